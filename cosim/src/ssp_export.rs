//! Writing a loaded system as an SSP 1.0 archive: SystemStructure.ssd, the FMUs under
//! resources/, and one parameter set (.ssv) per component that has parameters.
//!
//! What goes where, for the tools that read it:
//! - components, connectors and connections (with their transformations) as SSP 1.0 says;
//! - the parameters (the system's and the run's overrides) as a ParameterBinding on each
//!   component, whose source is `resources/<component>.ssv` (libcosim reads bindings on
//!   components only; fmpy's `simulate_ssp` reads none and takes a `parameter_set`);
//! - start and stop in ssd:DefaultExperiment, the stop being trials x (trial duration +
//!   step) for a system given by trials;
//! - the step, which SSP 1.0 cannot hold, in two annotations of ssd:DefaultExperiment: the
//!   Open Simulation Platform's `osp:FixedStepAlgorithm baseStepSize` (read by libcosim)
//!   and this program's `fes:Experiment step` (with the trial duration, the trial count,
//!   the recorded signals and the per-trial metrics, so that `fes-ilc run` of the archive
//!   is the run of the system it came from).

use crate::simulation::{LoadedSystem, RunOptions};
use cosim_algorithm::Transformation;
use cosim_base::error::Error;
use cosim_fmu::description::VariableType;
use cosim_system::ssp::read::{FES_ILC_ANNOTATION, OSP_ANNOTATION, SSD_NAME};
use cosim_system::ssp::xml::{self, Node};
use cosim_system::value::Value;
use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;

/// What an export wrote, for messages.
#[derive(Debug, Clone)]
pub struct Exported {
    pub components: usize,
    pub connections: usize,
    pub parameters: usize,
    pub step: f64,
    pub stop_time: f64,
}

/// An xs:double that reads back as the same f64 (Rust's shortest round-trip form).
fn number(x: f64) -> String {
    format!("{x:?}")
}

fn type_node(kind: VariableType) -> Node {
    Node::new(match kind {
        VariableType::Real => "ssc:Real",
        VariableType::Integer => "ssc:Integer",
        VariableType::Boolean => "ssc:Boolean",
        VariableType::String => "ssc:String",
        // an Enumeration connector would need its ssc:Enumeration declared in the SSD;
        // as an Integer it means the same to an FMI 2.0 master
        VariableType::Enumeration => "ssc:Integer",
    })
}

fn value_node(value: &Value, kind: VariableType) -> Node {
    match (value, kind) {
        (Value::Boolean(b), _) => Node::new("ssv:Boolean").attribute("value", b.to_string()),
        (Value::Integer(i), VariableType::Real) => {
            Node::new("ssv:Real").attribute("value", number(*i as f64))
        }
        (Value::Integer(i), _) => Node::new("ssv:Integer").attribute("value", i.to_string()),
        (Value::Real(x), _) => Node::new("ssv:Real").attribute("value", number(*x)),
        (Value::String(text), _) => Node::new("ssv:String").attribute("value", text.clone()),
    }
}

/// Refuse a document with a value XML 1.0 cannot hold (a control character in a name).
fn unwritable(document: &Node, file: &Path) -> Result<(), Error> {
    match xml::unwritable(document) {
        Some((element, key, value)) => Err(Error::Input(format!(
            "{}: {element} {key}={value:?} holds a character that XML 1.0 does not allow; rename it",
            file.display()
        ))),
        None => Ok(()),
    }
}

