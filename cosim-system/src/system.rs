//! The system description (TOML): FMUs, their parameters, connections, the
//! experiment and the signals to record. Every error names the file, the line and
//! the variable.
//!
//! ```toml
//! step = 0.05                 # communication step (s)
//! trials = 16                 # or: stop_time = 160.8
//! trial_duration = 10.0       # a trial is trial_duration + step (its last step resets)
//! connections = ["plant.position -> controller.position", "controller.stimulation -> plant.stimulation"]
//! record = ["controller.reference", "plant.position"]
//!
//! [[connection]]              # the long form, with SSP's transformations (optional)
//! from = "plant.torque"
//! to = "logger.torque"
//! factor = 2.0                # destination = factor * source + offset (Real)
//! offset = 0.0
//! # boolean_map = { "true" = false, "false" = true }   (Boolean)
//!
//! [[fmu]]
//! name = "plant"
//! path = "../../target/fmu/FesPlant.fmu"   # relative to this file
//!
//! [[fmu]]
//! name = "controller"
//! path = "../../target/fmu/FesController.fmu"
//! parameters = { mode = 1, L = 0.1 }
//! parameters_file = "patient.toml"        # optional: its [parameters] table added (fes-ilc identify writes one)
//!
//! [metrics]                   # per-trial metrics (optional)
//! trial = "controller.trial"
//! reference = "controller.reference"
//! output = "plant.position"
//! rest = "controller.resting"  # optional: points where it is true are not counted
//! at_trial_end = ["controller.identifiedK_B2"]  # optional: said with each trial's RMSE as the run goes
//! ```

/// A value given to a variable (kept here too, where systems are read).
pub use crate::value::Value;
use cosim_algorithm::connection::Transformation;
use cosim_base::error::Error;
use cosim_base::input::read_input_text;
use cosim_base::text::line_of;
use cosim_fmu::description::{Causality, ModelDescription, Variability, VariableType};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::ops::Range;
use std::path::{Path, PathBuf};
use toml::Spanned;

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FmuEntry {
    pub name: Spanned<String>,
    pub path: Spanned<String>,
    #[serde(default)]
    pub parameters: BTreeMap<Spanned<String>, Spanned<Value>>,
    /// a TOML file (relative to this one) whose `[parameters]` table is added to
    /// `parameters`: a parameter set kept apart from the system, such as the patient
    /// model `fes-ilc identify` writes (patient.toml); a parameter in both is refused
    pub parameters_file: Option<Spanned<String>>,
}

