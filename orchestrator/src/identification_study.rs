//! `fes-ilc identification-study`: how well one trial identifies a population of
//! virtual patients. Each patient runs two trials in process (the FesController and
//! FesPlant models, the FMUs' own code): the first with the design under study (PD
//! alone, or PD with the controller's multisine excitation), the second PD alone. The
//! first is identified exactly as `fes-ilc identify` does; the identified model then
//! predicts the second from its stimulation, against the true position.

use cosim::Error;
use fes_controller::closed_loop::{self, Ordering};
use fes_plant::arm_robot::ArmRobotParameters;
use fes_plant::hill_identification::{HILL_PARAMETER_NAMES, HillPatient, identify_hill};
use fes_plant::identification::{self, LinearPatient, PARAMETER_NAMES, Settings, TrialData};
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{Rng, SeedableRng};
use rayon::prelude::*;
use serde::Serialize;

/// The first trial's design.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Design {
    pub name: &'static str,
    /// identificationExcitation (RMS; 0: PD alone)
    pub excitation: f64,
    /// excitationLowestFrequency (rad/s)
    pub lowest_frequency: f64,
    /// excitationVelocityLimit (m/s)
    pub velocity_limit: f64,
    /// velocityStopLimit (m/s; 0: no stop)
    pub velocity_stop_limit: f64,
}

/// The designs compared.
pub const DESIGNS: [Design; 4] = [
    Design {
        name: "PD alone (the paper's trial 1)",
        excitation: 0.0,
        lowest_frequency: 4.0,
        velocity_limit: 0.1,
        velocity_stop_limit: 0.0,
    },
    Design {
        name: "PD + multisine, RMS 1.0, 4-16 rad/s",
        excitation: 1.0,
        lowest_frequency: 4.0,
        velocity_limit: 0.1,
        velocity_stop_limit: 0.0,
    },
    Design {
        name: "PD + multisine, RMS 2.0, 4-16 rad/s",
        excitation: 2.0,
        lowest_frequency: 4.0,
        velocity_limit: 0.1,
        velocity_stop_limit: 0.0,
    },
    Design {
        name: "PD + multisine, RMS 1.0, 4-16 rad/s, velocityStopLimit 0.15 m/s",
        excitation: 1.0,
        lowest_frequency: 4.0,
        velocity_limit: 0.1,
        velocity_stop_limit: 0.15,
    },
];

/// One virtual patient of the population.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Patient {
    pub truth: LinearPatient,
    pub effort: f64,
    pub seed: i32,
    /// the Hill muscle's recruitment (a1, a2, a3), for a Hill patient
    pub hill: Option<(f64, f64, f64)>,
}

