//! The sweep file: its format, its checks against the system (every error naming the
//! file and line), and the checked [`Sweep`].

use cosim::Error;
use cosim::description::VariableType;
use cosim::simulation::LoadedSystem;
use cosim::system::{System, Value};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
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

/// `[evaluate]`: what the per-trial figures are computed on, when it is not the
/// system's `[metrics]` (for a noisy patient, the true position, not the measured one).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EvaluateFile {
    /// the signal whose error against the metrics' reference is every RMSE of the row
    pub output: Option<Spanned<String>>,
    /// the signal whose peak per trial is the peak velocity
    pub velocity: Option<Spanned<String>>,
    /// the signal whose largest magnitude over the run is `peak_stimulation`
    pub stimulation: Option<Spanned<String>>,
    /// the signal whose last value is the limit `peak_velocity_ratio` divides by, when
    /// it is not the system's `[metrics] velocity_limit` (the constrained law's bound,
    /// `controller.velocityBound`)
    pub velocity_limit: Option<Spanned<String>>,
    /// the first trial `peak_velocity_ratio` counts (1, the default: every trial); the
    /// trials before it are the ones the controller's bound is identified from
    pub velocity_from_trial: Option<Spanned<u64>>,
    /// the RMSE (m) whose first trial at or below it is `trials_to_target`
    pub target_rmse: Option<Spanned<f64>>,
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
    pub evaluate: Option<EvaluateFile>,
}

/// The checked `[evaluate]` table, and the number of trials each row gives an RMSE of.
#[derive(Debug, Clone, Default)]
pub struct Evaluation {
    pub output: Option<String>,
    pub velocity: Option<String>,
    pub stimulation: Option<String>,
    pub velocity_limit: Option<String>,
    /// the first trial the peak velocity ratio counts, from 1
    pub velocity_from_trial: u64,
    pub target_rmse: Option<f64>,
    /// the system's trial count (0 for a system that runs to a stop time: no per-trial
    /// columns then)
    pub trials: usize,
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
    pub evaluation: Evaluation,
}

