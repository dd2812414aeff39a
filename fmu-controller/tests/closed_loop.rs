//! The controller and plant models in process (no FFI), in Gauss-Seidel and Jacobi
//! order, against the paper's Tables 2 and 3 (orchestrator/data/paper-tables.json).

use fes_controller::FesController;

use fes_controller::closed_loop::{self, Ordering};
use fmi_boundary::model::{Events, Fresh, Model};

struct Trials {
    /// position and stimulation at every communication point
    position: Vec<f64>,
    stimulation: Vec<f64>,
    rmse: Vec<f64>,
    peak_speed: Vec<f64>,
    peak_pd: Vec<f64>,
    velocity_limit: f64,
}

fn run(configure: impl Fn(&mut FesController), trials: usize) -> Trials {
    run_in(Ordering::GaussSeidel, configure, trials)
}

fn run_in(ordering: Ordering, configure: impl Fn(&mut FesController), trials: usize) -> Trials {
    let (controller, plant) = closed_loop::initialised(|c| configure(c)).unwrap();
    let samples = controller.runtime.samples;
    let mut out = Trials {
        position: vec![],
        stimulation: vec![],
        rmse: vec![],
        peak_speed: vec![],
        peak_pd: vec![],
        velocity_limit: 0.0,
    };
    let (mut sum, mut speed, mut pd) = (0.0, 0.0f64, 0.0f64);
    let (controller, _) = closed_loop::run(controller, plant, ordering, trials, |p, _| {
        out.position.push(p.position);
        out.stimulation.push(p.stimulation);
        let e = p.reference - p.position;
        sum += e * e;
        speed = speed.max(p.velocity.abs());
        pd = pd.max(p.pd_output.abs());
        if p.reset_step {
            out.rmse.push((sum / samples as f64).sqrt());
            out.peak_speed.push(speed);
            out.peak_pd.push(pd);
            (sum, speed, pd) = (0.0, 0.0, 0.0);
        }
    })
    .unwrap();
    out.velocity_limit = controller.identified_velocity_limit();
    out
}

fn paper_tables() -> serde_json::Value {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../orchestrator/data/paper-tables.json"
    );
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path}: {e}"));
    serde_json::from_str(&text).unwrap()
}

