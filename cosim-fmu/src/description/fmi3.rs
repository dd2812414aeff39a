//! modelDescription.xml of an FMI 3.0 FMU, read into the same [`ModelDescription`] as an
//! FMI 2.0 one, so that systems, connections, recording and `--set` need not know the
//! version. What FMI 3.0 adds is mapped:
//! - the type elements (Float32/64, Int8 to UInt64, Boolean, String, Enumeration) to the
//!   exchange types Real, Integer, Boolean, String, Enumeration, with the FMI 3.0 type
//!   kept in [`Fmi3Place`] for the calls;
//! - an array variable to one variable per element, named `name[i]` (`name[i,j]`, ...,
//!   1-based, row-major, as FMI 3.0's structured names write them), each exchanged
//!   under an id of its own above every value reference of the FMU; its size from
//!   `<Dimension start>` or the start value of the structural parameter or constant
//!   `<Dimension valueReference>` names;
//! - ModelStructure's `<Output valueReference dependencies>` to the same dependencies;
//! - Clocks, clocked variables and an FMU without `<CoSimulation>` (Model Exchange or
//!   Scheduled Execution only) are refused by name; Binary variables are listed but not
//!   exchanged.

use super::model_description::{
    ArrayVariable, Causality, CoSimulation, DefaultExperiment, DescriptionError, Fmi3Layout,
    Fmi3Place, Fmi3Type, ModelDescription, OutputDependencies, ScalarVariable, Variability,
};
use super::xml::{flag, number, walk};
use std::collections::HashMap;

/// One variable element as read, before arrays are expanded.
struct Declared {
    name: String,
    vr: u32,
    kind: Fmi3Type,
    causality: Causality,
    variability: Variability,
    initial: Option<String>,
    start: Option<String>,
    unit: Option<String>,
    min: Option<f64>,
    max: Option<f64>,
    description: Option<String>,
    /// Dimension elements: Ok(size) or Err(value reference)
    dimensions: Vec<Result<usize, u32>>,
    /// Alias elements: other names (and descriptions) of the same variable
    aliases: Vec<(String, Option<String>)>,
    line: usize,
}

fn error(line: usize, message: String) -> DescriptionError {
    DescriptionError { line, message }
}

/// Parse and check an FMI 3.0 modelDescription.xml.
pub fn parse(text: &str) -> Result<ModelDescription, DescriptionError> {
    parse_configured(text, &[])
}

