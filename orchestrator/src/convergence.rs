//! `fes-ilc convergence`: what the controller's nominal model alone predicts of a
//! learning law, before any trial is run.
//!
//! From the lifted model of the nominal loop (y = y_r + G U over one trial, see
//! `fes_controller::lifted`), for each gain:
//! - the trial-to-trial map of the learned offset, M = Q (I - L S_m G) for P-ILC (S_m
//!   the phase lead, Q the Q filter as a matrix), I - K G for norm-optimal ILC and
//!   I - beta G^T G for gradient ILC; its spectral radius (asymptotic convergence when
//!   below 1) and its 2-norm (no growth from trial to trial in any direction, in the
//!   2-norm, when at most 1; G is singular, its first row being 0, so a law can reach 1
//!   at best);
//! - for P-ILC, the frequency map |Q (1 - L e^{j w h m} T(e^{j w h}))| over the Nyquist
//!   band, T the loop's transfer function from U to y, and the band where it exceeds 1
//!   (the errors there grow from trial to trial);
//! - the finite-horizon prediction: the lifted model iterated over the trials from the
//!   PD-only error, and its class by this rule: **monotonic** when the RMSE falls in
//!   every trial, **turns up** when it falls and then rises but ends below the first
//!   trial's, **grows** when the last trial's RMSE is at or above the first's.

use cosim::Error;
use fes_controller::FesController;
use fes_controller::learning::LearningLaw;
use fes_controller::lifted::{self, Law, LiftedModel, ModelBasedLaw};
use fmi_boundary::model::{Access, Model};
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

/// The frequency map counts as above 1 from 1 + this (below it: the ripple of a
/// trial-long impulse response).
pub const GROWTH_THRESHOLD: f64 = 1e-3;

/// The class of the predicted RMSE sequence over the horizon (see the module's rule).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Class {
    Monotonic,
    TurnsUp,
    Grows,
}

impl Class {
    pub fn name(self) -> &'static str {
        match self {
            Class::Monotonic => "monotonic",
            Class::TurnsUp => "turns up",
            Class::Grows => "grows",
        }
    }

    /// The class of an RMSE sequence, by the stated rule.
    pub fn of(rmse: &[f64]) -> Class {
        let first = rmse[0];
        let last = rmse[rmse.len() - 1];
        if rmse.windows(2).all(|w| w[1] <= w[0] * (1.0 + 1e-9)) {
            Class::Monotonic
        } else if last < first {
            Class::TurnsUp
        } else {
            Class::Grows
        }
    }
}

/// The analysis of one gain.
#[derive(Debug, Clone, Serialize)]
pub struct GainAnalysis {
    pub gain: f64,
    pub spectral_radius: f64,
    pub norm: f64,
    /// the frequency map's peak and the band (Hz) where it exceeds 1 (P-ILC)
    pub peak_frequency_map: Option<f64>,
    pub growth_bands_hz: Vec<(f64, f64)>,
    pub predicted_rmse: Vec<f64>,
    pub class: Class,
    /// the trial (1-based) with the lowest predicted RMSE
    pub best_trial: usize,
}

#[derive(Debug, Clone, Serialize)]
pub struct Analysis {
    pub law: String,
    pub samples: usize,
    pub step: f64,
    pub trials: usize,
    /// 2 / sigma_max(G)^2: the gradient law is monotonic for steps below it
    pub gradient_bound: f64,
    pub gains: Vec<GainAnalysis>,
    /// the frequency grid (Hz) and, per gain, the map's values (P-ILC)
    pub frequencies_hz: Vec<f64>,
    pub frequency_maps: Vec<Vec<f64>>,
    /// seconds for one between-trial update of each model-based law and for one trial
    /// of the nominal loop, where measured (`fes-ilc convergence` does; the paper's
    /// report, which must not depend on the machine's speed, does not)
    pub update_seconds: Option<UpdateCost>,
    /// the worst case over an identified patient's 95 % interval box (`--patient` with
    /// a patient.toml that has its intervals)
    #[serde(skip_serializing_if = "Option::is_none")]
    pub robust: Option<RobustAnalysis>,
}

