//! The constrained law's active-set solver against Clarabel's interior-point method
//! (the reference, a different algorithm by other authors), on every trial boundary of
//! closed-loop runs: Table 4b's run (learningLaw = 3 on the nominal plant) and an
//! 81-patient mismatch grid, and on random problems with active, inactive and
//! infeasible bounds. Tolerances, relative to the largest entry of the change of the
//! learned offset: 1e-6 against Clarabel's solution polished on its active set, 1e-3
//! against Clarabel's solution as it returns it (its interior point stops at a gap of
//! 1e-11 here, which still leaves up to about 2.5e-4 relative along H's flattest
//! directions, whose eigenvalues are changeWeight = 1e-5: measured on the grid), and
//! ours never has a higher objective than Clarabel's (beyond 1e-12 relative).

use fes_controller::FesController;
use fes_controller::active_set::{Budget, Status};
use fes_controller::closed_loop::{self, Ordering};
use fes_controller::lifted::{ConstrainedProblem, Law, ModelBasedLaw, ReferenceSolution};
use fes_controller::parameters::Weights;
use fes_plant::FesPlant;
use nalgebra::DVector;

const RELATIVE: f64 = 1e-6;

fn close(ours: &DVector<f64>, reference: &DVector<f64>) -> Result<(), String> {
    let scale = reference.amax().max(ours.amax()).max(1e-12);
    let difference = (ours - reference).amax();
    if difference <= RELATIVE * scale {
        Ok(())
    } else {
        Err(format!(
            "differs by {difference:e}, {:e} relative",
            difference / scale
        ))
    }
}

fn agrees(
    law: &ModelBasedLaw,
    error: &[f64],
    ours: &DVector<f64>,
    reference: &ReferenceSolution,
) -> Result<(), String> {
    let polished = reference
        .polished
        .as_ref()
        .ok_or("Clarabel's solution did not polish")?;
    close(ours, polished).map_err(|e| format!("against the polished reference: {e}"))?;
    let (o, c) = (
        law.constrained_objective(error, ours),
        law.constrained_objective(error, &reference.raw),
    );
    if o > c + 1e-12 * c.abs() {
        return Err(format!("objective ours {o:e} above Clarabel's {c:e}"));
    }
    let scale = reference.raw.amax().max(1e-12);
    let raw = (ours - &reference.raw).amax() / scale;
    if raw > 1e-3 {
        return Err(format!("{raw:e} relative from Clarabel's raw solution"));
    }
    Ok(())
}

/// Run 16 trials of the constrained law and compare every update with Clarabel's;
/// returns the number of updates compared and how many had an active bound.
fn compare_run(configure_plant: impl FnOnce(&mut FesPlant)) -> (usize, usize) {
    let (controller, plant) = closed_loop::initialised_pair(
        |c| {
            c.parameters.mode = 1;
            c.parameters.learning_law = 3;
        },
        configure_plant,
    )
    .unwrap();
    let law = ModelBasedLaw::new(
        Law::Constrained,
        &controller.parameters,
        controller.runtime.samples,
        controller.parameters.weights,
    )
    .unwrap();
    let max_stimulation = controller.parameters.max_stimulation;
    let mut previous_offset = controller.runtime.offset.clone();
    let mut after_reset = false;
    let (mut compared, mut with_active) = (0, 0);
    closed_loop::run(
        controller,
        plant,
        Ordering::GaussSeidel,
        16,
        |point, c: &FesController| {
            let r = &c.runtime;
            if after_reset {
                // the update of the trial just ended: its data are still in the runtime
                let ours = DVector::from_iterator(
                    r.offset.len(),
                    r.offset.iter().zip(&previous_offset).map(|(a, b)| a - b),
                );
                let limit = r.law_velocity_limit.unwrap();
                let reference = law
                    .reference_constrained_change(&ConstrainedProblem {
                        error: &r.errors,
                        stimulation: &r.stimulations,
                        velocity: &r.velocities,
                        stimulation_limit: max_stimulation,
                        velocity_limit: limit,
                    })
                    .expect("Clarabel solves the trial's problem");
                if let Err(e) = agrees(&law, &r.errors, &ours, &reference) {
                    panic!("trial {} update: {e}", r.trial() - 1);
                }
                // the warm start did not change the answer either
                let (cold, outcome) = law.constrained_change(
                    &ConstrainedProblem {
                        error: &r.errors,
                        stimulation: &r.stimulations,
                        velocity: &r.velocities,
                        stimulation_limit: max_stimulation,
                        velocity_limit: limit,
                    },
                    &[],
                    Budget::work(u64::MAX),
                );
                assert!(outcome.solved());
                assert!((&cold - &ours).amax() <= 1e-12 * (1.0 + ours.amax()));
                compared += 1;
                with_active += usize::from(!r.constrained_active.is_empty());
                previous_offset = r.offset.clone();
            }
            after_reset = point.reset_step;
        },
    )
    .unwrap();
    (compared, with_active)
}

