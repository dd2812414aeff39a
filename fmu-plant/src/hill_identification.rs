//! The whole muscle's patient from one trial: the Hill-type model of eq 5 (the
//! recruitment curve H_irc of eq 5.2, the activation dynamics H_lad of eq 5.3, the
//! force-velocity factor F_ma of eq 5.4) in series with the arm-robot of eq 4, integrated
//! by the plant's own [`hill_step`], fitted to the measured position from the pulse
//! width the muscle received.
//!
//! Unknowns: the total inertia J, K_B2, wn, zeta, and the recruitment curve's a2 and a3;
//! with them the patient's own repeating torque (as the linear fit has it) and, above a
//! stated floor, a Gauss-Markov random torque. The curve's asymptote a1 is held at the
//! default: with F_mp = 0 (eq 5.5's passive torque off, the default) every torque at the
//! arm (the muscle's a1 f(u), the patient's effort, the random torque) and J, K_B2 can
//! be scaled together without changing the position, so one trial determines J / a1,
//! K_B2 / a1, wn, zeta, a2 and a3, not a1 itself. The fit reports the patient whose a1 is
//! the default: [`HillPatient::with_default_a1`] maps any patient to it. That patient
//! moves exactly as the true one under every stimulation, which is all a controller needs
//! (its linearisation and lifted model use these parameters, with the default a1).
//!
//! The prediction errors: an output-error fit first (from the paper's model and 8 starts
//! around it); then, with the random torque held at the floor
//! ([`Settings::random_torque_floor`], its ratio to the measurement noise set from the
//! estimate, twice), an extended Kalman filter over [z, z', position, velocity, random
//! torque], its transition the Jacobian of `hill_step` by forward differences. The
//! uncertainty, refusals, validation and whiteness test are the linear fit's.

use crate::arm_robot::ArmRobotParameters;
use crate::hill::DEFAULT_A1;
use crate::identification::{
    Estimate, LinearPatient, MIN_SAMPLES, Settings, TrialData, Whiteness, check_data,
    effort_profile, fit, fit_percent, intervals, kalman_step, likelihood, ljung_box,
};
use crate::muscle::MuscleParameters;
use crate::plant::{POSITION, hill_step};
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

/// The fitted parameters of the whole muscle, in the order of [`HILL_PARAMETER_NAMES`].
pub const HILL_PARAMETERS: usize = 6;
pub const HILL_PARAMETER_NAMES: [&str; HILL_PARAMETERS] =
    ["inertia", "K_B2", "wn", "zeta", "a2", "a3"];

/// The whole muscle's patient: the four linear parameters and the recruitment curve's
/// a2 and a3 (a1 the default, [`DEFAULT_A1`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct HillPatient {
    pub linear: LinearPatient,
    pub a2: f64,
    pub a3: f64,
}

impl HillPatient {
    /// The defaults: the paper's patient with the default recruitment curve.
    pub fn nominal() -> Self {
        let muscle = MuscleParameters::default();
        HillPatient {
            linear: LinearPatient::from_models(&ArmRobotParameters::default(), &muscle),
            a2: muscle.hill.a2,
            a3: muscle.hill.a3,
        }
    }

    /// The patient with the default a1 that moves exactly as `linear` with the curve
    /// (a1, a2, a3): J and K_B2 scaled by DEFAULT_A1 / a1 (and so would be the patient's
    /// own torques).
    pub fn with_default_a1(linear: LinearPatient, a1: f64, a2: f64, a3: f64) -> Self {
        let c = DEFAULT_A1 / a1;
        HillPatient {
            linear: LinearPatient {
                inertia: linear.inertia * c,
                damping: linear.damping * c,
                ..linear
            },
            a2,
            a3,
        }
    }

    pub fn as_array(&self) -> [f64; HILL_PARAMETERS] {
        let l = self.linear.as_array();
        [l[0], l[1], l[2], l[3], self.a2, self.a3]
    }

    /// The plant's parameters for this patient, the anthropometry (b_a3) the default's.
    pub fn models(&self) -> (ArmRobotParameters, MuscleParameters) {
        let (arm_robot, mut muscle) = self
            .linear
            .models(&ArmRobotParameters::default(), &MuscleParameters::default());
        muscle.hill.a1 = DEFAULT_A1;
        muscle.hill.a2 = self.a2;
        muscle.hill.a3 = self.a3;
        (arm_robot, muscle)
    }

