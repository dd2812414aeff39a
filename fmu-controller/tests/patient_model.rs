//! Learning with the patient at hand (learningModel 1) in process: the scheme's updates
//! against an independent computation from the same data, and its convergence on
//! patients far from the nominal model, with noise.

use fes_controller::FesController;
use fes_controller::active_set::Budget;
use fes_controller::closed_loop::{self, Ordering};
use fes_controller::lifted::{CONSTRAINED_WORK_BUDGET, ConstrainedProblem, Law, ModelBasedLaw};
use fes_plant::FesPlant;
use nalgebra::DVector;

/// A virtual patient: (total inertia, K_B2, wn, zeta, effort), noisy sensors and a random
/// torque as the study's population has.
fn patient(
    inertia: f64,
    damping: f64,
    frequency: f64,
    ratio: f64,
    effort: f64,
    seed: i32,
) -> impl Fn(&mut FesPlant) {
    move |p: &mut FesPlant| {
        let b_a3 = fes_plant::arm_robot::ArmRobotParameters::default().b_a3();
        p.arm_robot.virtual_mass = inertia - b_a3;
        p.arm_robot.virtual_damping = damping;
        p.muscle.natural_frequency = frequency;
        p.muscle.damping_ratio = ratio;
        p.patient.position_noise = 0.0005;
        p.patient.velocity_noise = 0.005;
        p.patient.noise_seed = seed;
        p.patient.disturbance_torque = 0.005;
        p.patient.disturbance_bandwidth = 1.0;
        p.patient.effort_torque = effort;
    }
}

fn scheme(learning_model: i32, law: i32) -> impl Fn(&mut FesController) {
    move |c: &mut FesController| {
        c.parameters.mode = 1;
        c.parameters.learning_law = law;
        c.parameters.learning_model = learning_model;
        c.parameters.identification_excitation = 1.0;
        c.parameters.excitation_lowest_frequency = 4.0;
        c.parameters.velocity_stop_limit = 0.0;
    }
}

/// The true RMSE of every trial (against the true position).
fn true_rmse(
    controller: impl Fn(&mut FesController),
    plant: impl Fn(&mut FesPlant),
    trials: usize,
) -> (Vec<f64>, FesController) {
    let (c, p) = closed_loop::initialised_pair(controller, plant).unwrap();
    let samples = c.runtime.samples as f64;
    let mut out = Vec::new();
    let mut sum = 0.0;
    let (c, _) = closed_loop::run(c, p, Ordering::GaussSeidel, trials, |point, _| {
        let e = point.reference - point.true_position;
        sum += e * e;
        if point.reset_step {
            out.push((sum / samples).sqrt());
            sum = 0.0;
        }
    })
    .unwrap();
    (out, c)
}

/// The true peak |velocity| of every trial, and the controller after them.
fn true_peaks(
    controller: impl Fn(&mut FesController),
    plant: impl Fn(&mut FesPlant),
    trials: usize,
) -> (Vec<f64>, FesController) {
    let (c, p) = closed_loop::initialised_pair(controller, plant).unwrap();
    let mut peaks = vec![0.0f64];
    let (c, _) = closed_loop::run(c, p, Ordering::GaussSeidel, trials, |point, _| {
        let last = peaks.last_mut().unwrap();
        *last = last.max(point.true_velocity.abs());
        if point.reset_step {
            peaks.push(0.0);
        }
    })
    .unwrap();
    peaks.pop();
    (peaks, c)
}

/// What the test sees of one trial boundary: the trial's data before the update, the
/// offset after it and the model the update used.
struct Boundary {
    trial: u64,
    errors: Vec<f64>,
    stimulations: Vec<f64>,
    velocities: Vec<f64>,
    limit: Option<f64>,
    active: Vec<fes_controller::active_set::ActiveBound>,
    before: Vec<f64>,
    after: Vec<f64>,
    patient: Option<fes_plant::identification::LinearPatient>,
}

fn boundaries(
    controller: impl Fn(&mut FesController),
    plant: impl Fn(&mut FesPlant),
    trials: usize,
) -> Vec<Boundary> {
    let (c, p) = closed_loop::initialised_pair(controller, plant).unwrap();
    let mut out: Vec<Boundary> = Vec::new();
    let mut waiting = false;
    closed_loop::run(c, p, Ordering::GaussSeidel, trials, |point, c| {
        let r = &c.runtime;
        if waiting && !point.reset_step {
            // the first point after the reset step: the update is in
            let last = out.last_mut().unwrap();
            last.after = r.offset.clone();
            // the reset step's own do_step records the trial's last sample
            last.errors = r.errors.clone();
            last.stimulations = r.stimulations.clone();
            last.velocities = r.velocities.clone();
            last.limit = r.law_velocity_limit;
            last.patient = r.patient_model.patient();
            waiting = false;
        }
        if point.reset_step {
            out.push(Boundary {
                trial: r.trial_index,
                errors: r.errors.clone(),
                stimulations: r.stimulations.clone(),
                velocities: r.velocities.clone(),
                limit: None,
                active: r.constrained_active.clone(),
                before: r.offset.clone(),
                after: Vec::new(),
                patient: None,
            });
            waiting = true;
        }
    })
    .unwrap();
    out.retain(|b| !b.after.is_empty());
    out
}