/// A parameter file's content: the `[parameters]` table; other tables (what wrote it,
/// how well) are for people and scripts, and not read.
#[derive(Debug, Clone, Deserialize)]
pub struct ParameterFile {
    pub parameters: BTreeMap<Spanned<String>, Spanned<Value>>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrialMetrics {
    pub trial: Spanned<String>,
    pub reference: Spanned<String>,
    pub output: Spanned<String>,
    /// for sweeps: the velocity whose peak is compared with the limit
    pub velocity: Option<Spanned<String>>,
    /// for sweeps: the identified velocity limit (else the first trial's peak velocity)
    pub velocity_limit: Option<Spanned<String>>,
    /// a Boolean signal true during the rest between trials (`controller.resting`):
    /// those points belong to no trial's metrics
    pub rest: Option<Spanned<String>>,
    /// recorded variables said with each trial's RMSE as the run goes, at the first
    /// point after the trial (what its boundary decided: `controller.identifiedK_B2`)
    pub at_trial_end: Option<Vec<Spanned<String>>>,
}

/// A connection in the long form (`[[connection]]`), with an optional transformation.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConnectionEntry {
    pub from: Spanned<String>,
    pub to: Spanned<String>,
    pub factor: Option<Spanned<f64>>,
    pub offset: Option<Spanned<f64>>,
    /// the destination's value for each of the source's ("true", "false")
    pub boolean_map: Option<Spanned<BTreeMap<String, bool>>>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SystemFile {
    pub step: Option<f64>,
    pub start_time: Option<f64>,
    pub stop_time: Option<f64>,
    pub trials: Option<u64>,
    pub trial_duration: Option<f64>,
    #[serde(default)]
    pub connections: Vec<Spanned<String>>,
    #[serde(default)]
    pub connection: Vec<ConnectionEntry>,
    #[serde(default)]
    pub record: Vec<Spanned<String>>,
    pub fmu: Vec<FmuEntry>,
    pub metrics: Option<TrialMetrics>,
    /// the patient's pseudonymous id, for the session's report (`patient = "P-017"`;
    /// never a name)
    pub patient: Option<Spanned<String>>,
    /// inputs the master sets when it stops a run that the FMUs did not fail (a
    /// real-time overrun under `--on-overrun stop`), before every FMU is terminated:
    /// `"plant.stimulation" = 0.0`, so that the stimulator is left at rest
    #[serde(default)]
    /// (a Real, Integer or Boolean input: `"stimulator.enable" = false` too)
    pub safe_inputs: BTreeMap<Spanned<String>, Spanned<Value>>,
}

/// A parsed system description with the text it came from, for line numbers.
///
/// `text` may hold several files one after the other (an SSP's SystemStructure.ssd and
/// its parameter sets): `sources` says where each starts and what to call it, and a
/// span is reported as a line of the file it falls in.
pub struct System {
    pub file: PathBuf,
    pub text: String,
    pub sources: Vec<Source>,
    pub spec: SystemFile,
    /// connectors the description declares (SSP), checked against the FMUs on loading
    pub connectors: Vec<DeclaredConnector>,
    /// parameters that name no variable are passed over with a warning (SSP 1.0 says a
    /// tool ignores them) instead of refused
    pub ignore_unknown_parameters: bool,
    /// FMU names may be paths through nested systems (`sub.component`)
    pub hierarchical_names: bool,
    /// the unpacked archive the FMU paths point into, kept as long as the system
    pub unpacked: Option<std::sync::Arc<cosim_fmu::archive::PrivateFolder>>,
    /// FMU names to their index, made on first use (`fmu_of` would otherwise scan every
    /// FMU for every signal: quadratic in a system of 10,000 components)
    pub names: NameIndex,
}

/// FMU names to their index in `spec.fmu`, made on first use; made again if the list
/// has changed length since.
#[derive(Default)]
pub struct NameIndex(std::sync::Mutex<Option<(usize, std::collections::HashMap<String, usize>)>>);

/// One file in [`System::text`]: from byte `start` on, called `label` in messages.
#[derive(Debug, Clone)]
pub struct Source {
    pub start: usize,
    pub label: String,
}

/// The kind of an SSP connector.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ConnectorKind {
    Input,
    Output,
    Parameter,
    CalculatedParameter,
}

impl ConnectorKind {
    pub fn name(self) -> &'static str {
        match self {
            ConnectorKind::Input => "input",
            ConnectorKind::Output => "output",
            ConnectorKind::Parameter => "parameter",
            ConnectorKind::CalculatedParameter => "calculatedParameter",
        }
    }

    /// The FMI 2.0 causality a connector of this kind stands for.
    pub fn causality(self) -> Causality {
        match self {
            ConnectorKind::Input => Causality::Input,
            ConnectorKind::Output => Causality::Output,
            ConnectorKind::Parameter => Causality::Parameter,
            ConnectorKind::CalculatedParameter => Causality::CalculatedParameter,
        }
    }
}

/// A connector declared on a component: the FMU must have a variable of that name,
/// causality and type (and unit, where both give one).
#[derive(Debug, Clone)]
pub struct DeclaredConnector {
    pub fmu: usize,
    pub name: String,
    pub kind: ConnectorKind,
    pub kind_of_type: Option<VariableType>,
    pub unit: Option<String>,
    pub span: Range<usize>,
}

/// `component.variable`, resolved against a model description.
#[derive(Debug, Clone, PartialEq)]
pub struct Endpoint {
    pub component: usize,
    pub variable: usize,
}

/// A checked connection: output to input, with its transformation.
#[derive(Debug, Clone)]
pub struct ResolvedConnection {
    pub from: Endpoint,
    pub to: Endpoint,
    pub label: String,
    pub transformation: Transformation,
}

impl System {
    pub fn load(path: &Path) -> Result<System, Error> {
        let text = read_input_text(path)?;
        Self::parse(path, text)
    }