/// The population: the total inertia uniform in 0.36-0.84 kg.m2 (through K_M2), K_B2,
/// wn and zeta uniform within +-50 % of the paper's, an effort uniform in +-0.05 N.m;
/// for Hill patients also a1, a2, a3 within +-30 % of the defaults.
pub fn population(count: usize, seed: u64, hill: bool) -> Vec<Patient> {
    let mut generator = ChaCha8Rng::seed_from_u64(seed);
    let mut uniform = |low: f64, high: f64| {
        low + (high - low) * ((generator.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    };
    let muscle = fes_plant::muscle::MuscleParameters::default();
    (0..count)
        .map(|index| {
            let truth = LinearPatient {
                inertia: uniform(0.36, 0.84),
                damping: fes_plant::arm_robot::PAPER_DAMPING * uniform(0.5, 1.5),
                natural_frequency: muscle.natural_frequency * uniform(0.5, 1.5),
                damping_ratio: muscle.damping_ratio * uniform(0.5, 1.5),
            };
            let effort = uniform(-0.05, 0.05);
            let hill = hill.then(|| {
                (
                    muscle.hill.a1 * uniform(0.7, 1.3),
                    muscle.hill.a2 * uniform(0.7, 1.3),
                    muscle.hill.a3 * uniform(0.7, 1.3),
                )
            });
            Patient {
                truth,
                effort,
                seed: index as i32 + 1,
                hill,
            }
        })
        .collect()
}

/// What one patient gave.
#[derive(Clone, Debug, Serialize)]
pub struct Outcome {
    pub refused: Option<String>,
    /// estimate / truth - 1 per parameter (the truth taken modulo the overdamped
    /// muscle's equivalent patients: the one nearest the estimate)
    pub relative_errors: Vec<f64>,
    pub inside: Vec<bool>,
    /// (estimate - truth) / standard error per parameter: standard normal if the
    /// intervals are honest
    pub z_scores: Vec<f64>,
    /// the random torque's model found (N.m, Hz) and the innovations' Ljung-Box p value
    pub noise_model: (f64, f64, f64),
    /// the second trial predicted from its stimulation, RMSE against the true position
    pub prediction_rmse: f64,
    /// the same prediction by the true model: what the random torque alone leaves
    pub floor_rmse: f64,
    pub peak_velocity: f64,
    /// the velocity stop (velocityStopLimit) tripped in the first trial
    pub stopped: bool,
    pub seconds: f64,
}

/// Two trials of `patient` under `design`; the first identified, the second predicted.
pub fn evaluate(patient: &Patient, design: &Design) -> Result<Outcome, String> {
    let b_a3 = ArmRobotParameters::default().b_a3();
    let truth = patient.truth;
    let (controller, plant) = closed_loop::initialised_pair(
        |c| {
            c.parameters.mode = 0;
            c.parameters.identification_excitation = design.excitation;
            c.parameters.excitation_lowest_frequency = design.lowest_frequency;
            c.parameters.excitation_velocity_limit = design.velocity_limit;
            c.parameters.velocity_stop_limit = design.velocity_stop_limit;
            if patient.hill.is_some() {
                c.parameters.linearisation = true;
            }
        },
        |p| {
            p.arm_robot.virtual_mass = truth.inertia - b_a3;
            p.arm_robot.virtual_damping = truth.damping;
            p.muscle.natural_frequency = truth.natural_frequency;
            p.muscle.damping_ratio = truth.damping_ratio;
            p.patient.position_noise = 0.0005;
            p.patient.velocity_noise = 0.005;
            p.patient.noise_seed = patient.seed;
            p.patient.effort_torque = patient.effort;
            p.patient.disturbance_torque = 0.005;
            p.patient.disturbance_bandwidth = 1.0;
            if let Some((a1, a2, a3)) = patient.hill {
                p.muscle_model = 1;
                p.muscle.hill.a1 = a1;
                p.muscle.hill.a2 = a2;
                p.muscle.hill.a3 = a3;
            }
        },
    )?;
    // points per trial (the last one's step is the reset step)
    let samples = controller.runtime.samples;
    let period = controller.runtime.period() as usize;
    // per trial: the stimulation held over each step, the measured and the true position
    let mut trials = vec![(Vec::new(), Vec::new(), Vec::new()); 2];
    let mut peak: f64 = 0.0;
    let mut n = 0usize;
    let mut stopped = false;
    closed_loop::run(controller, plant, Ordering::GaussSeidel, 2, |point, c| {
        let trial = n / period;
        n += 1;
        let Some(t) = trials.get_mut(trial) else {
            return;
        };
        // the points 0 ..= samples of the trial; the stimulation held over each step
        // but the reset step: the W_PD asked of the muscle, the linear model's input
        // (equal to the stimulation unless the Hill linearisation is on)
        t.1.push(point.position);
        t.2.push(point.true_position);
        if point.sample + 1 < samples {
            // the linear fit's input is W_PD; the whole muscle's the pulse width it got
            t.0.push(if patient.hill.is_some() {
                point.stimulation
            } else {
                point.torque_demand
            });
        }
        if trial == 0 {
            peak = peak.max(point.true_velocity.abs());
            stopped |= c.velocity_stopped();
        }
    })
    .map_err(|e| format!("{e:?}"))?;
    let data = TrialData {
        step: 0.05,
        stimulation: trials[0].0.clone(),
        position: trials[0].1.clone(),
    };
    let rmse = |predicted: &[f64]| {
        let truth = &trials[1].2;
        let m = truth.len().min(predicted.len());
        ((1..m)
            .map(|k| (truth[k] - predicted[k]).powi(2))
            .sum::<f64>()
            / (m - 1) as f64)
            .sqrt()
    };
    let true_effort = |scale: f64| -> Vec<f64> {
        (0..samples - 1)
            .map(|k| {
                scale
                    * patient.effort
                    * (std::f64::consts::PI * k as f64 * 0.05 / 10.0)
                        .sin()
                        .powi(2)
            })
            .collect()
    };
    // what each fit gives, the same for both muscles: the estimates, the truth they are
    // compared with, the noise model found and the second trial predicted
    type Fitted = (
        Vec<identification::Estimate>,
        Vec<f64>,
        (f64, f64, f64),
        Vec<f64>,
    );
    let started = std::time::Instant::now();
    let (identified, floor_rmse): (Result<Fitted, String>, f64) = match patient.hill {
        None => {
            let identified =
                identification::identify(&data, crate::identify::nominal(), &Settings::default());
            let floor = truth.simulate_with_torque(0.05, &trials[1].0, &true_effort(1.0))?;
            let fitted = identified.and_then(|id| {
                let nearest = truth
                    .equivalents()
                    .into_iter()
                    .min_by(|a, b| {
                        a.log_distance(&id.patient)
                            .total_cmp(&b.log_distance(&id.patient))
                    })
                    .unwrap_or(truth);
                let predicted = id.predict(0.05, &trials[1].0)?;
                Ok((
                    id.estimates.clone(),
                    nearest.as_array().to_vec(),
                    (
                        id.disturbance_torque,
                        id.disturbance_bandwidth,
                        id.whiteness.p_value,
                    ),
                    predicted,
                ))
            });
            (fitted, rmse(&floor))
        }
        Some((a1, a2, a3)) => {
            // the fit holds a1 at its default: the truth it estimates is the patient with
            // the default a1 that moves as this one (J, K_B2 and the torques scaled)
            let equivalent = HillPatient::with_default_a1(truth, a1, a2, a3);
            let scale = fes_plant::hill::DEFAULT_A1 / a1;
            let identified = identify_hill(&data, HillPatient::nominal(), &Settings::default());
            let floor = equivalent.simulate_with_torque(0.05, &trials[1].0, &true_effort(scale))?;
            let fitted = identified.and_then(|id| {
                let predicted = id.predict(0.05, &trials[1].0)?;
                Ok((
                    id.estimates.clone(),
                    equivalent.as_array().to_vec(),
                    (
                        id.disturbance_torque,
                        id.disturbance_bandwidth,
                        id.whiteness.p_value,
                    ),
                    predicted,
                ))
            });
            (fitted, rmse(&floor))
        }
    };
    let seconds = started.elapsed().as_secs_f64();
    match identified {
        Err(reason) => Ok(Outcome {
            refused: Some(reason),
            relative_errors: Vec::new(),
            inside: Vec::new(),
            z_scores: Vec::new(),
            noise_model: (f64::NAN, f64::NAN, f64::NAN),
            prediction_rmse: f64::NAN,
            floor_rmse,
            peak_velocity: peak,
            stopped,
            seconds,
        }),
        Ok((estimates, values, noise_model, predicted)) => Ok(Outcome {
            refused: None,
            relative_errors: (0..values.len())
                .map(|i| estimates[i].value / values[i] - 1.0)
                .collect(),
            inside: (0..values.len())
                .map(|i| estimates[i].low <= values[i] && values[i] <= estimates[i].high)
                .collect(),
            z_scores: (0..values.len())
                .map(|i| (estimates[i].value - values[i]) / estimates[i].standard_error)
                .collect(),
            noise_model,
            prediction_rmse: rmse(&predicted),
            floor_rmse,
            peak_velocity: peak,
            stopped,
            seconds,
        }),
    }
}

/// metres as millimetres to 2 decimals, or in powers of ten beyond 10 m (a prediction
/// that diverged)
fn millimetres(metres: f64) -> String {
    let mm = 1000.0 * metres;
    if mm.abs() < 1e4 {
        format!("{mm:.2}")
    } else {
        format!("{mm:.1e}")
    }
}

fn quantile(values: &[f64], q: f64) -> f64 {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

/// The summary of one design over one population.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    pub design: Design,
    pub population: String,
    pub patients: usize,
    pub refused: usize,
    /// per parameter: median and 95th percentile of |relative error|, share inside
    pub median_error: Vec<f64>,
    pub p95_error: Vec<f64>,
    pub coverage: Vec<f64>,
    pub prediction_median: f64,
    pub prediction_worst: f64,
    pub prediction_within_1mm: f64,
    pub floor_median: f64,
    pub floor_p95: f64,
    pub peak_velocity_median: f64,
    pub peak_velocity_max: f64,
    /// patients whose first trial tripped the velocity stop
    pub stopped: usize,
    pub seconds_median: f64,
    pub seconds_max: f64,
    /// the refusals' reasons, the most common first: (the reason's first words, count)
    pub refusals: Vec<(String, usize)>,
}

pub fn summarise(design: &Design, population: &str, outcomes: &[Outcome]) -> Summary {
    let fitted: Vec<&Outcome> = outcomes.iter().filter(|o| o.refused.is_none()).collect();
    // 4 parameters for the linear fit, 6 for the whole muscle's
    let parameters = fitted.first().map_or(0, |o| o.relative_errors.len());
    let share = |count: usize| {
        if fitted.is_empty() {
            f64::NAN
        } else {
            count as f64 / fitted.len() as f64
        }
    };
    let errors =
        |i: usize| -> Vec<f64> { fitted.iter().map(|o| o.relative_errors[i].abs()).collect() };
    let predictions: Vec<f64> = fitted.iter().map(|o| o.prediction_rmse).collect();
    let floors: Vec<f64> = outcomes.iter().map(|o| o.floor_rmse).collect();
    let peaks: Vec<f64> = outcomes.iter().map(|o| o.peak_velocity).collect();
    let seconds: Vec<f64> = outcomes.iter().map(|o| o.seconds).collect();
    Summary {
        design: *design,
        population: population.to_string(),
        patients: outcomes.len(),
        refused: outcomes.len() - fitted.len(),
        median_error: (0..parameters).map(|i| quantile(&errors(i), 0.5)).collect(),
        p95_error: (0..parameters)
            .map(|i| quantile(&errors(i), 0.95))
            .collect(),
        coverage: (0..parameters)
            .map(|i| share(fitted.iter().filter(|o| o.inside[i]).count()))
            .collect(),
        prediction_median: quantile(&predictions, 0.5),
        prediction_worst: predictions.iter().copied().fold(f64::NAN, f64::max),
        prediction_within_1mm: share(predictions.iter().filter(|r| **r <= 0.001).count()),
        floor_median: quantile(&floors, 0.5),
        floor_p95: quantile(&floors, 0.95),
        peak_velocity_median: quantile(&peaks, 0.5),
        peak_velocity_max: peaks.iter().copied().fold(0.0, f64::max),
        stopped: outcomes.iter().filter(|o| o.stopped).count(),
        seconds_median: quantile(&seconds, 0.5),
        seconds_max: seconds.iter().copied().fold(0.0, f64::max),
        refusals: {
            let mut counts: std::collections::BTreeMap<String, usize> = Default::default();
            for reason in outcomes.iter().filter_map(|o| o.refused.as_ref()) {
                // the reason without its numbers: "the trial does not determine inertia"
                let end = [reason.find(':'), reason.find(" (")]
                    .into_iter()
                    .flatten()
                    .min()
                    .unwrap_or(reason.len());
                let key = reason[..end].to_string();
                *counts.entry(key).or_default() += 1;
            }
            let mut list: Vec<(String, usize)> = counts.into_iter().collect();
            list.sort_by(|a, b| b.1.cmp(&a.1));
            list
        },
    }
}

/// The study: every design on the linear population, the chosen design on the Hill one.
pub fn run(patients: usize, hill_patients: usize, seed: u64) -> Result<Vec<Summary>, Error> {
    let linear = population(patients, seed, false);
    let hill = population(hill_patients, seed + 1, true);
    let mut out = Vec::new();
    for design in &DESIGNS {
        let outcomes: Result<Vec<Outcome>, String> =
            linear.par_iter().map(|p| evaluate(p, design)).collect();
        let outcomes = outcomes.map_err(Error::Input)?;
        out.push(summarise(
            design,
            &format!("{patients} linear patients"),
            &outcomes,
        ));
    }
    if hill_patients > 0 {
        // the design chosen for the linear patients (README: The patient at hand)
        let design = &DESIGNS[3];
        let outcomes: Result<Vec<Outcome>, String> =
            hill.par_iter().map(|p| evaluate(p, design)).collect();
        let outcomes = outcomes.map_err(Error::Input)?;
        out.push(summarise(
            design,
            &format!("{hill_patients} Hill patients (a1, a2, a3 +-30 %; linearisation on; the whole muscle's fit)"),
            &outcomes,
        ));
    }
    Ok(out)
}

/// The study's table (Markdown).
pub fn table(summaries: &[Summary]) -> String {
    let mut out = String::from(
        "| first trial | population | refused | median / 95th-percentile relative error: inertia, K_B2, wn, zeta | true value inside the 95 % interval: inertia, K_B2, wn, zeta | trial-2 prediction RMSE median / worst, share <= 1 mm | the true model's own (median / 95th) | trial-1 peak velocity median / max (m/s), velocity stops | identify's time median / max (ms) |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    let percent = |x: f64| format!("{:.1} %", 100.0 * x);
    for s in summaries {
        out.push_str(&format!(
            "| {} | {} | {} of {} | {} | {} | {} / {} mm, {} | {:.2} / {:.2} mm | {:.3} / {:.3}, {} | {:.0} / {:.0} |\n",
            s.design.name,
            s.population,
            s.refused,
            s.patients,
            (0..s.median_error.len())
                .map(|i| format!("{} / {}", percent(s.median_error[i]), percent(s.p95_error[i])))
                .collect::<Vec<_>>()
                .join(", "),
            (0..s.coverage.len())
                .map(|i| percent(s.coverage[i]))
                .collect::<Vec<_>>()
                .join(", "),
            millimetres(s.prediction_median),
            millimetres(s.prediction_worst),
            percent(s.prediction_within_1mm),
            1000.0 * s.floor_median,
            1000.0 * s.floor_p95,
            s.peak_velocity_median,
            s.peak_velocity_max,
            s.stopped,
            1000.0 * s.seconds_median,
            1000.0 * s.seconds_max,
        ));
    }
    for s in summaries.iter().filter(|s| !s.refusals.is_empty()) {
        out.push_str(&format!(
            "\nRefusals, {} on {}: {}.",
            s.design.name,
            s.population,
            s.refusals
                .iter()
                .map(|(reason, count)| format!("{count} {reason}"))
                .collect::<Vec<_>>()
                .join("; ")
        ));
    }
    out.push_str(&format!(
        "\n\nParameters in the order {} (for the Hill patients {}: the whole muscle's fit, a1 held at its default and the truth the patient with the default a1 that moves as the true one); errors against the true patient or, for an overdamped muscle in the linear fit, its equivalent patient nearest the estimate.\n",
        PARAMETER_NAMES.join(", "),
        HILL_PARAMETER_NAMES.join(", ")
    ));
    out
}
