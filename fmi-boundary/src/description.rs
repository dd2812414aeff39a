//! modelDescription.xml generated from a model's variable table.

use crate::model::{Access, Causality, Model, Variability, Variable, VariableType, fmi2_variables};
use std::fmt::Write;

/// Log categories every FMU of this layer declares.
pub const LOG_CATEGORIES: [(&str, &str); 3] = [
    (
        "logEvents",
        "Trial boundaries, learning updates and other model events",
    ),
    ("logStatusWarning", "Warnings (always logged)"),
    ("logStatusError", "Errors (always logged)"),
];

/// A variable's ` min="..." max="..."` attributes, where it has them: integers without a
/// fraction, reals as Rust prints them exactly.
pub(crate) fn write_range<M: Model>(
    attributes: &mut String,
    variable: &Variable<M>,
    integer: bool,
) {
    let number = |v: f64| {
        if integer {
            format!("{}", v as i64)
        } else {
            format!("{v:?}")
        }
    };
    if let Some(min) = variable.min {
        let _ = write!(attributes, r#" min="{}""#, number(min));
    }
    if let Some(max) = variable.max {
        let _ = write!(attributes, r#" max="{}""#, number(max));
    }
}

pub(crate) fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            _ => out.push(c),
        }
    }
    out
}

fn causality(c: Causality) -> &'static str {
    c.name()
}

fn variability(v: Variability) -> &'static str {
    v.name()
}

/// The `initial` attribute this layer writes (FMI 2.0 table of legal combinations).
pub fn initial<M>(variable: &Variable<M>) -> Option<&'static str> {
    match variable.causality {
        Causality::Parameter => Some("exact"),
        Causality::CalculatedParameter | Causality::Output => Some("calculated"),
        Causality::StructuralParameter => Some("exact"),
        Causality::Input | Causality::Local | Causality::Independent => None,
    }
}

/// Start value of a variable as text, read from the model's default instance.
pub fn start_text<M: Model>(variable: &Variable<M>, defaults: &M) -> String {
    match variable.access {
        Access::Real { get, .. } => format!("{:?}", get(defaults)),
        Access::Integer { get, .. } => get(defaults).to_string(),
        Access::Boolean { get, .. } => get(defaults).to_string(),
        Access::String { get, .. } => get(defaults).to_string(),
        Access::UInt64 { get, .. } => get(defaults).to_string(),
        Access::RealArray { get, .. } => {
            let values: Vec<String> = get(defaults).iter().map(|v| format!("{v:?}")).collect();
            values.join(" ")
        }
    }
}

/// The GUID of a model: derived from its modelDescription (written with a placeholder
/// in the guid attribute), so that any change of the interface (a variable, a unit, a
/// default, a description) changes the GUID, and no GUID is typed by hand. 128 bits of
/// two FNV-1a hashes, written as {8-4-4-4-12} hexadecimal digits.
pub fn guid<M: Model>() -> String {
    cached_token::<M>(false, || description_with_guid::<M>("{}"))
}

/// The FMI 3.0 instantiationToken: as [`guid`], from the FMI 3.0 modelDescription.
pub fn instantiation_token<M: Model>() -> String {
    cached_token::<M>(true, || {
        crate::description3::description_with_token::<M>("{}")
    })
}