    /// The position at every point of a trial from rest, the pulse width `stimulation[k]`
    /// and the patient's torque `torque[k]` (none when empty) held over step k, by the
    /// plant's own integration of the whole muscle (no fatigue).
    pub fn simulate_with_torque(
        &self,
        step: f64,
        stimulation: &[f64],
        torque: &[f64],
    ) -> Result<Vec<f64>, String> {
        let (arm_robot, muscle) = self.models();
        let mut x = [0.0; 4];
        let mut out = Vec::with_capacity(stimulation.len() + 1);
        out.push(0.0);
        for (k, w) in stimulation.iter().enumerate() {
            let tau = torque.get(k).copied().unwrap_or(0.0);
            x = hill_step(&arm_robot, &muscle, x, *w, |_| 1.0, tau, step);
            if !x.iter().all(|v| v.is_finite()) {
                return Err(format!(
                    "the whole muscle's state is not finite (at step {k})"
                ));
            }
            out.push(x[POSITION]);
        }
        Ok(out)
    }
}

/// What one trial tells about the whole muscle's patient.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct HillIdentification {
    pub patient: HillPatient,
    /// a1 as held (N.m): the default
    pub a1: f64,
    pub estimates: Vec<Estimate>,
    pub effort: Vec<Estimate>,
    /// the random torque held at the floor (N.m, Hz; 0: the output-error fit)
    pub disturbance_torque: f64,
    pub disturbance_bandwidth: f64,
    pub random_torque_floor: f64,
    pub random_torque_floor_bandwidth: f64,
    pub samples: usize,
    pub residual_sd: f64,
    pub fit_percent: f64,
    pub validation_fit_percent: f64,
    pub whiteness: Whiteness,
    pub iterations: usize,
}

impl HillIdentification {
    /// The position the identified patient gives for a trial from rest with this pulse
    /// width (its repeating effort as fitted, over a trial as long as the fitted one).
    pub fn predict(&self, step: f64, stimulation: &[f64]) -> Result<Vec<f64>, String> {
        let coefficients: Vec<f64> = self.effort.iter().map(|e| e.value).collect();
        let torque = effort_profile(&coefficients, self.samples);
        self.patient
            .simulate_with_torque(step, stimulation, &torque)
    }
}

/// z: the logarithms of J, K_B2, wn, zeta, a2 and a3 + 1 (a3 > -1), then the effort.
fn pack(patient: &HillPatient, effort: &[f64]) -> DVector<f64> {
    let l = patient.linear.as_array();
    DVector::from_iterator(
        HILL_PARAMETERS + effort.len(),
        [
            l[0].ln(),
            l[1].ln(),
            l[2].ln(),
            l[3].ln(),
            patient.a2.ln(),
            (patient.a3 + 1.0).ln(),
        ]
        .into_iter()
        .chain(effort.iter().copied()),
    )
}

fn unpack(z: &DVector<f64>) -> (HillPatient, Vec<f64>) {
    (
        HillPatient {
            linear: LinearPatient::from_array([z[0].exp(), z[1].exp(), z[2].exp(), z[3].exp()]),
            a2: z[4].exp(),
            a3: z[5].exp() - 1.0,
        },
        z.iter().skip(HILL_PARAMETERS).copied().collect(),
    )
}

/// The random torque's model: its stationary standard deviation as a ratio to the
/// measurement noise's, and its corner frequency (Hz).
#[derive(Clone, Copy, Debug)]
struct RandomTorque {
    ratio: f64,
    bandwidth: f64,
}

/// Normalised one-step prediction errors on points 1..=n and the sum of ln s_k: the
/// output error when `random_torque` is None, else the extended Kalman filter's.
fn residuals(
    z: &DVector<f64>,
    data: &TrialData,
    n: usize,
    random_torque: Option<RandomTorque>,
) -> Result<(DVector<f64>, f64), String> {
    let (patient, coefficients) = unpack(z);
    let torque = effort_profile(&coefficients, data.stimulation.len());
    let Some(model) = random_torque else {
        let simulated = patient.simulate_with_torque(
            data.step,
            &data.stimulation[..n],
            torque.get(..n).unwrap_or(&[]),
        )?;
        return Ok((
            DVector::from_iterator(n, (1..=n).map(|k| data.position[k] - simulated[k])),
            0.0,
        ));
    };
    let (arm_robot, muscle) = patient.models();
    let h = data.step;
    let phi = (-std::f64::consts::TAU * model.bandwidth * h).exp();
    let variance = model.ratio * model.ratio;
    let process = variance * (1.0 - phi * phi);
    let mut x = [0.0; 5];
    let mut p = [[0.0; 5]; 5];
    p[4][4] = variance;
    let mut out = DVector::zeros(n);
    let mut log_sum = 0.0;
    for k in 0..n {
        let w = data.stimulation[k];
        let tau = torque.get(k).copied().unwrap_or(0.0);
        let step = |s: [f64; 4], d: f64| hill_step(&arm_robot, &muscle, s, w, |_| 1.0, tau + d, h);
        let state = [x[0], x[1], x[2], x[3]];
        let mean = step(state, x[4]);
        // the transition's Jacobian by forward differences
        let mut f = [[0.0; 5]; 5];
        for j in 0..5 {
            let delta = 1e-7 * (1.0 + x[j].abs());
            let moved = if j < 4 {
                let mut s = state;
                s[j] += delta;
                step(s, x[4])
            } else {
                step(state, x[4] + delta)
            };
            for i in 0..4 {
                f[i][j] = (moved[i] - mean[i]) / delta;
            }
        }
        f[4][4] = phi;
        let next = [mean[0], mean[1], mean[2], mean[3], phi * x[4]];
        if !next.iter().all(|v| v.is_finite()) {
            return Err(format!(
                "the whole muscle's state is not finite (at step {k})"
            ));
        }
        let (updated, normalised, log_s) =
            kalman_step(&f, &mut p, process, next, data.position[k + 1]);
        out[k] = normalised;
        log_sum += log_s;
        x = updated;
    }
    Ok((out, log_sum))
}

