//! Reading an SSP 1.0 system (an `.ssp` archive, or a `SystemStructure.ssd` in a folder)
//! into a [`System`], the form every run takes. Nested systems are flattened (components
//! named by path, `sub.component`), connections traced through system connectors with
//! their transformations composed, and parameter bindings (parameter sets in `.ssv`
//! files and inline) applied in the standard's order of precedence. Everything the file
//! uses that cannot be run as written is refused with the element and its line.

use super::xml::{self, Element, Namespace};
use crate::system::{
    ConnectionEntry, ConnectorKind, DeclaredConnector, FmuEntry, Source, System, SystemFile,
    TrialMetrics,
};
use crate::value::Value;
use cosim_algorithm::connection::Transformation;
use cosim_base::error::Error;
use cosim_fmu::description::VariableType;
use std::collections::{BTreeMap, HashMap};
use std::ops::Range;
use std::path::{Component, Path, PathBuf};
use toml::Spanned;

/// The name of the system structure file in an `.ssp` (SSP 1.0, section 3).
pub const SSD_NAME: &str = "SystemStructure.ssd";

/// The annotation type of this program's experiment settings.
pub const FES_ILC_ANNOTATION: &str = "org.fes-ilc.experiment";
/// The Open Simulation Platform's annotation type (libcosim reads the step from it).
pub const OSP_ANNOTATION: &str = "com.opensimulationplatform";

/// Whether `path` is read as SSP: a `.ssp` or `.ssd` file, or a folder with a
/// SystemStructure.ssd.
pub fn is_ssp(path: &Path) -> bool {
    let extension = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    matches!(extension.as_deref(), Some("ssp" | "ssd"))
        || (path.is_dir() && path.join(SSD_NAME).is_file())
}

/// The texts read so far, one after the other, for line numbers.
struct Texts {
    text: String,
    sources: Vec<Source>,
}

impl Texts {
    fn add(&mut self, label: String, text: &str) -> usize {
        let start = self.text.len();
        self.sources.push(Source { start, label });
        self.text.push_str(text);
        // a separator, so that no span of one file reaches into the next
        self.text.push('\n');
        start
    }
}

/// A parsed XML file: its root and where its text starts in [`Texts`].
struct Document {
    root: Element,
    label: String,
    base: usize,
}

impl Document {
    fn error(&self, element: &Element, message: impl std::fmt::Display) -> Error {
        Error::Input(format!(
            "{}, line {}: <{}>: {message}",
            self.label, element.line, element.qualified
        ))
    }

    fn span(&self, element: &Element) -> Range<usize> {
        let start = self.base + element.offset;
        start..start + 1
    }

    fn required<'a>(&self, element: &'a Element, name: &str) -> Result<&'a str, Error> {
        element
            .attribute(name)
            .ok_or_else(|| self.error(element, format!("the attribute {name} is required")))
    }

    fn number(&self, element: &Element, name: &str) -> Result<Option<f64>, Error> {
        element
            .attribute(name)
            .map(|v| {
                let x: f64 = v
                    .trim()
                    .parse()
                    .map_err(|_| self.error(element, format!("{name}=\"{v}\" is not a number")))?;
                if x.is_finite() {
                    Ok(x)
                } else {
                    Err(self.error(element, format!("{name}=\"{v}\" is not finite")))
                }
            })
            .transpose()
    }

    fn boolean(&self, element: &Element, name: &str) -> Result<Option<bool>, Error> {
        element
            .attribute(name)
            .map(|v| match v.trim() {
                "true" | "1" => Ok(true),
                "false" | "0" => Ok(false),
                _ => Err(self.error(
                    element,
                    format!("{name}=\"{v}\" is not a Boolean (true, false, 1, 0)"),
                )),
            })
            .transpose()
    }
}

fn parse_document(texts: &mut Texts, label: String, text: &str) -> Result<Document, Error> {
    let base = texts.add(label.clone(), text);
    let root = xml::parse(text)
        .map_err(|e| Error::Input(format!("{label}, line {}: {}", e.line, e.message)))?;
    Ok(Document { root, label, base })
}

/// Elements that carry only graphics or tool information and change no result.
fn is_presentation(e: &Element) -> bool {
    e.namespace == Namespace::Description
        && matches!(
            e.local.as_str(),
            "ElementGeometry"
                | "ConnectorGeometry"
                | "ConnectionGeometry"
                | "SystemGeometry"
                | "GraphicalElements"
                | "Annotations"
        )
}

/// The settings found in the annotations of ssd:DefaultExperiment.
#[derive(Default)]
struct ExperimentAnnotation {
    step: Option<f64>,
    trial_duration: Option<f64>,
    trials: Option<u64>,
    record: Vec<(String, Range<usize>)>,
    metrics: Option<TrialMetrics>,
    safe_inputs: std::collections::BTreeMap<Spanned<String>, Spanned<Value>>,
}

/// A connector of a component or a system.
#[derive(Clone)]
struct Connector {
    kind: ConnectorKind,
    kind_of_type: Option<VariableType>,
    unit: Option<String>,
    span: Range<usize>,
}