fn cached_token<M: Model>(fmi3: bool, text: impl FnOnce() -> String) -> String {
    use std::collections::HashMap;
    use std::sync::{Mutex, OnceLock};
    static CACHE: OnceLock<Mutex<HashMap<(&'static str, bool), String>>> = OnceLock::new();
    let cache = CACHE.get_or_init(|| Mutex::new(HashMap::new()));
    let mut cache = cache.lock().unwrap_or_else(|e| e.into_inner());
    cache
        .entry((M::MODEL_IDENTIFIER, fmi3))
        .or_insert_with(|| {
            let text = text();
            let (a, b) = (
                crate::model::fnv1a(crate::model::FNV_OFFSET, text.as_bytes()),
                crate::model::fnv1a(0x6c62_272e_07bb_0142, text.as_bytes()),
            );
            format!(
                "{{{:08x}-{:04x}-{:04x}-{:04x}-{:012x}}}",
                a >> 32,
                (a >> 16) & 0xffff,
                a & 0xffff,
                b >> 48,
                b & 0xffff_ffff_ffff
            )
        })
        .clone()
}

/// Generate the complete modelDescription.xml.
pub fn model_description<M: Model>() -> String {
    description_with_guid::<M>(&guid::<M>())
}

fn description_with_guid<M: Model>(guid: &str) -> String {
    let defaults = M::default();
    let variables: Vec<&Variable<M>> = fmi2_variables(M::variables()).collect();
    let mut xml = String::new();
    let w = &mut xml;
    let _ = writeln!(w, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        w,
        r#"<fmiModelDescription fmiVersion="2.0" modelName="{}" guid="{}" description="{}" generationTool="fes-ilc fmi-boundary {}" variableNamingConvention="flat" numberOfEventIndicators="0">"#,
        escape(M::MODEL_NAME),
        escape(guid),
        escape(M::DESCRIPTION),
        env!("CARGO_PKG_VERSION")
    );
    let _ = writeln!(
        w,
        r#"  <CoSimulation modelIdentifier="{}" canHandleVariableCommunicationStepSize="{}" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>"#,
        escape(M::MODEL_IDENTIFIER),
        M::VARIABLE_STEP
    );
    write_units_categories_experiment::<M>(w, false);
    let _ = writeln!(w, "  <ModelVariables>");
    for (index, variable) in variables.iter().enumerate() {
        let _ = writeln!(w, "    <!-- index {} -->", index + 1);
        let mut attributes = format!(
            r#"name="{}" valueReference="{}" causality="{}" variability="{}""#,
            escape(variable.name),
            variable.value_reference,
            causality(variable.causality),
            variability(variable.variability)
        );
        if let Some(initial) = initial(variable) {
            let _ = write!(attributes, r#" initial="{initial}""#);
        }
        let _ = write!(
            attributes,
            r#" description="{}""#,
            escape(variable.description)
        );
        let mut type_attributes = String::new();
        if let Some(unit) = variable.unit {
            let _ = write!(type_attributes, r#" unit="{}""#, escape(unit));
        }
        if variable.base_type() != VariableType::Boolean {
            write_range(
                &mut type_attributes,
                variable,
                variable.base_type() == VariableType::Integer,
            );
        }
        if variable.has_start() {
            let _ = write!(
                type_attributes,
                r#" start="{}""#,
                escape(&start_text(variable, &defaults))
            );
        }
        let _ = writeln!(w, "    <ScalarVariable {attributes}>");
        let _ = writeln!(
            w,
            "      <{}{type_attributes}/>",
            variable.base_type().name()
        );
        let _ = writeln!(w, "    </ScalarVariable>");
    }
    let _ = writeln!(w, "  </ModelVariables>");
    let _ = writeln!(w, "  <ModelStructure>");
    let index_of = |name: &str| {
        variables
            .iter()
            .position(|v| v.name == name)
            .map(|i| i + 1)
            .unwrap_or_else(|| panic!("{}: dependency {name} is not a variable", M::MODEL_NAME))
    };
    let outputs: Vec<usize> = (0..variables.len())
        .filter(|i| variables[*i].causality == Causality::Output)
        .collect();
    let _ = writeln!(w, "    <Outputs>");
    for i in &outputs {
        let mut dependencies: Vec<usize> = variables[*i]
            .depends_on
            .iter()
            .map(|n| index_of(n))
            .collect();
        dependencies.sort_unstable();
        let list: Vec<String> = dependencies.iter().map(|d| d.to_string()).collect();
        let kinds: Vec<&str> = dependencies.iter().map(|_| "dependent").collect();
        let _ = writeln!(
            w,
            r#"      <Unknown index="{}" dependencies="{}" dependenciesKind="{}"/>"#,
            i + 1,
            list.join(" "),
            kinds.join(" ")
        );
    }
    let _ = writeln!(w, "    </Outputs>");
    // Outputs and calculated parameters with initial="calculated" are the
    // InitialUnknowns of a co-simulation FMU; their dependencies are left
    // unspecified (depend on all knowns), which is always correct.
    let _ = writeln!(w, "    <InitialUnknowns>");
    for (i, variable) in variables.iter().enumerate() {
        if matches!(
            variable.causality,
            Causality::Output | Causality::CalculatedParameter
        ) {
            let _ = writeln!(w, r#"      <Unknown index="{}"/>"#, i + 1);
        }
    }
    let _ = writeln!(w, "    </InitialUnknowns>");
    let _ = writeln!(w, "  </ModelStructure>");
    let _ = writeln!(w, "</fmiModelDescription>");
    xml
}

/// UnitDefinitions (with display units when `display_units`: FMI 3.0), LogCategories and
/// DefaultExperiment: the same in both versions' modelDescriptions.
pub(crate) fn write_units_categories_experiment<M: Model>(w: &mut String, display_units: bool) {
    let experiment = M::default_experiment();
    let _ = writeln!(w, "  <UnitDefinitions>");
    for unit in M::units() {
        let mut base: String = unit
            .exponents
            .iter()
            .filter(|(_, e)| *e != 0)
            .map(|(name, e)| format!(r#" {name}="{e}""#))
            .collect();
        if unit.factor != 1.0 {
            let _ = write!(base, r#" factor="{:?}""#, unit.factor);
        }
        let _ = writeln!(w, r#"    <Unit name="{}">"#, escape(unit.name));
        let _ = writeln!(w, "      <BaseUnit{base}/>");
        if let (true, Some((name, factor))) = (display_units, unit.display) {
            let _ = writeln!(
                w,
                r#"      <DisplayUnit name="{}" factor="{factor:?}"/>"#,
                escape(name)
            );
        }
        let _ = writeln!(w, "    </Unit>");
    }
    let _ = writeln!(w, "  </UnitDefinitions>");
    let _ = writeln!(w, "  <LogCategories>");
    for (name, description) in LOG_CATEGORIES {
        let _ = writeln!(
            w,
            r#"    <Category name="{name}" description="{}"/>"#,
            escape(description)
        );
    }
    let _ = writeln!(w, "  </LogCategories>");
    let _ = writeln!(
        w,
        r#"  <DefaultExperiment startTime="{:?}" stopTime="{:?}" stepSize="{:?}"/>"#,
        experiment.start_time, experiment.stop_time, experiment.step_size
    );
}

/// Check a variable table for mistakes that would make an invalid FMU: duplicate
/// names or value references (per base type), dependencies on non-inputs, units not
/// declared. Returns every problem found.
pub fn check_table<M: Model>() -> Vec<String> {
    let variables = M::variables();
    let mut problems = Vec::new();
    for (i, a) in variables.iter().enumerate() {
        for b in &variables[i + 1..] {
            if a.name == b.name {
                problems.push(format!("duplicate variable name {}", a.name));
            }
            if a.value_reference == b.value_reference
                && a.base_type() == b.base_type()
                && !a.fmi3_only()
                && !b.fmi3_only()
            {
                problems.push(format!(
                    "{} and {} share value reference {}",
                    a.name, b.name, a.value_reference
                ));
            }
        }
        for dependency in a.depends_on {
            match variables.iter().find(|v| v.name == *dependency) {
                Some(v) if v.causality == Causality::Input => {}
                _ => problems.push(format!(
                    "{} depends on {dependency}, which is not an input",
                    a.name
                )),
            }
        }
        if let Some(unit) = a.unit {
            if !M::units().iter().any(|u| u.name == unit) {
                problems.push(format!(
                    "{} uses unit {unit}, which is not declared",
                    a.name
                ));
            }
        }
        for b in &variables[i + 1..] {
            if a.fmi3_vr() == b.fmi3_vr() {
                problems.push(format!(
                    "{} and {} share the FMI 3.0 value reference {} (FMI 3.0 wants them unique over all types: give one .fmi3_value_reference)",
                    a.name,
                    b.name,
                    a.fmi3_vr()
                ));
            }
        }
        if let Some(dimension) = a.dimension() {
            match variables.iter().find(|v| v.name == dimension) {
                Some(v)
                    if v.causality == Causality::StructuralParameter
                        && matches!(v.access, Access::UInt64 { .. }) => {}
                _ => problems.push(format!(
                    "{}: its dimension {dimension} is not a UInt64 structural parameter",
                    a.name
                )),
            }
        }
        let settable = a.settable();
        let should_be_settable = a.has_start();
        if settable != should_be_settable {
            problems.push(format!(
                "{}: causality {:?} but setter {}",
                a.name,
                a.causality,
                if settable { "present" } else { "missing" }
            ));
        }
    }
    problems
}