    pub fn parse(path: &Path, text: String) -> Result<System, Error> {
        let spec: SystemFile = parse_toml(path, &text)?;
        let mut system = System {
            file: path.to_path_buf(),
            sources: vec![Source {
                start: 0,
                label: path.display().to_string(),
            }],
            text,
            spec,
            connectors: Vec::new(),
            ignore_unknown_parameters: false,
            hierarchical_names: false,
            unpacked: None,
            names: NameIndex::default(),
        };
        system.include_parameter_files()?;
        system.check_experiment()?;
        Ok(system)
    }

    /// Read each `[[fmu]]`'s `parameters_file` into its parameters. The file's text is
    /// appended to [`System::text`] as a source of its own, so that an error in one of
    /// its parameters names that file and line.
    fn include_parameter_files(&mut self) -> Result<(), Error> {
        for index in 0..self.spec.fmu.len() {
            let Some(name) = self.spec.fmu[index].parameters_file.clone() else {
                continue;
            };
            let included = self
                .file
                .parent()
                .unwrap_or(Path::new("."))
                .join(name.get_ref());
            if !included.is_file() {
                return Err(self.error(
                    name.span(),
                    format!("parameters_file {} does not exist", included.display()),
                ));
            }
            let text = read_input_text(&included)?;
            let file: ParameterFile = parse_toml(&included, &text)?;
            let start = self.text.len() + 1;
            self.text.push('\n');
            self.text.push_str(&text);
            self.sources.push(Source {
                start,
                label: included.display().to_string(),
            });
            let shift = |r: Range<usize>| r.start + start..r.end + start;
            for (key, value) in file.parameters {
                let key = Spanned::new(shift(key.span()), key.into_inner());
                let value = Spanned::new(shift(value.span()), value.into_inner());
                if let Some((earlier, _)) = self.spec.fmu[index].parameters.get_key_value(&key) {
                    return Err(self.error(
                        key.span(),
                        format!(
                            "parameter {} of {} is given here and at {}: give it once",
                            key.get_ref(),
                            self.spec.fmu[index].name.get_ref(),
                            self.location(&earlier.span())
                        ),
                    ));
                }
                self.spec.fmu[index].parameters.insert(key, value);
            }
        }
        Ok(())
    }

    /// "file, line N" of a span.
    pub fn location(&self, span: &Range<usize>) -> String {
        location_in(&self.text, &self.sources, span)
            .unwrap_or_else(|| self.file.display().to_string())
    }

    pub fn error(&self, span: Range<usize>, message: impl std::fmt::Display) -> Error {
        Error::Input(format!("{}: {message}", self.location(&span)))
    }

    /// Check the experiment and the FMU names (a system built by another reader, such as
    /// the SSP reader, passes through here too).
    pub fn check_experiment(&self) -> Result<(), Error> {
        let s = &self.spec;
        let whole = |m: String| Error::Input(format!("{}: {m}", self.file.display()));
        if let Some(h) = s.step {
            if !(h.is_finite() && h > 0.0) {
                return Err(whole(format!(
                    "step must be a positive number of seconds, got {h}"
                )));
            }
        }
        match (s.stop_time, s.trials) {
            (Some(_), Some(_)) => {
                return Err(whole("give either stop_time or trials, not both".into()));
            }
            (None, Some(_)) if s.trial_duration.is_none() => {
                return Err(whole(
                    "trials needs trial_duration (a trial is trial_duration + step)".into(),
                ));
            }
            _ => {}
        }
        if let Some(d) = s.trial_duration {
            if !(d.is_finite() && d > 0.0) {
                return Err(whole(format!("trial_duration must be positive, got {d}")));
            }
        }
        if s.fmu.is_empty() {
            return Err(whole("no [[fmu]] is given".into()));
        }
        let mut seen = std::collections::HashSet::with_capacity(s.fmu.len());
        for a in s.fmu.iter() {
            let name = a.name.get_ref();
            // a '.' separates the FMU from the variable in `fmu.variable`; flattened SSP
            // systems name their components by path (`sub.component`), matched longest
            // first, and never start or end with one
            if name.is_empty()
                || (!self.hierarchical_names && name.contains('.'))
                || name.starts_with('.')
                || name.ends_with('.')
            {
                return Err(self.error(
                    a.name.span(),
                    if self.hierarchical_names {
                        format!(
                            "FMU name {:?} must be non-empty and neither start nor end with '.'",
                            a.name.get_ref()
                        )
                    } else {
                        format!(
                            "FMU name {:?} must be non-empty and contain no '.'",
                            a.name.get_ref()
                        )
                    },
                ));
            }
            // a set, not a scan of the names before: linear in the number of FMUs
            if !seen.insert(name.as_str()) {
                return Err(self.error(
                    a.name.span(),
                    format!("FMU name {} is used twice", a.name.get_ref()),
                ));
            }
        }
        Ok(())
    }