#[test]
fn every_update_of_the_table_4b_run_equals_clarabels() {
    let (compared, active) = compare_run(|_| {});
    println!("Table 4b run: {compared} updates compared, {active} with active bounds");
    assert_eq!(compared, 15, "the updates between 16 trials");
    assert!(active > 0, "the bounds act in the Table 4b run");
}

/// the 81 patients: the plant's total inertia (through K_M2, 0.5571 -+ 30 %) and the
/// muscle's wn (-+ 30 %) on a 9 x 9 grid, the controller's model at the nominal values
fn grid_patient(index: usize) -> impl FnOnce(&mut FesPlant) {
    let (i, j) = (index / 9, index % 9);
    move |p: &mut FesPlant| {
        let nominal = FesPlant::default();
        let k_m2 = 0.0353 + (0.3695 - 0.0353) * i as f64 / 8.0;
        p.arm_robot.virtual_mass = k_m2;
        p.muscle.natural_frequency =
            nominal.muscle.natural_frequency * (0.7 + 0.6 * j as f64 / 8.0);
    }
}

fn compare_grid(patients: &[usize], what: &str) {
    let mut total = (0, 0);
    for index in patients {
        let (compared, active) = compare_run(grid_patient(*index));
        assert_eq!(compared, 15);
        total.0 += compared;
        total.1 += active;
    }
    println!(
        "{what}: {} updates compared, {} with active bounds",
        total.0, total.1
    );
}

/// The 5 x 5 patients of the grid's even rows and columns (its corners, edges' middles
/// and centre: the whole span of both parameters), in two halves for the two test
/// threads: 375 updates, about 40 s of 2 cores built optimised (scripts/test runs them
/// so). The whole 9 x 9 grid (1,215 updates, about 2 minutes) is the ignored test below.
fn coarse_grid(part: usize) -> Vec<usize> {
    (0..81)
        .filter(|k| (k / 9) % 2 == 0 && (k % 9) % 2 == 0)
        .skip(part)
        .step_by(2)
        .collect()
}

#[test]
#[cfg_attr(
    debug_assertions,
    ignore = "run optimised: cargo test --release -p fmu-controller --features reference-solver --test constrained_solver"
)]
fn every_update_of_the_coarse_mismatch_grid_equals_clarabels_first_half() {
    compare_grid(&coarse_grid(0), "coarse grid, first half");
}

#[test]
#[cfg_attr(
    debug_assertions,
    ignore = "run optimised: cargo test --release -p fmu-controller --features reference-solver --test constrained_solver"
)]
fn every_update_of_the_coarse_mismatch_grid_equals_clarabels_second_half() {
    compare_grid(&coarse_grid(1), "coarse grid, second half");
}

#[test]
#[ignore = "the whole 81-patient grid, about 2 minutes optimised: cargo test --release -p fmu-controller --features reference-solver --test constrained_solver -- --ignored"]
fn every_update_of_the_whole_mismatch_grid_equals_clarabels() {
    compare_grid(&(0..81).collect::<Vec<_>>(), "the whole 9 x 9 grid");
}

