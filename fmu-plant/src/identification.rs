//! The patient's linear model from one trial: a prediction-error fit of the plant's own
//! discretisation to the measured position.
//!
//! The model is the plant of eq 5.8 in series with the arm-robot of eq 4, exactly as the
//! FMU integrates it ([`DiscretePlant`], zero-order hold through the matrix exponential):
//! from the stimulation W_PD held over each step to the position. Its unknowns are the
//! total inertia J = b_a3 + K_M2, the damping K_B2, and the muscle's wn and zeta. (A
//! static gain k of the muscle is not among them: the transfer function is
//! k wn^2 / ((s^2 + 2 zeta wn s + wn^2) s (J s + K_B2)), so k and J, K_B2 only appear
//! as k / J and K_B2 / J, and a gain is indistinguishable from a change of inertia and
//! damping. With k = 1, as eq 5.8 has it, the fitted J and K_B2 give the patient's
//! transfer function, which is all the controller's lifted model depends on. For an
//! overdamped muscle three patients share one transfer function:
//! [`LinearPatient::equivalents`].)
//!
//! Beside them: the patient's own repeating torque (a constant and the first harmonic
//! over the trial, [`EFFORT_NAMES`]) and a Gauss-Markov random torque at the arm, whose
//! size and corner frequency the likelihood chooses. The one-step prediction errors come
//! from a Kalman filter over the state [T, T', position, velocity, random torque]; the
//! search is Levenberg-Marquardt (forward-difference Jacobian) on the parameters'
//! logarithms, first as an output-error fit from 9 starts, then with the noise model.
//! On closed-loop data (the paper's trial 1 computes the stimulation from the noisy
//! measured position) the prediction-error estimate stays consistent, because the
//! prediction at point k uses data before k only.
//!
//! Uncertainty: the Gauss-Newton covariance sigma^2 (J^T J)^-1 of every unknown at the
//! optimum, carried to the parameters by the delta method; 95 % intervals with Student's
//! t. The innovations' whiteness by the Ljung-Box test. The prediction on data not used
//! to fit: the output-error fit of the first 70 % of the trial, simulated over the whole
//! trial, compared on the last 30 % as MATLAB's `compare` does
//! (fit = 100 (1 - |y - y_hat| / |y - mean y|)).

use crate::arm_robot::ArmRobotParameters;
use crate::muscle::MuscleParameters;
use crate::plant::{DiscretePlant, POSITION, torque_input_column};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};
use statrs::distribution::{ChiSquared, ContinuousCDF, StudentsT};

/// The fitted parameters, in the order of [`PARAMETER_NAMES`].
pub const PARAMETERS: usize = 4;
/// Each parameter's name as the controller's nominal model calls it.
pub const PARAMETER_NAMES: [&str; PARAMETERS] = ["inertia", "K_B2", "wn", "zeta"];

/// The effort model's coefficients: a constant torque, and the cosine and sine over
/// the trial's length (N.m).
pub const EFFORT_NAMES: [&str; 3] = ["effortConstant", "effortCosine", "effortSine"];

/// The fewest samples a trial may have: 2 s at the paper's 0.05 s.
pub const MIN_SAMPLES: usize = 40;

/// One recorded trial from rest: `stimulation[k]` held over [t_k, t_k+1],
/// `position[k]` measured at t_k (position[0] at the start, the arm at rest), so
/// `position` has one more sample than `stimulation`.
#[derive(Clone, Debug)]
pub struct TrialData {
    pub step: f64,
    pub stimulation: Vec<f64>,
    pub position: Vec<f64>,
}

/// The four parameters of the linear patient.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LinearPatient {
    /// b_a3 + K_M2 (kg m^2)
    pub inertia: f64,
    /// K_B2 (N m s)
    pub damping: f64,
    /// wn (rad/s)
    pub natural_frequency: f64,
    /// zeta
    pub damping_ratio: f64,
}

impl LinearPatient {
    pub fn from_models(arm_robot: &ArmRobotParameters, muscle: &MuscleParameters) -> Self {
        LinearPatient {
            inertia: arm_robot.total_inertia(),
            damping: arm_robot.virtual_damping,
            natural_frequency: muscle.natural_frequency,
            damping_ratio: muscle.damping_ratio,
        }
    }

    pub fn as_array(&self) -> [f64; PARAMETERS] {
        [
            self.inertia,
            self.damping,
            self.natural_frequency,
            self.damping_ratio,
        ]
    }

    pub fn from_array(x: [f64; PARAMETERS]) -> Self {
        LinearPatient {
            inertia: x[0],
            damping: x[1],
            natural_frequency: x[2],
            damping_ratio: x[3],
        }
    }

    /// Every patient with the same transfer function from stimulation to position. For an
    /// underdamped muscle (zeta < 1) there is one, this one. For an overdamped one the
    /// muscle's two poles and the arm's K_B2 / J are three real poles, and any of them
    /// can be the arm's: G(s) = (wn^2 / J) / ((s + p1)(s + p2) s (s + a)) keeps its poles
    /// and its gain wn^2 / J (hence K_B2 = a J too) whichever of p1, p2, a is called the
    /// arm's. Those three are the same patient to every controller.
    pub fn equivalents(&self) -> Vec<LinearPatient> {
        let (wn, zeta) = (self.natural_frequency, self.damping_ratio);
        if zeta < 1.0 {
            return vec![*self];
        }
        let root = (zeta * zeta - 1.0).sqrt();
        let poles = [
            wn * (zeta - root),
            wn * (zeta + root),
            self.damping / self.inertia,
        ];
        let gain = wn * wn / self.inertia;
        let mut out = vec![*self];
        for arm in [0, 1] {
            let muscle: Vec<f64> = (0..3).filter(|i| *i != arm).map(|i| poles[i]).collect();
            let frequency = (muscle[0] * muscle[1]).sqrt();
            if !(frequency > 0.0 && frequency.is_finite()) {
                continue;
            }
            let inertia = frequency * frequency / gain;
            out.push(LinearPatient {
                inertia,
                damping: poles[arm] * inertia,
                natural_frequency: frequency,
                damping_ratio: (muscle[0] + muscle[1]) / (2.0 * frequency),
            });
        }
        out
    }

    /// The distance between two patients in logarithms of their parameters.
    pub fn log_distance(&self, other: &LinearPatient) -> f64 {
        self.as_array()
            .iter()
            .zip(other.as_array())
            .map(|(a, b)| (a / b).ln().powi(2))
            .sum::<f64>()
            .sqrt()
    }

    /// The arm-robot and muscle with these parameters, the inertia through K_M2 over the
    /// anthropometry of `base` (whose b_a3 stays).
    pub fn models(
        &self,
        base: &ArmRobotParameters,
        muscle: &MuscleParameters,
    ) -> (ArmRobotParameters, MuscleParameters) {
        let mut arm_robot = base.clone();
        arm_robot.virtual_mass = self.inertia - base.b_a3();
        arm_robot.virtual_damping = self.damping;
        let mut muscle = muscle.clone();
        muscle.natural_frequency = self.natural_frequency;
        muscle.damping_ratio = self.damping_ratio;
        (arm_robot, muscle)
    }

    /// The position at every point of the trial, simulated from rest with the
    /// stimulation held over each step, by the plant's own discretisation.
    pub fn simulate(&self, step: f64, stimulation: &[f64]) -> Result<Vec<f64>, String> {
        self.simulate_with_torque(step, stimulation, &[])
    }