    /// The FMU path, relative to the system file.
    pub fn fmu_path(&self, index: usize) -> PathBuf {
        let p = PathBuf::from(self.spec.fmu[index].path.get_ref());
        if p.is_absolute() {
            p
        } else {
            self.file.parent().unwrap_or(Path::new(".")).join(p)
        }
    }

    /// The index of the FMU named `name`.
    pub fn fmu_named(&self, name: &str) -> Option<usize> {
        self.index_of(name)
    }

    /// The index of the FMU called `name`, through the name index.
    fn index_of(&self, name: &str) -> Option<usize> {
        let mut index = self.names.0.lock().unwrap_or_else(|e| e.into_inner());
        let fresh = matches!(&*index, Some((len, _)) if *len == self.spec.fmu.len());
        if !fresh {
            let map = self
                .spec
                .fmu
                .iter()
                .enumerate()
                // the first of two equal names, as a scan would find it
                .rev()
                .map(|(i, f)| (f.name.get_ref().clone(), i))
                .collect();
            *index = Some((self.spec.fmu.len(), map));
        }
        index.as_ref().and_then(|(_, map)| map.get(name).copied())
    }

    /// Those of `signals` the system does not record, in their order.
    pub fn unrecorded<'a>(&self, signals: &[&'a str]) -> Vec<&'a str> {
        signals
            .iter()
            .copied()
            .filter(|s| !self.spec.record.iter().any(|r| r.get_ref() == s))
            .collect()
    }

    /// The FMU that `fmu.variable` names: the longest FMU name followed by '.' (names
    /// may themselves hold dots when they are paths through nested SSP systems).
    pub fn fmu_of(&self, text: &str) -> Option<usize> {
        // the longest name first: every '.' from the right ends a candidate
        text.char_indices()
            .rev()
            .filter(|(at, c)| *c == '.' && *at > 0 && *at + 1 < text.len())
            .find_map(|(at, _)| self.index_of(&text[..at]))
    }

    /// Resolve `component.variable` in `text` (at `span`).
    pub fn endpoint(
        &self,
        text: &str,
        span: Range<usize>,
        descriptions: &[&ModelDescription],
    ) -> Result<Endpoint, Error> {
        let text = text.trim();
        if !text.contains('.') {
            return Err(self.error(
                span.clone(),
                format!("{text:?} is not of the form fmu.variable"),
            ));
        }
        let c = self.fmu_of(text).ok_or_else(|| {
            let component = text.split_once('.').map_or(text, |(c, _)| c);
            self.error(
                span.clone(),
                format!("no FMU named {component} (in {text})"),
            )
        })?;
        let component = self.spec.fmu[c].name.get_ref().as_str();
        let variable = &text[component.len() + 1..];
        let v = descriptions[c]
            .variables
            .iter()
            .position(|x| x.name == variable)
            .ok_or_else(|| {
                self.error(
                    span.clone(),
                    format!(
                        "{component} ({}) has no variable {variable}",
                        descriptions[c].model_name
                    ),
                )
            })?;
        Ok(Endpoint {
            component: c,
            variable: v,
        })
    }

    /// Check and resolve the connections, the short and the long form: output to
    /// input, same type, each input fed once, a transformation that fits the type.
    pub fn connections(
        &self,
        descriptions: &[&ModelDescription],
    ) -> Result<Vec<ResolvedConnection>, Error> {
        let mut out: Vec<ResolvedConnection> = Vec::new();
        let mut listed: Vec<(Range<usize>, String, String, Transformation)> = Vec::new();
        for c in &self.spec.connections {
            let span = c.span();
            let (from, to) = c.get_ref().split_once("->").ok_or_else(|| {
                self.error(
                    span.clone(),
                    format!("connection {:?} is not of the form a.x -> b.y", c.get_ref()),
                )
            })?;
            listed.push((span, from.into(), to.into(), Transformation::Identity));
        }
        for c in &self.spec.connection {
            listed.push((
                c.from.span().start..c.to.span().end.max(c.from.span().end),
                c.from.get_ref().clone(),
                c.to.get_ref().clone(),
                self.transformation(c)?,
            ));
        }
        for (span, from, to, transformation) in listed {
            let from = self.endpoint(&from, span.clone(), descriptions)?;
            let to = self.endpoint(&to, span.clone(), descriptions)?;
            let source = &descriptions[from.component].variables[from.variable];
            let destination = &descriptions[to.component].variables[to.variable];
            let label = format!(
                "{}.{} -> {}.{}",
                self.spec.fmu[from.component].name.get_ref(),
                source.name,
                self.spec.fmu[to.component].name.get_ref(),
                destination.name
            );
            if source.causality != Causality::Output {
                return Err(self.error(
                    span,
                    format!(
                        "{label}: {} is not an output (causality {})",
                        source.name, source.causality
                    ),
                ));
            }
            if destination.causality != Causality::Input {
                return Err(self.error(
                    span,
                    format!(
                        "{label}: {} is not an input (causality {})",
                        destination.name, destination.causality
                    ),
                ));
            }
            if source.kind != destination.kind {
                return Err(self.error(
                    span,
                    format!(
                        "{label}: type mismatch, {} is {} but {} is {}",
                        source.name,
                        source.kind.name(),
                        destination.name,
                        destination.kind.name()
                    ),
                ));
            }
            if matches!(
                source.kind,
                VariableType::String | VariableType::Enumeration
            ) {
                return Err(self.error(
                    span,
                    format!(
                        "{label}: {} variables cannot be connected",
                        source.kind.name()
                    ),
                ));
            }
            let fits = match transformation {
                Transformation::Identity => true,
                Transformation::Linear { .. } => source.kind == VariableType::Real,
                Transformation::BooleanMapping { .. } => source.kind == VariableType::Boolean,
            };
            if !fits {
                return Err(self.error(
                    span,
                    format!(
                        "{label}: a {} transformation cannot apply to {} variables",
                        match transformation {
                            Transformation::Linear { .. } => "linear",
                            _ => "Boolean mapping",
                        },
                        source.kind.name()
                    ),
                ));
            }
            if let Some(first) = out.iter().find(|c| c.to == to) {
                return Err(self.error(
                    span,
                    format!(
                        "{label}: input {} is fed twice (already by {})",
                        destination.name, first.label
                    ),
                ));
            }
            out.push(ResolvedConnection {
                from,
                to,
                label,
                transformation,
            });
        }
        Ok(out)
    }

    /// The transformation of a `[[connection]]`: a linear one (factor, offset) or a
    /// Boolean mapping, not both; every number finite.
    fn transformation(&self, c: &ConnectionEntry) -> Result<Transformation, Error> {
        for (name, value) in [("factor", &c.factor), ("offset", &c.offset)] {
            if let Some(v) = value {
                if !v.get_ref().is_finite() {
                    return Err(self.error(
                        v.span(),
                        format!("{name} must be a finite number, got {}", v.get_ref()),
                    ));
                }
            }
        }
        let linear = c.factor.is_some() || c.offset.is_some();
        match (&c.boolean_map, linear) {
            (Some(map), true) => Err(self.error(
                map.span(),
                "a connection has either factor/offset or boolean_map, not both",
            )),
            (Some(map), false) => {
                let mut mapping = (false, true);
                for (key, value) in map.get_ref() {
                    match key.as_str() {
                        "false" => mapping.0 = *value,
                        "true" => mapping.1 = *value,
                        other => {
                            return Err(self.error(
                                map.span(),
                                format!(
                                    "boolean_map keys are \"true\" and \"false\", not {other:?}"
                                ),
                            ));
                        }
                    }
                }
                Ok(Transformation::BooleanMapping {
                    when_false: mapping.0,
                    when_true: mapping.1,
                })
            }
            (None, true) => Ok(Transformation::Linear {
                factor: c.factor.as_ref().map_or(1.0, |f| *f.get_ref()),
                offset: c.offset.as_ref().map_or(0.0, |f| *f.get_ref()),
            }),
            (None, false) => Ok(Transformation::Identity),
        }
    }

    /// Check the connectors the description declares against the FMUs: each names a
    /// variable of the kind (causality) and type it says, and the same unit if both
    /// give one (no unit conversion is applied).
    pub fn check_connectors(&self, descriptions: &[&ModelDescription]) -> Result<(), Error> {
        for c in &self.connectors {
            let fmu = self.spec.fmu[c.fmu].name.get_ref();
            let d = descriptions[c.fmu];
            let v = d.variable(&c.name).ok_or_else(|| {
                self.error(
                    c.span.clone(),
                    format!(
                        "connector {fmu}.{}: {} ({}) has no variable {}",
                        c.name, fmu, d.model_name, c.name
                    ),
                )
            })?;
            if v.causality != c.kind.causality() {
                return Err(self.error(
                    c.span.clone(),
                    format!(
                        "connector {fmu}.{} is of kind {} but the FMU's variable has causality {}",
                        c.name,
                        c.kind.name(),
                        v.causality
                    ),
                ));
            }
            if let Some(t) = c.kind_of_type {
                let same = t == v.kind
                    || (t == VariableType::Integer && v.kind == VariableType::Enumeration);
                if !same {
                    return Err(self.error(
                        c.span.clone(),
                        format!(
                            "connector {fmu}.{} is {} but the FMU's variable is {}",
                            c.name,
                            t.name(),
                            v.kind.name()
                        ),
                    ));
                }
            }
            if let (Some(a), Some(b)) = (&c.unit, &v.unit) {
                if a != b {
                    return Err(self.error(
                        c.span.clone(),
                        format!(
                            "connector {fmu}.{} has unit {a} but the FMU's variable has unit {b}: unit conversions are not supported",
                            c.name
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// FMI 3.0: the parameters of FMU `index` that are structural parameters of its
    /// description (name, value as text), for [`cosim_fmu::archive::LoadedFmu::configured`];
    /// a value of the wrong kind is refused at its line.
    pub fn structural_parameters(
        &self,
        index: usize,
        description: &ModelDescription,
    ) -> Result<Vec<(String, String)>, Error> {
        let entry = &self.spec.fmu[index];
        let mut out = Vec::new();
        for (name, value) in &entry.parameters {
            let Some(variable) = description
                .variable(name.get_ref())
                .filter(|v| v.causality == Causality::StructuralParameter)
            else {
                continue;
            };
            if !value.get_ref().fits(variable.kind) {
                return Err(self.error(
                    value.span(),
                    format!(
                        "{}.{} is a structural parameter of type {} but the value {} is not",
                        entry.name.get_ref(),
                        variable.name,
                        // FMI 3.0's integer types are exchanged as Integers: say which it is
                        description
                            .variables
                            .iter()
                            .position(|v| std::ptr::eq(v, variable))
                            .and_then(|i| description.fmi3.as_ref()?.places.get(i))
                            .map_or(variable.kind.name().to_string(), |p| match p.kind {
                                cosim_fmu::description::Fmi3Type::UInt64 => {
                                    "UInt64 (a whole number >= 0)".to_string()
                                }
                                kind => format!("{kind:?}"),
                            }),
                        value.get_ref()
                    ),
                ));
            }
            let text = match value.get_ref() {
                Value::Real(x) => format!("{x:?}"),
                Value::Integer(x) => x.to_string(),
                Value::Boolean(b) => b.to_string(),
                Value::String(text) => text.clone(),
            };
            out.push((variable.name.clone(), text));
        }
        Ok(out)
    }

    /// Check the parameters of FMU `index`: each must exist, be a parameter or an
    /// input, and have a value of its type. Returns (variable, value).
    pub fn parameters(
        &self,
        index: usize,
        description: &ModelDescription,
    ) -> Result<Vec<(usize, Value)>, Error> {
        let entry = &self.spec.fmu[index];
        let mut out = Vec::new();
        for (name, value) in &entry.parameters {
            let fmu = entry.name.get_ref();
            let found = description
                .variables
                .iter()
                .position(|x| &x.name == name.get_ref());
            if found.is_none() && self.ignore_unknown_parameters {
                log::warn!(
                    "{}: {fmu} ({}) has no variable {}; the parameter is ignored, as SSP 1.0 says",
                    self.location(&name.span()),
                    description.model_name,
                    name.get_ref()
                );
                continue;
            }
            let v = found.ok_or_else(|| {
                // an FMI 3.0 array named whole: its elements are the variables
                let array = description.fmi3.as_ref().and_then(|l| {
                    l.arrays.iter().find(|a| a.name == name.get_ref().trim())
                });
                let message = match array {
                    Some(a) => {
                        let count: usize = a.dimensions.iter().product();
                        format!(
                            "{fmu}.{0} is an array of {count} elements: set its elements under their quoted names (\"{0}[1]\" to \"{0}[{count}]\"), or the whole array with run --set \"{fmu}.{0}=v1 v2 ...\"",
                            a.name
                        )
                    }
                    None => format!(
                        "{fmu} ({}) has no parameter {}",
                        description.model_name,
                        name.get_ref()
                    ),
                };
                self.error(name.span(), message)
            })?;
            let variable = &description.variables[v];
            if !matches!(
                variable.causality,
                Causality::Parameter | Causality::Input | Causality::StructuralParameter
            ) || variable.variability == Variability::Constant
            {
                return Err(self.error(
                    name.span(),
                    format!(
                        "{fmu}.{} cannot be set: it is a {} {}",
                        variable.name, variable.variability, variable.causality
                    ),
                ));
            }
            if !value.get_ref().fits(variable.kind) {
                return Err(self.error(
                    value.span(),
                    format!(
                        "{fmu}.{} is {} but the value {} is not",
                        variable.name,
                        variable.kind.name(),
                        value.get_ref()
                    ),
                ));
            }
            if let (VariableType::Integer | VariableType::Enumeration, Value::Integer(x)) =
                (variable.kind, value.get_ref())
                && i32::try_from(*x).is_err()
            {
                return Err(self.error(
                    value.span(),
                    format!(
                        "{fmu}.{} = {x} does not fit an FMI 2.0 Integer (32 bits: {} to {})",
                        variable.name,
                        i32::MIN,
                        i32::MAX
                    ),
                ));
            }
            out.push((v, value.get_ref().clone()));
        }
        Ok(out)
    }
}

/// "file, line N" of a span of `text`, which holds the files of `sources` one after the
/// other; None when there are no sources.
pub fn location_in(text: &str, sources: &[Source], span: &Range<usize>) -> Option<String> {
    let s = sources
        .iter()
        .rev()
        .find(|s| s.start <= span.start)
        .or(sources.first())?;
    let end = sources
        .iter()
        .find(|n| n.start > s.start)
        .map_or(text.len(), |n| n.start);
    let part = text.get(s.start..end).unwrap_or("");
    Some(format!(
        "{}, line {}",
        s.label,
        line_of(part, span.start.saturating_sub(s.start))
    ))
}

/// Parse a TOML file into `T`; an error names the file and the line.
pub fn parse_toml<T: serde::de::DeserializeOwned>(path: &Path, text: &str) -> Result<T, Error> {
    toml::from_str(text).map_err(|e| {
        let line = e.span().map(|s| line_of(text, s.start)).unwrap_or(0);
        // serde's words for a value that is none of a Value's kinds: most often a table
        // made by an unquoted dotted name (plantModel.K_B2 = 1)
        let at = e
            .span()
            .and_then(|s| text.get(s.start..))
            .map(str::trim_start)
            .unwrap_or("");
        let message = if e.message().contains("untagged enum Value") && at.starts_with('[') {
            "a parameter's value is one number, true/false or a string, not a list: an FMI 3.0 array's elements are set one by one under their quoted names (\"initialLearnedOffset[3]\" = 0.01), or the whole array with run --set \"fmu.name=v1 v2 ...\"".to_string()
        } else if e.message().contains("untagged enum Value") {
            "a value must be a number or true/false; a name with a dot in it must be quoted (\"plantModel.K_B2\" = 1), or TOML reads it as a table".to_string()
        } else {
            e.message().to_string()
        };
        Error::Input(format!("{}, line {line}: {message}", path.display()))
    })
}

/// An error at `span` of a TOML file: names the file and the line.
pub fn error_at(
    path: &Path,
    text: &str,
    span: Range<usize>,
    message: impl std::fmt::Display,
) -> Error {
    Error::Input(format!(
        "{}, line {}: {message}",
        path.display(),
        line_of(text, span.start)
    ))
}