/// a small deterministic generator for the random problems
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[test]
fn random_problems_with_active_inactive_and_infeasible_bounds_match_clarabel() {
    let c = FesController::default();
    let samples = 61;
    let law =
        ModelBasedLaw::new(Law::Constrained, &c.parameters, samples, Weights::default()).unwrap();
    let mut rng = Lcg(2026);
    let (mut active, mut inactive, mut infeasible) = (0, 0, 0);
    for case in 0..60 {
        // a smooth random error and a trial's stimulation and velocity
        let (a, w, phase) = (
            1e-3 + 4e-3 * rng.next(),
            0.02 + 0.2 * rng.next(),
            6.0 * rng.next(),
        );
        let error: Vec<f64> = (0..samples)
            .map(|i| a * (w * i as f64 + phase).sin())
            .collect();
        let stimulation: Vec<f64> = (0..samples)
            .map(|i| 0.5 * (0.07 * i as f64).sin() * rng.next())
            .collect();
        let mut velocity: Vec<f64> = (0..samples)
            .map(|i| 0.02 * (0.05 * i as f64).sin() * rng.next())
            .collect();
        // the free change's reach sets the limits: from far beyond it (inactive) to below
        let free = law.change(&error);
        velocity[0] = 0.0;
        let tightness = 0.5 + rng.next();
        let limit_s = tightness
            * (DVector::from_column_slice(&stimulation) + &law.model.stimulation * &free).amax();
        let limit_v = tightness
            * (DVector::from_column_slice(&velocity) + &law.model.velocity * &free).amax();
        if case % 10 == 9 {
            // a velocity the model cannot undo: sample 0's velocity does not depend on U
            velocity[0] = 1.5 * limit_v;
        }
        let (ours, outcome) = law.constrained_change(
            &ConstrainedProblem {
                error: &error,
                stimulation: &stimulation,
                velocity: &velocity,
                stimulation_limit: limit_s,
                velocity_limit: limit_v,
            },
            &[],
            Budget::work(u64::MAX),
        );
        let reference = law.reference_constrained_change(&ConstrainedProblem {
            error: &error,
            stimulation: &stimulation,
            velocity: &velocity,
            stimulation_limit: limit_s,
            velocity_limit: limit_v,
        });
        match (outcome.status, reference) {
            (Status::Solved, Some(reference)) => {
                agrees(&law, &error, &ours, &reference)
                    .unwrap_or_else(|e| panic!("case {case}: {e}"));
                if outcome.active.is_empty() {
                    inactive += 1;
                } else {
                    active += 1;
                }
            }
            (Status::Infeasible, None) => {
                assert!(
                    ours.iter().all(|v| *v == 0.0),
                    "an infeasible update changes nothing"
                );
                infeasible += 1;
            }
            (status, reference) => panic!(
                "case {case}: ours {status:?}, Clarabel {}",
                if reference.is_some() {
                    "solved"
                } else {
                    "not solved"
                }
            ),
        }
    }
    // a budget too small to finish: no change, and said so
    let error: Vec<f64> = (0..samples)
        .map(|i| 3e-3 * (0.1 * i as f64).sin())
        .collect();
    let zeros = vec![0.0; samples];
    let free = law.change(&error);
    let limit_s = 0.3 * (&law.model.stimulation * &free).amax();
    let (change, outcome) = law.constrained_change(
        &ConstrainedProblem {
            error: &error,
            stimulation: &zeros,
            velocity: &zeros,
            stimulation_limit: limit_s,
            velocity_limit: 1e3,
        },
        &[],
        Budget::work(1),
    );
    assert_eq!(outcome.status, Status::BudgetExceeded);
    assert!(change.iter().all(|v| *v == 0.0));
    let (_, outcome) = law.constrained_change(
        &ConstrainedProblem {
            error: &error,
            stimulation: &zeros,
            velocity: &zeros,
            stimulation_limit: limit_s,
            velocity_limit: 1e3,
        },
        &[],
        Budget::work(u64::MAX),
    );
    assert_eq!(outcome.status, Status::Solved);
    println!("{active} with active bounds, {inactive} without, {infeasible} infeasible");
    assert!(
        active >= 10 && inactive >= 5 && infeasible == 6,
        "{active} {inactive} {infeasible}"
    );
}