    /// As [`LinearPatient::simulate`], with the patient's own torque `torque[k]` held
    /// over step k at the arm as well (none when `torque` is empty).
    pub fn simulate_with_torque(
        &self,
        step: f64,
        stimulation: &[f64],
        torque: &[f64],
    ) -> Result<Vec<f64>, String> {
        let (arm_robot, muscle) =
            self.models(&ArmRobotParameters::default(), &MuscleParameters::default());
        let discrete = DiscretePlant::new(&arm_robot, &muscle, step)?;
        let column = if torque.is_empty() {
            [0.0; 4]
        } else {
            torque_input_column(&arm_robot, &muscle, step)?
        };
        let mut x = [0.0; 4];
        let mut out = Vec::with_capacity(stimulation.len() + 1);
        out.push(0.0);
        for (k, w) in stimulation.iter().enumerate() {
            x = discrete.next(&x, *w);
            if let Some(tau) = torque.get(k) {
                for (state, c) in x.iter_mut().zip(column) {
                    *state += c * tau;
                }
            }
            out.push(x[POSITION]);
        }
        Ok(out)
    }
}

/// The 95 % intervals of a fit (Student's t with `freedom` degrees) from the covariance
/// of its unknowns: first the parameters, fitted as logarithms, whose standard errors
/// follow by the delta method (d theta = `scale` d ln(...): the value itself, or a3 + 1
/// for the recruitment curve's a3); then the effort's coefficients, fitted as they are.
/// With `refuse` ("the trial does"), a parameter whose interval is wider than its value
/// is refused in those words.
pub(crate) fn intervals(
    values: &[f64],
    names: &[&'static str],
    scale: &[f64],
    coefficients: &[f64],
    covariance: &DMatrix<f64>,
    freedom: usize,
    refuse: Option<&str>,
) -> Result<(Vec<Estimate>, Vec<Estimate>), String> {
    let t = StudentsT::new(0.0, 1.0, freedom as f64)
        .map(|d| d.inverse_cdf(0.975))
        .map_err(|e| format!("Student's t: {e}"))?;
    let estimate = |name, value: f64, standard_error: f64| Estimate {
        name,
        value,
        standard_error,
        low: value - t * standard_error,
        high: value + t * standard_error,
    };
    let mut estimates = Vec::with_capacity(values.len());
    for (i, (&value, &name)) in values.iter().zip(names).enumerate() {
        let e = estimate(name, value, scale[i] * covariance[(i, i)].max(0.0).sqrt());
        if let Some(subject) = refuse {
            if !(e.high - e.low <= value.abs()) {
                return Err(format!(
                    "{subject} not determine {}: its 95 % interval [{:.4}, {:.4}] is wider than the value {:.4} itself",
                    e.name, e.low, e.high, e.value
                ));
            }
        }
        estimates.push(e);
    }
    let k = values.len();
    let effort = coefficients
        .iter()
        .enumerate()
        .map(|(i, c)| {
            estimate(
                EFFORT_NAMES[i],
                *c,
                covariance[(k + i, k + i)].max(0.0).sqrt(),
            )
        })
        .collect();
    Ok((estimates, effort))
}

/// One parameter's estimate.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Estimate {
    pub name: &'static str,
    pub value: f64,
    pub standard_error: f64,
    /// the 95 % interval
    pub low: f64,
    pub high: f64,
}

/// The Ljung-Box test of the residuals' whiteness.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Whiteness {
    pub lags: usize,
    pub statistic: f64,
    /// the probability of a statistic this large for white residuals
    pub p_value: f64,
    /// p_value >= 0.05
    pub white: bool,
}

/// What one trial tells about the patient.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Identification {
    pub patient: LinearPatient,
    pub estimates: Vec<Estimate>,
    /// the coefficients of the patient's own repeating torque (N.m), [`EFFORT_NAMES`]
    pub effort: Vec<Estimate>,
    /// the noise model the likelihood chose: the random torque's standard deviation
    /// (N.m) and corner frequency (Hz)
    pub disturbance_torque: f64,
    pub disturbance_bandwidth: f64,
    /// the random torque assumed at least (N.m, Hz): [`Settings::random_torque_floor`]
    pub random_torque_floor: f64,
    pub random_torque_floor_bandwidth: f64,
    /// points fitted (the start at rest is not one)
    pub samples: usize,
    /// the measurement noise's standard deviation (m), estimated
    pub residual_sd: f64,
    /// fit % (as MATLAB's `compare`) on the whole trial
    pub fit_percent: f64,
    /// fit % on the last 30 % of the trial, of the model fitted on the first 70 %
    pub validation_fit_percent: f64,
    pub whiteness: Whiteness,
    /// Levenberg-Marquardt iterations of the final fit
    pub iterations: usize,
}

/// The random torque the fit assumes at least by default (N.m): the size the project's
/// virtual patient population has (0.005 N.m at 1 Hz); see [`Settings::random_torque_floor`].
pub const DEFAULT_RANDOM_TORQUE_FLOOR: f64 = 0.005;
/// Its corner frequency (Hz).
pub const DEFAULT_RANDOM_TORQUE_FLOOR_BANDWIDTH: f64 = 1.0;

/// The fit's settings.
#[derive(Clone, Copy, Debug)]
pub struct Settings {
    /// the share of the trial fitted for the validation (the rest is predicted)
    pub estimation_share: f64,
    pub max_iterations: usize,
    /// the Ljung-Box test's lags (at most a quarter of the samples)
    pub whiteness_lags: usize,
    /// the random torque's model (Kalman filter) chosen by the likelihood among these
    /// ratios of its standard deviation to the measurement noise's (N.m per m; 0:
    /// none, the output-error fit) and these corner frequencies (Hz)
    pub disturbance_ratios: &'static [f64],
    pub disturbance_bandwidths: &'static [f64],
    /// the chosen random torque's model refined with the parameters (else held at its
    /// grid point)
    pub refine_disturbance: bool,
    /// the random torque assumed at least (N.m, stationary standard deviation; 0: the
    /// likelihood may choose none). One trial cannot tell a small random torque's drift
    /// from a change of the parameters (on closed-loop data the output-error fit absorbs
    /// it), so without a floor the intervals understate the uncertainty; see the README.
    pub random_torque_floor: f64,
    /// the corner frequency (Hz) of the floor's random torque: the floor holds the
    /// random torque's power at low frequencies (variance / corner frequency, which
    /// decides its drift over a trial) at or above this torque's
    pub random_torque_floor_bandwidth: f64,
    /// terms of the patient's own repeating torque fitted with the parameters: 0 (none),
    /// 1 (a constant) or 3 (a constant and the first harmonic over the trial)
    pub effort_terms: usize,
    /// [`refine`] only: a parameter whose interval is wider than its value is kept (its
    /// interval says how little the trials tell) rather than refused. For a learning
    /// law, which needs the trials' response rather than each parameter: a stiff,
    /// overdamped patient's inertia barely changes the response, so the trials cannot
    /// determine it and need not.
    pub keep_undetermined: bool,
    /// [`refine`] only: a log-normal prior on the four parameters (the fit then is the
    /// maximum a posteriori estimate and its intervals the posterior's): what keeps a
    /// parameter the trials cannot determine near the population's centre instead of
    /// wherever the noise pushes it.
    pub prior: Option<Prior>,
}

/// A log-normal prior on the linear patient's parameters: ln(parameter) is normal about
/// ln(centre's) with standard deviation `log_sd`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Prior {
    pub centre: LinearPatient,
    pub log_sd: f64,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            estimation_share: 0.7,
            max_iterations: 200,
            whiteness_lags: 20,
            effort_terms: 3,
            disturbance_ratios: &[1.0, 3.0, 10.0, 30.0, 100.0],
            disturbance_bandwidths: &[0.3, 1.0, 3.0],
            refine_disturbance: true,
            random_torque_floor: DEFAULT_RANDOM_TORQUE_FLOOR,
            random_torque_floor_bandwidth: DEFAULT_RANDOM_TORQUE_FLOOR_BANDWIDTH,
            keep_undetermined: false,
            prior: None,
        }
    }
}