/// The norm-optimal law built on an identified patient's model, applied to every plant
/// of the 95 % interval box (its 16 corners and its centre): the trial-to-trial map of
/// the error, e_{k+1} = (I - alpha G_plant K) e_k, K the law's gain on the model, for
/// each step alpha (learningModel's step).
#[derive(Debug, Clone, Serialize)]
pub struct RobustAnalysis {
    /// [inertia, K_B2, wn, zeta]: the model's and the box's ends (a low end at or below
    /// 0 is taken at 1 % of the value: no plant has a zero or negative parameter)
    pub model: [f64; 4],
    pub low: [f64; 4],
    pub high: [f64; 4],
    pub plants: usize,
    pub steps: Vec<RobustStep>,
    /// the largest step whose map has 2-norm at most 1 for every plant of the box: the
    /// error does not grow in any direction from trial to trial, whichever of them the
    /// patient is (None: none of the steps)
    pub recommended_step: Option<f64>,
}

#[derive(Debug, Clone, Serialize)]
pub struct RobustStep {
    pub step: f64,
    pub worst_spectral_radius: f64,
    pub worst_norm: f64,
    /// the plant of the worst 2-norm
    pub worst_plant: [f64; 4],
}

/// The 2-norm that counts as at most 1 (G's first row is 0, so 1 is the least a map
/// can have: the first sample's error is the PD's whatever is learned).
pub const MONOTONIC_NORM: f64 = 1.0 + 1e-9;

/// The worst case of the norm-optimal law on `c`'s model (the identified patient's)
/// over the plants of the box [low, high] of [inertia, K_B2, wn, zeta].
pub fn robust(
    c: &FesController,
    low: [f64; 4],
    high: [f64; 4],
    steps: &[f64],
) -> Result<RobustAnalysis, Error> {
    use fes_plant::identification::LinearPatient;
    let p = &c.parameters;
    let n = c.runtime.samples;
    let model = LinearPatient::from_models(&p.plant_model.arm_robot, &p.plant_model.muscle);
    let centre = model.as_array();
    let fail = |e: String| Error::Input(format!("the interval box's analysis: {e}"));
    let law = ModelBasedLaw::new(Law::NormOptimal, p, n, p.weights).map_err(fail)?;
    let k = law.gain_matrix();
    let low: [f64; 4] = std::array::from_fn(|i| {
        if low[i] > 0.0 {
            low[i]
        } else {
            0.01 * centre[i]
        }
    });
    for i in 0..4 {
        if !(low[i] <= centre[i] && centre[i] <= high[i] && high[i].is_finite()) {
            return Err(fail(format!(
                "parameter {} of the model, {}, is not inside its interval [{}, {}]",
                i, centre[i], low[i], high[i]
            )));
        }
    }
    let mut plants: Vec<[f64; 4]> = (0..16)
        .map(|corner| {
            std::array::from_fn(|i| {
                if corner >> i & 1 == 1 {
                    high[i]
                } else {
                    low[i]
                }
            })
        })
        .collect();
    plants.push(centre);
    let identity = DMatrix::<f64>::identity(n, n);
    let mut worst: Vec<RobustStep> = steps
        .iter()
        .map(|&step| RobustStep {
            step,
            worst_spectral_radius: 0.0,
            worst_norm: 0.0,
            worst_plant: centre,
        })
        .collect();
    for plant in &plants {
        let patient = LinearPatient {
            inertia: plant[0],
            damping: plant[1],
            natural_frequency: plant[2],
            damping_ratio: plant[3],
        };
        let mut q = p.clone();
        let (arm_robot, muscle) = patient.models(&p.plant_model.arm_robot, &p.plant_model.muscle);
        q.plant_model.arm_robot = arm_robot;
        q.plant_model.muscle = muscle;
        let g = LiftedModel::new(&q, n).map_err(fail)?.position;
        let gk = &g * k;
        for w in worst.iter_mut() {
            let m = &identity - w.step * &gk;
            // (the QR iteration does not always converge on these maps: then Gelfand's
            // formula, ||M^k||^(1/k) for k = 1024)
            let radius = spectral_radius(&m).unwrap_or_else(|_| gelfand_radius(&m));
            let norm =
                largest_singular_value(&m, "the error's trial-to-trial map").map_err(fail)?;
            w.worst_spectral_radius = w.worst_spectral_radius.max(radius);
            if norm > w.worst_norm {
                w.worst_norm = norm;
                w.worst_plant = *plant;
            }
        }
    }
    let recommended_step = worst
        .iter()
        .filter(|w| w.worst_norm <= MONOTONIC_NORM)
        .map(|w| w.step)
        .fold(None, |m: Option<f64>, s| Some(m.map_or(s, |m| m.max(s))));
    Ok(RobustAnalysis {
        model: centre,
        low,
        high,
        plants: plants.len(),
        steps: worst,
        recommended_step,
    })
}