/// The declared min and max of a varied parameter (unbounded sides as infinities), if
/// it declares either.
pub(crate) fn declared_range(loaded: &LoadedSystem, v: &Varied) -> Option<(f64, f64)> {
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

pub(crate) use cosim::system::error_at as line_error;

impl Sweep {
    /// Read and check a sweep file: the system, every parameter name and range.
    pub fn load(path: &Path, max_unpacked_bytes: u64) -> Result<Sweep, Error> {
        let text = cosim::read_input_text(path)?;
        let spec: SweepFile = cosim::system::parse_toml(path, &text)?;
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
        // a sweep is never paced: a system at a patient's stimulator is refused here,
        // before any configuration is instantiated
        loaded.refuse_devices_unpaced("a sweep")?;
        // a Boolean parameter may be set for every configuration, not varied
        let resolve_kind =
            |name: &Spanned<String>, boolean: bool| -> Result<(Varied, Option<f64>), Error> {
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
                if v.causality != cosim::description::Causality::Parameter
                    || !(matches!(v.kind, VariableType::Real | VariableType::Integer)
                        || (boolean && v.kind == VariableType::Boolean))
                {
                    return Err(err(format!(
                        "{fmu}.{variable} is a {} {} {}, not a Real or Integer parameter{}",
                        v.variability,
                        v.kind.name(),
                        v.causality,
                        if v.kind == VariableType::Boolean {
                            " (a Boolean parameter may be given in set, not varied)"
                        } else {
                            ""
                        }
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
        let resolve = |name: &Spanned<String>| resolve_kind(name, false);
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
                                        let x = r.from
                                            + (r.to - r.from) * i as f64 / (r.count - 1) as f64;
                                        if x.is_finite() {
                                            x
                                        } else {
                                            // near the largest numbers the span or its
                                            // multiple overflows: a weighted mean does not
                                            // (the same points wherever the first is finite)
                                            let t = i as f64 / (r.count - 1) as f64;
                                            r.from * (1.0 - t) + r.to * t
                                        }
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
                    if varied.iter().any(|w: &Varied| w.label == v.label) {
                        return Err(line_error(
                            path,
                            &text,
                            p.parameter.span(),
                            format!("{} is varied twice", v.label),
                        ));
                    }
                    // every number finite, and relative or the absolute bounds, not both
                    for (name, value) in [
                        ("relative", p.relative),
                        ("low", p.low),
                        ("high", p.high),
                        ("mean", p.mean),
                        ("sd", p.sd),
                    ] {
                        if value.is_some_and(|x| !x.is_finite()) {
                            return Err(err(format!("{name} must be a finite number")));
                        }
                    }
                    if p.relative.is_some()
                        && [p.low, p.high, p.mean, p.sd].iter().any(Option::is_some)
                    {
                        return Err(err(
                            "give relative, or low and high (uniform) or mean and sd (normal), not both"
                                .into(),
                        ));
                    }
                    let draw = match (p.distribution.get_ref().as_str(), p.relative) {
                        ("uniform", Some(r)) | ("normal", Some(r)) => {
                            let x = start.ok_or_else(|| {
                                err("has no start value to vary relatively".into())
                            })?;
                            if x == 0.0 && r != 0.0 {
                                return Err(err(
                                    "its value in force is 0, and a spread relative to 0 is 0: every configuration would be the same; give low and high (uniform) or mean and sd (normal) instead".into(),
                                ));
                            }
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
                    // a draw's bounds must be numbers too (x * (1 + r) may overflow)
                    let finite = match draw {
                        Draw::Uniform { low, high } => low.is_finite() && high.is_finite(),
                        Draw::Normal { mean, sd } => mean.is_finite() && sd.is_finite(),
                    };
                    if !finite {
                        return Err(err("its draws would not be finite numbers".into()));
                    }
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
            let (v, _) = resolve_kind(name, true)?;
            fixed.push((v.fmu, v.variable, value.get_ref().clone()));
        }
        if loaded.system.spec.metrics.is_none() {
            return Err(Error::Input(format!(
                "{}: the system has no [metrics]: a sweep needs per-trial metrics",
                system_path.display()
            )));
        }
        let evaluation = evaluation(path, &text, &spec, &loaded)?;
        // the signals the figures are computed on are observed whether the system
        // records them or not
        let mut loaded = loaded;
        for name in [
            &evaluation.output,
            &evaluation.velocity,
            &evaluation.stimulation,
            &evaluation.velocity_limit,
        ]
        .into_iter()
        .flatten()
        {
            loaded.observe(name)?;
        }
        Ok(Sweep {
            file: path.to_path_buf(),
            loaded,
            fixed,
            varied,
            design,
            evaluation,
        })
    }

    pub(crate) fn overrides(&self, values: &[f64]) -> Vec<(String, String, Value)> {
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

/// The most trials a sweep's configuration runs (each is a column `rmse_trial_k`).
pub const MAX_TRIALS: usize = 10_000;

/// Check `[evaluate]`: each signal a variable of the system, the target a positive number.
fn evaluation(
    path: &Path,
    text: &str,
    spec: &SweepFile,
    loaded: &LoadedSystem,
) -> Result<Evaluation, Error> {
    // the run's length checked once here (at most cosim_fmu::limits::MAX_STEPS steps),
    // before the header gives every trial a column
    loaded
        .timing(&cosim::simulation::RunOptions::default())
        .map_err(|e| Error::Input(format!("{}: {e}", path.display())))?;
    let trials = loaded.system.spec.trials.unwrap_or(0) as usize;
    if trials > MAX_TRIALS {
        return Err(Error::Input(format!(
            "{}: trials = {trials}: a sweep's row has a column per trial; at most {MAX_TRIALS} trials are allowed",
            path.display()
        )));
    }
    let Some(e) = &spec.evaluate else {
        return Ok(Evaluation {
            trials,
            velocity_from_trial: 1,
            ..Default::default()
        });
    };
    let signal = |name: &Option<Spanned<String>>, what: &str| -> Result<Option<String>, Error> {
        let Some(name) = name else {
            return Ok(None);
        };
        let err = |m: String| line_error(path, text, name.span(), format!("evaluate.{what}: {m}"));
        let (fmu, variable) = name.get_ref().trim().split_once('.').ok_or_else(|| {
            err(format!(
                "{:?} is not of the form fmu.variable",
                name.get_ref()
            ))
        })?;
        let index = loaded
            .system
            .fmu_named(fmu)
            .ok_or_else(|| err(format!("the system has no FMU named {fmu}")))?;
        let d = &loaded.fmus[index].description;
        let v = d.variable(variable).ok_or_else(|| {
            err(format!(
                "{fmu} ({}) has no variable {variable}",
                d.model_name
            ))
        })?;
        if v.kind != VariableType::Real {
            return Err(err(format!(
                "{fmu}.{variable} is a {} variable, not a Real one",
                v.kind.name()
            )));
        }
        Ok(Some(format!("{fmu}.{variable}")))
    };
    let velocity_from_trial = match &e.velocity_from_trial {
        Some(k) if *k.get_ref() < 1 || (trials > 0 && *k.get_ref() as usize > trials) => {
            return Err(line_error(
                path,
                text,
                k.span(),
                format!(
                    "evaluate.velocity_from_trial = {}: must be a trial of the system, 1 to {trials}",
                    k.get_ref()
                ),
            ));
        }
        Some(k) => *k.get_ref(),
        None => 1,
    };
    let target_rmse = match &e.target_rmse {
        Some(t) if !(t.get_ref().is_finite() && *t.get_ref() > 0.0) => {
            return Err(line_error(
                path,
                text,
                t.span(),
                format!(
                    "evaluate.target_rmse = {}: must be a positive number of metres",
                    fmi_boundary::model::short_number(*t.get_ref())
                ),
            ));
        }
        Some(t) => Some(*t.get_ref()),
        None => None,
    };
    Ok(Evaluation {
        output: signal(&e.output, "output")?,
        velocity: signal(&e.velocity, "velocity")?,
        stimulation: signal(&e.stimulation, "stimulation")?,
        velocity_limit: signal(&e.velocity_limit, "velocity_limit")?,
        velocity_from_trial,
        target_rmse,
        trials,
    })
}