/// Refuse data that cannot identify the model; the message says why.
pub fn check_data(data: &TrialData) -> Result<(), String> {
    if !(data.step.is_finite() && data.step > 0.0) {
        return Err(format!(
            "the communication step {} s is not a positive number",
            data.step
        ));
    }
    if data.position.len() != data.stimulation.len() + 1 {
        return Err(format!(
            "{} positions for {} stimulation steps: a trial has one position more (the start at rest)",
            data.position.len(),
            data.stimulation.len()
        ));
    }
    if data.stimulation.len() < MIN_SAMPLES {
        return Err(format!(
            "too short: {} steps, at least {MIN_SAMPLES} are needed ({} s at h = {} s)",
            data.stimulation.len(),
            MIN_SAMPLES as f64 * data.step,
            data.step
        ));
    }
    if let Some(k) = data.stimulation.iter().position(|w| !w.is_finite()) {
        return Err(format!(
            "the stimulation at step {k} is {}: non-finite samples",
            data.stimulation[k]
        ));
    }
    if let Some(k) = data.position.iter().position(|p| !p.is_finite()) {
        return Err(format!(
            "the position at point {k} is {}: non-finite samples",
            data.position[k]
        ));
    }
    let (low, high) = data
        .stimulation
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), w| {
            (a.min(*w), b.max(*w))
        });
    if high - low <= 1e-9 * high.abs().max(low.abs()).max(1e-12) || high == low {
        return Err(format!(
            "no excitation: the stimulation is constant ({}) over the trial",
            low
        ));
    }
    // a stimulation pinned at its bounds most of the time excites nothing in between
    let at_bound = data
        .stimulation
        .iter()
        .filter(|w| **w == low || **w == high)
        .count();
    if at_bound as f64 > 0.9 * data.stimulation.len() as f64 {
        return Err(format!(
            "no excitation: the stimulation is saturated, at its least ({low}) or largest ({high}) value in {at_bound} of {} steps",
            data.stimulation.len()
        ));
    }
    Ok(())
}

/// The patient's own repeating torque over the trial as the fit models it: a constant
/// and the first harmonic over the trial's length (`terms` of them: 0, 1 or 3), whose
/// coefficients are fitted with the four parameters. The virtual patient's effort,
/// effortTorque sin^2(pi s / T) = effortTorque (1 - cos(2 pi s / T)) / 2, lies in it.
fn effort_basis(k: usize, steps: usize, terms: usize) -> [f64; 3] {
    let phase = std::f64::consts::TAU * k as f64 / steps as f64;
    let all = [1.0, libm::cos(phase), libm::sin(phase)];
    let mut out = [0.0; 3];
    out[..terms].copy_from_slice(&all[..terms]);
    out
}

/// z: the four parameters' logarithms, then the effort's coefficients.
fn unpack(z: &DVector<f64>) -> (LinearPatient, Vec<f64>) {
    (
        LinearPatient::from_array([z[0].exp(), z[1].exp(), z[2].exp(), z[3].exp()]),
        z.iter().skip(PARAMETERS).copied().collect(),
    )
}

/// The effort (N.m) held over each of the trial's `steps` steps.
pub(crate) fn effort_profile(coefficients: &[f64], steps: usize) -> Vec<f64> {
    if coefficients.is_empty() {
        return Vec::new();
    }
    (0..steps)
        .map(|k| {
            let basis = effort_basis(k, steps, coefficients.len());
            coefficients.iter().zip(basis).map(|(c, b)| c * b).sum()
        })
        .collect()
}

/// The random torque's model: a Gauss-Markov torque d at the arm, d_(k+1) = phi d_k + w,
/// of stationary standard deviation `ratio` times the measurement noise's.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Disturbance {
    ratio: f64,
    bandwidth: f64,
}

/// The normalised one-step prediction errors r_k = eps_k / sqrt(s_k) of a Kalman filter
/// over the model at z and its random torque, on the points 1..=n, with the sum of
/// ln s_k (the likelihood's other term). The scale of every variance is the measurement
/// noise's, which the caller estimates as mean(r^2). Without a random torque (ratio 0)
/// the filter is the simulation and r the output error.
fn residuals(
    z: &DVector<f64>,
    data: &TrialData,
    n: usize,
    disturbance: Disturbance,
) -> Result<(DVector<f64>, f64), String> {
    let (patient, coefficients) = unpack(z);
    let torque = effort_profile(&coefficients, data.stimulation.len());
    if disturbance.ratio == 0.0 {
        let simulated = patient.simulate_with_torque(
            data.step,
            &data.stimulation[..n],
            torque.get(..n).unwrap_or(&[]),
        )?;
        return Ok((
            DVector::from_iterator(n, (1..=n).map(|k| data.position[k] - simulated[k])),
            0.0,
        ));
    }
    let (arm_robot, muscle) =
        patient.models(&ArmRobotParameters::default(), &MuscleParameters::default());
    let discrete = DiscretePlant::new(&arm_robot, &muscle, data.step)?;
    let (a, b) = discrete.matrices();
    let column = torque_input_column(&arm_robot, &muscle, data.step)?;
    let phi = (-std::f64::consts::TAU * disturbance.bandwidth * data.step).exp();
    let variance = disturbance.ratio * disturbance.ratio;
    // the augmented state [T, T', p, v, d] and its transition
    let mut f = [[0.0; 5]; 5];
    for i in 0..4 {
        f[i][..4].copy_from_slice(&a[i]);
        f[i][4] = column[i];
    }
    f[4][4] = phi;
    let mut x = [0.0; 5];
    // from rest, the random torque drawn from its stationary distribution
    let mut p = [[0.0; 5]; 5];
    p[4][4] = variance;
    let process = variance * (1.0 - phi * phi);
    let mut out = DVector::zeros(n);
    let mut log_sum = 0.0;
    for k in 0..n {
        // predict over step k
        let w = data.stimulation[k];
        let tau = torque.get(k).copied().unwrap_or(0.0);
        let mut next = [0.0; 5];
        for i in 0..5 {
            let mut sum = 0.0;
            for j in 0..5 {
                sum += f[i][j] * x[j];
            }
            if i < 4 {
                sum += b[i] * w + column[i] * tau;
            }
            next[i] = sum;
        }
        // the measurement of point k + 1: the position, with unit noise variance
        let (updated, normalised, log_s) =
            kalman_step(&f, &mut p, process, next, data.position[k + 1]);
        out[k] = normalised;
        log_sum += log_s;
        x = updated;
    }
    Ok((out, log_sum))
}

/// One step of the Kalman filter over the augmented state [T, T', p, v, d] (the linear
/// muscle's and the whole muscle's): the covariance `p` carried through the transition
/// `f` with the random torque's `process` variance, then updated by the measured
/// position (unit noise variance) against the predicted state `next`. Returns the
/// updated state, the normalised innovation and ln s of its variance s.
pub(crate) fn kalman_step(
    f: &[[f64; 5]; 5],
    p: &mut [[f64; 5]; 5],
    process: f64,
    mut next: [f64; 5],
    measured: f64,
) -> ([f64; 5], f64, f64) {
    let mut fp = [[0.0; 5]; 5];
    for i in 0..5 {
        for j in 0..5 {
            fp[i][j] = (0..5).map(|l| f[i][l] * p[l][j]).sum();
        }
    }
    for i in 0..5 {
        for j in 0..5 {
            p[i][j] = (0..5).map(|l| fp[i][l] * f[j][l]).sum();
        }
    }
    p[4][4] += process;
    let innovation = measured - next[POSITION];
    let s = p[POSITION][POSITION] + 1.0;
    let gain: [f64; 5] = std::array::from_fn(|i| p[i][POSITION] / s);
    for i in 0..5 {
        next[i] += gain[i] * innovation;
    }
    let row = p[POSITION];
    for i in 0..5 {
        for j in 0..5 {
            p[i][j] -= gain[i] * row[j];
        }
    }
    (next, innovation / s.sqrt(), s.ln())
}