struct FlatComponent {
    path: String,
    fmu: PathBuf,
    span: Range<usize>,
    connectors: Vec<(String, Connector)>,
}

/// A connector by owner: a component (index) or a system (path, "" at the top).
#[derive(Clone, PartialEq, Eq, Hash, Debug)]
enum Owner {
    Component(usize),
    System(String),
}

type Node = (Owner, String);

/// A data flow from `source` to `sink` inside one system.
struct Edge {
    source: Node,
    transformation: Transformation,
    span: Range<usize>,
    line: String,
}

struct Binding {
    depth: usize,
    /// the component it targets, or the system path whose elements' names it uses
    target: Owner,
    parameters: Vec<(String, Spanned<Value>, Range<usize>)>,
}

struct Reader<'a> {
    texts: Texts,
    /// the folder that relative sources are resolved against (the SSD's)
    base: PathBuf,
    /// the unpacked archive (nothing may be referenced outside it), if an .ssp
    archive: Option<PathBuf>,
    archive_name: &'a str,
    components: Vec<FlatComponent>,
    system_connectors: HashMap<(String, String), Connector>,
    edges: HashMap<Node, Edge>,
    bindings: Vec<Binding>,
}

/// Read an SSP system: `path` is an `.ssp` archive (unpacked into a private temporary
/// folder, with the same checks as an FMU), an `.ssd` file, or a folder holding one.
pub fn read(path: &Path, max_unpacked_bytes: u64) -> Result<System, Error> {
    let (ssd_path, label, unpacked) = if path.is_dir() {
        (
            path.join(SSD_NAME),
            path.join(SSD_NAME).display().to_string(),
            None,
        )
    } else if path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("ssp"))
    {
        if !path.is_file() {
            return Err(Error::Input(format!("{}: no such file", path.display())));
        }
        let folder = cosim_fmu::archive::private_folder()?;
        cosim_fmu::archive::unpack(path, folder.path(), max_unpacked_bytes)?;
        let ssd = folder.path().join(SSD_NAME);
        if !ssd.is_file() {
            return Err(Error::Input(format!(
                "{}: refused: no {SSD_NAME} at the root of the archive",
                path.display()
            )));
        }
        (
            ssd,
            format!("{} ({SSD_NAME})", path.display()),
            Some(folder),
        )
    } else {
        (path.to_path_buf(), path.display().to_string(), None)
    };
    let bytes = cosim_base::input::read_input_bytes(&ssd_path, &label)?;
    let text = String::from_utf8(bytes).map_err(|e| {
        Error::Input(format!(
            "{label}: not UTF-8 (byte {} is invalid)",
            e.utf8_error().valid_up_to()
        ))
    })?;
    let archive_name = path.display().to_string();
    let mut reader = Reader {
        texts: Texts {
            text: String::new(),
            sources: Vec::new(),
        },
        base: ssd_path
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_else(|| PathBuf::from(".")),
        archive: unpacked.as_ref().map(|f| f.path().to_path_buf()),
        archive_name: &archive_name,
        components: Vec::new(),
        system_connectors: HashMap::new(),
        edges: HashMap::new(),
        bindings: Vec::new(),
    };
    let document = parse_document(&mut reader.texts, label, &text)?;
    let spec = reader.description(&document)?;
    let mut connectors = Vec::new();
    for (i, c) in reader.components.iter().enumerate() {
        for (name, connector) in &c.connectors {
            connectors.push(DeclaredConnector {
                fmu: i,
                name: name.clone(),
                kind: connector.kind,
                kind_of_type: connector.kind_of_type,
                unit: connector.unit.clone(),
                span: connector.span.clone(),
            });
        }
    }
    let system = System {
        file: path.to_path_buf(),
        text: reader.texts.text,
        sources: reader.texts.sources,
        spec,
        connectors,
        ignore_unknown_parameters: true,
        hierarchical_names: true,
        unpacked: unpacked.map(std::sync::Arc::new),
        names: crate::system::NameIndex::default(),
    };
    system.check_experiment()?;
    Ok(system)
}