/// Identify the whole muscle's patient from one trial of pulse widths (`data.stimulation`,
/// the stimulation the muscle received) and measured positions.
pub fn identify_hill(
    data: &TrialData,
    start: HillPatient,
    settings: &Settings,
) -> Result<HillIdentification, String> {
    check_data(data)?;
    if ![0, 1, 3].contains(&settings.effort_terms) {
        return Err(format!(
            "effort_terms = {}: the effort's model has 0, 1 or 3 terms",
            settings.effort_terms
        ));
    }
    let n = data.stimulation.len();
    let terms = settings.effort_terms;
    let zeros = vec![0.0; terms];
    let unknowns = HILL_PARAMETERS + terms;
    // the output-error fit of the first `count` points from the nominal patient and 8
    // starts around it, the best kept
    let output_error =
        |count: usize| -> Result<(DVector<f64>, DMatrix<f64>, DVector<f64>, usize), String> {
            let evaluate = |z: &DVector<f64>| residuals(z, data, count, None);
            let mut best: Option<(DVector<f64>, DMatrix<f64>, DVector<f64>, f64, usize)> = None;
            let mut starts = vec![start];
            for inertia in [0.7, 1.4] {
                for frequency in [0.7, 1.4] {
                    for damping_ratio in [0.6, 1.5] {
                        let mut other = start;
                        other.linear.inertia *= inertia;
                        other.linear.natural_frequency *= frequency;
                        other.linear.damping_ratio *= damping_ratio;
                        starts.push(other);
                    }
                }
            }
            let mut last_error = String::new();
            for s in &starts {
                match fit(pack(s, &zeros), &evaluate, settings) {
                    Ok(candidate) => {
                        if best
                            .as_ref()
                            .is_none_or(|b| candidate.2.norm_squared() < b.2.norm_squared())
                        {
                            best = Some(candidate);
                        }
                    }
                    Err(e) => last_error = e,
                }
            }
            let (z, j, r, _, iterations) = best.ok_or(last_error)?;
            Ok((z, j, r, iterations))
        };
    let leaves =
        |e: String| format!("the fit left the range of patients the plant's model can hold ({e})");
    // validation: the first share fitted, the rest predicted
    let estimation = ((n as f64 * settings.estimation_share).round() as usize)
        .clamp((unknowns + 3).max(MIN_SAMPLES / 2), n);
    let (partial, ..) = output_error(estimation).map_err(leaves)?;
    let predicted = {
        let (patient, coefficients) = unpack(&partial);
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
    let (mut z, mut jacobian, mut residual, mut iterations) = output_error(n).map_err(leaves)?;
    let mut model: Option<RandomTorque> = None;
    let floor = settings.random_torque_floor;
    if floor > 0.0 {
        // the random torque at its floor, its ratio to the measurement noise set from the
        // output error's standard deviation (an upper bound), then from the innovations'
        let mut noise_sd = (residual.norm_squared() / n as f64).sqrt();
        for _pass in 0..2 {
            let candidate = RandomTorque {
                ratio: (floor / noise_sd.max(1e-300)).min(1e3),
                bandwidth: settings.random_torque_floor_bandwidth,
            };
            let evaluate = |z: &DVector<f64>| residuals(z, data, n, Some(candidate));
            let (next, j, r, log_sum, count) =
                fit(z.clone(), &evaluate, settings).map_err(leaves)?;
            let _ = likelihood(&r, log_sum);
            z = next;
            jacobian = j;
            residual = r;
            iterations = count;
            model = Some(candidate);
            let previous = noise_sd;
            noise_sd = (residual.norm_squared() / n as f64).sqrt();
            if (noise_sd / previous - 1.0).abs() < 0.02 {
                break;
            }
        }
    }
    let (patient, coefficients) = unpack(&z);
    let freedom = n - unknowns;
    let variance = residual.norm_squared() / freedom as f64;
    let information = jacobian.transpose() * &jacobian;
    let covariance = information
        .try_inverse()
        .filter(|m| m.iter().all(|x| x.is_finite()))
        .ok_or_else(|| {
            "the parameters cannot be told apart from this trial: the fit's information matrix is singular"
                .to_string()
        })?
        * variance;
    let values = patient.as_array();
    // a3 is fitted as ln(a3 + 1): d a3 = (a3 + 1) d ln(a3 + 1)
    let mut scale = values;
    scale[5] = values[5] + 1.0;
    let (estimates, effort) = intervals(
        &values,
        &HILL_PARAMETER_NAMES,
        &scale,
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
    let noise_sd = (residual.norm_squared() / freedom as f64).sqrt();
    let lags = settings.whiteness_lags.min(n / 4).max(1);
    Ok(HillIdentification {
        patient,
        a1: DEFAULT_A1,
        estimates,
        effort,
        disturbance_torque: model.map_or(0.0, |m| m.ratio * noise_sd),
        disturbance_bandwidth: model.map_or(0.0, |m| m.bandwidth),
        random_torque_floor: settings.random_torque_floor,
        random_torque_floor_bandwidth: settings.random_torque_floor_bandwidth,
        samples: n,
        residual_sd: noise_sd,
        fit_percent: fit_percent(&data.position[1..], &simulated[1..]),
        validation_fit_percent,
        whiteness: ljung_box(residual.as_slice(), lags),
        iterations,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A trial from rest of the whole muscle under pulse widths 0.1-0.9 (a multisine
    /// about 0.5, 0.5 to 16 rad/s), which climbs the recruitment curve's whole bend.
    fn trial(patient: &HillPatient, noise: f64, seed: i32) -> TrialData {
        let step = 0.05;
        let count = 12;
        let stimulation: Vec<f64> = (0..200)
            .map(|k| {
                let t = k as f64 * step;
                0.5 + (1..=count)
                    .map(|i| {
                        let phase = -std::f64::consts::PI * (i * (i - 1)) as f64 / count as f64;
                        0.1 * (0.5 * (32.0f64).powf((i - 1) as f64 / (count - 1) as f64) * t
                            + phase)
                            .sin()
                    })
                    .sum::<f64>()
                    .clamp(-0.4, 0.4)
            })
            .collect();
        let mut position = patient
            .simulate_with_torque(step, &stimulation, &[])
            .unwrap();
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

    fn truth() -> HillPatient {
        HillPatient {
            linear: LinearPatient {
                inertia: 0.62,
                damping: 4.6,
                natural_frequency: 3.3,
                damping_ratio: 0.8,
            },
            a2: 3.4,
            a3: 5.1,
        }
    }

    #[test]
    fn a_noise_free_hill_patient_is_recovered_to_one_part_in_a_million() {
        let settings = Settings {
            effort_terms: 0,
            random_torque_floor: 0.0,
            ..Settings::default()
        };
        let truth = truth();
        let identified =
            identify_hill(&trial(&truth, 0.0, 1), HillPatient::nominal(), &settings).unwrap();
        for (got, want) in identified.patient.as_array().iter().zip(truth.as_array()) {
            assert!((got / want - 1.0).abs() < 1e-6, "{got} vs {want}");
        }
    }

    #[test]
    fn another_a1_is_the_same_patient_scaled_to_the_default_a1() {
        // a patient with a1 = 2.6 and its default-a1 equivalent move alike to 1e-12
        let truth = truth();
        let (mut arm_robot, mut muscle) = truth.models();
        muscle.hill.a1 = 2.6;
        arm_robot.virtual_mass = truth.linear.inertia - arm_robot.b_a3();
        let equivalent = HillPatient::with_default_a1(truth.linear, 2.6, truth.a2, truth.a3);
        let data = trial(&truth, 0.0, 1);
        let mut x = [0.0; 4];
        let along = equivalent
            .simulate_with_torque(0.05, &data.stimulation, &[])
            .unwrap();
        for (k, w) in data.stimulation.iter().enumerate() {
            x = hill_step(&arm_robot, &muscle, x, *w, |_| 1.0, 0.0, 0.05);
            assert!((x[POSITION] - along[k + 1]).abs() < 1e-12, "step {k}");
        }
    }
}