/// The concentrated negative log-likelihood of a fit: n ln(mean r^2) + sum ln s_k.
pub(crate) fn likelihood(r: &DVector<f64>, log_sum: f64) -> f64 {
    let n = r.len() as f64;
    n * (r.norm_squared() / n).max(1e-300).ln() + log_sum
}

/// The residuals of the whole likelihood at v = [z, ln ratio, ln bandwidth]: the
/// normalised prediction errors times the geometric mean of sqrt(s_k), whose sum of
/// squares is the concentrated likelihood's n ln(mean r^2) + sum ln s_k up to a monotone
/// map, so that Levenberg-Marquardt fits the noise model with the parameters.
fn likelihood_residuals(
    v: &DVector<f64>,
    data: &TrialData,
    n: usize,
    (floor_ratio, floor_bandwidth): (f64, f64),
) -> Result<(DVector<f64>, f64), String> {
    let m = v.len();
    let z = v.rows(0, m - 2).into_owned();
    let disturbance = Disturbance {
        ratio: v[m - 2].exp(),
        bandwidth: v[m - 1].exp(),
    };
    // the noise model within what one trial can tell: a corner frequency from a tenth
    // of the trial's lowest frequency to the sampling's Nyquist frequency (beyond it the
    // random torque is white and its bandwidth undetermined), a ratio within 1e-3-1e4
    let nyquist = 0.5 / data.step;
    let lowest = 0.1 / (data.step * n as f64);
    if !(lowest..=nyquist).contains(&disturbance.bandwidth)
        || !(1e-3..=1e4).contains(&disturbance.ratio)
        || disturbance.ratio
            < floor_ratio * (disturbance.bandwidth / floor_bandwidth).sqrt() * (1.0 - 1e-12)
    {
        return Err(format!(
            "the random torque's model left its range (ratio {}, {} Hz)",
            disturbance.ratio, disturbance.bandwidth
        ));
    }
    let (r, log_sum) = residuals(&z, data, n, disturbance)?;
    let scale = (log_sum / (2.0 * n as f64)).exp();
    Ok((r * scale, log_sum))
}

/// From the output-error fit `output_error`, the fit with a random torque: each model
/// of the grid fitted with the parameters, the most likely one refined with them (the
/// noise model's two numbers then free within their range). With
/// `settings.random_torque_floor` > 0 the random torque is held at or above it (N.m;
/// its ratio to the measurement noise's standard deviation, which the fit estimates, is
/// set again from the estimate once) and the output-error fit is not a candidate;
/// without, the output-error fit stays if it is the most likely.
fn fit_noise_model(
    output_error: Fitted,
    models: &[Disturbance],
    data: &TrialData,
    count: usize,
    settings: &Settings,
) -> Result<Fitted, String> {
    let floor = settings.random_torque_floor;
    // the measurement noise's standard deviation: first the output error's (an upper
    // bound: it holds the random torque's effect too), then the innovations'
    let mut noise_sd = (output_error.2.norm_squared() / count as f64).sqrt();
    let mut start = output_error.0.clone();
    let mut best: Option<Fitted> = (floor == 0.0).then_some(output_error);
    for _pass in 0..2 {
        // (at most the ratio's range: on noise-free data the floor has no scale)
        let floor_ratio = if floor > 0.0 {
            (floor / noise_sd.max(1e-300)).min(1e3)
        } else {
            0.0
        };
        let mut most_likely: Option<Fitted> = None;
        // the grid's models raised to the floor, each once
        let mut raised: Vec<Disturbance> = Vec::new();
        for model in models {
            let model = Disturbance {
                ratio: model.ratio.max(
                    floor_ratio * (model.bandwidth / settings.random_torque_floor_bandwidth).sqrt(),
                ),
                ..*model
            };
            if !raised.contains(&model) {
                raised.push(model);
            }
        }
        for model in raised {
            let evaluate = |z: &DVector<f64>| residuals(z, data, count, model);
            let Ok((z, j, r, log_sum, iterations)) = fit(start.clone(), &evaluate, settings) else {
                continue;
            };
            let value = likelihood(&r, log_sum);
            if value.is_finite() && most_likely.as_ref().is_none_or(|b| value < b.4) {
                most_likely = Some((z, j, r, iterations, value, Some(model)));
            }
        }
        let Some(mut candidate) = most_likely else {
            break;
        };
        if settings.refine_disturbance {
            let model = candidate.5.unwrap_or(Disturbance {
                ratio: floor_ratio,
                bandwidth: 1.0,
            });
            let v = DVector::from_iterator(
                candidate.0.len() + 2,
                candidate
                    .0
                    .iter()
                    .copied()
                    .chain([model.ratio.ln(), model.bandwidth.ln()]),
            );
            let evaluate = |v: &DVector<f64>| {
                likelihood_residuals(
                    v,
                    data,
                    count,
                    (floor_ratio, settings.random_torque_floor_bandwidth),
                )
            };
            if let Ok((v, j, r, log_sum, iterations)) = fit(v, &evaluate, settings) {
                let m = v.len();
                let z = v.rows(0, m - 2).into_owned();
                let model = Disturbance {
                    ratio: v[m - 2].exp(),
                    bandwidth: v[m - 1].exp(),
                };
                let (plain, _) = residuals(&z, data, count, model)?;
                let value = likelihood(&plain, log_sum);
                if value < candidate.4 {
                    candidate = (v, j, r, iterations, value, Some(model));
                }
            }
        }
        // the innovations' standard deviation at the candidate: the measurement noise's
        let z = candidate.0.rows(0, start.len()).into_owned();
        let model = candidate.5.unwrap_or(Disturbance {
            ratio: 0.0,
            bandwidth: 1.0,
        });
        let (innovations, _) = residuals(&z, data, count, model)?;
        let previous = noise_sd;
        noise_sd = (innovations.norm_squared() / count as f64).sqrt();
        start = z;
        let replaced = best.as_ref().is_none_or(|b| candidate.4 < b.4);
        if replaced {
            best = Some(candidate);
        }
        // without a floor, or with one whose ratio barely moved, one pass is all
        if floor == 0.0 || (noise_sd / previous - 1.0).abs() < 0.02 {
            break;
        }
    }
    best.ok_or_else(|| "no random torque's model could be fitted to this trial".to_string())
}

/// Levenberg-Marquardt on the residuals `evaluate` gives, from `start`. Returns the
/// final point, the Jacobian of the residuals there, the residuals, the evaluation's
/// second value (the sum of ln s_k) and the iterations.
pub(crate) fn fit(
    start: DVector<f64>,
    evaluate: &dyn Fn(&DVector<f64>) -> Result<(DVector<f64>, f64), String>,
    settings: &Settings,
) -> Result<(DVector<f64>, DMatrix<f64>, DVector<f64>, f64, usize), String> {
    let unknowns = start.len();
    let cost = |r: &DVector<f64>| r.norm_squared();
    let mut z = start;
    let (mut r, mut log_sum) = evaluate(&z)?;
    let n = r.len();
    let mut lambda = 1e-3;
    let jacobian = |z: &DVector<f64>, r: &DVector<f64>| -> Result<DMatrix<f64>, String> {
        let mut j = DMatrix::zeros(n, unknowns);
        for i in 0..unknowns {
            let delta = 1e-7;
            let mut moved = z.clone();
            moved[i] += delta;
            let (r_moved, _) = evaluate(&moved)?;
            j.set_column(i, &((r_moved - r) / delta));
        }
        Ok(j)
    };
    let mut j = jacobian(&z, &r)?;
    let mut iterations = 0;
    while iterations < settings.max_iterations {
        iterations += 1;
        let jt_j = j.transpose() * &j;
        let gradient = j.transpose() * &r;
        let mut improved = false;
        for _ in 0..30 {
            let mut damped = jt_j.clone();
            for i in 0..unknowns {
                damped[(i, i)] += lambda * jt_j[(i, i)].max(1e-30);
            }
            let Some(step) = damped.lu().solve(&(-&gradient)) else {
                lambda *= 10.0;
                continue;
            };
            let candidate = &z + &step;
            if candidate.iter().any(|x| !x.is_finite() || x.abs() > 30.0) {
                lambda *= 10.0;
                continue;
            }
            let (r_candidate, log_candidate) = match evaluate(&candidate) {
                Ok(r) if r.0.iter().all(|x| x.is_finite()) => r,
                _ => {
                    lambda *= 10.0;
                    continue;
                }
            };
            if cost(&r_candidate) < cost(&r) {
                let decrease = (cost(&r) - cost(&r_candidate)) / cost(&r).max(1e-300);
                let step_size = step.amax();
                z = candidate;
                r = r_candidate;
                log_sum = log_candidate;
                lambda = (lambda / 10.0).max(1e-12);
                improved = decrease > 1e-14 && step_size > 1e-10;
                break;
            }
            lambda *= 10.0;
        }
        j = jacobian(&z, &r)?;
        if !improved {
            break;
        }
    }
    Ok((z, j, r, log_sum, iterations))
}