fn numbers(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

#[test]
fn table_2_pd_only() {
    let tables = paper_tables();
    let paper = numbers(&tables["table2_pd_only"]["rmse"]);
    let ours = run(|c| c.parameters.mode = 0, paper.len());
    for (k, (o, p)) in ours.rmse.iter().zip(&paper).enumerate() {
        assert!(
            (o - p).abs() <= 0.0005,
            "trial {}: ours {o:.5} paper {p}",
            k + 1
        );
    }
    // PD alone does not change from trial to trial: every trial starts from rest
    assert!(ours.rmse.iter().all(|r| (r - ours.rmse[0]).abs() < 1e-15));
}

/// Every entry of Table 3 within 0.0005 m, P-ILC run in `ordering` with `feedthrough`.
fn assert_table_3(ordering: Ordering, feedthrough: i32) {
    let tables = paper_tables();
    for (gain, column) in tables["table3_p_ilc"]["rmse"].as_object().unwrap() {
        let paper = numbers(column);
        let l: f64 = gain.parse().unwrap();
        let ours = run_in(ordering, pilc(feedthrough, l), paper.len());
        for (k, (o, p)) in ours.rmse.iter().zip(&paper).enumerate() {
            assert!(
                (o - p).abs() <= 0.0005,
                "{ordering:?}, feedthrough {feedthrough}, L = {l}, trial {}: ours {o:.5} paper {p}",
                k + 1
            );
        }
    }
}

#[test]
fn table_3_p_ilc() {
    assert_table_3(Ordering::GaussSeidel, 0);
}

#[test]
fn zero_order_hold_lead_is_the_documented_alternative() {
    let ours = run(
        |c| {
            c.parameters.mode = 0;
            c.parameters.lead_discretisation = 1;
        },
        1,
    );
    assert!(
        (ours.rmse[0] - 0.0154).abs() < 0.0005,
        "ZOH PD RMSE {}",
        ours.rmse[0]
    );
}

#[test]
fn constrained_runs_keep_the_identified_velocity() {
    for l in [0.1, 0.8] {
        let ours = run(
            |c| {
                c.parameters.mode = 2;
                c.parameters.learning_gain = l;
            },
            16,
        );
        let limit = ours.velocity_limit;
        assert!((limit - ours.peak_speed[0]).abs() < 1e-15);
        for (k, v) in ours.peak_speed.iter().enumerate().skip(7) {
            assert!(
                *v <= 1.02 * limit,
                "L = {l}, trial {}: peak {v} > 1.02 * {limit}",
                k + 1
            );
        }
        let pd_only = run(|c| c.parameters.mode = 0, 1).rmse[0];
        assert!(
            ours.rmse[15] < pd_only,
            "L = {l}: final RMSE {} vs PD {pd_only}",
            ours.rmse[15]
        );
        eprintln!(
            "L = {l}: rmse {:?}\n peak speeds {:?} limit {limit}",
            ours.rmse, ours.peak_speed
        );
    }
}

#[test]
fn unconstrained_high_gain_shows_transient_growth() {
    let ours = run(
        |c| {
            c.parameters.mode = 1;
            c.parameters.learning_gain = 0.8;
        },
        16,
    );
    let best = ours.rmse.iter().cloned().fold(f64::INFINITY, f64::min);
    eprintln!("L = 0.8 unconstrained: {:?}", ours.rmse);
    assert!(
        ours.rmse[15] >= 2.0 * best,
        "trial 16 {} vs best {best}",
        ours.rmse[15]
    );
}

fn max_difference(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

fn pilc(feedthrough: i32, gain: f64) -> impl Fn(&mut FesController) {
    move |c| {
        c.parameters.mode = 1;
        c.parameters.learning_gain = gain;
        c.parameters.feedthrough = feedthrough;
    }
}

#[test]
fn predicted_and_delayed_feedthrough_do_not_depend_on_the_ordering() {
    for feedthrough in [1, 2] {
        for mode in [0, 1, 2] {
            let configure = |c: &mut FesController| {
                c.parameters.mode = mode;
                c.parameters.feedthrough = feedthrough;
            };
            let a = run_in(Ordering::GaussSeidel, configure, 16);
            let b = run_in(Ordering::Jacobi, configure, 16);
            // the same arithmetic in either order: equal to the last bit
            assert_eq!(
                a.position, b.position,
                "feedthrough {feedthrough}, mode {mode}"
            );
            assert_eq!(
                a.stimulation, b.stimulation,
                "feedthrough {feedthrough}, mode {mode}"
            );
        }
    }
    // while the direct feedthrough does depend on it (the reason for the other two)
    let a = run_in(Ordering::GaussSeidel, pilc(0, 0.1), 2);
    let b = run_in(Ordering::Jacobi, pilc(0, 0.1), 2);
    assert!(max_difference(&a.position, &b.position) > 1e-3);
}

#[test]
fn predicted_feedthrough_with_the_nominal_model_is_the_direct_loop() {
    // the prediction is the plant's own discretisation, so mode 1 in any order gives the
    // paper's loop (mode 0 in Gauss-Seidel order); the tolerance is rounding level
    for (mode, gain) in [(0, 0.1), (1, 0.1), (1, 0.9), (2, 0.1), (2, 0.8)] {
        let configure = |f: i32| {
            move |c: &mut FesController| {
                c.parameters.mode = mode;
                c.parameters.learning_gain = gain;
                c.parameters.feedthrough = f;
            }
        };
        let direct = run_in(Ordering::GaussSeidel, configure(0), 16);
        let predicted = run_in(Ordering::Jacobi, configure(1), 16);
        let dp = max_difference(&direct.position, &predicted.position);
        let ds = max_difference(&direct.stimulation, &predicted.stimulation);
        eprintln!(
            "mode {mode}, L = {gain}: predicted vs direct: position {dp:e} m, stimulation {ds:e}"
        );
        assert!(
            dp <= 1e-12 && ds <= 1e-10,
            "mode {mode}, L = {gain}: {dp:e} m, {ds:e}"
        );
    }
}

#[test]
fn predicted_feedthrough_in_jacobi_order_reproduces_table_3() {
    assert_table_3(Ordering::Jacobi, 1);
}

#[test]
fn delayed_feedthrough_is_a_one_sample_delay_of_the_direct_output() {
    // with the plant removed from the picture (position held at 0, as a test bench
    // would), delayed stimulation at sample j is the direct one at j - 1 within a trial
    let run_open = |feedthrough: i32| {
        let mut c = FesController::default();
        c.parameters.mode = 0;
        c.parameters.feedthrough = feedthrough;
        c.exit_initialization(0.0, None).unwrap();
        let mut c = Fresh::new(c);
        let mut events = Events::default();
        let mut out = vec![];
        for n in 0..201u64 {
            c.change(|c| c.position = 0.01 * (n as f64 * 0.3).sin());
            out.push(c.read().cached.outputs.stimulation);
            c.do_step(n as f64 * 0.05, 0.05, &mut events).unwrap();
        }
        out
    };
    let (direct, delayed) = (run_open(0), run_open(2));
    assert_eq!(
        delayed[0], direct[0],
        "the first sample needs no measurement"
    );
    for j in 2..200 {
        assert_eq!(delayed[j], direct[j - 1], "sample {j}");
    }
}

fn decreasing(rmse: &[f64]) -> bool {
    rmse.windows(2).all(|w| w[1] < w[0])
}

#[test]
fn norm_optimal_ilc_falls_in_every_trial_to_below_a_fifth_of_p_ilc() {
    // acceptance (issue 10): default weights, the stimulator's bound of 5 in force
    for max_stimulation in [5.0, 50.0] {
        let t = run(
            |c| {
                c.parameters.mode = 1;
                c.parameters.learning_law = 1;
                c.parameters.max_stimulation = max_stimulation;
            },
            16,
        );
        println!(
            "norm-optimal, maxStimulation {max_stimulation}: {:?}",
            t.rmse
        );
        assert!(decreasing(&t.rmse), "{:?}", t.rmse);
        let limit = if max_stimulation > 5.0 { 0.001 } else { 0.0015 };
        assert!(t.rmse[15] < limit, "trial 16: {}", t.rmse[15]);
        assert!(t.stimulation.iter().all(|s| s.abs() <= max_stimulation));
    }
}

/// 2 / sigma_max(G)^2: below it |I - beta G G^T| < 1 (monotonic in the 2-norm).
fn gradient_bound() -> f64 {
    let c = FesController::default();
    let m = fes_controller::lifted::LiftedModel::new(&c.parameters, c.runtime.samples).unwrap();
    let sigma = m.position.singular_values().max();
    2.0 / (sigma * sigma)
}

#[test]
fn gradient_ilc_is_monotonic_below_the_bound_and_diverges_above() {
    let bound = gradient_bound();
    let rmse = |beta: f64| {
        run(
            |c| {
                c.parameters.mode = 1;
                c.parameters.learning_law = 2;
                c.parameters.weights.gradient_step = beta;
            },
            16,
        )
        .rmse
    };
    let below = rmse(0.9 * bound);
    println!("gradient at 0.9 x bound {bound}: {below:?}");
    assert!(decreasing(&below), "{below:?}");
    assert!(below[15] < 0.5 * below[0]);
    let above = rmse(1.5 * bound);
    println!("gradient at 1.5 x bound: {above:?}");
    assert!(above[15] > above[0], "{above:?}");
}

#[test]
fn the_constrained_law_keeps_the_velocity_within_one_percent_of_the_identified_limit() {
    // scenario 3's setting: the limit identified as trial 0's peak velocity under PD
    let constrained = run(
        |c| {
            c.parameters.mode = 1;
            c.parameters.learning_law = 3;
        },
        16,
    );
    let limit = constrained.peak_speed[0];
    let worst = constrained
        .peak_speed
        .iter()
        .fold(0.0f64, |m, v| m.max(*v / limit));
    println!(
        "constrained: RMSE {:?}\n  peak velocity / limit, worst {worst:.5}",
        constrained.rmse
    );
    assert!(worst <= 1.01, "{worst}");
    // it learns: the last trial well below PD alone
    assert!(
        constrained.rmse[15] < 0.5 * constrained.rmse[0],
        "{:?}",
        constrained.rmse
    );
    // and the unconstrained norm-optimal law does exceed the limit (so the bound acts)
    let free = run(
        |c| {
            c.parameters.mode = 1;
            c.parameters.learning_law = 1;
        },
        16,
    );
    let free_worst = free
        .peak_speed
        .iter()
        .fold(0.0f64, |m, v| m.max(*v / limit));
    println!("unconstrained norm-optimal: peak velocity / limit, worst {free_worst:.5}");
    assert!(free_worst > 1.01, "{free_worst}");
}

/// The first trial's excitation for identifying the patient: (torque demand, PD output,
/// measured velocity) at every point of two trials of PD alone.
fn excited(excitation: f64, limit: f64) -> Vec<(f64, f64, f64)> {
    let (controller, plant) = closed_loop::initialised(|c| {
        c.parameters.mode = 0;
        c.parameters.identification_excitation = excitation;
        c.parameters.excitation_lowest_frequency = 4.0;
        c.parameters.excitation_velocity_limit = limit;
    })
    .unwrap();
    let mut out = Vec::new();
    closed_loop::run(controller, plant, Ordering::GaussSeidel, 2, |p, _| {
        out.push((p.torque_demand, p.pd_output, p.velocity));
    })
    .unwrap();
    out
}

#[test]
fn the_first_trials_excitation_acts_in_it_alone_within_the_limits() {
    let period = 201;
    let quiet = excited(0.0, 0.1);
    let loud = excited(1.0, 10.0);
    // the first trial differs by the multisine (nearly all of it: it is faded in over
    // the first second), the second is PD alone from rest in both runs: the same
    let differing = (0..period).filter(|k| loud[*k].0 != quiet[*k].0).count();
    assert!(differing > 150, "{differing}");
    assert_eq!(&loud[period..], &quiet[period..]);
    // within +-maxStimulation (5) whatever it adds
    assert!(loud.iter().all(|(w, _, _)| w.is_finite() && w.abs() <= 5.0));
    // with a low velocity limit the excitation fades, then stops for the rest of the
    // trial at the first point over the limit: from there on the torque demand is the
    // PD output (PD alone: no SAT, no learning)
    let limit = 0.02;
    let capped = excited(1.0, limit);
    let first_over = (0..period)
        .find(|k| capped[*k].2.abs() > limit)
        .expect("the velocity passes 0.02 m/s");
    for k in first_over + 1..period {
        assert_eq!(capped[k].0, capped[k].1.clamp(-5.0, 5.0), "point {k}");
    }
    // and before it, it was acting
    assert!((0..first_over).any(|k| capped[k].0 != capped[k].1));
}

/// Two trials of PD with the first trial's excitation on a patient whose PD loop is
/// unstable (patient 63 of `fes-ilc identification-study`'s population: a heavy arm,
/// little damping, a slow and lightly damped muscle), the velocity stop at `stop`:
/// (stimulation, measured velocity, true velocity, velocityStopped) at every point.
fn unstable_patient(stop: f64) -> Vec<(f64, f64, f64, bool)> {
    let b_a3 = fes_plant::arm_robot::ArmRobotParameters::default().b_a3();
    let (controller, plant) = closed_loop::initialised_pair(
        |c| {
            c.parameters.mode = 0;
            c.parameters.identification_excitation = 1.0;
            c.parameters.excitation_lowest_frequency = 4.0;
            c.parameters.velocity_stop_limit = stop;
        },
        |p| {
            p.arm_robot.virtual_mass = 0.72 - b_a3;
            p.arm_robot.virtual_damping = 3.19;
            p.muscle.natural_frequency = 1.99;
            p.muscle.damping_ratio = 0.526;
            p.patient.position_noise = 0.0005;
            p.patient.velocity_noise = 0.005;
            p.patient.noise_seed = 64;
            p.patient.disturbance_torque = 0.005;
            p.patient.disturbance_bandwidth = 1.0;
        },
    )
    .unwrap();
    let mut out = Vec::new();
    closed_loop::run(controller, plant, Ordering::GaussSeidel, 2, |p, c| {
        out.push((
            p.stimulation,
            p.velocity,
            p.true_velocity,
            c.velocity_stopped(),
        ));
    })
    .unwrap();
    out
}

#[test]
fn the_velocity_stop_ends_the_stimulation_from_the_point_over_the_limit() {
    // without a stop the loop's oscillation grows to several times the stop's level
    let free = unstable_patient(0.0);
    let free_peak = free.iter().fold(0.0f64, |m, p| m.max(p.2.abs()));
    assert!(free_peak > 0.4, "{free_peak}");
    assert!(free.iter().all(|p| !p.3));
    let stop = 0.15;
    let stopped = unstable_patient(stop);
    let first_over = stopped
        .iter()
        .position(|p| p.1.abs() > stop)
        .expect("the measured velocity passes the stop");
    // identical up to that point, no stimulation from it on, the flag set from it on
    assert_eq!(&stopped[..first_over], &free[..first_over]);
    for (k, p) in stopped.iter().enumerate().skip(first_over) {
        assert_eq!(p.0, 0.0, "point {k}");
        assert!(p.3, "point {k}");
    }
    // the arm coasts to rest on its damping and the muscle's decay: the true peak stays
    // within a third above the stop (0.184 m/s measured), against 0.7 m/s without it
    let peak = stopped.iter().fold(0.0f64, |m, p| m.max(p.2.abs()));
    assert!(peak < stop * 4.0 / 3.0, "{peak}");
    let last = stopped.last().unwrap().2.abs();
    assert!(last < 0.01, "at rest at the end: {last}");
}

#[test]
fn the_controller_identifies_the_patient_as_identify_does_and_a_restored_state_too() {
    use fes_controller::patient_identification::PatientIdentification;
    use fes_plant::identification::{Settings, TrialData, identify};
    let configure = |c: &mut FesController| {
        c.parameters.mode = 0;
        c.parameters.identify_patient = true;
        c.parameters.identification_excitation = 1.0;
        c.parameters.excitation_lowest_frequency = 4.0;
    };
    let configure_plant = |p: &mut fes_plant::FesPlant| {
        p.arm_robot.virtual_mass = 0.45;
        p.arm_robot.virtual_damping = 4.2;
        p.muscle.natural_frequency = 3.3;
        p.muscle.damping_ratio = 0.7;
        p.patient.position_noise = 0.0005;
        p.patient.velocity_noise = 0.005;
        p.patient.noise_seed = 3;
        p.patient.disturbance_torque = 0.005;
    };
    let (controller, plant) = closed_loop::initialised_pair(configure, configure_plant).unwrap();
    // trial 0's record, as a master would write it: the torque demand held over each
    // step, the measured position at each point
    let mut stimulation = Vec::new();
    let mut position = Vec::new();
    let mut saved = None;
    let mut statuses = Vec::new();
    let mut n = 0;
    let (controller, _) = closed_loop::run(controller, plant, Ordering::GaussSeidel, 3, |p, c| {
        if n < 201 {
            position.push(if p.sample == 0 { 0.0 } else { p.position });
            if p.sample < 200 {
                stimulation.push(p.torque_demand);
            }
        }
        if n == 201 + 50 {
            // an FMU state saved while the fit runs: JSON, as fmi2SerializeFMUstate
            saved = Some(serde_json::to_string(c).unwrap());
        }
        statuses.push(c.runtime.patient_identification.status());
        n += 1;
    })
    .unwrap();
    // nothing is published before the end of trial 1
    assert!(statuses[..402].iter().all(|s| *s == 0));
    let expected = identify(
        &TrialData {
            step: 0.05,
            stimulation,
            position,
        },
        fes_controller::patient_identification::start_of(&controller.parameters.plant_model),
        &Settings::default(),
    )
    .unwrap();
    let PatientIdentification::Identified { values, low, high } =
        &controller.runtime.patient_identification
    else {
        panic!("{:?}", controller.runtime.patient_identification);
    };
    for i in 0..4 {
        assert_eq!(values[i], expected.estimates[i].value);
        assert_eq!(low[i], expected.estimates[i].low);
        assert_eq!(high[i], expected.estimates[i].high);
    }
    // near the truth (J = 0.45 + b_a3): within 10 % (the intervals themselves are not
    // yet honest under the random torque: README, The patient at hand)
    let b_a3 = fes_plant::arm_robot::ArmRobotParameters::default().b_a3();
    for (i, truth) in [0.45 + b_a3, 4.2, 3.3, 0.7].iter().enumerate() {
        assert!(
            (values[i] / truth - 1.0).abs() < 0.1,
            "{i}: {} against {truth}",
            values[i]
        );
    }
    // the state saved while the fit ran has no thread: restored, it fits again at the
    // publication point, with the same result
    let mut restored: FesController = serde_json::from_str(&saved.unwrap()).unwrap();
    let mut events = fmi_boundary::model::Events::default();
    let mut plant = fes_plant::FesPlant::default();
    configure_plant(&mut plant);
    use fmi_boundary::model::Model;
    plant.exit_initialization(0.0, None).unwrap();
    // step the restored controller through the rest of trial 1 (its inputs do not
    // matter for the published result: trial 0 is over)
    for k in 251..402 {
        restored.refresh();
        restored
            .do_step(k as f64 * 0.05, 0.05, &mut events)
            .unwrap();
    }
    assert_eq!(
        restored.runtime.patient_identification,
        controller.runtime.patient_identification
    );
}
