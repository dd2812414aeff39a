//! The FMI 2.0 modelDescription.xml, generated from the variable table, and the checks of
//! the table itself.

use super::text::{
    causality, escape, initial, start_text, variability, write_range,
    write_units_categories_experiment,
};
use crate::model::{Access, Causality, Model, Variable, VariableType, fmi2_variables};
use std::fmt::Write;

/// The FMI 2.0 modelDescription.xml with `guid` in its guid attribute.
pub fn description_with_guid<M: Model>(guid: &str) -> String {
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