impl Identification {
    /// The position the identified model predicts for a trial from rest with this
    /// stimulation (the patient's repeating effort as fitted included; a trial of the
    /// same length as the fitted one, for the effort's harmonic).
    pub fn predict(&self, step: f64, stimulation: &[f64]) -> Result<Vec<f64>, String> {
        let coefficients: Vec<f64> = self.effort.iter().map(|e| e.value).collect();
        let torque = effort_profile(&coefficients, self.samples);
        let torque: Vec<f64> = (0..stimulation.len())
            .map(|k| torque.get(k).copied().unwrap_or(0.0))
            .collect();
        self.patient.simulate_with_torque(
            step,
            stimulation,
            if coefficients.is_empty() {
                &[]
            } else {
                &torque
            },
        )
    }
}

/// fit % of `simulated` against `measured` (as MATLAB's `compare`).
pub fn fit_percent(measured: &[f64], simulated: &[f64]) -> f64 {
    let mean = measured.iter().sum::<f64>() / measured.len() as f64;
    let error: f64 = measured
        .iter()
        .zip(simulated)
        .map(|(y, s)| (y - s).powi(2))
        .sum();
    let spread: f64 = measured.iter().map(|y| (y - mean).powi(2)).sum();
    100.0 * (1.0 - (error / spread).sqrt())
}

/// The Ljung-Box statistic of `residuals` over `lags` lags and its p-value.
pub fn ljung_box(residuals: &[f64], lags: usize) -> Whiteness {
    let n = residuals.len();
    let mean = residuals.iter().sum::<f64>() / n as f64;
    let centred: Vec<f64> = residuals.iter().map(|r| r - mean).collect();
    let variance: f64 = centred.iter().map(|r| r * r).sum();
    let mut statistic = 0.0;
    for k in 1..=lags {
        let c: f64 = (k..n).map(|i| centred[i] * centred[i - k]).sum();
        let rho = if variance > 0.0 { c / variance } else { 0.0 };
        statistic += rho * rho / (n - k) as f64;
    }
    statistic *= n as f64 * (n as f64 + 2.0);
    let p_value = ChiSquared::new(lags as f64)
        .map(|d| d.sf(statistic))
        .unwrap_or(f64::NAN);
    Whiteness {
        lags,
        statistic,
        p_value,
        white: p_value >= 0.05,
    }
}

/// One fit: the point, the Jacobian and the residuals there, the iterations, the
/// concentrated negative log-likelihood, and the random torque's model (None: the
/// output-error fit).
type Fitted = (
    DVector<f64>,
    DMatrix<f64>,
    DVector<f64>,
    usize,
    f64,
    Option<Disturbance>,
);

/// Identify the linear patient from one trial, starting the search at `start` (the
/// controller's nominal model) and, should that fit poorly, from a few spread starts;
/// the random torque's model is the one of the settings' grid with the largest
/// likelihood.
pub fn identify(
    data: &TrialData,
    start: LinearPatient,
    settings: &Settings,
) -> Result<Identification, String> {
    check_data(data)?;
    if ![0, 1, 3].contains(&settings.effort_terms) {
        return Err(format!(
            "effort_terms = {}: the effort's model has 0, 1 or 3 terms",
            settings.effort_terms
        ));
    }
    let n = data.stimulation.len();
    let terms = settings.effort_terms;
    let pack = |patient: &LinearPatient, coefficients: &[f64]| {
        DVector::from_iterator(
            PARAMETERS + terms,
            patient
                .as_array()
                .iter()
                .map(|x| x.ln())
                .chain(coefficients.iter().copied()),
        )
    };
    let zeros = vec![0.0; terms];
    let models: Vec<Disturbance> = settings
        .disturbance_ratios
        .iter()
        .flat_map(|ratio| {
            let bandwidths: &[f64] = if *ratio == 0.0 {
                &[1.0]
            } else {
                settings.disturbance_bandwidths
            };
            bandwidths.iter().map(move |bandwidth| Disturbance {
                ratio: *ratio,
                bandwidth: *bandwidth,
            })
        })
        .collect();
    if models.is_empty() {
        return Err("the settings give no random torque's model".into());
    }
    // the output-error fit first (from the nominal model and spread starts); then, from
    // it, each random torque's model of the grid with the parameters alone; then, from
    // the most likely, the parameters and the noise model together by the likelihood.
    // Returns the point [z, ln ratio, ln bandwidth] (no noise model: the output-error
    // fit alone, when the likelihood prefers it), the Jacobian, the residuals, the
    // iterations and the concentrated negative log-likelihood.
    let output_error = Disturbance {
        ratio: 0.0,
        bandwidth: 1.0,
    };
    let fit_count =
        |count: usize, from: Option<&DVector<f64>>, noise_model: bool| -> Result<Fitted, String> {
            let simulated_error = |z: &DVector<f64>| residuals(z, data, count, output_error);
            let seed = match from {
                Some(z) => z.clone(),
                None => {
                    // the output-error cost has local minima across J, wn and zeta: the
                    // search starts from the nominal model and from 8 starts around it, and
                    // keeps the best
                    let mut best = fit(pack(&start, &zeros), &simulated_error, settings)?;
                    for inertia in [0.7, 1.4] {
                        for frequency in [0.7, 1.4] {
                            for damping_ratio in [0.6, 1.5] {
                                let other = LinearPatient {
                                    inertia: start.inertia * inertia,
                                    natural_frequency: start.natural_frequency * frequency,
                                    damping_ratio: start.damping_ratio * damping_ratio,
                                    ..start
                                };
                                if let Ok(candidate) =
                                    fit(pack(&other, &zeros), &simulated_error, settings)
                                {
                                    if candidate.2.norm_squared() < best.2.norm_squared() {
                                        best = candidate;
                                    }
                                }
                            }
                        }
                    }
                    // of the equivalent patients (an overdamped muscle's poles and the arm's
                    // can swap), the one nearest the nominal model
                    let (found, effort) = unpack(&best.0);
                    let nearest = found
                        .equivalents()
                        .into_iter()
                        .min_by(|a, b| a.log_distance(&start).total_cmp(&b.log_distance(&start)))
                        .unwrap_or(found);
                    pack(&nearest, &effort)
                }
            };
            let (z, j, r, log_sum, iterations) = fit(seed.clone(), &simulated_error, settings)?;
            let best: Fitted = (z, j, r.clone(), iterations, likelihood(&r, log_sum), None);
            if !noise_model {
                return Ok(best);
            }
            fit_noise_model(best, &models, data, count, settings)
        };
    // validation: the output-error fit of the first share, simulated over the whole
    // trial, compared on the rest
    let estimation =
        ((n as f64 * settings.estimation_share).round() as usize).clamp(PARAMETERS + terms + 3, n);
    let partial = fit_count(estimation, None, false).map_err(|e| {
        format!("the fit left the range of patients the plant's model can hold ({e})")
    })?;
    let predicted = {
        let (patient, coefficients) = unpack(&partial.0.rows(0, PARAMETERS + terms).into_owned());
        patient.simulate_with_torque(
            data.step,
            &data.stimulation,
            &effort_profile(&coefficients, n),
        )?
    };
    let validation_fit_percent = if estimation < n {
        fit_percent(
            &data.position[estimation + 1..],
            &predicted[estimation + 1..],
        )
    } else {
        f64::NAN
    };
    // the estimate: all of the trial, the noise model's likelihood included
    let leaves =
        |e: String| format!("the fit left the range of patients the plant's model can hold ({e})");
    let (v, jacobian, residual, iterations, _, disturbance) =
        fit_count(n, None, true).map_err(leaves)?;
    let (patient, coefficients) = unpack(&v.rows(0, PARAMETERS + terms).into_owned());
    let unknowns = v.len();
    let freedom = n - unknowns;
    // the scale of the residuals (for the noise model's fit, times the geometric mean of
    // sqrt(s_k)); the covariance of every unknown, the noise model's included
    let variance = residual.norm_squared() / freedom as f64;
    let information = jacobian.transpose() * &jacobian;
    // a noise model that went to a limit (no random torque left, a corner frequency far
    // outside the data's band) carries no information: the parameters' covariance is
    // then the one with the noise model held where it is
    let covariance = match information.clone().try_inverse() {
        Some(inverse) if inverse.iter().all(|x| x.is_finite()) => inverse * variance,
        _ => {
            let parameters = jacobian.columns(0, PARAMETERS + terms).into_owned();
            let block = (parameters.transpose() * &parameters)
                .try_inverse()
                .ok_or_else(|| "the parameters cannot be told apart from this trial: the fit's information matrix is singular".to_string())?;
            let mut full = DMatrix::zeros(unknowns, unknowns);
            full.view_mut((0, 0), (PARAMETERS + terms, PARAMETERS + terms))
                .copy_from(&(block * variance));
            full
        }
    };
    // the measurement noise's standard deviation and the normalised innovations
    let disturbance = disturbance.unwrap_or(output_error);
    let (innovations, _) = residuals(
        &v.rows(0, PARAMETERS + terms).into_owned(),
        data,
        n,
        disturbance,
    )?;
    let values = patient.as_array();
    let (estimates, effort) = intervals(
        &values,
        &PARAMETER_NAMES,
        &values,
        &coefficients,
        &covariance,
        freedom,
        Some("the trial does"),
    )?;
    let simulated = patient.simulate_with_torque(
        data.step,
        &data.stimulation,
        &effort_profile(&coefficients, n),
    )?;
    let lags = settings.whiteness_lags.min(n / 4).max(1);
    let noise_sd = (innovations.norm_squared() / freedom as f64).sqrt();
    Ok(Identification {
        patient,
        estimates,
        effort,
        disturbance_torque: disturbance.ratio * noise_sd,
        disturbance_bandwidth: disturbance.bandwidth,
        random_torque_floor: settings.random_torque_floor,
        random_torque_floor_bandwidth: settings.random_torque_floor_bandwidth,
        samples: n,
        residual_sd: noise_sd,
        fit_percent: fit_percent(&data.position[1..], &simulated[1..]),
        validation_fit_percent,
        whiteness: ljung_box(innovations.as_slice(), lags),
        iterations,
    })
}