/// The spectral radius by Gelfand's formula, ||M^k||^(1/k) with k = 2^10, by repeated
/// squaring with the scale carried in logarithms (an upper estimate that converges to
/// the radius as k grows).
fn gelfand_radius(m: &DMatrix<f64>) -> f64 {
    let mut a = m.clone();
    let mut log_scale = 0.0;
    let mut power = 1.0;
    for _ in 0..10 {
        let norm = a.norm();
        if !(norm > 0.0) {
            return 0.0;
        }
        a /= norm;
        log_scale += norm.ln() / power;
        a = &a * &a;
        power *= 2.0;
    }
    (log_scale + a.norm().ln() / power).exp()
}

/// The robust analysis as the table `fes-ilc convergence` prints.
pub fn robust_table(r: &RobustAnalysis) -> String {
    use std::fmt::Write;
    let names = fes_plant::identification::PARAMETER_NAMES;
    let mut t = String::new();
    let _ = writeln!(
        t,
        "\nThe norm-optimal law on the identified patient, applied to the {} plants of its 95 % interval box (its corners and its centre): the error's trial-to-trial map I - alpha G_plant K\n",
        r.plants
    );
    for i in 0..4 {
        let _ = writeln!(
            t,
            "- {}: model {:.4}, box [{:.4}, {:.4}]",
            names[i], r.model[i], r.low[i], r.high[i]
        );
    }
    let _ = writeln!(
        t,
        "\n| step alpha | worst spectral radius | worst 2-norm | at the plant (inertia, K_B2, wn, zeta) | monotonic for every plant |"
    );
    let _ = writeln!(t, "|---|---|---|---|---|");
    for w in &r.steps {
        let _ = writeln!(
            t,
            "| {} | {:.6} | {:.6} | {:.4}, {:.4}, {:.4}, {:.4} | {} |",
            w.step,
            w.worst_spectral_radius,
            w.worst_norm,
            w.worst_plant[0],
            w.worst_plant[1],
            w.worst_plant[2],
            w.worst_plant[3],
            if w.worst_norm <= MONOTONIC_NORM {
                "yes"
            } else {
                "no"
            }
        );
    }
    let _ = writeln!(
        t,
        "\nRecommended: {}",
        match r.recommended_step {
            Some(s) => format!("the step alpha = {s} (the largest with the worst 2-norm at most 1: the error falls monotonically, in the 2-norm, for every plant of the box), with the weights as they are"),
            None => "no step of these keeps every plant of the box monotonic: raise changeWeight (r) or identify the patient from more trials".into(),
        }
    );
    t
}

#[derive(Debug, Clone, Serialize)]
pub struct UpdateCost {
    pub trial_of_the_loop: f64,
    pub norm_optimal: f64,
    pub gradient: f64,
    pub constrained: f64,
}

/// The FesController of a loaded system, with the system's parameters and `extra`
/// (FMI names) set, initialised.
pub fn controller_of(
    loaded: &cosim::simulation::LoadedSystem,
    extra: &[(String, f64)],
) -> Result<FesController, Error> {
    // the FesController named controller (the paper's), else the first FesController
    let controllers: Vec<usize> = (0..loaded.fmus.len())
        .filter(|i| loaded.fmus[*i].description.model_name == "FesController")
        .collect();
    let index = controllers
        .iter()
        .copied()
        .find(|i| Some(*i) == loaded.system.fmu_named("controller"))
        .or(controllers.first().copied())
        .ok_or_else(|| {
            Error::Input(format!(
                "{}: no FesController in the system",
                loaded.system.file.display()
            ))
        })?;
    let description = &loaded.fmus[index].description;
    let mut parameters: Vec<(String, f64)> = loaded
        .system
        .parameters(index, description)?
        .into_iter()
        .filter_map(|(v, value)| {
            let x = match value {
                cosim::system::Value::Real(x) => x,
                cosim::system::Value::Integer(i) => i as f64,
                cosim::system::Value::Boolean(b) => b as i32 as f64,
                // the controller has no String parameter
                cosim::system::Value::String(_) => return None,
            };
            Some((description.variables[v].name.clone(), x))
        })
        .collect();
    parameters.extend_from_slice(extra);
    controller_with(&parameters)
}