/// The lifted law built from a patient by hand: the nominal parameters with the
/// patient's arm and muscle in place.
fn law_for(
    c: &FesController,
    law: Law,
    patient: &fes_plant::identification::LinearPatient,
) -> ModelBasedLaw {
    let mut p = c.parameters.clone();
    let (arm_robot, muscle) = patient.models(&p.plant_model.arm_robot, &p.plant_model.muscle);
    p.plant_model.arm_robot = arm_robot;
    p.plant_model.muscle = muscle;
    ModelBasedLaw::new(law, &p, c.runtime.samples, p.weights).unwrap()
}

/// From the third trial on (no excitation left to take out), every update of
/// learningModel 1 is the lifted law rebuilt from the model in force times the step
/// 1 - mean(m^2) / (2 mean(e^2)) within [0.1, 1], m being what the model failed to
/// predict of this trial's error from the previous trial's and the change taken: the
/// model built here by hand, the change by the law's own norm-optimal gain or by the
/// constrained solver from a cold start, the previous change read from the offsets.
fn updates_equal_the_independent_computation(law_index: i32, law: Law, velocity_limit: f64) {
    let configure = |c: &mut FesController| {
        scheme(1, law_index)(c);
        c.parameters.velocity_limit = velocity_limit;
    };
    let (reference, _) = closed_loop::initialised_pair(configure, |_| {}).unwrap();
    let seen = boundaries(configure, patient(0.45, 4.2, 3.3, 0.7, 0.02, 5), 7);
    assert_eq!(seen.len(), 6);
    let mut checked = 0;
    let mut active = 0;
    for pair in seen.windows(2).skip(1) {
        let (previous, this) = (&pair[0], &pair[1]);
        let Some(patient) = this.patient else {
            continue;
        };
        let model = law_for(&reference, law, &patient);
        let n = this.errors.len();
        let taken: Vec<f64> = previous
            .after
            .iter()
            .zip(&previous.before)
            .map(|(a, b)| a - b)
            .collect();
        let predicted = DVector::from_column_slice(&previous.errors)
            - &model.model.position * DVector::from_column_slice(&taken);
        let missed = this
            .errors
            .iter()
            .zip(predicted.iter())
            .map(|(e, q)| (e - q).powi(2))
            .sum::<f64>()
            / n as f64;
        let energy = this.errors.iter().map(|e| e * e).sum::<f64>() / n as f64;
        let step = (1.0 - 0.5 * missed / energy).clamp(0.1, 1.0);
        let change = match law {
            Law::Constrained => {
                let problem = ConstrainedProblem {
                    error: &this.errors,
                    stimulation: &this.stimulations,
                    velocity: &this.velocities,
                    stimulation_limit: reference.parameters.max_stimulation,
                    velocity_limit: this.limit.unwrap(),
                };
                // the scheme's warm start and work budget: an update not solved within
                // it is no change
                let (change, outcome) = model.constrained_change(
                    &problem,
                    &this.active,
                    Budget::work(CONSTRAINED_WORK_BUDGET),
                );
                if outcome.solved() {
                    active += outcome.active.len();
                    // the same optimum as from a cold start with no budget
                    let (cold, _) =
                        model.constrained_change(&problem, &[], Budget::work(u64::MAX / 4));
                    assert!(
                        (&cold - &change).amax() <= 1e-9,
                        "trial {}: warm and cold solves differ",
                        this.trial
                    );
                    change
                } else {
                    change * 0.0
                }
            }
            _ => model.change(&this.errors),
        };
        let worst = this
            .after
            .iter()
            .zip(&this.before)
            .zip(change.iter())
            .map(|((a, b), d)| (a - (b + step * d)).abs())
            .fold(0.0f64, f64::max);
        let taken_now: f64 = this
            .after
            .iter()
            .zip(&this.before)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(
            worst <= 1e-9,
            "trial {}: the update differs by {worst:e} (taken {taken_now}, computed {} times {step})",
            this.trial,
            change.norm()
        );
        checked += 1;
    }
    assert!(
        checked >= 4,
        "only {checked} updates with an identified model"
    );
    if law == Law::Constrained {
        assert!(
            active > 0,
            "no bound was active: the constrained check is the norm-optimal one (peak velocity {})",
            seen.iter()
                .flat_map(|b| b.velocities.iter())
                .fold(0.0f64, |m, v| m.max(v.abs()))
        );
    }
}