/// Where [`refine`] starts: an earlier fit's patient, effort and noise model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FitStart {
    pub patient: LinearPatient,
    /// the effort's coefficients ([`EFFORT_NAMES`])
    pub effort: Vec<f64>,
    pub disturbance_torque: f64,
    pub disturbance_bandwidth: f64,
    pub residual_sd: f64,
    pub random_torque_floor: f64,
    pub random_torque_floor_bandwidth: f64,
}

impl FitStart {
    /// A start without an earlier fit: `patient` (the nominal model), no effort, and
    /// the noise model of `settings`' floor: the random torque at its floor against a
    /// measurement noise of `position_noise` (m, standard deviation).
    pub fn nominal(patient: LinearPatient, settings: &Settings, position_noise: f64) -> FitStart {
        FitStart {
            patient,
            effort: vec![0.0; settings.effort_terms],
            disturbance_torque: settings.random_torque_floor,
            disturbance_bandwidth: settings.random_torque_floor_bandwidth,
            residual_sd: position_noise,
            random_torque_floor: settings.random_torque_floor,
            random_torque_floor_bandwidth: settings.random_torque_floor_bandwidth,
        }
    }
}

impl From<&Identification> for FitStart {
    fn from(id: &Identification) -> FitStart {
        FitStart {
            patient: id.patient,
            effort: id.effort.iter().map(|e| e.value).collect(),
            disturbance_torque: id.disturbance_torque,
            disturbance_bandwidth: id.disturbance_bandwidth,
            residual_sd: id.residual_sd,
            random_torque_floor: id.random_torque_floor,
            random_torque_floor_bandwidth: id.random_torque_floor_bandwidth,
        }
    }
}