/// Set the controller's parameters by their FMI names (the system's values in force).
pub fn controller_with(parameters: &[(String, f64)]) -> Result<FesController, Error> {
    let mut c = FesController::default();
    // FMI 3.0 array elements (`initialLearnedOffset[3]`), set once the sizes are known
    let mut elements: std::collections::BTreeMap<&str, Vec<(usize, f64)>> = Default::default();
    for (name, value) in parameters {
        if let Some((base, index)) = name
            .strip_suffix(']')
            .and_then(|n| n.split_once('['))
            .and_then(|(base, i)| Some((base, i.parse::<usize>().ok()?)))
        {
            elements.entry(base).or_default().push((index, *value));
            continue;
        }
        let v = FesController::variables()
            .iter()
            .find(|v| v.name == name)
            .ok_or_else(|| Error::Input(format!("FesController has no parameter {name}")))?;
        match v.access {
            Access::Real { set: Some(set), .. } => set(&mut c, *value),
            Access::Integer { set: Some(set), .. } => set(&mut c, value.round() as i32),
            Access::Boolean { set: Some(set), .. } => set(&mut c, *value != 0.0),
            // FMI 3.0's structural parameter samplesPerTrial
            Access::UInt64 { set: Some(set), .. } => {
                if !(*value >= 0.0 && value.fract() == 0.0 && *value <= u64::MAX as f64) {
                    return Err(Error::Input(format!(
                        "FesController.{name} = {value}: expected a whole number >= 0"
                    )));
                }
                set(&mut c, *value as u64)
            }
            _ => return Err(Error::Input(format!("FesController.{name} cannot be set"))),
        }
    }
    for (base, values) in elements {
        let v = FesController::variables().iter().find(|v| v.name == base);
        let Some(Access::RealArray {
            get,
            set: Some(set),
            ..
        }) = v.map(|v| &v.access)
        else {
            return Err(Error::Input(format!(
                "FesController has no array parameter {base}"
            )));
        };
        let mut array = get(&c).to_vec();
        for (index, x) in values {
            if index == 0 || index > array.len() {
                return Err(Error::Input(format!(
                    "FesController.{base}[{index}]: the array has elements 1 to {}",
                    array.len()
                )));
            }
            array[index - 1] = x;
        }
        set(&mut c, &array);
    }
    c.exit_initialization(0.0, None)
        .map_err(|e| Error::Input(format!("the controller's parameters: {e}")))?;
    Ok(c)
}

fn q_matrix(law: &LearningLaw, n: usize, step: f64) -> DMatrix<f64> {
    let filter = LearningLaw {
        gain: 0.0,
        ..law.clone()
    };
    let zeros = vec![0.0; n];
    let mut q = DMatrix::zeros(n, n);
    for j in 0..n {
        let mut column = vec![0.0; n];
        column[j] = 1.0;
        filter.update(&mut column, &zeros, step);
        for i in 0..n {
            q[(i, j)] = column[i];
        }
    }
    q
}

fn shift(n: usize, m: usize) -> DMatrix<f64> {
    // (S e)_i = e_{min(i + m, n - 1)}, as the P-ILC update reads the error
    DMatrix::from_fn(n, n, |i, j| if j == (i + m).min(n - 1) { 1.0 } else { 0.0 })
}

/// The most sweeps nalgebra's SVD and Schur iterations may take: far more than a
/// well-posed lifted model needs (tens), so that parameters that make the model
/// numerically meaningless (Kp = 1e20) end in an error instead of a loop without end.
const MAX_ITERATIONS: usize = 100_000;

/// The largest singular value (the 2-norm), by a bounded SVD.
fn largest_singular_value(m: &DMatrix<f64>, what: &str) -> Result<f64, String> {
    if m.iter().any(|x| !x.is_finite()) {
        return Err(format!("{what} has entries that are not finite numbers"));
    }
    m.clone()
        .try_svd(false, false, f64::EPSILON, MAX_ITERATIONS)
        .map(|svd| svd.singular_values.max())
        .ok_or_else(|| {
            format!("the singular values of {what} did not converge in {MAX_ITERATIONS} iterations")
        })
}