#[test]
fn norm_optimal_updates_equal_the_independent_computation() {
    updates_equal_the_independent_computation(1, Law::NormOptimal, 0.0);
}

/// The velocity bound 0.04 m/s, above the reference's 0.028 m/s, with bounds active in
/// the checked updates. At 0.03 m/s, since trial 2 became PD alone (no change before the
/// patient's model), no checked update had an active bound, and the check would have
/// been the norm-optimal one.
#[test]
fn constrained_updates_equal_the_independent_computation() {
    updates_equal_the_independent_computation(3, Law::Constrained, 0.04);
}

/// Patients far from the nominal model (inertia 0.38-0.84 kg m^2, K_B2, wn and zeta up
/// to +-50 % off, with effort): learningModel 1 is at 2 mm by the third trial and stays
/// there, where the norm-optimal law on the nominal model is several times worse.
#[test]
fn far_patients_are_tracked_to_2_mm_by_the_third_trial() {
    for (i, (j, k, w, z, effort)) in [
        (0.38, 7.0, 6.5, 1.2, 0.0),
        (0.45, 4.2, 3.3, 0.7, 0.02),
        (0.70, 6.0, 2.2, 1.3, 0.05),
        (0.84, 3.0, 4.5, 0.9, -0.03),
        (0.50, 5.0, 2.0, 0.6, 0.0),
    ]
    .into_iter()
    .enumerate()
    {
        let (nominal, _) = true_rmse(scheme(0, 1), patient(j, k, w, z, effort, 20 + i as i32), 3);
        let (learned, c) = true_rmse(scheme(1, 1), patient(j, k, w, z, effort, 20 + i as i32), 10);
        let mm: Vec<f64> = learned.iter().map(|r| r * 1000.0).collect();
        println!(
            "patient {i}: nominal model {:.2} mm at trial 3, the patient's model {mm:.2?}",
            nominal[2] * 1000.0
        );
        assert!(
            c.runtime.patient_model.current.is_some(),
            "patient {i}: never identified"
        );
        assert!(mm[2] <= 2.0, "patient {i}: {:.2} mm at trial 3", mm[2]);
        assert!(
            mm[2..].iter().all(|r| *r <= 2.0),
            "patient {i}: over 2 mm after trial 3: {mm:.2?}"
        );
        assert!(
            learned[2] < 0.5 * nominal[2],
            "patient {i}: not better than the nominal model's"
        );
    }
}

/// The whole muscle (eq 5) behind the linearisation, with patient.toml's controller
/// settings and the study's noise: learningModel 1 fits and learns from the torque
/// demand the pulse width stood for (a demand below the passive torque is not given: a
/// muscle cannot push), so the first identification (half of trial 1's pulse widths at 0)
/// describes the loop and the error is under 2 mm from the fourth trial on (measured:
/// 21.3, 17.4, 14.0, 1.77, then 1.63-1.81 mm). Fitted and learned on W_PD as demanded,
/// as before, the same run was at 11.0 mm at trial 3, 5.77 mm at trial 4 and 2.25 mm at
/// trial 6, and this test failed.
#[test]
fn the_whole_muscle_is_learned_from_the_demand_it_was_given() {
    let controller = |c: &mut FesController| {
        scheme(1, 1)(c);
        c.parameters.linearisation = true;
        c.parameters.weights.change = 3e-6;
        c.parameters.weights.stimulation_change = 3e-5;
    };
    // the paper's arm and muscle, whole, with the study's sensors and random torque
    let plant = |p: &mut FesPlant| {
        p.muscle_model = 1;
        p.patient.position_noise = 0.0005;
        p.patient.velocity_noise = 0.005;
        p.patient.noise_seed = 7;
        p.patient.disturbance_torque = 0.005;
        p.patient.disturbance_bandwidth = 1.0;
    };
    let (rmse, c) = true_rmse(controller, plant, 8);
    let mm: Vec<f64> = rmse.iter().map(|r| r * 1000.0).collect();
    println!("the whole muscle, learningModel 1: {mm:.2?} mm");
    assert!(
        c.runtime.patient_model.current.is_some(),
        "never identified"
    );
    assert!(
        mm[3..].iter().all(|r| *r <= 2.0),
        "over 2 mm from trial 4 on: {mm:.2?}"
    );
    assert!(
        mm[3] < 0.2 * mm[0],
        "trial 4 not a fifth of trial 1's: {mm:.2?}"
    );
}