/// The patient fitted again from several trials at once (each from rest, each with its
/// own random torque; the patient's repeating effort the same in all), starting at an
/// earlier identification and holding its noise model: the parameters and the effort's
/// coefficients by Levenberg-Marquardt on the stacked one-step prediction errors of
/// every trial's own Kalman filter. The intervals are the Gauss-Newton covariance of the
/// stacked fit (more data, narrower intervals); refused, as [`identify`] refuses, when
/// an interval is wider than its value. The validation fit % is the last trial's as the
/// fit of the trials before it predicts it (NaN with one trial).
pub fn refine(
    trials: &[TrialData],
    previous: &FitStart,
    settings: &Settings,
) -> Result<Identification, String> {
    let Some(last) = trials.last() else {
        return Err("no trial to fit".into());
    };
    for (i, data) in trials.iter().enumerate() {
        check_data(data).map_err(|e| format!("trial {i} of the fit: {e}"))?;
        let first = &trials[0];
        if data.stimulation.len() != first.stimulation.len() || data.step != first.step {
            return Err(format!(
                "trial {i} of the fit has {} steps of {} s, the first {} of {} s: the trials must be alike",
                data.stimulation.len(),
                data.step,
                first.stimulation.len(),
                first.step
            ));
        }
    }
    let n = last.stimulation.len();
    let terms = previous.effort.len();
    let disturbance = Disturbance {
        ratio: if previous.residual_sd > 0.0 {
            previous.disturbance_torque / previous.residual_sd
        } else {
            0.0
        },
        bandwidth: previous.disturbance_bandwidth,
    };
    let stacked = |z: &DVector<f64>, trials: &[TrialData]| -> Result<(DVector<f64>, f64), String> {
        let mut out = DVector::zeros(n * trials.len());
        let mut log_sum = 0.0;
        for (i, data) in trials.iter().enumerate() {
            let (r, l) = residuals(z, data, n, disturbance)?;
            out.rows_mut(i * n, n).copy_from(&r);
            log_sum += l;
        }
        Ok((out, log_sum))
    };
    let start = DVector::from_iterator(
        PARAMETERS + terms,
        previous
            .patient
            .as_array()
            .iter()
            .map(|x| x.ln())
            .chain(previous.effort.iter().copied()),
    );
    let leaves =
        |e: String| format!("the fit left the range of patients the plant's model can hold ({e})");
    // the prior's rows: (ln x - ln centre) / log_sd in the units of the innovations
    // (the measurement noise's standard deviation, the previous fit's)
    let with_prior =
        |z: &DVector<f64>, trials: &[TrialData]| -> Result<(DVector<f64>, f64), String> {
            let (r, l) = stacked(z, trials)?;
            let Some(prior) = settings.prior else {
                return Ok((r, l));
            };
            let scale = previous.residual_sd / prior.log_sd;
            let centre = prior.centre.as_array();
            let rows = r.len();
            let mut out = r.resize_vertically(rows + PARAMETERS, 0.0);
            for i in 0..PARAMETERS {
                out[rows + i] = (z[i] - centre[i].ln()) * scale;
            }
            Ok((out, l))
        };
    let evaluate = |z: &DVector<f64>| with_prior(z, trials);
    let (z, jacobian, residual, _, iterations) =
        fit(start.clone(), &evaluate, settings).map_err(leaves)?;
    let validation_fit_percent = if trials.len() > 1 {
        let earlier = &trials[..trials.len() - 1];
        let evaluate = |z: &DVector<f64>| with_prior(z, earlier);
        let (w, ..) = fit(start, &evaluate, settings).map_err(leaves)?;
        let (patient, coefficients) = unpack(&w);
        let predicted = patient.simulate_with_torque(
            last.step,
            &last.stimulation,
            &effort_profile(&coefficients, n),
        )?;
        fit_percent(&last.position[1..], &predicted[1..])
    } else {
        f64::NAN
    };
    let (patient, coefficients) = unpack(&z);
    let unknowns = z.len();
    let total = residual.len();
    let freedom = total - unknowns;
    let variance = residual.norm_squared() / freedom as f64;
    let covariance = (jacobian.transpose() * &jacobian)
        .try_inverse()
        .filter(|c| c.iter().all(|x| x.is_finite()))
        .ok_or_else(|| {
            "the parameters cannot be told apart from these trials: the fit's information matrix is singular"
                .to_string()
        })?
        * variance;
    let values = patient.as_array();
    let (estimates, effort) = intervals(
        &values,
        &PARAMETER_NAMES,
        &values,
        &coefficients,
        &covariance,
        freedom,
        (!settings.keep_undetermined).then_some("the trials do"),
    )?;
    let (innovations, _) = stacked(&z, trials)?;
    let noise_sd = (innovations.norm_squared() / freedom as f64).sqrt();
    let simulated = patient.simulate_with_torque(
        last.step,
        &last.stimulation,
        &effort_profile(&coefficients, n),
    )?;
    let lags = settings.whiteness_lags.min(total / 4).max(1);
    Ok(Identification {
        patient,
        estimates,
        effort,
        disturbance_torque: disturbance.ratio * noise_sd,
        disturbance_bandwidth: disturbance.bandwidth,
        random_torque_floor: previous.random_torque_floor,
        random_torque_floor_bandwidth: previous.random_torque_floor_bandwidth,
        samples: n,
        residual_sd: noise_sd,
        fit_percent: fit_percent(&last.position[1..], &simulated[1..]),
        validation_fit_percent,
        whiteness: ljung_box(innovations.as_slice(), lags),
        iterations,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A trial from rest of a patient under a multisine stimulation (0.5 to 16 rad/s,
    /// Schroeder phases), which excites all four parameters.
    pub(super) fn trial(patient: &LinearPatient, noise: f64, seed: i32) -> TrialData {
        let step = 0.05;
        let count = 12;
        let stimulation: Vec<f64> = (0..200)
            .map(|k| {
                let t = k as f64 * step;
                1.5 + (1..=count)
                    .map(|i| {
                        let phase = -std::f64::consts::PI * (i * (i - 1)) as f64 / count as f64;
                        0.25 * (0.5 * (32.0f64).powf((i - 1) as f64 / (count - 1) as f64) * t
                            + phase)
                            .sin()
                    })
                    .sum::<f64>()
            })
            .collect();
        let mut position = patient.simulate(step, &stimulation).unwrap();
        let mut generator = crate::patient::PatientState::new(seed);
        for p in position.iter_mut().skip(1) {
            *p += noise * generator.gaussian();
        }
        TrialData {
            step,
            stimulation,
            position,
        }
    }

    pub(super) fn nominal() -> LinearPatient {
        LinearPatient::from_models(&ArmRobotParameters::default(), &MuscleParameters::default())
    }

    #[test]
    fn refining_on_several_trials_recovers_the_patient_and_narrows_the_intervals() {
        let truth = LinearPatient {
            inertia: 0.55,
            damping: 4.1,
            natural_frequency: 3.9,
            damping_ratio: 0.7,
        };
        // noise-free: from the nominal model's identification of another patient, two
        // trials give the truth back
        let first = identify(
            &trial(&nominal(), 0.001, 3),
            nominal(),
            &Settings::default(),
        )
        .unwrap();
        let trials = [trial(&truth, 0.0, 1), trial(&truth, 0.0, 2)];
        let refined = refine(&trials, &(&first).into(), &Settings::default()).unwrap();
        for (got, want) in refined.patient.as_array().iter().zip(truth.as_array()) {
            assert!((got / want - 1.0).abs() < 1e-6, "{got} vs {want}");
        }
        assert!(refined.validation_fit_percent > 99.99);
        // noisy: three trials' intervals are narrower than one's, by about sqrt(3)
        let noisy: Vec<TrialData> = (0..3).map(|i| trial(&truth, 0.0005, 10 + i)).collect();
        let one = identify(&noisy[0], nominal(), &Settings::default()).unwrap();
        let three = refine(&noisy, &(&one).into(), &Settings::default()).unwrap();
        for (a, b) in one.estimates.iter().zip(&three.estimates) {
            let ratio = a.standard_error / b.standard_error;
            assert!((1.3..2.5).contains(&ratio), "{}: {ratio}", a.name);
        }
        // trials of different lengths are refused, naming the trial
        let mut short = trial(&truth, 0.0, 1);
        short.stimulation.truncate(100);
        short.position.truncate(101);
        let error = refine(
            &[trials[0].clone(), short],
            &(&first).into(),
            &Settings::default(),
        )
        .unwrap_err();
        assert!(error.contains("trial 1"), "{error}");
    }

    #[test]
    fn a_noise_free_patient_is_recovered_to_one_part_in_a_million() {
        let truth = LinearPatient {
            inertia: 0.78,
            damping: 3.4,
            natural_frequency: 3.6,
            damping_ratio: 0.62,
        };
        let identified = identify(&trial(&truth, 0.0, 1), nominal(), &Settings::default()).unwrap();
        for (got, want) in identified.patient.as_array().iter().zip(truth.as_array()) {
            assert!((got / want - 1.0).abs() < 1e-6, "{got} vs {want}");
        }
        assert!(identified.validation_fit_percent > 99.99);
    }

    #[test]
    fn a_patients_repeating_effort_is_fitted_with_the_parameters() {
        let truth = LinearPatient {
            inertia: 0.62,
            damping: 4.4,
            natural_frequency: 3.1,
            damping_ratio: 0.8,
        };
        let mut data = trial(&truth, 0.0, 1);
        // the virtual patient's effort, -0.04 sin^2(pi s / T) over the trial
        let n = data.stimulation.len();
        let effort: Vec<f64> = (0..n)
            .map(|k| -0.04 * (std::f64::consts::PI * k as f64 / n as f64).sin().powi(2))
            .collect();
        data.position = truth
            .simulate_with_torque(data.step, &data.stimulation, &effort)
            .unwrap();
        let identified = identify(&data, nominal(), &Settings::default()).unwrap();
        for (got, want) in identified.patient.as_array().iter().zip(truth.as_array()) {
            assert!((got / want - 1.0).abs() < 1e-6, "{got} vs {want}");
        }
        // -0.04 sin^2 = -0.02 + 0.02 cos
        assert!((identified.effort[0].value + 0.02).abs() < 1e-7);
        assert!((identified.effort[1].value - 0.02).abs() < 1e-7);
        assert!(identified.effort[2].value.abs() < 1e-7);
        // without the effort's model the same data gives another patient
        let blind = identify(
            &data,
            nominal(),
            &Settings {
                effort_terms: 0,
                ..Settings::default()
            },
        );
        assert!(blind.map_or(true, |b| (b.patient.damping / 4.4 - 1.0).abs() > 1e-3));
    }

    #[test]
    fn intervals_cover_the_truth_about_95_times_in_100() {
        let truth = LinearPatient {
            inertia: 0.45,
            damping: 7.0,
            natural_frequency: 2.2,
            damping_ratio: 1.3,
        };
        let mut inside = [0usize; PARAMETERS];
        let runs = 100;
        let mut white = 0;
        // the data has no effort of the patient's: the model without one
        let settings = Settings {
            effort_terms: 0,
            ..Settings::default()
        };
        for seed in 0..runs {
            let identified = identify(&trial(&truth, 0.0005, seed), nominal(), &settings).unwrap();
            for (i, e) in identified.estimates.iter().enumerate() {
                if e.low <= truth.as_array()[i] && truth.as_array()[i] <= e.high {
                    inside[i] += 1;
                }
            }
            white += identified.whiteness.white as usize;
        }
        // 95 of 100 with a binomial standard error of 2.2: within 88 and 100
        for (i, count) in inside.iter().enumerate() {
            assert!(*count >= 88, "{}: {count} of {runs}", PARAMETER_NAMES[i]);
        }
        // white noise passes the 5 % whiteness test about 95 times in 100
        assert!(white >= 85, "{white}");
    }

    #[test]
    fn data_that_cannot_identify_is_refused_with_the_reason() {
        let truth = nominal();
        let good = trial(&truth, 0.0, 1);
        let settings = Settings::default();
        let short = TrialData {
            step: 0.05,
            stimulation: good.stimulation[..20].to_vec(),
            position: good.position[..21].to_vec(),
        };
        assert!(
            identify(&short, truth, &settings)
                .unwrap_err()
                .contains("too short")
        );
        let constant = TrialData {
            stimulation: vec![1.0; 200],
            ..good.clone()
        };
        assert!(
            identify(&constant, truth, &settings)
                .unwrap_err()
                .contains("constant")
        );
        let mut saturated = good.clone();
        for (k, w) in saturated.stimulation.iter_mut().enumerate() {
            *w = if k == 7 {
                0.5
            } else if k % 2 == 0 {
                0.0
            } else {
                3.0
            };
        }
        assert!(
            identify(&saturated, truth, &settings)
                .unwrap_err()
                .contains("saturated")
        );
        let mut broken = good.clone();
        broken.position[50] = f64::NAN;
        assert!(
            identify(&broken, truth, &settings)
                .unwrap_err()
                .contains("non-finite")
        );
        // noise a hundred times the motion: no parameter is determined
        let drowned = trial(&truth, 30.0, 3);
        let message = identify(&drowned, truth, &settings).unwrap_err();
        assert!(
            message.contains("wider than the value") || message.contains("cannot be told apart"),
            "{message}"
        );
    }

    #[test]
    fn an_overdamped_muscle_has_three_equivalent_patients() {
        // the paper's zeta = 1 and one above: the three assignments of the real poles
        // give the same position for the same stimulation (to rounding), and K_B2
        // stays, since K_B2 = (arm pole) J with J scaled as the gain wn^2 / J requires
        for zeta in [1.0, 1.3] {
            let patient = LinearPatient {
                damping_ratio: zeta,
                ..nominal()
            };
            let equivalents = patient.equivalents();
            assert_eq!(equivalents.len(), 3);
            assert_eq!(equivalents[0], patient);
            let data = trial(&patient, 0.0, 1);
            let reference = patient.simulate(data.step, &data.stimulation).unwrap();
            let largest = reference.iter().fold(0.0f64, |m, p| m.max(p.abs()));
            for other in &equivalents[1..] {
                assert!(other.log_distance(&patient) > 0.1, "{other:?}");
                let positions = other.simulate(data.step, &data.stimulation).unwrap();
                let worst = positions
                    .iter()
                    .zip(&reference)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
                assert!(worst < 1e-9 * largest, "{other:?}: {worst:e}");
            }
        }
        // an underdamped muscle's complex pair cannot be an arm's pole
        let underdamped = LinearPatient {
            damping_ratio: 0.7,
            ..nominal()
        };
        assert_eq!(underdamped.equivalents(), vec![underdamped]);
    }

    #[test]
    fn the_ljung_box_test_tells_white_from_coloured() {
        let mut generator = crate::patient::PatientState::new(5);
        let white: Vec<f64> = (0..500).map(|_| generator.gaussian()).collect();
        assert!(ljung_box(&white, 20).white);
        let mut coloured = vec![0.0];
        for w in &white {
            let last = *coloured.last().unwrap();
            coloured.push(0.8 * last + w);
        }
        let test = ljung_box(&coloured, 20);
        assert!(!test.white && test.p_value < 1e-6, "{test:?}");
    }

    /// A multisine trial of `truth` with a Gauss-Markov random torque (0.005 N.m
    /// standard deviation, 1 Hz, ZOH over each step as the plant holds it) and 0.5 mm
    /// position noise, the torque and the noise from `seed`.
    fn trial_with_random_torque(truth: &LinearPatient, seed: i32) -> TrialData {
        let mut data = trial(truth, 0.0, seed);
        let n = data.stimulation.len();
        let mut generator = crate::patient::PatientState::new(seed + 1000);
        let phi = (-std::f64::consts::TAU * 1.0 * data.step).exp();
        let mut d = 0.005 * generator.gaussian();
        let torque: Vec<f64> = (0..n)
            .map(|_| {
                let held = d;
                d = phi * d + 0.005 * (1.0 - phi * phi).sqrt() * generator.gaussian();
                held
            })
            .collect();
        data.position = truth
            .simulate_with_torque(data.step, &data.stimulation, &torque)
            .unwrap();
        for p in data.position.iter_mut().skip(1) {
            *p += 0.0005 * generator.gaussian();
        }
        data
    }

    #[test]
    fn intervals_cover_the_truth_under_a_random_torque() {
        let truth = LinearPatient {
            inertia: 0.6,
            damping: 4.0,
            natural_frequency: 3.0,
            damping_ratio: 0.8,
        };
        let runs = 100;
        let coverage = |settings: &Settings| {
            let mut inside = [0usize; PARAMETERS];
            for seed in 0..runs {
                let data = trial_with_random_torque(&truth, seed);
                if let Ok(identified) = identify(&data, nominal(), settings) {
                    for (i, e) in identified.estimates.iter().enumerate() {
                        let t = truth.as_array()[i];
                        inside[i] += (e.low <= t && t <= e.high) as usize;
                    }
                }
            }
            inside
        };
        let settings = Settings {
            effort_terms: 0,
            ..Settings::default()
        };
        // with the floor at the random torque's size: within 88 and 100 of 100 (95 with
        // a binomial standard error of 2.2)
        let floored = coverage(&settings);
        for (i, count) in floored.iter().enumerate() {
            assert!(*count >= 88, "{}: {count} of {runs}", PARAMETER_NAMES[i]);
        }
        // without it, the likelihood often takes the random torque's drift for the
        // parameters, and the intervals cover less
        let free = coverage(&Settings {
            random_torque_floor: 0.0,
            ..settings
        });
        assert!(
            free.iter().sum::<usize>() < floored.iter().sum::<usize>(),
            "{free:?} against {floored:?}"
        );
        println!("coverage with the floor {floored:?}, without {free:?}");
    }
}