fn spectral_radius(m: &DMatrix<f64>) -> Result<f64, String> {
    // a triangular map (P-ILC without a zero-phase filter, the gradient and
    // norm-optimal laws are not) has its eigenvalues on the diagonal: read them there,
    // exactly, since a defective eigenvalue (a Jordan block of 201) is beyond any
    // numerical eigensolver
    let (rows, cols) = m.shape();
    let lower = (0..rows).all(|i| (i + 1..cols).all(|j| m[(i, j)] == 0.0));
    let upper = (0..rows).all(|i| (0..i.min(cols)).all(|j| m[(i, j)] == 0.0));
    if lower || upper {
        return Ok((0..rows.min(cols))
            .map(|i| m[(i, i)].abs())
            .fold(0.0, f64::max));
    }
    if m.iter().any(|x| !x.is_finite()) {
        return Err("the trial-to-trial map has entries that are not finite numbers".into());
    }
    let schur = m
        .clone()
        .try_schur(f64::EPSILON, MAX_ITERATIONS)
        .ok_or_else(|| {
            format!("the eigenvalues of the trial-to-trial map did not converge in {MAX_ITERATIONS} iterations")
        })?;
    Ok(schur
        .complex_eigenvalues()
        .iter()
        .map(|z| z.norm())
        .fold(0.0, f64::max))
}

fn rms(v: &DVector<f64>) -> f64 {
    (v.norm_squared() / v.len() as f64).sqrt()
}

