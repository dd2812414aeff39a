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
//! [[fmu]]
//! name = "plant"
//! path = "../../target/fmu/FesPlant.fmu"   # relative to this file
//!
//! [[fmu]]
//! name = "controller"
//! path = "../../target/fmu/FesController.fmu"
//! parameters = { mode = 1, L = 0.1 }
//!
//! [metrics]                   # per-trial metrics (optional)
//! trial = "controller.trial"
//! reference = "controller.reference"
//! output = "plant.position"
//! ```

use crate::Error;
use crate::model_description::{ModelDescription, VariableType};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::ops::Range;
use std::path::{Path, PathBuf};
use toml::Spanned;

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum Value {
    Boolean(bool),
    Integer(i64),
    Real(f64),
}

impl std::fmt::Display for Value {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Value::Boolean(b) => write!(f, "{b}"),
            Value::Integer(i) => write!(f, "{i}"),
            Value::Real(r) => write!(f, "{}", fmi_boundary::model::short_number(*r)),
        }
    }
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FmuEntry {
    pub name: Spanned<String>,
    pub path: Spanned<String>,
    #[serde(default)]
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
    pub record: Vec<Spanned<String>>,
    pub fmu: Vec<FmuEntry>,
    pub metrics: Option<TrialMetrics>,
}

/// A parsed system description with the text it came from, for line numbers.
pub struct System {
    pub file: PathBuf,
    pub text: String,
    pub spec: SystemFile,
}

/// `component.variable`, resolved against a model description.
#[derive(Debug, Clone, PartialEq)]
pub struct Endpoint {
    pub component: usize,
    pub variable: usize,
}

impl System {
    pub fn load(path: &Path) -> Result<System, Error> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| Error::Input(format!("{}: {e}", path.display())))?;
        Self::parse(path, text)
    }

    pub fn parse(path: &Path, text: String) -> Result<System, Error> {
        let spec: SystemFile = toml::from_str(&text).map_err(|e| {
            let line = e.span().map(|s| line_of(&text, s.start)).unwrap_or(0);
            Error::Input(format!("{}, line {line}: {}", path.display(), e.message()))
        })?;
        let system = System {
            file: path.to_path_buf(),
            text,
            spec,
        };
        system.check_experiment()?;
        Ok(system)
    }

    pub fn error(&self, span: Range<usize>, message: impl std::fmt::Display) -> Error {
        Error::Input(format!(
            "{}, line {}: {message}",
            self.file.display(),
            line_of(&self.text, span.start)
        ))
    }

    fn check_experiment(&self) -> Result<(), Error> {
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
        for (i, a) in s.fmu.iter().enumerate() {
            if a.name.get_ref().contains('.') || a.name.get_ref().is_empty() {
                return Err(self.error(
                    a.name.span(),
                    format!(
                        "FMU name {:?} must be non-empty and contain no '.'",
                        a.name.get_ref()
                    ),
                ));
            }
            if s.fmu[..i]
                .iter()
                .any(|b| b.name.get_ref() == a.name.get_ref())
            {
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

    /// Resolve `component.variable` in `text` (at `span`).
    pub fn endpoint(
        &self,
        text: &str,
        span: Range<usize>,
        descriptions: &[&ModelDescription],
    ) -> Result<Endpoint, Error> {
        let (component, variable) = text.trim().split_once('.').ok_or_else(|| {
            self.error(
                span.clone(),
                format!("{text:?} is not of the form fmu.variable"),
            )
        })?;
        let c = self
            .spec
            .fmu
            .iter()
            .position(|f| f.name.get_ref() == component)
            .ok_or_else(|| {
                self.error(
                    span.clone(),
                    format!("no FMU named {component} (in {text})"),
                )
            })?;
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

    /// Check and resolve the connections: output to input, same type, each input fed once.
    pub fn connections(
        &self,
        descriptions: &[&ModelDescription],
    ) -> Result<Vec<(Endpoint, Endpoint, String)>, Error> {
        let mut out: Vec<(Endpoint, Endpoint, String)> = Vec::new();
        for c in &self.spec.connections {
            let span = c.span();
            let (from, to) = c.get_ref().split_once("->").ok_or_else(|| {
                self.error(
                    span.clone(),
                    format!("connection {:?} is not of the form a.x -> b.y", c.get_ref()),
                )
            })?;
            let from = self.endpoint(from, span.clone(), descriptions)?;
            let to = self.endpoint(to, span.clone(), descriptions)?;
            let source = &descriptions[from.component].variables[from.variable];
            let destination = &descriptions[to.component].variables[to.variable];
            let label = format!(
                "{}.{} -> {}.{}",
                self.spec.fmu[from.component].name.get_ref(),
                source.name,
                self.spec.fmu[to.component].name.get_ref(),
                destination.name
            );
            if source.causality != "output" {
                return Err(self.error(
                    span,
                    format!(
                        "{label}: {} is not an output (causality {})",
                        source.name, source.causality
                    ),
                ));
            }
            if destination.causality != "input" {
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
            if let Some((_, _, first)) = out.iter().find(|(_, t, _)| *t == to) {
                return Err(self.error(
                    span,
                    format!(
                        "{label}: input {} is fed twice (already by {first})",
                        destination.name
                    ),
                ));
            }
            out.push((from, to, label));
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
            let v = description
                .variables
                .iter()
                .position(|x| &x.name == name.get_ref())
                .ok_or_else(|| {
                    self.error(
                        name.span(),
                        format!(
                            "{fmu} ({}) has no parameter {}",
                            description.model_name,
                            name.get_ref()
                        ),
                    )
                })?;
            let variable = &description.variables[v];
            if !matches!(variable.causality.as_str(), "parameter" | "input")
                || variable.variability == "constant"
            {
                return Err(self.error(
                    name.span(),
                    format!(
                        "{fmu}.{} cannot be set: it is a {} {}",
                        variable.name, variable.variability, variable.causality
                    ),
                ));
            }
            let fits = matches!(
                (variable.kind, value.get_ref()),
                (VariableType::Real, Value::Real(_) | Value::Integer(_))
                    | (
                        VariableType::Integer | VariableType::Enumeration,
                        Value::Integer(_)
                    )
                    | (VariableType::Boolean, Value::Boolean(_))
            );
            if !fits {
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
            out.push((v, value.get_ref().clone()));
        }
        Ok(out)
    }
}

pub fn line_of(text: &str, offset: usize) -> usize {
    text.as_bytes()[..offset.min(text.len())]
        .iter()
        .filter(|b| **b == b'\n')
        .count()
        + 1
}
