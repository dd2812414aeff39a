//! The controller with the Hill plant (muscleModel = 1): the inverse-dynamics
//! linearisation of eq 5.6, the rest between trials, and fatigue, in process.

use fes_controller::FesController;
use fes_controller::closed_loop::{self, Ordering, Point};
use fes_plant::FesPlant;
use fmi_boundary::model::{Fresh, Model};

/// Per-trial RMSE over the trial's points (rest excluded), and every point.
struct Run {
    rmse: Vec<f64>,
    points: Vec<Point>,
    /// largest |T_beta - H_lad(W_PD)| per trial, H_lad(W_PD) from a linear plant
    /// (eq 5.8, exact) driven by the torque demand and reset with the Hill plant
    residual: Vec<f64>,
    fitness: Vec<f64>,
}

fn run(
    configure: impl FnOnce(&mut FesController),
    configure_plant: impl FnOnce(&mut FesPlant),
    trials: usize,
) -> Run {
    let (controller, plant) = closed_loop::initialised_pair(configure, configure_plant).unwrap();
    let h = controller.parameters.communication_step;
    let mut shadow = Fresh::new(FesPlant::default());
    let mut out = Run {
        rmse: vec![],
        points: vec![],
        residual: vec![],
        fitness: vec![],
    };
    let (mut sum, mut n, mut worst) = (0.0, 0usize, 0.0f64);
    // the Hill plant's torque at a point is that of its state: read it from a copy the
    // loop keeps stepping alongside (the helper owns the plant)
    let mut hill = Fresh::new(plant.clone());
    let mut events = fmi_boundary::model::Events::default();
    closed_loop::run(controller, plant, Ordering::GaussSeidel, trials, |p, _| {
        out.points.push(*p);
        if !p.resting {
            let e = p.reference - p.position;
            sum += e * e;
            n += 1;
            worst = worst.max((hill.read().torque() - shadow.read().torque()).abs());
        }
        let holds = p.reset_step || p.resting;
        hill.change(|m| {
            m.stimulation = p.stimulation;
            m.reset = holds;
        });
        shadow.change(|m| {
            m.stimulation = p.torque_demand;
            m.reset = holds;
        });
        hill.do_step(p.time, h, &mut events).unwrap();
        shadow.do_step(p.time, h, &mut events).unwrap();
        if p.reset_step {
            out.rmse.push((sum / n as f64).sqrt());
            out.residual.push(worst);
            out.fitness.push(hill.read().fitness);
            (sum, n, worst) = (0.0, 0, 0.0);
        }
    })
    .unwrap();
    out
}

fn hill(p: &mut FesPlant) {
    p.muscle_model = 1;
}

fn pilc(linearisation: bool) -> impl FnOnce(&mut FesController) {
    move |c| {
        c.parameters.mode = 1;
        c.parameters.learning_gain = 0.1;
        c.parameters.linearisation = linearisation;
    }
}

#[test]
fn the_shadow_plant_reproduces_the_hill_plant_of_the_loop() {
    // the residual is read from a copy of the plant stepped beside the loop's; the copy
    // must be the loop's plant: same positions at every point
    let (controller, plant) = closed_loop::initialised_pair(pilc(true), hill).unwrap();
    let h = controller.parameters.communication_step;
    let mut copy = Fresh::new(plant.clone());
    let mut events = fmi_boundary::model::Events::default();
    let mut worst: f64 = 0.0;
    closed_loop::run(controller, plant, Ordering::GaussSeidel, 2, |p, _| {
        worst = worst.max((copy.read().position() - p.position).abs());
        let holds = p.reset_step || p.resting;
        copy.change(|m| {
            m.stimulation = p.stimulation;
            m.reset = holds;
        });
        copy.do_step(p.time, h, &mut events).unwrap();
    })
    .unwrap();
    assert_eq!(worst, 0.0);
}