/// The analysis for `law` at each of `gains` (L for P-ILC, beta for gradient ILC; one
/// value, ignored, for norm-optimal ILC, whose weights are the controller's).
pub fn analyse(
    c: &FesController,
    law: Law,
    gains: &[f64],
    trials: usize,
) -> Result<Analysis, Error> {
    let p = &c.parameters;
    let n = c.runtime.samples;
    let h = p.communication_step;
    // the lead's gains are what most often make the lifted model meaningless
    let fail = |e: String| {
        Error::Input(format!(
            "the controller's nominal model (Kp = {}, Kd = {}, varpi = {}): {e}",
            fmi_boundary::model::short_number(p.gains.kp),
            fmi_boundary::model::short_number(p.gains.kd),
            fmi_boundary::model::short_number(p.gains.varpi)
        ))
    };
    let model = LiftedModel::new(p, n).map_err(fail)?;
    let g = &model.position;
    let sigma = largest_singular_value(g, "the lifted plant model G").map_err(fail)?;
    let gradient_bound = 2.0 / (sigma * sigma);
    let line_reference = {
        let zero = vec![0.0; n];
        let r = lifted::simulate(p, n, &zero, true).map_err(fail)?;
        // r_i - y_r,i: the PD-only error
        let target: Vec<f64> = (0..n)
            .map(|i| c.runtime.line.along(i as f64 * h) - r.position[i])
            .collect();
        DVector::from_vec(target)
    };
    let q = q_matrix(&c.runtime.law, n, h);
    let s = shift(n, c.runtime.law.phase_lead);
    let identity = DMatrix::<f64>::identity(n, n);
    let noilc_gain = match law {
        Law::NormOptimal | Law::Constrained => {
            ModelBasedLaw::new(Law::NormOptimal, p, n, p.weights)
                .map_err(fail)?
                .gain_matrix()
                .clone()
        }
        _ => DMatrix::zeros(n, n),
    };
    // frequency grid over (0, Nyquist]
    let points = 200;
    let nyquist = 0.5 / h;
    let frequencies: Vec<f64> = (1..=points)
        .map(|k| nyquist * k as f64 / points as f64)
        .collect();
    let impulse: Vec<f64> = (0..n).map(|i| g[(i, 0)]).collect();
    let q_impulse: Vec<f64> = {
        // the filter's response to an impulse mid-trial (its magnitude is the filter's)
        let mid = n / 2;
        (0..n).map(|i| q[(i, mid)]).collect()
    };
    let dtft = |x: &[f64], f: f64, origin: usize| {
        let w = 2.0 * std::f64::consts::PI * f * h;
        x.iter().enumerate().fold((0.0, 0.0), |(re, im), (k, v)| {
            let a = -w * (k as f64 - origin as f64);
            (re + v * a.cos(), im + v * a.sin())
        })
    };
    let mut results = Vec::new();
    let mut maps = Vec::new();
    for &gain in gains {
        let m = match law {
            Law::Proportional => &q * (&identity - gain * &s * g),
            Law::Gradient => &identity - gain * g.transpose() * g,
            _ => &identity - &noilc_gain * g,
        };
        // the map's troubles are the gain's
        let at_gain = |e: String| {
            Error::Input(format!(
                "gain {}: {e}",
                fmi_boundary::model::short_number(gain)
            ))
        };
        let spectral = spectral_radius(&m).map_err(at_gain)?;
        let norm = largest_singular_value(&m, "the trial-to-trial map").map_err(at_gain)?;
        // the finite horizon: U_{k+1} = M U_k + (the law's part from the PD-only error)
        let mut u = DVector::<f64>::zeros(n);
        let mut predicted = Vec::with_capacity(trials);
        for _ in 0..trials {
            let e = &line_reference - g * &u;
            predicted.push(rms(&e));
            u = match law {
                Law::Proportional => &q * (&u + gain * &s * &e),
                Law::Gradient => &u + gain * g.transpose() * &e,
                _ => &u + &noilc_gain * &e,
            };
        }
        if let Some(k) = predicted.iter().position(|x| !x.is_finite()) {
            return Err(at_gain(format!(
                "the predicted RMSE is not a finite number from trial {} on: the learning diverges beyond what a double holds",
                k + 1
            )));
        }
        let class = Class::of(&predicted);
        let best_trial = predicted
            .iter()
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(b.1))
            .map_or(1, |(i, _)| i + 1);
        let (peak, bands, map) = if law == Law::Proportional {
            let m_lead = c.runtime.law.phase_lead as f64;
            let map: Vec<f64> = frequencies
                .iter()
                .map(|f| {
                    let (tr, ti) = dtft(&impulse, *f, 0);
                    // e^{j w h m} T
                    let w = 2.0 * std::f64::consts::PI * f * h * m_lead;
                    let (lr, li) = (tr * w.cos() - ti * w.sin(), tr * w.sin() + ti * w.cos());
                    let one_minus = ((1.0 - gain * lr).powi(2) + (gain * li).powi(2)).sqrt();
                    let (qr, qi) = dtft(&q_impulse, *f, n / 2);
                    one_minus * (qr * qr + qi * qi).sqrt()
                })
                .collect();
            let mut bands = Vec::new();
            let mut open: Option<f64> = None;
            for (f, v) in frequencies.iter().zip(&map) {
                match (open, *v > 1.0 + GROWTH_THRESHOLD) {
                    (None, true) => open = Some(*f),
                    (Some(start), false) => {
                        bands.push((start, *f));
                        open = None;
                    }
                    _ => {}
                }
            }
            if let Some(start) = open {
                bands.push((start, nyquist));
            }
            (Some(map.iter().copied().fold(0.0, f64::max)), bands, map)
        } else {
            (None, Vec::new(), Vec::new())
        };
        maps.push(map);
        results.push(GainAnalysis {
            gain,
            spectral_radius: spectral,
            norm,
            peak_frequency_map: peak,
            growth_bands_hz: bands,
            predicted_rmse: predicted,
            class,
            best_trial,
        });
    }
    Ok(Analysis {
        law: match law {
            Law::Proportional => "P-ILC".into(),
            Law::NormOptimal => "norm-optimal ILC".into(),
            Law::Gradient => "gradient ILC".into(),
            Law::Constrained => "constrained norm-optimal ILC (analysed without its bounds)".into(),
        },
        samples: n,
        step: h,
        trials,
        gradient_bound,
        gains: results,
        frequencies_hz: frequencies,
        frequency_maps: maps,
        update_seconds: None,
        robust: None,
    })
}