impl Reader<'_> {
    fn description(&mut self, d: &Document) -> Result<SystemFile, Error> {
        let root = &d.root;
        if !root.is(Namespace::Description, "SystemStructureDescription") {
            return Err(d.error(
                root,
                format!(
                    "the root element must be ssd:SystemStructureDescription in the namespace {}",
                    xml::DESCRIPTION_URI
                ),
            ));
        }
        let version = d.required(root, "version")?;
        if version != "1.0" {
            return Err(d.error(
                root,
                format!("version=\"{version}\": only SSP 1.0 is supported"),
            ));
        }
        d.required(root, "name")?;
        let mut system = None;
        let mut experiment = (None, None, ExperimentAnnotation::default());
        for child in &root.children {
            match (child.namespace, child.local.as_str()) {
                (Namespace::Description, "System") if system.is_none() => system = Some(child),
                (Namespace::Description, "Enumerations" | "Units" | "Annotations") => {}
                (Namespace::Description, "DefaultExperiment") => {
                    experiment = self.default_experiment(d, child)?;
                }
                _ => {
                    return Err(d.error(
                        child,
                        "unexpected here (SSP 1.0 allows System, Enumerations, Units, DefaultExperiment, Annotations)",
                    ));
                }
            }
        }
        let system = system.ok_or_else(|| d.error(root, "ssd:System is required and missing"))?;
        self.system(d, system, "", 0)?;
        let connections = self.flat_connections()?;
        let fmu = self.fmu_entries()?;
        let (start_time, stop_time, annotation) = experiment;
        let record = if annotation.record.is_empty() {
            // every output connector that can be recorded, component by component
            self.components
                .iter()
                .flat_map(|c| {
                    c.connectors
                        .iter()
                        .filter(|(_, k)| {
                            k.kind == ConnectorKind::Output
                                && !matches!(k.kind_of_type, Some(VariableType::String))
                        })
                        .map(move |(name, k)| {
                            Spanned::new(k.span.clone(), format!("{}.{name}", c.path))
                        })
                })
                .collect()
        } else {
            annotation
                .record
                .into_iter()
                .map(|(name, span)| Spanned::new(span, name))
                .collect()
        };
        Ok(SystemFile {
            step: annotation.step,
            start_time,
            stop_time,
            trials: if stop_time.is_none() {
                annotation.trials
            } else {
                None
            },
            trial_duration: annotation.trial_duration,
            connections: Vec::new(),
            connection: connections,
            record,
            fmu,
            metrics: annotation.metrics,
            patient: None,
            safe_inputs: annotation.safe_inputs,
        })
    }

    fn default_experiment(
        &mut self,
        d: &Document,
        e: &Element,
    ) -> Result<(Option<f64>, Option<f64>, ExperimentAnnotation), Error> {
        let start = d.number(e, "startTime")?;
        let stop = d.number(e, "stopTime")?;
        let mut found = ExperimentAnnotation::default();
        let mut osp_step = None;
        for annotations in e.children_named(Namespace::Description, "Annotations") {
            for a in &annotations.children {
                if !a.is(Namespace::Common, "Annotation") {
                    return Err(d.error(a, "ssd:Annotations holds ssc:Annotation elements only"));
                }
                match d.required(a, "type")? {
                    OSP_ANNOTATION => {
                        for algorithm in
                            a.children_named(Namespace::OpenSimulationPlatform, "Algorithm")
                        {
                            for fixed in &algorithm.children {
                                if fixed.is(Namespace::OpenSimulationPlatform, "FixedStepAlgorithm")
                                {
                                    osp_step = d.number(fixed, "baseStepSize")?;
                                } else {
                                    return Err(d.error(
                                        fixed,
                                        "only osp:FixedStepAlgorithm can be run (a fixed communication step)",
                                    ));
                                }
                            }
                        }
                    }
                    FES_ILC_ANNOTATION => {
                        let Some(x) = a.child(Namespace::FesIlc, "Experiment") else {
                            return Err(d.error(a, "holds no fes:Experiment"));
                        };
                        found.step = d.number(x, "step")?;
                        found.trial_duration = d.number(x, "trialDuration")?;
                        found.trials = x
                            .attribute("trials")
                            .map(|v| {
                                v.trim().parse::<u64>().map_err(|_| {
                                    d.error(x, format!("trials=\"{v}\" is not a whole number"))
                                })
                            })
                            .transpose()?;
                        for r in x.children_named(Namespace::FesIlc, "Record") {
                            found
                                .record
                                .push((d.required(r, "variable")?.to_string(), d.span(r)));
                        }
                        for input in x.children_named(Namespace::FesIlc, "SafeInput") {
                            let variable = d.required(input, "variable")?.to_string();
                            let text = d.required(input, "value")?;
                            let value = match d.required(input, "type")? {
                                "Real" => {
                                    Value::Real(d.number(input, "value")?.unwrap_or(f64::NAN))
                                }
                                "Integer" => Value::Integer(text.trim().parse().map_err(|_| {
                                    d.error(input, format!("value=\"{text}\" is not an integer"))
                                })?),
                                "Boolean" => {
                                    Value::Boolean(d.boolean(input, "value")?.unwrap_or(false))
                                }
                                other => {
                                    return Err(d.error(
                                        input,
                                        format!("type=\"{other}\": a safe input is Real, Integer or Boolean"),
                                    ));
                                }
                            };
                            let span = d.span(input);
                            found.safe_inputs.insert(
                                Spanned::new(span.clone(), variable),
                                Spanned::new(span, value),
                            );
                        }
                        if let Some(m) = x.child(Namespace::FesIlc, "Metrics") {
                            let get = |name: &str| -> Result<Spanned<String>, Error> {
                                Ok(Spanned::new(d.span(m), d.required(m, name)?.to_string()))
                            };
                            let optional = |name: &str| {
                                m.attribute(name)
                                    .map(|v| Spanned::new(d.span(m), v.to_string()))
                            };
                            found.metrics = Some(TrialMetrics {
                                trial: get("trial")?,
                                reference: get("reference")?,
                                output: get("output")?,
                                velocity: optional("velocity"),
                                velocity_limit: optional("velocityLimit"),
                                rest: optional("rest"),
                                // whitespace-separated variable names
                                at_trial_end: m.attribute("atTrialEnd").map(|v| {
                                    v.split_whitespace()
                                        .map(|name| Spanned::new(d.span(m), name.to_string()))
                                        .collect()
                                }),
                            });
                        }
                    }
                    // other tools' annotations: SSP lets a tool ignore what it does not know
                    _ => {}
                }
            }
        }
        if found.step.is_none() {
            found.step = osp_step;
        }
        Ok((start, stop, found))
    }

    /// Read the system at `path` ("" for the top) and everything in it.
    fn system(&mut self, d: &Document, s: &Element, path: &str, depth: usize) -> Result<(), Error> {
        d.required(s, "name")?;
        let mut elements: HashMap<String, Owner> = HashMap::new();
        let mut connections = None;
        for child in &s.children {
            match (child.namespace, child.local.as_str()) {
                (Namespace::Description, "Connectors") => {
                    for (name, c) in self.connectors(d, child, true)? {
                        self.system_connectors.insert((path.to_string(), name), c);
                    }
                }
                (Namespace::Description, "ParameterBindings") => {
                    let target = Owner::System(path.to_string());
                    self.parameter_bindings(d, child, target, depth)?;
                }
                (Namespace::Description, "Elements") => {
                    for e in &child.children {
                        let name = d.required(e, "name")?;
                        if name.is_empty() || name.contains('.') {
                            return Err(d.error(
                                e,
                                format!("name=\"{name}\" must be non-empty and contain no '.'"),
                            ));
                        }
                        if elements.contains_key(name) {
                            return Err(d.error(
                                e,
                                format!("the name {name} is used twice in this system"),
                            ));
                        }
                        let full = join(path, name);
                        let owner = match (e.namespace, e.local.as_str()) {
                            (Namespace::Description, "Component") => {
                                Owner::Component(self.component(d, e, &full, depth + 1)?)
                            }
                            (Namespace::Description, "System") => {
                                self.system(d, e, &full, depth + 1)?;
                                Owner::System(full)
                            }
                            (Namespace::Description, "SignalDictionaryReference") => {
                                return Err(d.error(e, "signal dictionaries are not supported"));
                            }
                            _ => return Err(d.error(e, "unexpected in ssd:Elements")),
                        };
                        elements.insert(name.to_string(), owner);
                    }
                }
                (Namespace::Description, "Connections") => connections = Some(child),
                (Namespace::Description, "SignalDictionaries") => {
                    return Err(d.error(child, "signal dictionaries are not supported"));
                }
                _ if is_presentation(child) => {}
                _ => return Err(d.error(child, "unexpected in ssd:System")),
            }
        }
        if let Some(connections) = connections {
            for c in &connections.children {
                if !c.is(Namespace::Description, "Connection") {
                    return Err(d.error(c, "unexpected in ssd:Connections"));
                }
                self.connection(d, c, path, &elements)?;
            }
        }
        Ok(())
    }

    fn component(
        &mut self,
        d: &Document,
        e: &Element,
        path: &str,
        depth: usize,
    ) -> Result<usize, Error> {
        let kind = e
            .attribute("type")
            .unwrap_or("application/x-fmu-sharedlibrary");
        if kind != "application/x-fmu-sharedlibrary" {
            return Err(d.error(
                e,
                format!(
                    "type=\"{kind}\": only FMUs (application/x-fmu-sharedlibrary) can be components"
                ),
            ));
        }
        if let Some(i) = e.attribute("implementation") {
            if i != "CoSimulation" && i != "any" {
                return Err(d.error(
                    e,
                    format!("implementation=\"{i}\": only CoSimulation FMUs can be run"),
                ));
            }
        }
        let source = d.required(e, "source")?;
        let fmu = self.resolve(d, e, source)?;
        let index = self.components.len();
        self.components.push(FlatComponent {
            path: path.to_string(),
            fmu,
            span: d.span(e),
            connectors: Vec::new(),
        });
        for child in &e.children {
            match (child.namespace, child.local.as_str()) {
                (Namespace::Description, "Connectors") => {
                    let list = self.connectors(d, child, false)?;
                    self.components[index].connectors = list;
                }
                (Namespace::Description, "ParameterBindings") => {
                    self.parameter_bindings(d, child, Owner::Component(index), depth)?;
                }
                _ if is_presentation(child) => {}
                _ => return Err(d.error(child, "unexpected in ssd:Component")),
            }
        }
        Ok(index)
    }

    /// A file that `source` (a relative URI) names, which must exist; in an `.ssp` it
    /// must lie inside the archive.
    fn resolve(&self, d: &Document, e: &Element, source: &str) -> Result<PathBuf, Error> {
        let decoded = percent_decode(source)
            .ok_or_else(|| d.error(e, format!("source=\"{source}\" is not a valid URI")))?;
        let scheme = decoded
            .split_once(':')
            .is_some_and(|(s, _)| !s.is_empty() && !s.contains('/'));
        if scheme || decoded.starts_with('/') || decoded.starts_with('\\') || decoded.is_empty() {
            return Err(d.error(
                e,
                format!("source=\"{source}\" must be a path relative to the SSD (no scheme, not absolute)"),
            ));
        }
        let relative = Path::new(&decoded);
        if let Some(archive) = &self.archive {
            if relative
                .components()
                .any(|c| !matches!(c, Component::Normal(_) | Component::CurDir))
            {
                return Err(d.error(
                    e,
                    format!(
                        "source=\"{source}\" points outside the archive {}",
                        self.archive_name
                    ),
                ));
            }
            let target = self.base.join(relative);
            if !target.is_file() {
                return Err(d.error(
                    e,
                    format!(
                        "source=\"{source}\": the archive {} has no such file",
                        self.archive_name
                    ),
                ));
            }
            // unpacking refused links, but be sure the file is where its name says
            let canonical = target.canonicalize().ok();
            let root = archive.canonicalize().ok();
            match (canonical, root) {
                (Some(c), Some(r)) if c.starts_with(&r) => Ok(c),
                _ => Err(d.error(
                    e,
                    format!(
                        "source=\"{source}\" points outside the archive {}",
                        self.archive_name
                    ),
                )),
            }
        } else {
            let target = self.base.join(relative);
            if !target.is_file() {
                return Err(d.error(
                    e,
                    format!("source=\"{source}\": {} does not exist", target.display()),
                ));
            }
            Ok(target)
        }
    }

    fn connectors(
        &self,
        d: &Document,
        list: &Element,
        of_system: bool,
    ) -> Result<Vec<(String, Connector)>, Error> {
        let mut out: Vec<(String, Connector)> = Vec::new();
        for c in &list.children {
            if !c.is(Namespace::Description, "Connector") {
                return Err(d.error(c, "unexpected in ssd:Connectors"));
            }
            let name = d.required(c, "name")?;
            let kind = match d.required(c, "kind")? {
                "input" => ConnectorKind::Input,
                "output" => ConnectorKind::Output,
                "parameter" => ConnectorKind::Parameter,
                "calculatedParameter" => ConnectorKind::CalculatedParameter,
                "inout" => {
                    return Err(d.error(
                        c,
                        "kind=\"inout\" is for signal dictionaries, which are not supported",
                    ));
                }
                other => {
                    return Err(d.error(
                        c,
                        format!("kind=\"{other}\" is not one of input, output, parameter, calculatedParameter"),
                    ));
                }
            };
            if of_system
                && matches!(
                    kind,
                    ConnectorKind::Parameter | ConnectorKind::CalculatedParameter
                )
            {
                return Err(d.error(c, "parameter connectors of systems are not supported"));
            }
            let mut kind_of_type = None;
            let mut unit = None;
            for t in &c.children {
                if t.namespace == Namespace::Common {
                    kind_of_type = Some(match t.local.as_str() {
                        "Real" => {
                            unit = t.attribute("unit").map(str::to_string);
                            VariableType::Real
                        }
                        "Integer" => VariableType::Integer,
                        "Boolean" => VariableType::Boolean,
                        "String" => VariableType::String,
                        "Enumeration" => VariableType::Enumeration,
                        "Binary" => {
                            return Err(d.error(t, "Binary connectors do not exist in FMI 2.0"));
                        }
                        _ => return Err(d.error(t, "not a connector type")),
                    });
                } else if !is_presentation(t) {
                    return Err(d.error(t, "unexpected in ssd:Connector"));
                }
            }
            if out.iter().any(|(n, _)| n == name) {
                return Err(d.error(c, format!("the connector {name} is declared twice")));
            }
            out.push((
                name.to_string(),
                Connector {
                    kind,
                    kind_of_type,
                    unit,
                    span: d.span(c),
                },
            ));
        }
        Ok(out)
    }

    fn connector(&self, owner: &Owner, name: &str) -> Option<&Connector> {
        match owner {
            Owner::Component(i) => self.components[*i]
                .connectors
                .iter()
                .find(|(n, _)| n == name)
                .map(|(_, c)| c),
            Owner::System(path) => self
                .system_connectors
                .get(&(path.clone(), name.to_string())),
        }
    }

    fn owner_name(&self, owner: &Owner) -> String {
        match owner {
            Owner::Component(i) => self.components[*i].path.clone(),
            Owner::System(p) if p.is_empty() => "the system".into(),
            Owner::System(p) => p.clone(),
        }
    }

    /// One ssd:Connection of the system at `path`: find its two connectors, tell the
    /// source from the sink by their kinds, and record the flow.
    fn connection(
        &mut self,
        d: &Document,
        c: &Element,
        path: &str,
        elements: &HashMap<String, Owner>,
    ) -> Result<(), Error> {
        let end =
            |element: Option<&str>, connector: &str| -> Result<(Owner, String, bool), Error> {
                let (owner, own) = match element {
                    None | Some("") => (Owner::System(path.to_string()), true),
                    Some(e) => (
                        elements.get(e).cloned().ok_or_else(|| {
                            d.error(c, format!("no element named {e} in this system"))
                        })?,
                        false,
                    ),
                };
                if self.connector(&owner, connector).is_none() {
                    return Err(d.error(
                        c,
                        format!(
                            "{} has no connector {connector} (declare it in its ssd:Connectors)",
                            element.map_or_else(|| self.owner_name(&owner), str::to_string)
                        ),
                    ));
                }
                Ok((owner, connector.to_string(), own))
            };
        let a = end(
            c.attribute("startElement"),
            d.required(c, "startConnector")?,
        )?;
        let b = end(c.attribute("endElement"), d.required(c, "endConnector")?)?;
        // inside this system, its own input and a child's output give data; its own
        // output and a child's input take it
        let role = |(owner, name, own): &(Owner, String, bool)| {
            let kind = self.connector(owner, name).map(|k| k.kind);
            match (kind, own) {
                (Some(ConnectorKind::Output), false) | (Some(ConnectorKind::Input), true) => {
                    Some(true)
                }
                (Some(ConnectorKind::Input), false) | (Some(ConnectorKind::Output), true) => {
                    Some(false)
                }
                _ => None,
            }
        };
        let describe = |(owner, name, _): &(Owner, String, bool)| {
            let kind = self.connector(owner, name).map_or("?", |k| k.kind.name());
            format!("{}.{name} ({kind})", self.owner_name(owner))
        };
        let (source, sink) = match (role(&a), role(&b)) {
            (Some(true), Some(false)) => (a, b),
            (Some(false), Some(true)) => (b, a),
            (None, _) | (_, None) => {
                return Err(d.error(
                    c,
                    format!(
                        "connects {} to {}: parameter connections are not supported (only output to input)",
                        describe(&a),
                        describe(&b)
                    ),
                ));
            }
            _ => {
                return Err(d.error(
                    c,
                    format!(
                        "connects {} to {}: a connector of the wrong kind (one end must give data, an output, the other take it, an input)",
                        describe(&a),
                        describe(&b)
                    ),
                ));
            }
        };
        let source_connector = self.connector(&source.0, &source.1).cloned();
        let sink_connector = self.connector(&sink.0, &sink.1).cloned();
        let suppress = d.boolean(c, "suppressUnitConversion")?.unwrap_or(false);
        if let (Some(s), Some(t)) = (&source_connector, &sink_connector) {
            if let (Some(u), Some(v)) = (&s.unit, &t.unit) {
                if u != v && !suppress {
                    return Err(d.error(
                        c,
                        format!(
                            "connects unit {u} to unit {v}: unit conversions are not supported"
                        ),
                    ));
                }
            }
        }
        let mut transformation = Transformation::Identity;
        for t in &c.children {
            match (t.namespace, t.local.as_str()) {
                (Namespace::Common, "LinearTransformation") => {
                    transformation = Transformation::Linear {
                        factor: d.number(t, "factor")?.unwrap_or(1.0),
                        offset: d.number(t, "offset")?.unwrap_or(0.0),
                    };
                }
                (Namespace::Common, "BooleanMappingTransformation") => {
                    let (mut when_false, mut when_true) = (false, true);
                    for entry in &t.children {
                        if !entry.is(Namespace::Common, "MapEntry") {
                            return Err(
                                d.error(entry, "unexpected in ssc:BooleanMappingTransformation")
                            );
                        }
                        let from = d
                            .boolean(entry, "source")?
                            .ok_or_else(|| d.error(entry, "the attribute source is required"))?;
                        let to = d
                            .boolean(entry, "target")?
                            .ok_or_else(|| d.error(entry, "the attribute target is required"))?;
                        if from {
                            when_true = to;
                        } else {
                            when_false = to;
                        }
                    }
                    transformation = Transformation::BooleanMapping {
                        when_false,
                        when_true,
                    };
                }
                (Namespace::Common, other) => {
                    return Err(d.error(t, format!("{other} is not supported (only LinearTransformation and BooleanMappingTransformation)")));
                }
                _ if is_presentation(t) => {}
                _ => return Err(d.error(t, "unexpected in ssd:Connection")),
            }
        }
        let sink_node = (sink.0.clone(), sink.1.clone());
        if let Some(first) = self.edges.get(&sink_node) {
            return Err(d.error(
                c,
                format!(
                    "{} is fed twice (already at {})",
                    describe(&sink),
                    first.line
                ),
            ));
        }
        self.edges.insert(
            sink_node,
            Edge {
                source: (source.0, source.1),
                transformation,
                span: d.span(c),
                line: format!("{}, line {}", d.label, c.line),
            },
        );
        Ok(())
    }

    /// Every component input that is fed, traced back through system connectors to a
    /// component output, with the transformations on the way composed.
    fn flat_connections(&self) -> Result<Vec<ConnectionEntry>, Error> {
        let mut sinks: Vec<(&Node, &Edge)> = self
            .edges
            .iter()
            .filter(|(n, _)| matches!(n.0, Owner::Component(_)))
            .collect();
        // document order, so that runs and messages do not depend on hashing
        sinks.sort_by_key(|(_, e)| e.span.start);
        let mut out = Vec::new();
        for (sink, edge) in sinks {
            let mut transformation = edge.transformation;
            let mut source = &edge.source;
            let mut hops = 0;
            while let Owner::System(path) = &source.0 {
                match self.edges.get(source) {
                    Some(feeding) => {
                        transformation = feeding.transformation.and_then(transformation);
                        source = &feeding.source;
                    }
                    None if path.is_empty() => {
                        return Err(Error::Input(format!(
                            "{}: the system's own input {} feeds a component, but inputs of the top-level system are not supported",
                            edge.line, source.1
                        )));
                    }
                    // an input of a subsystem that nothing feeds: the component keeps
                    // its start value
                    None => break,
                }
                hops += 1;
                if hops > self.edges.len() {
                    return Err(Error::Input(format!(
                        "{}: the connection runs in a circle",
                        edge.line
                    )));
                }
            }
            let Owner::Component(from) = &source.0 else {
                continue;
            };
            let Owner::Component(to) = &sink.0 else {
                continue;
            };
            let name = |i: usize, c: &str| format!("{}.{c}", self.components[i].path);
            let span = edge.span.clone();
            let (factor, offset, boolean_map) = match transformation {
                Transformation::Identity => (None, None, None),
                Transformation::Linear { factor, offset } => (
                    Some(Spanned::new(span.clone(), factor)),
                    Some(Spanned::new(span.clone(), offset)),
                    None,
                ),
                Transformation::BooleanMapping {
                    when_false,
                    when_true,
                } => {
                    let map = BTreeMap::from([
                        ("false".to_string(), when_false),
                        ("true".to_string(), when_true),
                    ]);
                    (None, None, Some(Spanned::new(span.clone(), map)))
                }
            };
            out.push(ConnectionEntry {
                from: Spanned::new(span.clone(), name(*from, &source.1)),
                to: Spanned::new(span.clone(), name(*to, &sink.1)),
                factor,
                offset,
                boolean_map,
            });
        }
        Ok(out)
    }

    fn parameter_bindings(
        &mut self,
        d: &Document,
        list: &Element,
        target: Owner,
        depth: usize,
    ) -> Result<(), Error> {
        for b in &list.children {
            if !b.is(Namespace::Description, "ParameterBinding") {
                return Err(d.error(b, "unexpected in ssd:ParameterBindings"));
            }
            let kind = b
                .attribute("type")
                .unwrap_or("application/x-ssp-parameter-set");
            if kind != "application/x-ssp-parameter-set" {
                return Err(d.error(
                    b,
                    format!("type=\"{kind}\": only SSP parameter sets are supported"),
                ));
            }
            if b.attribute("sourceBase").is_some_and(|s| s != "SSD") {
                return Err(d.error(
                    b,
                    "sourceBase=\"component\" (a parameter set inside the FMU) is not supported",
                ));
            }
            let prefix = b.attribute("prefix").unwrap_or("").to_string();
            let inline = b.child(Namespace::Description, "ParameterValues");
            for child in &b.children {
                match (child.namespace, child.local.as_str()) {
                    (Namespace::Description, "ParameterValues") => {}
                    (Namespace::Description, "ParameterMapping") => {
                        return Err(d.error(child, "parameter mappings are not supported"));
                    }
                    _ if is_presentation(child) => {}
                    _ => return Err(d.error(child, "unexpected in ssd:ParameterBinding")),
                }
            }
            let mut parameters = Vec::new();
            match (b.attribute("source").filter(|s| !s.is_empty()), inline) {
                (Some(_), Some(_)) => {
                    return Err(d.error(
                        b,
                        "has both a source and inline ssd:ParameterValues (SSP 1.0 allows one)",
                    ));
                }
                (Some(source), None) => {
                    let file = self.resolve(d, b, source)?;
                    let text = std::fs::read_to_string(&file).map_err(|e| {
                        d.error(
                            b,
                            format!("source=\"{source}\" cannot be read as UTF-8 text: {e}"),
                        )
                    })?;
                    let label = match &self.archive {
                        Some(_) => format!("{} ({source})", self.archive_name),
                        None => file.display().to_string(),
                    };
                    let set = parse_document(&mut self.texts, label, &text)?;
                    parameter_set(&set, &set.root, &prefix, &mut parameters)?;
                }
                (None, Some(values)) => {
                    let Some(set) = values.child(Namespace::ParameterValues, "ParameterSet") else {
                        return Err(d.error(values, "holds no ssv:ParameterSet"));
                    };
                    parameter_set(d, set, &prefix, &mut parameters)?;
                }
                (None, None) => {}
            }
            self.bindings.push(Binding {
                depth,
                target: target.clone(),
                parameters,
            });
        }
        Ok(())
    }

    /// The FMU entries with their parameters: deeper bindings first, so that a
    /// system's bindings override its elements' and, at one level, later ones earlier
    /// ones (SSP 1.0, ParameterBinding).
    fn fmu_entries(&self) -> Result<Vec<FmuEntry>, Error> {
        let mut parameters: Vec<BTreeMap<Spanned<String>, Spanned<Value>>> =
            self.components.iter().map(|_| BTreeMap::new()).collect();
        let mut order: Vec<&Binding> = self.bindings.iter().collect();
        order.sort_by_key(|b| std::cmp::Reverse(b.depth));
        for binding in order {
            for (name, value, span) in &binding.parameters {
                let target = match &binding.target {
                    Owner::Component(i) => Some((*i, name.clone())),
                    Owner::System(path) => self.component_of(path, name),
                };
                let Some((i, variable)) = target else {
                    let scope = match &binding.target {
                        Owner::System(p) if !p.is_empty() => format!("system {p}"),
                        _ => "the system".into(),
                    };
                    log::warn!(
                        "{}: the parameter {name} names no component variable of {scope}; it is ignored, as SSP 1.0 says",
                        self.location(span)
                    );
                    continue;
                };
                let key = Spanned::new(span.clone(), variable);
                parameters[i].remove(&key);
                parameters[i].insert(key, value.clone());
            }
        }
        Ok(self
            .components
            .iter()
            .zip(parameters)
            .map(|(c, parameters)| FmuEntry {
                name: Spanned::new(c.span.clone(), c.path.clone()),
                path: Spanned::new(c.span.clone(), c.fmu.display().to_string()),
                parameters,
                parameters_file: None,
            })
            .collect())
    }

    /// The component under system `path` whose name prefixes `name` (longest first),
    /// and the variable name that remains.
    fn component_of(&self, path: &str, name: &str) -> Option<(usize, String)> {
        let full = join(path, name);
        self.components
            .iter()
            .enumerate()
            .filter(|(_, c)| {
                full.len() > c.path.len() + 1
                    && full.starts_with(c.path.as_str())
                    && full.as_bytes()[c.path.len()] == b'.'
                    && (path.is_empty() || c.path.starts_with(&format!("{path}.")))
            })
            .max_by_key(|(_, c)| c.path.len())
            .map(|(i, c)| (i, full[c.path.len() + 1..].to_string()))
    }

    fn location(&self, span: &Range<usize>) -> String {
        crate::system::location_in(&self.texts.text, &self.texts.sources, span)
            .unwrap_or_else(|| self.archive_name.to_string())
    }
}