#[test]
fn linearisation_with_exact_estimates_gives_the_linear_loop_closely() {
    let linear = run(pilc(false), |_| {}, 16);
    let whole = run(pilc(true), hill, 16);
    let difference = linear
        .rmse
        .iter()
        .zip(&whole.rmse)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    // measured: 0.00025 m at most over 16 trials (trial 16); F_ma cannot be cancelled
    // exactly across H_lad, and the residual grows with the learned stimulation
    assert!(difference < 5e-4, "largest RMSE difference {difference}");
    let residual = whole.residual.iter().copied().fold(0.0, f64::max);
    // measured: 0.0079 N.m in trial 1 to 0.032 N.m in trial 16
    assert!(residual > 0.0 && residual < 0.05, "residual {residual}");
    // without the linearisation the Hill plant is a different loop
    let raw = run(pilc(false), hill, 16);
    let raw_difference = linear
        .rmse
        .iter()
        .zip(&raw.rmse)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(
        raw_difference > difference,
        "{raw_difference} vs {difference}"
    );
    // the stimulation is a pulse width
    assert!(
        whole
            .points
            .iter()
            .all(|p| (0.0..=1.0).contains(&p.stimulation))
    );
}

#[test]
fn a_rest_changes_nothing_in_the_trials_of_an_untiring_muscle() {
    let without = run(pilc(false), |_| {}, 4);
    let with = run(
        |c| {
            pilc(false)(c);
            c.parameters.rest_duration = 1.0;
        },
        |_| {},
        4,
    );
    assert_eq!(without.rmse, with.rmse);
    let resting: Vec<&Point> = with.points.iter().filter(|p| p.resting).collect();
    assert_eq!(resting.len(), 4 * 20);
    assert!(
        resting
            .iter()
            .all(|p| p.stimulation == 0.0 && p.position == 0.0 && p.velocity == 0.0)
    );
    // the trial index does not move during the rest; the rest follows the reset step
    let trial_points: Vec<&Point> = with.points.iter().filter(|p| !p.resting).collect();
    assert_eq!(trial_points.len(), 4 * 201);
    assert!(with.points[201].resting && with.points[200].reset_step && !with.points[221].resting);
    assert_eq!(with.points[221].sample, 0);
}

#[test]
fn the_muscle_recovers_during_the_rest() {
    let tiring = |p: &mut FesPlant| {
        p.muscle_model = 1;
        p.fatigue.enabled = true;
    };
    let no_rest = run(pilc(true), tiring, 6);
    let rested = run(
        |c| {
            pilc(true)(c);
            c.parameters.rest_duration = 20.0;
        },
        tiring,
        6,
    );
    // fitness at each trial's end: falls without rest, and less with it
    assert!(
        no_rest.fitness.windows(2).all(|w| w[1] < w[0]),
        "{:?}",
        no_rest.fitness
    );
    for (a, b) in no_rest.fitness.iter().zip(&rested.fitness).skip(1) {
        assert!(b > a, "{b} vs {a}");
    }
}

#[test]
fn linearised_stimulation_stays_a_bounded_pulse_width_whatever_it_is_fed() {
    for feedthrough in [0, 2] {
        let mut c = FesController::default();
        c.parameters.linearisation = true;
        c.parameters.feedthrough = feedthrough;
        c.exit_initialization(0.0, None).unwrap();
        let mut c = Fresh::new(c);
        for (position, velocity) in [
            (1e300, 0.0),
            (-1e300, 1e300),
            (f64::NAN, 0.0),
            (0.0, f64::NAN),
            (0.0, f64::INFINITY),
            (-0.3, -5.0),
        ] {
            c.change(|m| {
                m.position = position;
                m.velocity = velocity;
            });
            let s = c.read().cached.outputs.stimulation;
            assert!((0.0..=1.0).contains(&s), "{position} {velocity}: {s}");
        }
    }
}

#[test]
fn delayed_feedthrough_linearises_with_the_previous_measurement() {
    // the stimulation must not depend on the inputs of its own point (feedthrough 2)
    let mut c = FesController::default();
    c.parameters.linearisation = true;
    c.parameters.feedthrough = 2;
    c.exit_initialization(0.0, None).unwrap();
    let mut c = Fresh::new(c);
    let mut events = fmi_boundary::model::Events::default();
    for n in 0..5 {
        c.change(|m| {
            m.position = 0.001 * n as f64;
            m.velocity = 0.01;
        });
        c.do_step(n as f64 * 0.05, 0.05, &mut events).unwrap();
    }
    let before = c.read().cached.outputs.stimulation;
    c.change(|m| {
        m.position = 0.2;
        m.velocity = -0.5;
    });
    assert_eq!(c.read().cached.outputs.stimulation, before);
    assert!(before > 0.0);
}