/// The cost of one between-trial update of each model-based law, and of one trial of
/// the nominal loop (for scale), measured here (medians of repeated runs).
pub fn update_cost(c: &FesController) -> Result<UpdateCost, Error> {
    let p = &c.parameters;
    let n = c.runtime.samples;
    let fail = |e: String| Error::Input(format!("the controller's nominal model: {e}"));
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let time = |repeats: usize, f: &mut dyn FnMut()| {
        median(
            (0..repeats)
                .map(|_| {
                    let t = std::time::Instant::now();
                    f();
                    t.elapsed().as_secs_f64()
                })
                .collect(),
        )
    };
    let error: Vec<f64> = (0..n).map(|i| 1e-3 * (i as f64 * 0.05).sin()).collect();
    let zeros = vec![0.0; n];
    let norm_optimal = ModelBasedLaw::new(Law::NormOptimal, p, n, p.weights).map_err(fail)?;
    let gradient = ModelBasedLaw::new(Law::Gradient, p, n, p.weights).map_err(fail)?;
    let constrained = ModelBasedLaw::new(Law::Constrained, p, n, p.weights).map_err(fail)?;
    let mut sink = 0.0;
    let trial = time(21, &mut || {
        sink += lifted::simulate(p, n, &zeros, true).map_or(0.0, |r| r.position[n - 1]);
    });
    let no = time(21, &mut || sink += norm_optimal.change(&error)[0]);
    let gr = time(21, &mut || sink += gradient.change(&error)[0]);
    let co = time(3, &mut || {
        sink += constrained
            .constrained_change(
                &lifted::ConstrainedProblem {
                    error: &error,
                    stimulation: &zeros,
                    velocity: &zeros,
                    stimulation_limit: p.max_stimulation,
                    velocity_limit: 0.05,
                },
                &[],
                fes_controller::active_set::Budget::work(u64::MAX),
            )
            .0[0]
    });
    std::hint::black_box(sink);
    Ok(UpdateCost {
        trial_of_the_loop: trial,
        norm_optimal: no,
        gradient: gr,
        constrained: co,
    })
}