/// The constrained law with learningModel 1 takes no change until a model of the
/// patient is in force: trial 1's boundary leaves the learned offset at 0, where the
/// norm-optimal law takes its cautious half step on the nominal model. On the study's
/// lightest patients (patients 21 and 57 of the population: K_M2 0.027 and 0.060, the
/// inertia 0.28-0.31 of the nominal 0.56 kg m^2) no trial's true peak velocity is then
/// more than 2 % above trial 1's measured one, the law's bound (measured: at most 0.055
/// m/s after trial 1, the bound 0.129 and 0.149 m/s). With the half step on the nominal
/// model, as before, the first patient's trial 2 peaked at 0.578 m/s, 4.5 times its bound,
/// and this test failed.
#[test]
fn the_constrained_scheme_waits_for_the_patients_model_and_keeps_the_velocity_bound() {
    let b_a3 = fes_plant::arm_robot::ArmRobotParameters::default().b_a3();
    for (k, (mass, damping, frequency, ratio, effort, seed)) in [
        (
            0.026600084727826843,
            3.2546277640248973,
            2.299559274322855,
            0.6140342685534461,
            -0.000374,
            286341,
        ),
        (
            0.06027843607779959,
            3.5596271711846508,
            3.0363884914956287,
            0.5540212459154916,
            0.041948,
            311923,
        ),
    ]
    .into_iter()
    .enumerate()
    {
        let plant = patient(b_a3 + mass, damping, frequency, ratio, effort, seed);
        let seen = boundaries(scheme(1, 3), &plant, 3);
        assert!(
            seen[0].after.iter().all(|u| *u == 0.0),
            "patient {k}: trial 1's boundary changed the offset"
        );
        let nominal = boundaries(scheme(1, 1), &plant, 2);
        assert!(nominal[0].after.iter().any(|u| *u != 0.0));
        // the true peak velocity of every trial against the law's bound
        let (peaks, c) = true_peaks(scheme(1, 3), &plant, 8);
        let limit = c.runtime.law_velocity_limit.unwrap();
        println!("patient {k}: bound {limit:.4} m/s, true peaks {peaks:.4?}");
        for (t, v) in peaks.iter().enumerate() {
            assert!(
                *v <= 1.02 * limit,
                "patient {k}, trial {}: {v} over {limit}",
                t + 1
            );
        }
        assert!(
            c.runtime.patient_model.current.is_some(),
            "patient {k}: never identified"
        );
    }
}

/// With learningModel 1 the constrained law's velocity bound is the largest measured peak
/// of the trials before its first change: trial 1 with its multisine, then PD alone.
/// Before, it was trial 1's peak with the multisine's response taken out on the nominal
/// model, which may be 50 % off the patient: on the study's patient 186 (K_M2 0.23, K_B2
/// 2.98, wn 1.51 rad/s, zeta 0.60) that was 0.210 m/s, and trial 2, PD alone, then peaked
/// at 0.258 m/s (1.27 times trial 1's true peak, the one patient of 300 over the bound).
/// With trial 2's own peak in the bound, no trial's true peak is more than 2 % above it
/// (measured: at most 0.061 m/s after trial 2), and the bound holds from the first change
/// on. With the bound left at trial 1's estimate, as before, this test failed (the bound
/// stayed 0.210 m/s).
#[test]
fn the_constrained_laws_bound_takes_in_every_trial_of_pd_alone() {
    let b_a3 = fes_plant::arm_robot::ArmRobotParameters::default().b_a3();
    let plant = patient(
        b_a3 + 0.23039772849234608,
        2.98109259331621,
        1.5142522792407727,
        0.6021459085965883,
        0.017083940463030092,
        100344,
    );
    let seen = boundaries(scheme(1, 3), &plant, 5);
    let bound = |k: usize| {
        seen[k]
            .limit
            .expect("the bound is known from trial 1's boundary")
    };
    // trial 2 is PD alone (no change at trial 1's boundary), and its measured peak is in
    // the bound; from trial 2's boundary on a change is taken and the bound holds
    assert!(seen[0].after.iter().all(|u| *u == 0.0));
    let peak = |k: usize| {
        seen[k]
            .velocities
            .iter()
            .fold(0.0f64, |m, v| m.max(v.abs()))
    };
    assert_eq!(bound(0), peak(0));
    assert_eq!(bound(1), peak(0).max(peak(1)));
    assert!(
        seen[1].after.iter().any(|u| *u != 0.0),
        "trial 2's boundary took no change"
    );
    assert_eq!(bound(2), bound(1));
    assert_eq!(bound(3), bound(1));
    // the true peak of every trial against the bound in force
    let (peaks, c) = true_peaks(scheme(1, 3), &plant, 8);
    let limit = c.runtime.law_velocity_limit.unwrap();
    println!(
        "patient 186: trial 1's estimate {:.4} m/s, the bound {limit:.4} m/s, true peaks {peaks:.4?}",
        bound(0)
    );
    for (t, v) in peaks.iter().enumerate() {
        assert!(*v <= 1.02 * limit, "trial {}: {v} over {limit}", t + 1);
    }
}