/// Parse and check an FMI 3.0 modelDescription.xml as an instance configured in
/// Configuration Mode sees it: each of `configured` names a structural parameter and the
/// value it is given (as text), which sizes the arrays that refer to it. An array whose
/// size a configured value changed keeps only a single start value (one for every
/// element); a list of start values written for the old size is dropped, and the
/// elements' values are the FMU's own (FMI 3.0 leaves them to it).
pub fn parse_configured(
    text: &str,
    configured: &[(String, String)],
) -> Result<ModelDescription, DescriptionError> {
    let mut root: Option<HashMap<String, String>> = None;
    let mut co_simulation: Option<CoSimulation> = None;
    let mut other_interfaces: Vec<&str> = Vec::new();
    let mut experiment = DefaultExperiment::default();
    let mut declared: Vec<Declared> = Vec::new();
    let mut binaries: Vec<String> = Vec::new();
    let mut binary_vrs: std::collections::HashSet<u32> = std::collections::HashSet::new();
    let mut outputs: Vec<(u32, Option<Vec<u32>>, usize)> = Vec::new();
    walk(text, |element| {
        let (tag, map, parent, grandparent, line) = (
            element.tag,
            &element.map,
            element.parent,
            element.grandparent,
            element.line,
        );
        match (tag, parent) {
            ("fmiModelDescription", None) => root = Some(map.clone()),
            ("CoSimulation", Some("fmiModelDescription")) => {
                let model_identifier = map.get("modelIdentifier").cloned().ok_or_else(|| {
                    error(
                        line,
                        "<CoSimulation> has no modelIdentifier attribute".into(),
                    )
                })?;
                co_simulation = Some(CoSimulation {
                    model_identifier,
                    can_handle_variable_communication_step_size: flag(
                        &map,
                        "canHandleVariableCommunicationStepSize",
                    ),
                    can_get_and_set_fmu_state: flag(&map, "canGetAndSetFMUState"),
                    can_serialize_fmu_state: flag(&map, "canSerializeFMUState"),
                    can_interpolate_inputs: false,
                    provides_directional_derivative: flag(&map, "providesDirectionalDerivatives"),
                    can_be_instantiated_only_once_per_process: flag(
                        &map,
                        "canBeInstantiatedOnlyOncePerProcess",
                    ),
                });
            }
            ("ModelExchange", Some("fmiModelDescription")) => {
                other_interfaces.push("ModelExchange")
            }
            ("ScheduledExecution", Some("fmiModelDescription")) => {
                other_interfaces.push("ScheduledExecution")
            }
            ("DefaultExperiment", Some("fmiModelDescription")) => {
                experiment = DefaultExperiment {
                    start_time: number(&map, "startTime", &tag, line)?,
                    stop_time: number(&map, "stopTime", &tag, line)?,
                    step_size: number(&map, "stepSize", &tag, line)?,
                };
            }
            ("Clock", Some("ModelVariables")) => {
                return Err(error(
                    line,
                    format!(
                        "variable {} is a Clock: FMUs with clocks need Event Mode and are not supported",
                        map.get("name").map_or("(unnamed)", |s| s.as_str())
                    ),
                ));
            }
            ("Binary", Some("ModelVariables")) => {
                binaries.push(map.get("name").cloned().unwrap_or_default());
                if let Some(vr) = map
                    .get("valueReference")
                    .and_then(|v| v.trim().parse::<u32>().ok())
                {
                    binary_vrs.insert(vr);
                }
            }
            (_, Some("ModelVariables")) => {
                let kind = Fmi3Type::parse(&tag).ok_or_else(|| {
                    error(
                        line,
                        if tag == "ScalarVariable" {
                            "<ScalarVariable> is FMI 2.0's: an FMI 3.0 description names each variable by its type (<Float64>, <Int32>, <Boolean>, ...)".to_string()
                        } else {
                            format!("<{tag}> is not an FMI 3.0 variable type")
                        },
                    )
                })?;
                let name = map
                    .get("name")
                    .cloned()
                    .ok_or_else(|| error(line, format!("<{tag}> has no name attribute")))?;
                if map.contains_key("clocks") {
                    return Err(error(
                        line,
                        format!(
                            "variable {name} is clocked (clocks=\"...\"): FMUs with clocks need Event Mode and are not supported"
                        ),
                    ));
                }
                let vr = map
                    .get("valueReference")
                    .ok_or_else(|| {
                        error(line, format!("<{tag} name=\"{name}\"> has no valueReference attribute"))
                    })?
                    .trim()
                    .parse::<u32>()
                    .map_err(|_| {
                        error(
                            line,
                            format!("<{tag} name=\"{name}\"> attribute valueReference is not an unsigned integer"),
                        )
                    })?;
                let causality = match map.get("causality") {
                    None => Causality::Local,
                    Some(c) => Causality::parse(c).ok_or_else(|| {
                        error(line, format!("<{tag} name=\"{name}\"> causality=\"{c}\" is not an FMI 3.0 causality"))
                    })?,
                };
                let variability = match map.get("variability") {
                    None if matches!(kind, Fmi3Type::Float32 | Fmi3Type::Float64) => {
                        Variability::Continuous
                    }
                    None => Variability::Discrete,
                    Some(v) => Variability::parse(v).ok_or_else(|| {
                        error(line, format!("<{tag} name=\"{name}\"> variability=\"{v}\" is not an FMI 3.0 variability"))
                    })?,
                };
                declared.push(Declared {
                    name,
                    vr,
                    kind,
                    causality,
                    variability,
                    initial: map.get("initial").cloned(),
                    start: map.get("start").cloned(),
                    unit: map.get("unit").cloned(),
                    min: number(&map, "min", &tag, line)?,
                    max: number(&map, "max", &tag, line)?,
                    description: map.get("description").cloned(),
                    dimensions: Vec::new(),
                    aliases: Vec::new(),
                    line,
                });
            }
            ("Dimension", Some(_)) if grandparent == Some("ModelVariables") => {
                let Some(variable) = declared.last_mut() else {
                    return Ok(());
                };
                let dimension = match (map.get("start"), map.get("valueReference")) {
                    (Some(start), None) => Ok(start.trim().parse::<usize>().map_err(|_| {
                        error(line, format!("variable {}: <Dimension start=\"{start}\"> is not a size", variable.name))
                    })?),
                    (None, Some(vr)) => Err(vr.trim().parse::<u32>().map_err(|_| {
                        error(line, format!("variable {}: <Dimension valueReference=\"{vr}\"> is not a value reference", variable.name))
                    })?),
                    _ => {
                        return Err(error(
                            line,
                            format!("variable {}: <Dimension> needs exactly one of start and valueReference", variable.name),
                        ));
                    }
                };
                variable.dimensions.push(dimension);
            }
            ("Alias", Some(_)) if grandparent == Some("ModelVariables") => {
                if let (Some(variable), Some(name)) = (declared.last_mut(), map.get("name")) {
                    variable
                        .aliases
                        .push((name.clone(), map.get("description").cloned()));
                }
            }
            ("Start", Some(_)) if grandparent == Some("ModelVariables") => {
                // String (and Binary) start values, one <Start value> per element
                if let Some(variable) = declared.last_mut() {
                    let value = map.get("value").cloned().unwrap_or_default();
                    variable.start = Some(match variable.start.take() {
                        None => value,
                        Some(before) => format!("{before}\u{0}{value}"),
                    });
                }
            }
            ("Output", Some("ModelStructure")) => {
                let vr = map
                    .get("valueReference")
                    .and_then(|v| v.trim().parse::<u32>().ok())
                    .ok_or_else(|| {
                        error(line, "<Output> needs a valueReference attribute".into())
                    })?;
                let dependencies = match map.get("dependencies") {
                    None => None,
                    Some(list) => Some(
                        list.split_whitespace()
                            .map(|d| d.parse::<u32>().ok())
                            .collect::<Option<Vec<u32>>>()
                            .ok_or_else(|| {
                                error(line, format!("<Output valueReference=\"{vr}\"> attribute dependencies=\"{list}\" is not a list of value references"))
                            })?,
                    ),
                };
                outputs.push((vr, dependencies, line));
            }
            _ => {}
        }
        Ok(())
    })?;
    let root = root.ok_or(error(1, "no <fmiModelDescription> root element".into()))?;
    let fmi_version = root.get("fmiVersion").cloned().unwrap_or_default();
    // FMI 3.0 and its patch releases (3.0.1, 3.0.2: the same schema); a later minor
    // version or a pre-release may change what this reader does not know
    let known = fmi_version == "3.0"
        || fmi_version
            .strip_prefix("3.0.")
            .is_some_and(|p| !p.is_empty() && p.bytes().all(|b| b.is_ascii_digit()));
    if !known {
        return Err(error(
            1,
            format!(
                "fmiVersion=\"{fmi_version}\": this program reads FMI 2.0 (\"2.0\") and FMI 3.0 (\"3.0\", \"3.0.1\", ...) modelDescriptions, not this version"
            ),
        ));
    }
    let token = root.get("instantiationToken").cloned().ok_or(error(
        1,
        "<fmiModelDescription> has no instantiationToken attribute".into(),
    ))?;
    let co_simulation = co_simulation.ok_or_else(|| {
        error(
            1,
            if other_interfaces.is_empty() {
                "no <CoSimulation> element: the FMU does not support co-simulation".to_string()
            } else {
                format!(
                    "no <CoSimulation> element: the FMU is {} only, and fes-ilc runs co-simulation FMUs",
                    other_interfaces.join(" and ")
                )
            },
        )
    })?;
    // value references are unique over all types in FMI 3.0
    let mut by_vr: HashMap<u32, usize> = HashMap::new();
    for (i, d) in declared.iter().enumerate() {
        if let Some(j) = by_vr.insert(d.vr, i) {
            return Err(error(
                d.line,
                format!(
                    "variables {} and {} share value reference {} (FMI 3.0 wants them unique)",
                    declared[j].name, d.name, d.vr
                ),
            ));
        }
    }
    let mut names = std::collections::HashSet::new();
    for d in &declared {
        for name in std::iter::once(&d.name).chain(d.aliases.iter().map(|(n, _)| n)) {
            if !names.insert(name.as_str()) {
                return Err(error(d.line, format!("variable name {name} is used twice")));
            }
        }
    }
    // the structural parameters' values as configured
    let mut reconfigured: std::collections::HashSet<u32> = std::collections::HashSet::new();
    for (name, value) in configured {
        let d = declared
            .iter_mut()
            .find(|d| &d.name == name)
            .ok_or_else(|| error(1, format!("no variable {name} to configure")))?;
        if d.causality != Causality::StructuralParameter {
            return Err(error(
                d.line,
                format!(
                    "{name} is a {} {}, not a structural parameter: it is not set in Configuration Mode",
                    d.variability, d.causality
                ),
            ));
        }
        if !d.dimensions.is_empty() {
            return Err(error(
                d.line,
                format!("{name} is an array: structural parameters are configured one value each"),
            ));
        }
        if d.start.as_deref().map(str::trim) != Some(value.trim()) {
            reconfigured.insert(d.vr);
        }
        d.start = Some(value.trim().to_string());
    }
    // array sizes: a number, or the start value of a structural parameter or constant
    let size_of = |d: &Declared,
                   dimension: &Result<usize, u32>|
     -> Result<(usize, String), DescriptionError> {
        match dimension {
            Ok(n) => Ok((*n, n.to_string())),
            Err(vr) => {
                let source = by_vr.get(vr).map(|i| &declared[*i]).ok_or_else(|| {
                    error(d.line, format!("variable {}: its Dimension refers to value reference {vr}, which no variable has", d.name))
                })?;
                if !(source.causality == Causality::StructuralParameter
                    || source.variability == Variability::Constant)
                {
                    return Err(error(
                        d.line,
                        format!(
                            "variable {}: its Dimension refers to {}, which is neither a structural parameter nor a constant",
                            d.name, source.name
                        ),
                    ));
                }
                let n = source
                    .start
                    .as_deref()
                    .and_then(|s| s.trim().parse::<usize>().ok())
                    .ok_or_else(|| {
                        error(
                            d.line,
                            format!(
                                "variable {}: the size {} has no start value that is a size",
                                d.name, source.name
                            ),
                        )
                    })?;
                Ok((n, source.name.clone()))
            }
        }
    };
    let mut next_id = declared
        .iter()
        .map(|d| d.vr)
        .max()
        .map_or(0, |m| m as u64 + 1);
    let mut variables: Vec<ScalarVariable> = Vec::new();
    let mut places: Vec<Fmi3Place> = Vec::new();
    let mut arrays = Vec::new();
    let mut elements_of: HashMap<u32, Vec<usize>> = HashMap::new();
    /// the most elements all arrays of one FMU may expand to: each becomes a variable of
    /// its own for the master (a name, a description, about 500 bytes), so that an
    /// FMU's description stays under half a gigabyte; checked before any is made
    const MAX_ELEMENTS: usize = 1_000_000;
    for d in &declared {
        let mut start_values: Vec<String> = match &d.start {
            None => Vec::new(),
            Some(s) if d.kind == Fmi3Type::String => s.split('\u{0}').map(str::to_string).collect(),
            Some(s) => s.split_whitespace().map(str::to_string).collect(),
        };
        let base = ScalarVariable {
            name: d.name.clone(),
            value_reference: d.vr,
            causality: d.causality,
            variability: d.variability,
            initial: d.initial.clone(),
            kind: d.kind.exchanged(),
            start: d.start.clone().map(|s| s.replace('\u{0}', " ")),
            unit: d.unit.clone(),
            min: d.min,
            max: d.max,
            description: d.description.clone(),
            line: d.line,
        };
        if d.dimensions.is_empty() {
            // an alias is another name of the same value (fmpy records both)
            let aliases = d.aliases.iter().map(|(name, description)| ScalarVariable {
                name: name.clone(),
                description: description.clone().or_else(|| base.description.clone()),
                ..base.clone()
            });
            let all: Vec<ScalarVariable> = std::iter::once(base.clone()).chain(aliases).collect();
            for variable in all {
                elements_of.entry(d.vr).or_default().push(variables.len());
                variables.push(variable);
                places.push(Fmi3Place {
                    vr: d.vr,
                    kind: d.kind,
                    element: None,
                });
            }
            continue;
        }
        let mut dimensions = Vec::new();
        let mut sizes_from = Vec::new();
        for dimension in &d.dimensions {
            let (n, from) = size_of(d, dimension)?;
            dimensions.push(n);
            sizes_from.push(from);
        }
        let count = dimensions
            .iter()
            .try_fold(1usize, |a, n| a.checked_mul(*n))
            .ok_or_else(|| {
                error(d.line, format!("variable {}: its dimensions {dimensions:?} give more elements than a number can count", d.name))
            })?;
        let sizes = sizes_from.join(" x ");
        if count == 0 {
            return Err(error(
                d.line,
                format!(
                    "variable {}: its size ({sizes}) is 0, an array of no elements, which the master can neither exchange nor record: give {sizes} a value of 1 or more",
                    d.name
                ),
            ));
        }
        if count > MAX_ELEMENTS - variables.len().min(MAX_ELEMENTS) {
            return Err(error(
                d.line,
                format!(
                    "variable {}: its {count} elements ({sizes}) would make {} variables of this FMU; at most {MAX_ELEMENTS} are allowed (each element is a variable of its own for the master)",
                    d.name,
                    variables.len().saturating_add(count)
                ),
            ));
        }
        let resized = d
            .dimensions
            .iter()
            .any(|x| matches!(x, Err(vr) if reconfigured.contains(vr)));
        if resized && start_values.len() > 1 && start_values.len() != count {
            // the start values were written for the size before configuration
            start_values.clear();
        }
        if !(start_values.is_empty() || start_values.len() == 1 || start_values.len() == count) {
            return Err(error(
                d.line,
                format!(
                    "variable {}: {} start values for an array of {count} elements",
                    d.name,
                    start_values.len()
                ),
            ));
        }
        arrays.push(ArrayVariable {
            name: d.name.clone(),
            value_reference: d.vr,
            kind: d.kind,
            causality: d.causality,
            dimensions: dimensions.clone(),
            sizes_from,
        });
        for index in 0..count {
            // row-major, 1-based subscripts
            let mut rest = index;
            let mut subscripts = vec![0usize; dimensions.len()];
            for (k, n) in dimensions.iter().enumerate().rev() {
                subscripts[k] = rest % n + 1;
                rest /= n;
            }
            let subscripts: Vec<String> = subscripts.iter().map(|s| s.to_string()).collect();
            let id = u32::try_from(next_id).map_err(|_| {
                error(
                    d.line,
                    "too many array elements for 32-bit value references".into(),
                )
            })?;
            next_id += 1;
            elements_of.entry(d.vr).or_default().push(variables.len());
            variables.push(ScalarVariable {
                name: format!("{}[{}]", d.name, subscripts.join(",")),
                value_reference: id,
                start: match start_values.len() {
                    0 => None,
                    1 => Some(start_values[0].clone()),
                    _ => Some(start_values[index].clone()),
                },
                ..base.clone()
            });
            places.push(Fmi3Place {
                vr: d.vr,
                kind: d.kind,
                element: Some((index, count)),
            });
        }
    }
    let mut output_dependencies = Vec::new();
    for (vr, dependencies, line) in outputs {
        // a Binary output is listed but not exchanged
        if binary_vrs.contains(&vr) {
            continue;
        }
        let dependencies = dependencies.map(|list| {
            list.into_iter()
                .filter(|d| !binary_vrs.contains(d))
                .collect::<Vec<u32>>()
        });
        let Some(elements) = elements_of.get(&vr) else {
            return Err(error(
                line,
                format!("<Output valueReference=\"{vr}\"> refers to no variable"),
            ));
        };
        let dependencies = match dependencies {
            None => None,
            Some(list) => {
                let mut indices = Vec::new();
                for d in list {
                    indices.extend(elements_of.get(&d).ok_or_else(|| {
                        error(line, format!("<Output valueReference=\"{vr}\"> depends on value reference {d}, which no variable has"))
                    })?);
                }
                Some(indices)
            }
        };
        for e in elements {
            output_dependencies.push(OutputDependencies {
                variable: *e,
                dependencies: dependencies.clone(),
            });
        }
    }
    Ok(ModelDescription {
        fmi_version,
        model_name: root.get("modelName").cloned().unwrap_or_default(),
        guid: token,
        description: root.get("description").cloned(),
        generation_tool: root.get("generationTool").cloned(),
        co_simulation,
        default_experiment: experiment,
        outputs: output_dependencies,
        fmi3: Some(Fmi3Layout::new(&variables, places, arrays, binaries)),
        variables,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::description::VariableType;

    #[test]
    fn reads_our_controller_with_its_arrays() {
        let d = crate::description::parse(include_str!(
            "../../../modelDescription/fmi3/FesController.xml"
        ))
        .unwrap();
        assert_eq!(d.fmi_version, "3.0");
        let layout = d.fmi3.as_ref().unwrap();
        let offset = layout
            .arrays
            .iter()
            .find(|a| a.name == "trialLearnedOffset")
            .unwrap();
        assert_eq!(offset.dimensions, vec![201]);
        assert_eq!(offset.sizes_from, vec!["samplesPerTrial".to_string()]);
        let first = d.variable("trialLearnedOffset[1]").unwrap();
        let last = d.variable("trialLearnedOffset[201]").unwrap();
        assert_eq!(first.kind, VariableType::Real);
        assert!(
            first.value_reference > 999_999 && last.value_reference == first.value_reference + 200
        );
        // the scalar variables keep their value references
        assert_eq!(d.variable("stimulation").unwrap().value_reference, 10);
        let stimulation = d
            .variables
            .iter()
            .position(|v| v.name == "stimulation")
            .unwrap();
        let position = d
            .variables
            .iter()
            .position(|v| v.name == "position")
            .unwrap();
        let f = d.feedthrough();
        let (_, deps) = f.iter().find(|(o, _)| *o == stimulation).unwrap();
        assert!(deps.contains(&position));
    }

    #[test]
    fn clocks_and_model_exchange_only_are_refused_by_name() {
        let clock = r#"<fmiModelDescription fmiVersion="3.0" instantiationToken="t"><CoSimulation modelIdentifier="m"/>
<ModelVariables><Clock name="tick" valueReference="1" causality="input"/></ModelVariables></fmiModelDescription>"#;
        let e = crate::description::parse(clock).unwrap_err();
        assert!(e.message.contains("tick is a Clock"), "{e}");
        assert_eq!(e.line, 2);
        let me = r#"<fmiModelDescription fmiVersion="3.0" instantiationToken="t"><ModelExchange modelIdentifier="m"/></fmiModelDescription>"#;
        let e = crate::description::parse(me).unwrap_err();
        assert!(e.message.contains("ModelExchange only"), "{e}");
    }

    #[test]
    fn a_configured_structural_parameter_resizes_its_arrays() {
        let text = include_str!("../../../modelDescription/fmi3/FesController.xml");
        let configured = [("samplesPerTrial".to_string(), "101".to_string())];
        let d = parse_configured(text, &configured).unwrap();
        let layout = d.fmi3.as_ref().unwrap();
        for name in [
            "trialLearnedOffset",
            "trialConstraint",
            "initialLearnedOffset",
            "initialConstraintProfile",
        ] {
            let array = layout.arrays.iter().find(|a| a.name == name).unwrap();
            assert_eq!(array.dimensions, vec![101], "{name}");
            assert!(d.variable(&format!("{name}[101]")).is_some(), "{name}");
            assert!(d.variable(&format!("{name}[102]")).is_none(), "{name}");
        }
        // the 201 start values written for the old size are dropped, not misapplied
        assert_eq!(d.variable("initialLearnedOffset[1]").unwrap().start, None);
        assert_eq!(
            d.variable("samplesPerTrial").unwrap().start.as_deref(),
            Some("101")
        );
        // the whole description is as before around the arrays
        let before = parse(text).unwrap();
        assert_eq!(d.variables.len(), before.variables.len() - 4 * 100);
        assert_eq!(
            d.variable("stimulation").unwrap().value_reference,
            before.variable("stimulation").unwrap().value_reference
        );
        // the start value again: nothing resized, the start values stand
        let same = parse_configured(text, &[("samplesPerTrial".into(), "201".into())]).unwrap();
        assert_eq!(
            same.variable("initialLearnedOffset[1]")
                .unwrap()
                .start
                .as_deref(),
            Some("0.0")
        );
        // only structural parameters are configured, and only by a name they have
        let e = parse_configured(text, &[("trialDuration".into(), "5".into())]).unwrap_err();
        assert!(e.message.contains("not a structural parameter"), "{e}");
        let e = parse_configured(text, &[("samples".into(), "5".into())]).unwrap_err();
        assert!(e.message.contains("no variable samples"), "{e}");
        for version in ["3.1", "3.0-beta.2", "3.0.", "3"] {
            let e = parse(&text.replacen(
                "fmiVersion=\"3.0\"",
                &format!("fmiVersion=\"{version}\""),
                1,
            ))
            .unwrap_err();
            assert!(
                e.message
                    .contains(&format!("fmiVersion=\"{version}\": this program reads")),
                "{e}"
            );
        }
        assert!(parse(&text.replacen("fmiVersion=\"3.0\"", "fmiVersion=\"3.0.2\"", 1)).is_ok());
        let e = parse_configured(text, &[("samplesPerTrial".into(), "-1".into())]).unwrap_err();
        assert!(e.message.contains("no start value that is a size"), "{e}");
        // sizes bounded before any element is made, with the true count; 0 named as 0
        for (n, words) in [
            (
                "18446744073709551615",
                "its 18446744073709551615 elements (samplesPerTrial) would make 18446744073709551615 variables",
            ),
            (
                "1000001",
                // (the count adds the controller's scalar variables, which grow with it)
                "its 1000001 elements (samplesPerTrial) would make 10000",
            ),
            (
                "300000",
                "variable initialConstraintProfile: its 300000 elements (samplesPerTrial) would make 12000",
            ),
            (
                "0",
                "variable trialLearnedOffset: its size (samplesPerTrial) is 0, an array of no elements",
            ),
        ] {
            let e = parse_configured(text, &[("samplesPerTrial".into(), n.into())]).unwrap_err();
            assert!(e.message.contains(words), "{n}: {e}");
        }
    }

    #[test]
    fn two_dimensional_arrays_expand_row_major() {
        let text = r#"<fmiModelDescription fmiVersion="3.0" instantiationToken="t"><CoSimulation modelIdentifier="m"/>
<ModelVariables><Float64 name="A" valueReference="3" causality="parameter" variability="tunable" start="1 2 3 4 5 6"><Dimension start="2"/><Dimension start="3"/></Float64></ModelVariables></fmiModelDescription>"#;
        let d = crate::description::parse(text).unwrap();
        let names: Vec<&str> = d.variables.iter().map(|v| v.name.as_str()).collect();
        assert_eq!(
            names,
            ["A[1,1]", "A[1,2]", "A[1,3]", "A[2,1]", "A[2,2]", "A[2,3]"]
        );
        assert_eq!(d.variable("A[2,1]").unwrap().start.as_deref(), Some("4"));
        let bad = text.replace("1 2 3 4 5 6", "1 2");
        let e = crate::description::parse(&bad).unwrap_err();
        assert!(
            e.message.contains("2 start values for an array of 6"),
            "{e}"
        );
    }
}