/// The analysis as a Markdown table and a paragraph.
pub fn table(a: &Analysis) -> String {
    use std::fmt::Write;
    let mut t = String::new();
    let _ = writeln!(
        t,
        "{} over {} samples per trial (h = {} s), {} trials predicted by the lifted nominal model:\n",
        a.law, a.samples, a.step, a.trials
    );
    let _ = writeln!(
        t,
        "| gain | spectral radius | 2-norm | peak of the frequency map | band where it exceeds 1 (Hz) | predicted RMSE trial 1 / 2 / 8 / last (m) | best trial | class |"
    );
    let _ = writeln!(t, "|---|---|---|---|---|---|---|---|");
    for g in &a.gains {
        let r = &g.predicted_rmse;
        let bands = if g.growth_bands_hz.is_empty() {
            "none".to_string()
        } else {
            g.growth_bands_hz
                .iter()
                .map(|(a, b)| format!("{a:.3} to {b:.3}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let _ = writeln!(
            t,
            "| {} | {:.6} | {:.4} | {} | {} | {:.4} / {:.4} / {:.4} / {:.4} | {} | {} |",
            g.gain,
            g.spectral_radius,
            g.norm,
            g.peak_frequency_map
                .map_or("-".into(), |p| format!("{p:.4}")),
            bands,
            r[0],
            r.get(1).copied().unwrap_or(r[0]),
            r.get(7).copied().unwrap_or(r[r.len() - 1]),
            r[r.len() - 1],
            g.best_trial,
            g.class.name()
        );
    }
    let _ = write!(
        t,
        "\nGradient ILC is monotonic (its map has 2-norm 1: nothing grows) for steps below 2 / sigma_max(G)^2 = {:.4}.",
        a.gradient_bound
    );
    if let Some(c) = &a.update_seconds {
        let _ = write!(
            t,
            " One between-trial update costs {:.1} us (norm-optimal), {:.1} us (gradient) and {:.1} ms (constrained, the FMU's active-set solver), \
             against {:.1} us for one trial of the nominal loop in process.",
            c.norm_optimal * 1e6,
            c.gradient * 1e6,
            c.constrained * 1e3,
            c.trial_of_the_loop * 1e6
        );
    }
    let _ = writeln!(t);
    if let Some(r) = &a.robust {
        t.push_str(&robust_table(r));
    }
    t
}

/// An SVG of the frequency maps (P-ILC), one curve per gain, with the line at 1.
pub fn plot(a: &Analysis, path: &std::path::Path) -> Result<(), Error> {
    use plotters::prelude::*;
    let fail = |e: &dyn std::fmt::Display| Error::Input(format!("{}: {e}", path.display()));
    let top = a
        .frequency_maps
        .iter()
        .flatten()
        .copied()
        .fold(1.2, f64::max)
        .min(10.0);
    let nyquist = a.frequencies_hz.last().copied().unwrap_or(10.0);
    let root = SVGBackend::new(path, (800, 480)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(&e))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!("{}: |Q (1 - L T(e^jwh))| over the Nyquist band", a.law),
            ("sans-serif", 18),
        )
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(0.0..nyquist, 0.0..top * 1.05)
        .map_err(|e| fail(&e))?;
    chart
        .configure_mesh()
        .x_desc("frequency (Hz)")
        .y_desc("trial-to-trial gain")
        .draw()
        .map_err(|e| fail(&e))?;
    chart
        .draw_series(LineSeries::new(
            vec![(0.0, 1.0), (nyquist, 1.0)],
            BLACK.stroke_width(1),
        ))
        .map_err(|e| fail(&e))?;
    for (i, (g, map)) in a.gains.iter().zip(&a.frequency_maps).enumerate() {
        if map.is_empty() {
            continue;
        }
        let color = Palette99::pick(i).to_rgba();
        chart
            .draw_series(LineSeries::new(
                a.frequencies_hz
                    .iter()
                    .copied()
                    .zip(map.iter().map(|v| v.min(top * 1.05))),
                color.stroke_width(2),
            ))
            .map_err(|e| fail(&e))?
            .label(format!("L = {}", g.gain))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| fail(&e))?;
    root.present().map_err(|e| fail(&e))?;
    Ok(())
}

/// The paper report's section: P-ILC at the paper's gains, explained from the analysis.
pub fn paper_section(a: &Analysis, figure: &str) -> String {
    use std::fmt::Write;
    let mut t = String::new();
    let _ = writeln!(t, "{}", table(a));
    let _ = writeln!(
        t,
        "![The trial-to-trial gain of P-ILC over frequency]({figure})\n"
    );
    let radius = a
        .gains
        .iter()
        .map(|g| g.spectral_radius)
        .fold(0.0, f64::max);
    let _ = writeln!(
        t,
        "Reading: the plant has no direct feedthrough, so the lifted map from U to y is strictly lower triangular and I - L G has \
         a unit diagonal: its spectral radius is exactly {radius:.6} for every gain (no asymptotic convergence guarantee, nor divergence), \
         and its 2-norm is above 1 (no monotonic guarantee). What decides the 16 trials is the band where |1 - L T| exceeds 1: \
         errors there grow by that factor each trial while the rest shrinks. The band and its peak grow with L, so the low gain learns \
         the bulk of the error before the growing band matters, and higher gains turn up sooner:"
    );
    for g in &a.gains {
        let band = g
            .growth_bands_hz
            .first()
            .map_or("none".into(), |(a, b)| format!("{a:.2} to {b:.2} Hz"));
        let _ = writeln!(
            t,
            "- L = {}: peak {:.3} ({band}); predicted best trial {}, {} (predicted trial-16 RMSE {:.4} m)",
            g.gain,
            g.peak_frequency_map.unwrap_or(f64::NAN),
            g.best_trial,
            g.class.name(),
            g.predicted_rmse[g.predicted_rmse.len() - 1]
        );
    }
    let _ = writeln!(
        t,
        "\nThe paper's Table 3 shows the same: L = 0.2 turning up after trial 8, L = 0.8 and 0.9 growing after their early best trial."
    );
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Gelfand's estimate against matrices whose spectral radius is known in closed form:
    /// a non-normal Jordan-like block (radius 0.9, 2-norm above 1) and a scaled rotation
    /// (radius 0.8): from above, within 2 % (k = 1024: the Jordan block's factor
    /// (k^2 25 / 0.81)^(1/k) is 1.017).
    #[test]
    fn gelfand_radius_matches_closed_forms() {
        let jordan = DMatrix::from_row_slice(3, 3, &[0.9, 5.0, 0.0, 0.0, 0.9, 5.0, 0.0, 0.0, 0.9]);
        let r = gelfand_radius(&jordan);
        assert!(r >= 0.9 && r / 0.9 - 1.0 < 0.02, "{r}");
        assert!(largest_singular_value(&jordan, "").unwrap() > 1.0);
        let (c, s) = (0.8 * 0.3f64.cos(), 0.8 * 0.3f64.sin());
        let rotation = DMatrix::from_row_slice(2, 2, &[c, -s, s, c]);
        let r = gelfand_radius(&rotation);
        assert!(r >= 0.8 * (1.0 - 1e-12) && r / 0.8 - 1.0 < 0.02, "{r}");
    }
}