/// The learned offset of every trial (at its first point) and whether each reset step
/// left its update pending (seen at the point after it); with `wait_for_fit`, every point whose update is pending
/// waits (as the rig's wall clock does through the rest) until the trial's fit is done.
fn offsets_and_pending(
    controller: impl Fn(&mut FesController),
    plant: impl Fn(&mut FesPlant),
    trials: usize,
    wait_for_fit: bool,
) -> (Vec<Vec<f64>>, Vec<bool>) {
    let (c, p) = closed_loop::initialised_pair(controller, plant).unwrap();
    let (mut offsets, mut pending) = (Vec::new(), Vec::new());
    let mut after_reset = false;
    // (called before each point's step)
    closed_loop::run(c, p, Ordering::GaussSeidel, trials, |point, c| {
        let r = &c.runtime;
        if point.sample == 0 && !point.resting {
            offsets.push(r.offset.clone());
        }
        if after_reset {
            pending.push(r.update_pending);
        }
        after_reset = point.reset_step;
        if wait_for_fit && r.update_pending {
            let start = std::time::Instant::now();
            while !r.patient_model.fit_finished() {
                assert!(start.elapsed().as_secs() < 120, "the fit never finished");
                std::thread::sleep(std::time::Duration::from_millis(1));
            }
        }
    })
    .unwrap();
    (offsets, pending)
}

/// fitBeforeUpdate: each update is made on the fit of the trials up to the one just
/// ended. Offline (updateDeadline 0) the fit is waited for at the reset step. At the rig
/// (updateDeadline > 0) the reset step only starts it, and the update is taken in the
/// rest, at the first point at which the fit is finished: where the rest gives the fit
/// its time, the rig's offsets are the offline ones exactly. Where it does not (no wait
/// here: the rest's 20 points pass in microseconds), the update is taken at the rest's
/// last point with the model in force, and the run goes on. Without a rest the rig's
/// configuration is refused.
#[test]
fn at_the_rig_the_update_waits_in_the_rest_for_the_fit_of_the_trial_just_ended() {
    let b_a3 = fes_plant::arm_robot::ArmRobotParameters::default().b_a3();
    let plant = patient(b_a3 + 0.2303977, 2.981, 1.514, 0.602, 0.017, 100344);
    let with = |deadline: f64, rest: f64| {
        move |c: &mut FesController| {
            scheme(1, 3)(c);
            c.parameters.fit_before_update = true;
            c.parameters.rest_duration = rest;
            c.parameters.update_deadline = deadline;
        }
    };
    let (offline, offline_pending) = offsets_and_pending(with(0.0, 1.0), &plant, 4, false);
    let (rig, rig_pending) = offsets_and_pending(with(0.0025, 1.0), &plant, 4, true);
    assert!(
        offline_pending.iter().all(|p| !p),
        "offline waits at the reset step"
    );
    assert!(
        rig_pending.iter().all(|p| *p),
        "the rig's reset steps leave the update to the rest: {rig_pending:?}"
    );
    // the first update is taken (on the patient identified from trial 1)
    assert!(offline[1].iter().any(|u| *u != 0.0));
    assert_eq!(offline, rig);
    // no time for the fit: the model in force (none yet: the constrained law takes no
    // change), and the later trials' updates on the fits that finished meanwhile
    let (hurried, _) = offsets_and_pending(with(0.0025, 1.0), &plant, 4, false);
    assert!(hurried.iter().flatten().all(|u| u.is_finite()));
    assert_ne!(hurried, offline);
    // without a rest the rig's configuration is refused, naming the parameters
    let refused = closed_loop::initialised_pair(with(0.0025, 0.0), &plant);
    let message = format!("{:?}", refused.err().expect("refused"));
    assert!(
        message.contains("fitBeforeUpdate") && message.contains("restDuration > 0"),
        "{message}"
    );
}