/// The fatigue session's weak, tiring muscle (session-fatigue.toml: a1 = 0.6 N.m, fatigue,
/// 5 s rests) with the whole muscle's scheme (patient.toml's controller, each update in the
/// rest on the fit of the trial just ended): from trial 3 to trial 30 the RMSE stays at
/// most 0.6 times P-ILC's at trial 30 (measured 2.76-3.19 mm against 6.9 mm; 3.1-3.45 mm
/// with the update on the fit one trial older) and never more than 5 % under what no stimulation can beat, the lag of
/// the arm under full stimulation from t = 0 on the fresh muscle (computed here by the
/// plant alone: 2.0 mm, so the 2 mm is out of this muscle's reach).
#[test]
fn a_tiring_weak_muscle_is_tracked_as_close_as_its_start_allows() {
    const A1: f64 = 0.6;
    const A2: f64 = 8.336064172557641;
    let weak = |p: &mut FesPlant| {
        p.muscle_model = 1;
        p.fatigue.enabled = true;
        p.muscle.hill.a1 = A1;
        p.muscle.hill.a2 = A2;
    };
    let session = |c: &mut FesController| {
        c.parameters.mode = 1;
        c.parameters.learning_gain = 0.1;
        c.parameters.linearisation = true;
        c.parameters.rest_duration = 5.0;
        c.parameters.plant_model.muscle.hill.a1 = A1;
        c.parameters.plant_model.muscle.hill.a2 = A2;
    };
    let scheme = |c: &mut FesController| {
        session(c);
        c.parameters.learning_law = 3;
        c.parameters.learning_model = 1;
        c.parameters.weights.change = 3e-6;
        c.parameters.weights.stimulation_change = 3e-5;
        c.parameters.identification_excitation = 0.3;
        c.parameters.excitation_lowest_frequency = 4.0;
        c.parameters.fit_before_update = true;
    };
    let learned = run(scheme, weak, 30);
    let pilc = run(session, weak, 30);
    // the bound: the plant alone, full stimulation from rest, the fresh muscle
    let mut fresh = FesPlant::default();
    fresh.muscle_model = 1;
    fresh.muscle.hill.a1 = A1;
    fresh.muscle.hill.a2 = A2;
    fresh.exit_initialization(0.0, None).unwrap();
    let mut plant = Fresh::new(fresh);
    let mut events = fmi_boundary::model::Events::default();
    let trial: Vec<&Point> = learned
        .points
        .iter()
        .filter(|p| !p.resting)
        .take(201)
        .collect();
    let h = 0.05;
    let mut lag = 0.0;
    for (k, point) in trial.iter().enumerate() {
        let position = plant.read().position();
        lag += (point.reference - position).max(0.0).powi(2);
        plant.change(|p| p.stimulation = 1.0);
        plant.do_step(k as f64 * h, h, &mut events).unwrap();
    }
    let bound = (lag / trial.len() as f64).sqrt();
    let mm = |v: &[f64]| v.iter().map(|r| r * 1000.0).collect::<Vec<_>>();
    println!(
        "the weak tiring muscle: the scheme {:.2?} mm, P-ILC {:.2?} mm, the start's bound {:.2} mm",
        mm(&learned.rmse),
        mm(&pilc.rmse),
        bound * 1000.0
    );
    let pilc_last = pilc.rmse[29];
    for (k, r) in learned.rmse.iter().enumerate().skip(2) {
        assert!(
            *r <= 0.6 * pilc_last,
            "trial {}: {r} against P-ILC's {pilc_last}",
            k + 1
        );
    }
    for (k, r) in learned.rmse.iter().enumerate() {
        assert!(
            *r >= 0.95 * bound,
            "trial {}: {r} under the bound {bound}",
            k + 1
        );
    }
    assert!(
        learned.fitness[29] < 0.8,
        "the muscle did not tire: {:?}",
        learned.fitness
    );
}