/// The parameters of an ssv:ParameterSet (the root of an .ssv file or inline), names
/// with the binding's prefix.
fn parameter_set(
    d: &Document,
    set: &Element,
    prefix: &str,
    out: &mut Vec<(String, Spanned<Value>, Range<usize>)>,
) -> Result<(), Error> {
    if !set.is(Namespace::ParameterValues, "ParameterSet") {
        return Err(d.error(
            set,
            format!(
                "a parameter set must be ssv:ParameterSet in the namespace {}",
                xml::PARAMETER_VALUES_URI
            ),
        ));
    }
    let version = d.required(set, "version")?;
    if version != "1.0" {
        return Err(d.error(
            set,
            format!("version=\"{version}\": only SSP 1.0 parameter sets are supported"),
        ));
    }
    d.required(set, "name")?;
    for child in &set.children {
        match (child.namespace, child.local.as_str()) {
            (Namespace::ParameterValues, "Parameters") => {
                for p in &child.children {
                    if !p.is(Namespace::ParameterValues, "Parameter") {
                        return Err(d.error(p, "unexpected in ssv:Parameters"));
                    }
                    let name = d.required(p, "name")?;
                    let typed: Vec<&Element> = p
                        .children
                        .iter()
                        .filter(|t| t.namespace == Namespace::ParameterValues)
                        .collect();
                    let [t] = typed.as_slice() else {
                        return Err(d.error(
                            p,
                            "must hold exactly one value (ssv:Real, ssv:Integer, ssv:Boolean or ssv:String)",
                        ));
                    };
                    let text = d.required(t, "value")?;
                    let value = match t.local.as_str() {
                        "Real" => {
                            if let Some(unit) = t.attribute("unit") {
                                log::debug!(
                                    "{}: unit {unit} of {name} taken as the FMU's own",
                                    d.label
                                );
                            }
                            Value::Real(d.number(t, "value")?.unwrap_or(0.0))
                        }
                        "Integer" => Value::Integer(text.trim().parse().map_err(|_| {
                            d.error(t, format!("value=\"{text}\" is not an integer"))
                        })?),
                        "Boolean" => Value::Boolean(d.boolean(t, "value")?.unwrap_or(false)),
                        // a serial port's name (FesStimulator's port): what ssp export writes
                        "String" => Value::String(text.to_string()),
                        other => {
                            return Err(d.error(
                                t,
                                format!(
                                    "{other} parameters are not supported (Real, Integer, Boolean, String)"
                                ),
                            ));
                        }
                    };
                    let span = d.span(t);
                    out.push((
                        format!("{prefix}{name}"),
                        Spanned::new(span.clone(), value),
                        d.span(p),
                    ));
                }
            }
            (Namespace::ParameterValues, "Enumerations" | "Units" | "Annotations") => {}
            _ => return Err(d.error(child, "unexpected in ssv:ParameterSet")),
        }
    }
    Ok(())
}

fn join(path: &str, name: &str) -> String {
    if path.is_empty() {
        name.to_string()
    } else {
        format!("{path}.{name}")
    }
}

/// Decode %XX escapes of a URI reference; None for a malformed escape or non-UTF-8.
fn percent_decode(s: &str) -> Option<String> {
    let bytes = s.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hex = s.get(i + 1..i + 3)?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percent_escapes_decode() {
        assert_eq!(
            percent_decode("resources/a%20b.fmu").as_deref(),
            Some("resources/a b.fmu")
        );
        assert_eq!(percent_decode("a%2"), None);
        assert_eq!(percent_decode("a%zz"), None);
    }
}
