//! The FMI 3.0 modelDescription.xml, generated from the same variable table as the FMI
//! 2.0 one ([`super::fmi2`]): the same names, units, ranges, start values and
//! dependencies; FMI 3.0's type names (Float64, Int32, Boolean, String, UInt64), value
//! references unique over all types ([`Variable::fmi3_vr`]), the rows only FMI 3.0 can
//! carry (arrays sized by a structural parameter), display units, and the independent
//! variable `time` that FMI 3.0 asks every FMU to declare.

use super::text::{escape, initial, start_text, write_range, write_units_categories_experiment};
use crate::model::{Access, Causality, Model, Variability, Variable};
use std::fmt::Write;

/// The FMI 3.0 `initial` attribute, where one is written (the same table as FMI 2.0's;
/// a structural parameter is exact).
fn initial3<M>(variable: &Variable<M>) -> Option<&'static str> {
    initial(variable)
}

/// The FMI 3.0 modelDescription.xml with `token` as its instantiationToken.
pub fn description_with_token<M: Model>(token: &str) -> String {
    let defaults = M::default();
    let variables = M::variables();
    let mut xml = String::new();
    let w = &mut xml;
    let _ = writeln!(w, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        w,
        r#"<fmiModelDescription fmiVersion="3.0" modelName="{}" instantiationToken="{}" description="{}" generationTool="fes-ilc fmi-boundary {}" variableNamingConvention="flat">"#,
        escape(M::MODEL_NAME),
        escape(token),
        escape(M::DESCRIPTION),
        env!("CARGO_PKG_VERSION")
    );
    let _ = writeln!(
        w,
        r#"  <CoSimulation modelIdentifier="{}" canHandleVariableCommunicationStepSize="{}" canGetAndSetFMUState="true" canSerializeFMUState="true" providesDirectionalDerivatives="false" providesAdjointDerivatives="false" hasEventMode="false" maxOutputDerivativeOrder="0" canReturnEarlyAfterIntermediateUpdate="false" providesIntermediateUpdate="false" providesEvaluateDiscreteStates="false"/>"#,
        escape(M::MODEL_IDENTIFIER),
        M::VARIABLE_STEP
    );
    write_units_categories_experiment::<M>(w, true);
    let _ = writeln!(w, "  <ModelVariables>");
    let _ = writeln!(
        w,
        r#"    <Float64 name="time" valueReference="{}" causality="independent" variability="continuous" description="Simulation time" unit="s"/>"#,
        M::TIME_VALUE_REFERENCE
    );
    let vr_of = |name: &str| {
        variables
            .iter()
            .find(|v| v.name == name)
            .map(|v| v.fmi3_vr())
            .unwrap_or_else(|| panic!("{}: {name} is not a variable", M::MODEL_NAME))
    };
    for variable in variables {
        let kind = variable.fmi3_type();
        let mut attributes = format!(
            r#"name="{}" valueReference="{}" causality="{}""#,
            escape(variable.name),
            variable.fmi3_vr(),
            variable.causality.name(),
        );
        // FMI 3.0's default variability is continuous for Float64 and discrete for the
        // rest; written always, as the FMI 2.0 file does
        let _ = write!(
            attributes,
            r#" variability="{}""#,
            variable.variability.name()
        );
        if let Some(initial) = initial3(variable) {
            let _ = write!(attributes, r#" initial="{initial}""#);
        }
        let _ = write!(
            attributes,
            r#" description="{}""#,
            escape(variable.description)
        );
        if let Some(unit) = variable.unit {
            let _ = write!(attributes, r#" unit="{}""#, escape(unit));
        }
        if matches!(kind, "Float64" | "Int32" | "UInt64") {
            write_range(&mut attributes, variable, kind != "Float64");
        }
        let start = variable
            .has_start()
            .then(|| start_text(variable, &defaults));
        let string = matches!(variable.access, Access::String { .. });
        if let (Some(start), false) = (&start, string) {
            let _ = write!(attributes, r#" start="{}""#, escape(start));
        }
        let dimension = variable.dimension();
        if dimension.is_none() && !(string && start.is_some()) {
            let _ = writeln!(w, "    <{kind} {attributes}/>");
            continue;
        }
        let _ = writeln!(w, "    <{kind} {attributes}>");
        if let (true, Some(start)) = (string, &start) {
            let _ = writeln!(w, r#"      <Start value="{}"/>"#, escape(start));
        }
        if let Some(dimension) = dimension {
            let _ = writeln!(
                w,
                r#"      <Dimension valueReference="{}"/>"#,
                vr_of(dimension)
            );
        }
        let _ = writeln!(w, "    </{kind}>");
    }
    let _ = writeln!(w, "  </ModelVariables>");
    let _ = writeln!(w, "  <ModelStructure>");
    for variable in variables
        .iter()
        .filter(|v| v.causality == Causality::Output)
    {
        let mut dependencies: Vec<u32> = variable.depends_on.iter().map(|n| vr_of(n)).collect();
        dependencies.sort_unstable();
        let list: Vec<String> = dependencies.iter().map(|d| d.to_string()).collect();
        let kinds: Vec<&str> = dependencies.iter().map(|_| "dependent").collect();
        let _ = writeln!(
            w,
            r#"    <Output valueReference="{}" dependencies="{}" dependenciesKind="{}"/>"#,
            variable.fmi3_vr(),
            list.join(" "),
            kinds.join(" ")
        );
    }
    // the outputs and calculated parameters are the initial unknowns; their
    // dependencies left unspecified (on every known), which is always correct
    for variable in variables.iter().filter(|v| {
        matches!(
            v.causality,
            Causality::Output | Causality::CalculatedParameter
        )
    }) {
        let _ = writeln!(
            w,
            r#"    <InitialUnknown valueReference="{}"/>"#,
            variable.fmi3_vr()
        );
    }
    let _ = writeln!(w, "  </ModelStructure>");
    let _ = writeln!(w, "</fmiModelDescription>");
    xml
}

/// The problems of a table that only FMI 3.0 sees: the time variable's value reference
/// taken, a Boolean or Integer declared continuous (FMI 3.0 allows that for Float64
/// only). [`super::fmi2::check_table`] checks the rest.
pub fn check_table<M: Model>() -> Vec<String> {
    let mut problems = Vec::new();
    for variable in M::variables() {
        if variable.fmi3_vr() == M::TIME_VALUE_REFERENCE {
            problems.push(format!(
                "{} uses value reference {}, which FMI 3.0's time variable has (Model::TIME_VALUE_REFERENCE)",
                variable.name,
                M::TIME_VALUE_REFERENCE
            ));
        }
        if variable.variability == Variability::Continuous && variable.fmi3_type() != "Float64" {
            problems.push(format!(
                "{} is a continuous {}: FMI 3.0 allows continuous Float64 only",
                variable.name,
                variable.fmi3_type()
            ));
        }
    }
    problems
}
