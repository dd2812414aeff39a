//! `fes-ilc sweep`: many full multi-trial runs of one system over a grid or a seeded
//! Monte-Carlo sample of FMU parameters, in parallel, resumable and shardable.
//!
//! ```toml
//! system = "paper.toml"        # relative to this file
//! trials = 16                  # optional: overrides the system's
//!
//! [[grid]]                     # a full grid over every [[grid]] entry (first varies slowest)
//! parameter = "controller.L"
//! range = { from = 0.05, to = 1.0, count = 20 }     # or: values = [0.1, 0.2]
//!
//! [monte_carlo]                # or a seeded Monte-Carlo sample
//! samples = 1000
//! seed = 1
//! [[monte_carlo.parameter]]
//! parameter = "plant.K_B2"
//! distribution = "uniform"     # or "normal"
//! relative = 0.3               # +-30 % of the start value (normal: standard deviation 30 %)
//! # absolute: low = 1.0, high = 2.0 (uniform) or mean = 1.5, sd = 0.1 (normal)
//! ```

use cosim::master::RunEnd;
use cosim::metrics;
use cosim::model_description::VariableType;
use cosim::simulation::{LoadedSystem, RunOptions};
use cosim::system::{System, Value};
use cosim::{Error, write_atomically};
use rayon::prelude::*;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use toml::Spanned;

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Range {
    pub from: f64,
    pub to: f64,
    pub count: usize,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GridAxis {
    pub parameter: Spanned<String>,
    pub values: Option<Vec<f64>>,
    pub range: Option<Spanned<Range>>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomParameter {
    pub parameter: Spanned<String>,
    pub distribution: Spanned<String>,
    pub relative: Option<f64>,
    pub low: Option<f64>,
    pub high: Option<f64>,
    pub mean: Option<f64>,
    pub sd: Option<f64>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MonteCarlo {
    pub samples: usize,
    pub seed: u64,
    pub parameter: Vec<RandomParameter>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepFile {
    pub system: Spanned<String>,
    pub trials: Option<u64>,
    /// parameters set for every configuration: { "controller.mode" = 2 }
    #[serde(default)]
    pub set: BTreeMap<Spanned<String>, Spanned<Value>>,
    #[serde(default)]
    pub grid: Vec<GridAxis>,
    pub monte_carlo: Option<MonteCarlo>,
}

/// One varied parameter: FMU name, variable name, and its type.
#[derive(Debug, Clone)]
pub struct Varied {
    pub label: String,
    pub fmu: String,
    pub variable: String,
    pub kind: VariableType,
}

/// How configurations are generated.
#[derive(Debug, Clone)]
pub enum Design {
    Grid {
        axes: Vec<Vec<f64>>,
    },
    MonteCarlo {
        samples: usize,
        seed: u64,
        draws: Vec<Draw>,
    },
}

#[derive(Debug, Clone, Copy)]
pub enum Draw {
    Uniform { low: f64, high: f64 },
    Normal { mean: f64, sd: f64 },
}

/// A checked sweep, ready to run.
pub struct Sweep {
    pub file: PathBuf,
    pub loaded: LoadedSystem,
    pub fixed: Vec<(String, String, Value)>,
    pub varied: Vec<Varied>,
    pub design: Design,
}

/// SplitMix64: a small, well-mixed generator; one stream per configuration index so
/// a configuration's values do not depend on threads, shards or resumption.
struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// uniform on [0, 1)
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// standard normal (Box-Muller)
    fn normal(&mut self) -> f64 {
        let u1 = 1.0 - self.unit();
        let u2 = self.unit();
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

impl Design {
    pub fn count(&self) -> usize {
        match self {
            Design::Grid { axes } => axes.iter().map(Vec::len).product(),
            Design::MonteCarlo { samples, .. } => *samples,
        }
    }

    /// The parameter values of configuration `index`.
    pub fn values(&self, index: usize) -> Vec<f64> {
        match self {
            Design::Grid { axes } => {
                let mut rest = index;
                let mut out = vec![0.0; axes.len()];
                for (i, axis) in axes.iter().enumerate().rev() {
                    out[i] = axis[rest % axis.len()];
                    rest /= axis.len();
                }
                out
            }
            Design::MonteCarlo { seed, draws, .. } => {
                let mut rng = SplitMix(seed ^ (index as u64).wrapping_mul(0xD1B5_4A32_D192_ED03));
                rng.next();
                draws
                    .iter()
                    .map(|d| match d {
                        Draw::Uniform { low, high } => low + (high - low) * rng.unit(),
                        Draw::Normal { mean, sd } => mean + sd * rng.normal(),
                    })
                    .collect()
            }
        }
    }
}

/// The declared min and max of a varied parameter (unbounded sides as infinities), if
/// it declares either.
fn declared_range(loaded: &LoadedSystem, v: &Varied) -> Option<(f64, f64)> {
    let index = loaded
        .system
        .spec
        .fmu
        .iter()
        .position(|f| f.name.get_ref() == &v.fmu)?;
    let d = loaded.fmus[index].description.variable(&v.variable)?;
    if d.min.is_none() && d.max.is_none() {
        return None;
    }
    Some((
        d.min.unwrap_or(f64::NEG_INFINITY),
        d.max.unwrap_or(f64::INFINITY),
    ))
}

fn line_error(
    file: &Path,
    text: &str,
    span: std::ops::Range<usize>,
    message: impl std::fmt::Display,
) -> Error {
    Error::Input(format!(
        "{}, line {}: {message}",
        file.display(),
        cosim::system::line_of(text, span.start)
    ))
}

impl Sweep {
    /// Read and check a sweep file: the system, every parameter name and range.
    pub fn load(path: &Path, max_unpacked_bytes: u64) -> Result<Sweep, Error> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| Error::Input(format!("{}: {e}", path.display())))?;
        let spec: SweepFile = toml::from_str(&text).map_err(|e| {
            let line = e
                .span()
                .map(|s| cosim::system::line_of(&text, s.start))
                .unwrap_or(0);
            Error::Input(format!("{}, line {line}: {}", path.display(), e.message()))
        })?;
        let system_path = path
            .parent()
            .unwrap_or(Path::new("."))
            .join(spec.system.get_ref());
        if !(system_path.is_file() || cosim::ssp::is_ssp(&system_path)) {
            return Err(line_error(
                path,
                &text,
                spec.system.span(),
                format!("the system {} does not exist", system_path.display()),
            ));
        }
        let mut system = System::load_any(&system_path, max_unpacked_bytes)?;
        if let Some(trials) = spec.trials {
            system.spec.trials = Some(trials);
            system.spec.stop_time = None;
        }
        let loaded = LoadedSystem::load(system, max_unpacked_bytes)?;
        let resolve = |name: &Spanned<String>| -> Result<(Varied, Option<f64>), Error> {
            let err = |m: String| line_error(path, &text, name.span(), m);
            let (fmu, variable) = name.get_ref().split_once('.').ok_or_else(|| {
                err(format!(
                    "{:?} is not of the form fmu.parameter",
                    name.get_ref()
                ))
            })?;
            let index = loaded
                .system
                .spec
                .fmu
                .iter()
                .position(|f| f.name.get_ref() == fmu)
                .ok_or_else(|| err(format!("the system has no FMU named {fmu}")))?;
            let d = &loaded.fmus[index].description;
            let v = d.variable(variable).ok_or_else(|| {
                err(format!(
                    "{fmu} ({}) has no parameter {variable}",
                    d.model_name
                ))
            })?;
            if v.causality != "parameter"
                || !matches!(v.kind, VariableType::Real | VariableType::Integer)
            {
                return Err(err(format!(
                    "{fmu}.{variable} is a {} {} {}, not a Real or Integer parameter",
                    v.variability,
                    v.kind.name(),
                    v.causality
                )));
            }
            let start = loaded.value_in_force(index, variable);
            Ok((
                Varied {
                    label: name.get_ref().clone(),
                    fmu: fmu.to_string(),
                    variable: variable.to_string(),
                    kind: v.kind,
                },
                start,
            ))
        };
        let (varied, design) = match (&spec.monte_carlo, spec.grid.is_empty()) {
            (Some(_), false) => {
                return Err(Error::Input(format!(
                    "{}: give [[grid]] or [monte_carlo], not both",
                    path.display()
                )));
            }
            (None, true) => {
                return Err(Error::Input(format!(
                    "{}: no [[grid]] or [monte_carlo] parameter to vary",
                    path.display()
                )));
            }
            (None, false) => {
                let mut varied = Vec::new();
                let mut axes = Vec::new();
                for axis in &spec.grid {
                    let (v, _) = resolve(&axis.parameter)?;
                    let values = match (&axis.values, &axis.range) {
                        (Some(values), None) => values.clone(),
                        (None, Some(range)) => {
                            let r = range.get_ref();
                            let refuse = |m: String| {
                                line_error(path, &text, range.span(), format!("{}: {m}", v.label))
                            };
                            if !(r.from.is_finite() && r.to.is_finite()) {
                                return Err(refuse(format!(
                                    "the range's from = {} and to = {} must be finite numbers",
                                    fmi_boundary::model::short_number(r.from),
                                    fmi_boundary::model::short_number(r.to)
                                )));
                            }
                            if r.count == 0 {
                                return Err(refuse("the range is empty (count = 0)".into()));
                            }
                            if r.count as u64 > cosim::limits::MAX_CONFIGURATIONS {
                                return Err(refuse(format!(
                                    "count = {} is more than the {} configurations a sweep may have",
                                    r.count,
                                    cosim::limits::MAX_CONFIGURATIONS
                                )));
                            }
                            if r.count == 1 {
                                vec![r.from]
                            } else {
                                (0..r.count)
                                    .map(|i| {
                                        r.from + (r.to - r.from) * i as f64 / (r.count - 1) as f64
                                    })
                                    .collect()
                            }
                        }
                        _ => {
                            return Err(line_error(
                                path,
                                &text,
                                axis.parameter.span(),
                                format!("{}: give values or range", v.label),
                            ));
                        }
                    };
                    if values.is_empty() {
                        return Err(line_error(
                            path,
                            &text,
                            axis.parameter.span(),
                            format!("{}: the list of values is empty", v.label),
                        ));
                    }
                    if v.kind == VariableType::Integer {
                        if let Some(x) = values.iter().find(|x| x.fract() != 0.0 || !x.is_finite())
                        {
                            return Err(line_error(
                                path,
                                &text,
                                axis.parameter.span(),
                                format!(
                                    "{} is an Integer parameter: the value {} is not a whole number",
                                    v.label,
                                    fmi_boundary::model::short_number(*x)
                                ),
                            ));
                        }
                    }
                    if varied.iter().any(|x: &Varied| x.label == v.label) {
                        return Err(line_error(
                            path,
                            &text,
                            axis.parameter.span(),
                            format!("{} is varied twice", v.label),
                        ));
                    }
                    varied.push(v);
                    axes.push(values);
                }
                // the product of the axes, without overflow, within the limit
                let count = axes
                    .iter()
                    .try_fold(1u64, |n, a| n.checked_mul(a.len() as u64));
                match count {
                    Some(n) if n <= cosim::limits::MAX_CONFIGURATIONS => {}
                    _ => {
                        return Err(Error::Input(format!(
                            "{}: the grid has {} configurations; at most {} are allowed",
                            path.display(),
                            axes.iter()
                                .map(|a| a.len().to_string())
                                .collect::<Vec<_>>()
                                .join(" x "),
                            cosim::limits::MAX_CONFIGURATIONS
                        )));
                    }
                }
                (varied, Design::Grid { axes })
            }
            (Some(mc), true) => {
                if mc.samples == 0 || mc.samples as u64 > cosim::limits::MAX_CONFIGURATIONS {
                    return Err(Error::Input(format!(
                        "{}: monte_carlo.samples must be between 1 and {}, got {}",
                        path.display(),
                        cosim::limits::MAX_CONFIGURATIONS,
                        mc.samples
                    )));
                }
                let mut varied = Vec::new();
                let mut draws = Vec::new();
                for p in &mc.parameter {
                    let (v, start) = resolve(&p.parameter)?;
                    let err = |m: String| {
                        line_error(
                            path,
                            &text,
                            p.distribution.span(),
                            format!("{}: {m}", v.label),
                        )
                    };
                    let draw = match (p.distribution.get_ref().as_str(), p.relative) {
                        ("uniform", Some(r)) | ("normal", Some(r)) => {
                            let x = start.ok_or_else(|| {
                                err("has no start value to vary relatively".into())
                            })?;
                            if let Some((min, max)) = declared_range(&loaded, &v) {
                                if x < min || x > max {
                                    return Err(err(format!(
                                        "its value in force {} lies outside its declared range [{}, {}]: not a base to vary from",
                                        fmi_boundary::model::short_number(x),
                                        fmi_boundary::model::short_number(min),
                                        fmi_boundary::model::short_number(max)
                                    )));
                                }
                            }
                            if p.distribution.get_ref() == "uniform" {
                                Draw::Uniform {
                                    low: x * (1.0 - r),
                                    high: x * (1.0 + r),
                                }
                            } else {
                                Draw::Normal {
                                    mean: x,
                                    sd: (x * r).abs(),
                                }
                            }
                        }
                        ("uniform", None) => match (p.low, p.high) {
                            (Some(low), Some(high)) if high >= low => Draw::Uniform { low, high },
                            _ => return Err(err("uniform needs relative, or low <= high".into())),
                        },
                        ("normal", None) => match (p.mean, p.sd) {
                            (Some(mean), Some(sd)) if sd >= 0.0 => Draw::Normal { mean, sd },
                            _ => {
                                return Err(err(
                                    "normal needs relative, or mean and sd >= 0".into()
                                ));
                            }
                        },
                        (other, _) => {
                            return Err(err(format!(
                                "unknown distribution {other:?} (uniform or normal)"
                            )));
                        }
                    };
                    varied.push(v);
                    draws.push(draw);
                }
                if varied.is_empty() {
                    return Err(Error::Input(format!(
                        "{}: [monte_carlo] varies no parameter",
                        path.display()
                    )));
                }
                (
                    varied,
                    Design::MonteCarlo {
                        samples: mc.samples,
                        seed: mc.seed,
                        draws,
                    },
                )
            }
        };
        let mut fixed = Vec::new();
        for (name, value) in &spec.set {
            let (v, _) = resolve(name)?;
            fixed.push((v.fmu, v.variable, value.get_ref().clone()));
        }
        if loaded.system.spec.metrics.is_none() {
            return Err(Error::Input(format!(
                "{}: the system has no [metrics]: a sweep needs per-trial metrics",
                system_path.display()
            )));
        }
        Ok(Sweep {
            file: path.to_path_buf(),
            loaded,
            fixed,
            varied,
            design,
        })
    }

    fn overrides(&self, values: &[f64]) -> Vec<(String, String, Value)> {
        let mut out = self.fixed.clone();
        out.extend(self.varied.iter().zip(values).map(|(v, x)| {
            let value = if v.kind == VariableType::Integer {
                Value::Integer(x.round() as i64)
            } else {
                Value::Real(*x)
            };
            (v.fmu.clone(), v.variable.clone(), value)
        }));
        out
    }
}

/// Metrics of one configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    pub index: usize,
    pub values: Vec<f64>,
    pub outcome: Result<ConfigurationMetrics, String>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct ConfigurationMetrics {
    pub rmse_first: f64,
    pub rmse_last: f64,
    pub best_rmse: f64,
    pub best_trial: usize,
    pub growth_ratio: f64,
    pub peak_velocity_ratio: f64,
    pub final_velocity_ratio: f64,
    pub monotonic: bool,
}

pub const METRICS_HEADER: [&str; 10] = [
    "status",
    "rmse_first",
    "rmse_last",
    "best_rmse",
    "best_trial",
    "growth_ratio",
    "peak_velocity_ratio",
    "final_velocity_ratio",
    "monotonic",
    "message",
];

fn number(v: f64) -> String {
    format!("{v:?}")
}

impl Row {
    pub fn to_csv(&self) -> String {
        let mut fields = vec![self.index.to_string()];
        fields.extend(self.values.iter().map(|v| number(*v)));
        match &self.outcome {
            Ok(m) => {
                fields.push("ok".into());
                fields.extend([m.rmse_first, m.rmse_last, m.best_rmse].map(number));
                fields.push(m.best_trial.to_string());
                fields.extend(
                    [
                        m.growth_ratio,
                        m.peak_velocity_ratio,
                        m.final_velocity_ratio,
                    ]
                    .map(number),
                );
                fields.push(m.monotonic.to_string());
                fields.push(String::new());
            }
            Err(message) => {
                fields.push("failed".into());
                fields.extend(std::iter::repeat_n(String::new(), 8));
                // one row per line (resumption reads whole lines): line breaks become
                // spaces; quotes and commas are kept, quoted as CSV says
                fields.push(message.replace(['\n', '\r'], " "));
            }
        }
        let mut out = csv::WriterBuilder::new()
            .quote_style(csv::QuoteStyle::Necessary)
            .from_writer(Vec::new());
        // writing into a Vec cannot fail
        let _ = out.write_record(&fields);
        let bytes = out.into_inner().unwrap_or_default();
        String::from_utf8_lossy(&bytes).trim_end().to_string()
    }
}

/// Run one configuration and reduce it to its metrics.
pub fn evaluate(sweep: &Sweep, index: usize) -> Row {
    let values = sweep.design.values(index);
    let options = RunOptions {
        overrides: sweep.overrides(&values),
        ..Default::default()
    };
    let outcome = run_metrics(sweep, &options);
    Row {
        index,
        values,
        outcome,
    }
}

fn run_metrics(sweep: &Sweep, options: &RunOptions) -> Result<ConfigurationMetrics, String> {
    let spec = sweep
        .loaded
        .system
        .spec
        .metrics
        .as_ref()
        .expect("checked at load");
    // only the metrics' signals are read, and no series is kept
    let signals = metrics::TrialSignals {
        trial: spec.trial.get_ref().trim().to_string(),
        reference: spec.reference.get_ref().trim().to_string(),
        output: spec.output.get_ref().trim().to_string(),
        velocity: spec
            .velocity
            .as_ref()
            .map(|v| v.get_ref().trim().to_string()),
        last_value: spec
            .velocity_limit
            .as_ref()
            .map(|v| v.get_ref().trim().to_string()),
    };
    let mut options = options.clone();
    options.record_only = Some(
        [&signals.trial, &signals.reference, &signals.output]
            .into_iter()
            .chain(signals.velocity.iter())
            .chain(signals.last_value.iter())
            .cloned()
            .collect(),
    );
    let mut observer = metrics::TrialObserver::new(signals);
    let result = sweep
        .loaded
        .run_observed(&options, &mut [&mut observer])
        .map_err(|e| e.to_string())?;
    if let RunEnd::Failed { time, message } = &result.end {
        return Err(format!("t = {time}: {message}"));
    }
    let has_velocity = observer.signals.velocity.is_some();
    let (trials, peaks, last_value) = observer.finish()?;
    if trials.is_empty() {
        return Err("no complete trial".into());
    }
    let rmse: Vec<f64> = trials.iter().map(|t| t.rmse).collect();
    let (best_trial, best_rmse) =
        rmse.iter().enumerate().fold(
            (0, f64::INFINITY),
            |b, (i, v)| if *v < b.1 { (i, *v) } else { b },
        );
    let last = *rmse.last().expect("non-empty");
    // peak velocity over the limit: the identified limit when the controller reports
    // one, else the peak velocity of the first trial (PD alone, as the controller
    // would identify it)
    let (peak_velocity_ratio, final_velocity_ratio) = if has_velocity {
        let identified = last_value.filter(|x| *x > 0.0);
        let reference = identified.unwrap_or(peaks[0]);
        (
            peaks.iter().fold(0.0f64, |m, p| m.max(*p)) / reference,
            peaks[peaks.len() - 1] / reference,
        )
    } else {
        (f64::NAN, f64::NAN)
    };
    Ok(ConfigurationMetrics {
        rmse_first: rmse[0],
        rmse_last: last,
        best_rmse,
        best_trial: best_trial + 1,
        growth_ratio: last / best_rmse,
        peak_velocity_ratio,
        final_velocity_ratio,
        monotonic: rmse.windows(2).all(|w| w[1] <= w[0] * (1.0 + 1e-9)),
    })
}

/// `--shard I/N`
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl std::str::FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Shard, String> {
        let (i, n) = s
            .split_once('/')
            .ok_or_else(|| format!("--shard {s}: expected I/N, for example 0/4"))?;
        let (index, count): (usize, usize) = (
            i.trim()
                .parse()
                .map_err(|_| format!("--shard {s}: I is not a number"))?,
            n.trim()
                .parse()
                .map_err(|_| format!("--shard {s}: N is not a number"))?,
        );
        if count == 0 || index >= count {
            return Err(format!("--shard {s}: expected 0 <= I < N"));
        }
        Ok(Shard { index, count })
    }
}

pub fn header(sweep: &Sweep) -> String {
    let mut h = vec!["index".to_string()];
    h.extend(sweep.varied.iter().map(|v| v.label.clone()));
    h.extend(METRICS_HEADER.iter().map(|s| s.to_string()));
    h.join(",")
}

/// The file in an output folder that says which sweep wrote it.
const FINGERPRINT_FILE: &str = "sweep.fingerprint";

/// What identifies a sweep's results: a hash of the sweep file, the system file and
/// every FMU archive, and the number of configurations. Two runs with the same
/// fingerprint compute the same rows; rows of another fingerprint are never mixed in.
pub fn fingerprint(sweep: &Sweep) -> Result<String, Error> {
    use fmi_boundary::model::{FNV_OFFSET, fnv1a};
    let mut hash = FNV_OFFSET;
    // each file followed by a separator byte, so that moving bytes between files
    // changes the hash
    let mut feed = |bytes: &[u8]| hash = fnv1a(fnv1a(hash, bytes), &[0xff]);
    let read =
        |p: &Path| std::fs::read(p).map_err(|e| Error::Input(format!("{}: {e}", p.display())));
    feed(&read(&sweep.file)?);
    feed(&read(&sweep.loaded.system.file)?);
    for i in 0..sweep.loaded.system.spec.fmu.len() {
        feed(&read(&sweep.loaded.system.fmu_path(i))?);
    }
    Ok(format!(
        "fingerprint {hash:016x}\nconfigurations {}\n",
        sweep.design.count()
    ))
}

/// A stored row is whole: its index, one field per varied parameter and metric, a known
/// status, and (for failures) a quoted message. A line two writes ran together into, or
/// the start of one a kill cut short, is not.
/// The fields of one CSV line (the csv crate's reading of it), or None when it is not
/// one whole record.
fn fields_of(line: &str) -> Option<Vec<String>> {
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .from_reader(line.as_bytes());
    let mut records = reader.records();
    let record = records.next()?.ok()?;
    if records.next().is_some() {
        return None;
    }
    Some(record.iter().map(str::to_string).collect())
}

fn valid_row(line: &str, header_fields: usize) -> bool {
    let Some(fields) = fields_of(line) else {
        return false;
    };
    if fields.len() != header_fields {
        return false;
    }
    let status = fields[header_fields - 10].as_str();
    let message = &fields[header_fields - 1];
    fields[0].parse::<usize>().is_ok()
        && fields[1..header_fields - 10]
            .iter()
            .all(|f| f.parse::<f64>().is_ok())
        && match status {
            "ok" => message.is_empty(),
            "failed" => !message.is_empty(),
            _ => false,
        }
}

/// Indices already written in `dir` (sweep.csv and the streamed partial file).
fn done(dir: &Path, header: &str) -> Result<BTreeMap<usize, String>, Error> {
    let mut rows = BTreeMap::new();
    for name in ["sweep.csv", "sweep.partial.csv"] {
        let path = dir.join(name);
        let Ok(text) = std::fs::read_to_string(&path) else {
            continue;
        };
        let mut lines = text.split_inclusive('\n');
        match lines.next() {
            Some(first) if first.trim_end() == header => {}
            Some(_) => {
                return Err(Error::Input(format!(
                    "{}: written by a different sweep (its header differs); use another --out folder",
                    path.display()
                )));
            }
            None => continue,
        }
        let fields = header.split(',').count();
        for line in lines {
            // only complete, whole lines count: a run killed mid-write leaves a partial one
            if !line.ends_with('\n') || !valid_row(line.trim_end(), fields) {
                continue;
            }
            if let Some(index) = line.split(',').next().and_then(|i| i.parse::<usize>().ok()) {
                // the index is the first field, never quoted
                rows.insert(index, line.trim_end().to_string());
            }
        }
    }
    Ok(rows)
}

fn write_sorted(
    dir: &Path,
    header: &str,
    rows: &BTreeMap<usize, String>,
) -> Result<PathBuf, Error> {
    let path = dir.join("sweep.csv");
    let partial = dir.join("sweep.csv.tmp");
    let io = |e: std::io::Error| Error::Input(format!("{}: {e}", path.display()));
    {
        let mut out = std::io::BufWriter::new(std::fs::File::create(&partial).map_err(io)?);
        writeln!(out, "{header}").map_err(io)?;
        for line in rows.values() {
            writeln!(out, "{line}").map_err(io)?;
        }
        out.flush().map_err(io)?;
    }
    std::fs::rename(&partial, &path).map_err(io)?;
    Ok(path)
}

pub struct SweepOptions {
    pub out: PathBuf,
    pub threads: Option<usize>,
    pub shard: Option<Shard>,
    pub progress: bool,
}

pub struct SweepOutcome {
    /// peak resident memory of this process (VmHWM), in bytes, where known
    pub peak_memory: Option<u64>,
    pub configurations: usize,
    pub ran: usize,
    pub skipped: usize,
    pub failed: usize,
    pub seconds: f64,
    pub csv: PathBuf,
}

/// Check every configuration initialises (without stepping), so a value the FMU
/// refuses stops the sweep before any run, naming the parameter.
fn check_initialisation(sweep: &Sweep, indices: &[usize]) -> Result<(), Error> {
    indices.par_iter().try_for_each(|index| {
        let values = sweep.design.values(*index);
        let options = RunOptions {
            overrides: sweep.overrides(&values),
            ..Default::default()
        };
        sweep.loaded.initialise(&options).map(|_| ()).map_err(|e| {
            let assignment: Vec<String> = sweep
                .varied
                .iter()
                .zip(&values)
                .map(|(v, x)| format!("{} = {}", v.label, fmi_boundary::model::short_number(*x)))
                .collect();
            Error::Input(format!(
                "{}: configuration {index} ({}) is refused: {e}",
                sweep.file.display(),
                assignment.join(", ")
            ))
        })
    })
}

pub fn run(sweep: &Sweep, options: &SweepOptions) -> Result<SweepOutcome, Error> {
    let started = std::time::Instant::now();
    std::fs::create_dir_all(&options.out)
        .map_err(|e| Error::Input(format!("{}: {e}", options.out.display())))?;
    let header = header(sweep);
    // rows already in the folder count only if this very sweep wrote them
    let print = fingerprint(sweep)?;
    let print_path = options.out.join(FINGERPRINT_FILE);
    let has_rows = ["sweep.csv", "sweep.partial.csv"]
        .iter()
        .any(|f| options.out.join(f).exists());
    match std::fs::read_to_string(&print_path) {
        Ok(existing) if existing != print => {
            return Err(Error::Input(format!(
                "{}: the results there were written by a different sweep (another sweep file, system or FMU: {} against {}); use another --out folder",
                options.out.display(),
                existing.lines().next().unwrap_or(""),
                print.lines().next().unwrap_or("")
            )));
        }
        Ok(_) => {}
        Err(_) if has_rows => {
            return Err(Error::Input(format!(
                "{}: holds sweep results without a {FINGERPRINT_FILE}: cannot tell which sweep wrote them; use another --out folder",
                options.out.display()
            )));
        }
        Err(_) => write_atomically(&print_path, print.as_bytes())?,
    }
    let partial_path = options.out.join("sweep.partial.csv");
    if partial_path.exists() {
        // keep the whole rows of a killed run, drop a torn last line, before appending
        let text = std::fs::read_to_string(&partial_path)
            .map_err(|e| Error::Input(format!("{}: {e}", partial_path.display())))?;
        let fields = header.split(',').count();
        let mut kept = String::new();
        for (i, line) in text.split_inclusive('\n').enumerate() {
            let whole = line.ends_with('\n');
            if (i == 0 && whole && line.trim_end() == header)
                || (i > 0 && whole && valid_row(line.trim_end(), fields))
            {
                kept.push_str(line);
            }
        }
        if !kept.starts_with(&header) {
            kept = format!("{header}\n{kept}");
        }
        write_atomically(&partial_path, kept.as_bytes())?;
    }
    let mut rows = done(&options.out, &header)?;
    let total = sweep.design.count();
    let mine: Vec<usize> = (0..total)
        .filter(|i| options.shard.is_none_or(|s| i % s.count == s.index))
        .collect();
    let todo: Vec<usize> = mine
        .iter()
        .copied()
        .filter(|i| !rows.contains_key(i))
        .collect();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(options.threads.unwrap_or(0))
        .build()
        .map_err(|e| Error::Input(format!("--threads: {e}")))?;
    pool.install(|| check_initialisation(sweep, &todo))?;
    let fresh = !partial_path.exists();
    let mut partial = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&partial_path)
        .map_err(|e| Error::Input(format!("{}: {e}", partial_path.display())))?;
    if fresh {
        partial
            .write_all(format!("{header}\n").as_bytes())
            .map_err(|e| Error::Input(e.to_string()))?;
    }
    let partial = Mutex::new(partial);
    let bar = if options.progress {
        let bar = indicatif::ProgressBar::new(todo.len() as u64);
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "[{bar:40}] {pos}/{len} configurations, {per_sec}, eta {eta}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        bar
    } else {
        indicatif::ProgressBar::hidden()
    };
    let results: Vec<(usize, String, bool)> = pool.install(|| {
        todo.par_iter()
            .map(|index| {
                let row = evaluate(sweep, *index);
                let line = row.to_csv();
                // one write per row, newline included: a kill leaves whole rows or a
                // torn last one, which the next run drops
                if let Ok(mut f) = partial.lock() {
                    let _ = f.write_all(format!("{line}\n").as_bytes());
                }
                bar.inc(1);
                (*index, line, row.outcome.is_err())
            })
            .collect()
    });
    bar.finish_and_clear();
    let failed = results.iter().filter(|(_, _, f)| *f).count();
    for (index, line, _) in results {
        rows.insert(index, line);
    }
    let csv = write_sorted(&options.out, &header, &rows)?;
    let _ = std::fs::remove_file(&partial_path);
    Ok(SweepOutcome {
        peak_memory: peak_memory(),
        configurations: mine.len(),
        ran: todo.len(),
        skipped: mine.len() - todo.len(),
        failed,
        seconds: started.elapsed().as_secs_f64(),
        csv,
    })
}

/// The process's peak resident set (VmHWM in /proc/self/status).
pub fn peak_memory() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// `fes-ilc sweep merge DIR...`: join shard folders into `out`/sweep.csv.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<(PathBuf, usize), Error> {
    let mut header: Option<String> = None;
    let mut rows = BTreeMap::new();
    let mut print: Option<(String, &PathBuf)> = None;
    let mut from: BTreeMap<usize, &PathBuf> = BTreeMap::new();
    for dir in dirs {
        let print_path = dir.join(FINGERPRINT_FILE);
        let this = std::fs::read_to_string(&print_path).map_err(|e| {
            Error::Input(format!(
                "{}: {e}: not a sweep output folder (each shard folder holds one)",
                print_path.display()
            ))
        })?;
        match &print {
            None => print = Some((this, dir)),
            Some((first, first_dir)) if *first != this => {
                return Err(Error::Input(format!(
                    "{} and {}: shards of different sweeps (their {FINGERPRINT_FILE} differ)",
                    first_dir.display(),
                    dir.display()
                )));
            }
            _ => {}
        }
        let path = dir.join("sweep.csv");
        let text = std::fs::read_to_string(&path)
            .map_err(|e| Error::Input(format!("{}: {e}", path.display())))?;
        let first = text.lines().next().unwrap_or("").to_string();
        match &header {
            None => header = Some(first.clone()),
            Some(h) if *h != first => {
                return Err(Error::Input(format!(
                    "{}: its header differs from the first shard's: not the same sweep",
                    path.display()
                )));
            }
            _ => {}
        }
        let h = header.clone().unwrap_or_default();
        for (index, line) in done(dir, &h)? {
            if let Some(other) = from.insert(index, dir) {
                return Err(Error::Input(format!(
                    "configuration {index} is in both {} and {}: shards must not overlap",
                    other.display(),
                    dir.display()
                )));
            }
            rows.insert(index, line);
        }
    }
    let header = header.ok_or_else(|| Error::Input("sweep merge: no folder given".into()))?;
    let (print, _) = print.ok_or_else(|| Error::Input("sweep merge: no folder given".into()))?;
    let total: usize = print
        .lines()
        .find_map(|l| l.strip_prefix("configurations "))
        .and_then(|n| n.trim().parse().ok())
        .ok_or_else(|| Error::Input(format!("{FINGERPRINT_FILE}: no configuration count")))?;
    let missing: Vec<usize> = (0..total).filter(|i| !rows.contains_key(i)).collect();
    if !missing.is_empty() {
        return Err(Error::Input(format!(
            "sweep merge: {} of the {total} configurations are in none of the folders (the first: {}): a shard is missing or incomplete",
            missing.len(),
            missing
                .iter()
                .take(5)
                .map(|i| i.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        )));
    }
    if let Some(extra) = rows.keys().find(|i| **i >= total) {
        return Err(Error::Input(format!(
            "sweep merge: configuration {extra} is beyond the sweep's {total}"
        )));
    }
    std::fs::create_dir_all(out).map_err(|e| Error::Input(format!("{}: {e}", out.display())))?;
    write_atomically(&out.join(FINGERPRINT_FILE), print.as_bytes())?;
    let n = rows.len();
    Ok((write_sorted(out, &header, &rows)?, n))
}

/// Configurations whose last trial is within 10 % of their best (no transient growth
/// at the end) and within 2 % of the velocity limit.
pub fn converged(growth_ratio: f64, final_velocity_ratio: f64) -> bool {
    growth_ratio <= 1.1 && final_velocity_ratio <= 1.02
}

/// Read sweep.csv back: (header, rows of fields).
fn read_rows(path: &Path) -> Result<(Vec<String>, Vec<Vec<String>>), Error> {
    let failed = |e: &dyn std::fmt::Display| Error::Input(format!("{}: {e}", path.display()));
    let mut reader = csv::ReaderBuilder::new()
        .flexible(true)
        .from_path(path)
        .map_err(|e| failed(&e))?;
    let header: Vec<String> = reader
        .headers()
        .map_err(|e| failed(&e))?
        .iter()
        .map(str::to_string)
        .collect();
    let mut rows = Vec::new();
    for record in reader.records() {
        rows.push(
            record
                .map_err(|e| failed(&e))?
                .iter()
                .map(str::to_string)
                .collect(),
        );
    }
    Ok((header, rows))
}

/// Heatmaps (two-parameter grids) or histograms (Monte-Carlo), and a text summary.
pub fn figures(sweep: &Sweep, csv: &Path, out: &Path) -> Result<String, Error> {
    let (header, rows) = read_rows(csv)?;
    let col = |name: &str| header.iter().position(|h| h == name);
    let field = |row: &Vec<String>, name: &str| {
        col(name)
            .and_then(|i| row.get(i))
            .and_then(|v| v.parse::<f64>().ok())
            .unwrap_or(f64::NAN)
    };
    let ok: Vec<&Vec<String>> = rows
        .iter()
        .filter(|r| col("status").and_then(|i| r.get(i)).map(String::as_str) == Some("ok"))
        .collect();
    let converging = ok
        .iter()
        .filter(|r| converged(field(r, "growth_ratio"), field(r, "final_velocity_ratio")))
        .count();
    let mut summary = format!(
        "{} configurations in {}: {} ran, {} failed; {} ({:.1} % of those that ran) converge within the velocity limit \
         (last trial's RMSE within 10 % of the best trial's, its peak velocity within 2 % of the limit)\n",
        rows.len(),
        csv.display(),
        ok.len(),
        rows.len() - ok.len(),
        converging,
        if ok.is_empty() {
            0.0
        } else {
            100.0 * converging as f64 / ok.len() as f64
        }
    );
    match &sweep.design {
        Design::Grid { axes } if axes.len() == 2 => {
            let (xs, ys) = (&axes[0], &axes[1]);
            let mut last = vec![vec![f64::NAN; ys.len()]; xs.len()];
            let mut velocity = vec![vec![f64::NAN; ys.len()]; xs.len()];
            for r in &rows {
                let Some(index) = r.first().and_then(|i| i.parse::<usize>().ok()) else {
                    continue;
                };
                let (i, j) = (index / ys.len(), index % ys.len());
                if i < xs.len() {
                    last[i][j] = field(r, "rmse_last");
                    velocity[i][j] = field(r, "peak_velocity_ratio");
                }
            }
            let (xl, yl) = (&sweep.varied[0].label, &sweep.varied[1].label);
            crate::plots::heatmap(
                &out.join("heatmap_final_rmse.svg"),
                "final RMSE (m)",
                xl,
                yl,
                xs,
                ys,
                &|i, j| last[i][j],
            )?;
            crate::plots::heatmap(
                &out.join("heatmap_peak_velocity_ratio.svg"),
                "peak velocity / limit",
                xl,
                yl,
                xs,
                ys,
                &|i, j| velocity[i][j],
            )?;
            summary.push_str("figures: heatmap_final_rmse.svg, heatmap_peak_velocity_ratio.svg\n");
        }
        Design::MonteCarlo { .. } => {
            let last: Vec<f64> = ok.iter().map(|r| field(r, "rmse_last")).collect();
            let velocity: Vec<f64> = ok.iter().map(|r| field(r, "peak_velocity_ratio")).collect();
            crate::plots::histogram(
                &out.join("histogram_final_rmse.svg"),
                "final RMSE",
                "trial-16 RMSE (m)",
                &last,
                30,
            )?;
            crate::plots::histogram(
                &out.join("histogram_peak_velocity_ratio.svg"),
                "peak velocity / limit",
                "peak velocity / limit",
                &velocity,
                30,
            )?;
            summary
                .push_str("figures: histogram_final_rmse.svg, histogram_peak_velocity_ratio.svg\n");
        }
        _ => {}
    }
    std::fs::write(out.join("summary.txt"), &summary).map_err(|e| Error::Input(e.to_string()))?;
    Ok(summary)
}