/// Write `loaded`, with the run options' step and overrides, to `out` (an `.ssp`),
/// through a sibling file and a rename: a failure leaves nothing half-written.
pub fn export(loaded: &LoadedSystem, options: &RunOptions, out: &Path) -> Result<Exported, Error> {
    // never over the system itself, one of its FMUs, a device, a FIFO or a link
    let inputs = loaded.input_files();
    crate::output::check_output_file(out, &inputs)?;
    let system = &loaded.system;
    let spec = &system.spec;
    let descriptions = loaded.descriptions();
    let (start, stop, step, _) = loaded.timing(options)?;
    let connections = system.connections(&descriptions)?;
    let recorded: Vec<String> = loaded
        .recorded(&descriptions)?
        .into_iter()
        .map(|(name, _)| name)
        .collect();
    let name = system
        .file
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "system".into());

    // the FMUs, one copy per file, named by their file names
    let mut resources: Vec<(String, std::path::PathBuf)> = Vec::new();
    let mut sources = Vec::new();
    for i in 0..spec.fmu.len() {
        let path = system.fmu_path(i);
        if let Some((entry, _)) = resources.iter().find(|(_, p)| *p == path) {
            sources.push(entry.clone());
            continue;
        }
        let file = path
            .file_name()
            .map(|f| f.to_string_lossy().into_owned())
            .unwrap_or_else(|| format!("component{i}.fmu"));
        let mut entry = format!("resources/{file}");
        if resources.iter().any(|(e, _)| *e == entry) {
            entry = format!("resources/{i}_{file}");
        }
        resources.push((entry.clone(), path));
        sources.push(entry);
    }

    // parameters: the system's, then the overrides (which win)
    let mut parameter_sets: Vec<BTreeMap<usize, Value>> = Vec::new();
    for (i, d) in descriptions.iter().enumerate() {
        let mut set: BTreeMap<usize, Value> = system.parameters(i, d)?.into_iter().collect();
        for (fmu, parameter, value) in &options.overrides {
            if fmu == spec.fmu[i].name.get_ref() {
                let v = d
                    .variables
                    .iter()
                    .position(|x| &x.name == parameter)
                    .ok_or_else(|| {
                        Error::Input(format!(
                            "{fmu} ({}) has no parameter {parameter}",
                            d.model_name
                        ))
                    })?;
                set.insert(v, value.clone());
            }
        }
        parameter_sets.push(set);
    }

    let mut elements = Vec::new();
    let mut ssv_files = Vec::new();
    let mut parameter_count = 0;
    for (i, d) in descriptions.iter().enumerate() {
        let component = spec.fmu[i].name.get_ref();
        let fed: Vec<usize> = connections
            .iter()
            .filter(|c| c.to.component == i)
            .map(|c| c.to.variable)
            .collect();
        // inputs that are connected (a master that drives every declared input, as
        // fmpy's does, would otherwise overwrite the others with 0), every output that
        // can be exchanged, and the parameters that are set
        let connectors: Vec<Node> = d
            .variables
            .iter()
            .enumerate()
            .filter_map(|(v, x)| {
                let kind = match x.causality.name() {
                    "input" if fed.contains(&v) => "input",
                    "output" if x.kind != VariableType::String => "output",
                    "parameter" if parameter_sets[i].contains_key(&v) => "parameter",
                    _ => return None,
                };
                Some(
                    Node::new("ssd:Connector")
                        .attribute("name", x.name.clone())
                        .attribute("kind", kind)
                        .child(type_node(x.kind)),
                )
            })
            .collect();
        let mut node = Node::new("ssd:Component")
            .attribute("name", component.clone())
            .attribute("type", "application/x-fmu-sharedlibrary")
            .attribute("source", sources[i].clone())
            .attribute("implementation", "CoSimulation");
        if !connectors.is_empty() {
            node = node.child(Node::new("ssd:Connectors").children(connectors));
        }
        if !parameter_sets[i].is_empty() {
            let file = format!("resources/{component}.ssv");
            let parameters = parameter_sets[i].iter().map(|(v, value)| {
                let x = &d.variables[*v];
                Node::new("ssv:Parameter")
                    .attribute("name", x.name.clone())
                    .child(value_node(value, x.kind))
            });
            parameter_count += parameter_sets[i].len();
            let set = Node::new("ssv:ParameterSet")
                .attribute("xmlns:ssv", xml::PARAMETER_VALUES_URI)
                .attribute("version", "1.0")
                .attribute("name", component.clone())
                .child(Node::new("ssv:Parameters").children(parameters));
            unwritable(&set, &system.file)?;
            ssv_files.push((file.clone(), xml::write(&set)));
            node = node.child(
                Node::new("ssd:ParameterBindings")
                    .child(Node::new("ssd:ParameterBinding").attribute("source", file)),
            );
        }
        elements.push(node);
    }

    let connection_nodes = connections.iter().map(|c| {
        let variable = |e: &cosim_system::system::Endpoint| {
            descriptions[e.component].variables[e.variable].name.clone()
        };
        let mut node = Node::new("ssd:Connection")
            .attribute(
                "startElement",
                spec.fmu[c.from.component].name.get_ref().clone(),
            )
            .attribute("startConnector", variable(&c.from))
            .attribute(
                "endElement",
                spec.fmu[c.to.component].name.get_ref().clone(),
            )
            .attribute("endConnector", variable(&c.to));
        match c.transformation {
            Transformation::Identity => {}
            Transformation::Linear { factor, offset } => {
                node = node.child(
                    Node::new("ssc:LinearTransformation")
                        .attribute("factor", number(factor))
                        .attribute("offset", number(offset)),
                );
            }
            Transformation::BooleanMapping {
                when_false,
                when_true,
            } => {
                let entry = |s: bool, t: bool| {
                    Node::new("ssc:MapEntry")
                        .attribute("source", s.to_string())
                        .attribute("target", t.to_string())
                };
                node = node.child(
                    Node::new("ssc:BooleanMappingTransformation")
                        .child(entry(false, when_false))
                        .child(entry(true, when_true)),
                );
            }
        }
        node
    });
    let mut systems = Node::new("ssd:System")
        .attribute("name", name.clone())
        .child(Node::new("ssd:Elements").children(elements));
    if !connections.is_empty() {
        systems = systems.child(Node::new("ssd:Connections").children(connection_nodes));
    }

    let mut experiment = Node::new("fes:Experiment").attribute("step", number(step));
    if let Some(d) = spec.trial_duration {
        experiment = experiment.attribute("trialDuration", number(d));
    }
    if let Some(n) = spec.trials {
        experiment = experiment.attribute("trials", n.to_string());
    }
    experiment = experiment.children(
        recorded
            .iter()
            .map(|r| Node::new("fes:Record").attribute("variable", r.clone())),
    );
    // the system's safe inputs: what the master sets when it stops a run (a rig's
    // stimulator must not lose them on the way through SSP)
    experiment = experiment.children(spec.safe_inputs.iter().map(|(name, value)| {
        let (kind, text) = match value.get_ref() {
            cosim_system::value::Value::Real(x) => ("Real", number(*x)),
            cosim_system::value::Value::Integer(i) => ("Integer", i.to_string()),
            cosim_system::value::Value::Boolean(b) => ("Boolean", b.to_string()),
            cosim_system::value::Value::String(t) => ("String", t.clone()),
        };
        Node::new("fes:SafeInput")
            .attribute("variable", name.get_ref().trim().to_string())
            .attribute("type", kind)
            .attribute("value", text)
    }));
    if let Some(m) = &spec.metrics {
        let mut metrics = Node::new("fes:Metrics")
            .attribute("trial", m.trial.get_ref().trim().to_string())
            .attribute("reference", m.reference.get_ref().trim().to_string())
            .attribute("output", m.output.get_ref().trim().to_string());
        if let Some(v) = &m.velocity {
            metrics = metrics.attribute("velocity", v.get_ref().trim().to_string());
        }
        if let Some(v) = &m.velocity_limit {
            metrics = metrics.attribute("velocityLimit", v.get_ref().trim().to_string());
        }
        if let Some(v) = &m.rest {
            metrics = metrics.attribute("rest", v.get_ref().trim().to_string());
        }
        if let Some(names) = m.at_trial_end.as_ref().filter(|n| !n.is_empty()) {
            let joined: Vec<&str> = names.iter().map(|v| v.get_ref().trim()).collect();
            metrics = metrics.attribute("atTrialEnd", joined.join(" "));
        }
        experiment = experiment.child(metrics);
    }
    let annotations = Node::new("ssd:Annotations")
        .child(
            Node::new("ssc:Annotation")
                .attribute("type", OSP_ANNOTATION)
                .child(Node::new("osp:Algorithm").child(
                    Node::new("osp:FixedStepAlgorithm").attribute("baseStepSize", number(step)),
                )),
        )
        .child(
            Node::new("ssc:Annotation")
                .attribute("type", FES_ILC_ANNOTATION)
                .child(experiment),
        );
    let root = Node::new("ssd:SystemStructureDescription")
        .attribute("xmlns:ssd", xml::DESCRIPTION_URI)
        .attribute("xmlns:ssc", xml::COMMON_URI)
        .attribute("xmlns:ssv", xml::PARAMETER_VALUES_URI)
        .attribute("xmlns:osp", xml::OSP_URI)
        .attribute("xmlns:fes", xml::FES_ILC_URI)
        .attribute("version", "1.0")
        .attribute("name", name)
        .attribute(
            "generationTool",
            concat!("fes-ilc ", env!("CARGO_PKG_VERSION")),
        )
        .child(systems)
        .child(
            Node::new("ssd:DefaultExperiment")
                .attribute("startTime", number(start))
                .attribute("stopTime", number(stop))
                .child(annotations),
        );

    // nothing the reader (or any XML parser) would refuse
    unwritable(&root, &system.file)?;
    // the archive, in memory, then written whole
    let failed = |e: &dyn std::fmt::Display| Error::Input(format!("{}: {e}", out.display()));
    let mut zip = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let deflated = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated);
    // FMUs are ZIP archives already
    let stored =
        zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Stored);
    zip.start_file(SSD_NAME, deflated).map_err(|e| failed(&e))?;
    zip.write_all(&xml::write(&root)).map_err(|e| failed(&e))?;
    for (entry, path) in &resources {
        let bytes =
            std::fs::read(path).map_err(|e| Error::Input(format!("{}: {e}", path.display())))?;
        zip.start_file(entry.as_str(), stored)
            .map_err(|e| failed(&e))?;
        zip.write_all(&bytes).map_err(|e| failed(&e))?;
    }
    for (entry, bytes) in &ssv_files {
        zip.start_file(entry.as_str(), deflated)
            .map_err(|e| failed(&e))?;
        zip.write_all(bytes).map_err(|e| failed(&e))?;
    }
    let bytes = zip.finish().map_err(|e| failed(&e))?.into_inner();
    if let Some(parent) = out.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent)
            .map_err(|e| Error::Input(format!("{}: {e}", parent.display())))?;
    }
    cosim_base::atomic::write_file(out, &bytes)?;
    Ok(Exported {
        components: spec.fmu.len(),
        connections: connections.len(),
        parameters: parameter_count,
        step,
        stop_time: stop,
    })
}
