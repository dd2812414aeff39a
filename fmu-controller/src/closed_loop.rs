//! The controller and the plant stepped together in process, without FFI: the one
//! closed-loop helper for the model tests and the benchmark's floor.
//!
//! At each communication point the plant's outputs go to the controller and its outputs
//! to the plant, in dependency order (Gauss-Seidel) or from the values before the
//! exchange (Jacobi), then both step. Both models are held as [`Fresh`], so their
//! outputs are those of their inputs.

use crate::FesController;
use fes_plant::FesPlant;
use fmi_boundary::model::{Events, Fresh, Model, StepError};

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum Ordering {
    /// plant outputs, then the controller's inputs, then its outputs to the plant
    GaussSeidel,
    /// every input from the outputs read before any input is set
    Jacobi,
}

/// One communication point, after the exchange.
#[derive(Clone, Copy, Debug)]
pub struct Point {
    pub time: f64,
    /// the controller's sample within its trial, and whether the step is the reset step
    pub sample: usize,
    pub reset_step: bool,
    /// a point of the rest between trials (restDuration), not part of the trial
    pub resting: bool,
    /// the plant's outputs, as measured
    pub position: f64,
    pub velocity: f64,
    /// the state without the sensors' noise
    pub true_position: f64,
    pub true_velocity: f64,
    pub reference: f64,
    pub pd_output: f64,
    /// W_PD, which the stimulation stands for (equal to it without linearisation)
    pub torque_demand: f64,
    /// the stimulation the plant receives over the coming step
    pub stimulation: f64,
}

/// Run `trials` trials of the initialised pair; `each` sees every point.
pub fn run(
    controller: FesController,
    plant: FesPlant,
    ordering: Ordering,
    trials: usize,
    each: impl FnMut(&Point, &FesController),
) -> Result<(FesController, FesPlant), StepError> {
    run_timed(controller, plant, ordering, trials, each, None)
}

/// The same, with the seconds of every controller step (its do_step, the trial
/// boundaries' learning updates included) pushed to `controller_steps`.
pub fn run_timed(
    controller: FesController,
    plant: FesPlant,
    ordering: Ordering,
    trials: usize,
    mut each: impl FnMut(&Point, &FesController),
    mut controller_steps: Option<&mut Vec<f64>>,
) -> Result<(FesController, FesPlant), StepError> {
    let h = controller.parameters.communication_step;
    let period = controller.runtime.period() as usize;
    let (mut controller, mut plant) = (Fresh::new(controller), Fresh::new(plant));
    let mut events = Events::default();
    for n in 0..(trials * period) as u64 {
        let t = n as f64 * h;
        // Jacobi reads the controller's outputs before its inputs are set
        let before = controller.read().cached.outputs;
        // the plant's outputs: the measured position and velocity (the true ones while
        // the virtual patient's sensors are noise-free)
        let (position, velocity, true_position, true_velocity) = {
            let p = plant.read();
            (
                p.measured_position(),
                p.measured_velocity(),
                p.position(),
                p.velocity(),
            )
        };
        controller.change(|c| {
            c.position = position;
            c.velocity = velocity;
        });
        let c = controller.read();
        let o = match ordering {
            Ordering::GaussSeidel => c.cached.outputs,
            Ordering::Jacobi => before,
        };
        let point = Point {
            time: t,
            sample: c.runtime.sample(),
            reset_step: c.runtime.is_reset_step(),
            resting: c.runtime.is_resting(),
            position,
            velocity,
            true_position,
            true_velocity,
            reference: o.reference,
            pd_output: o.pd_output,
            torque_demand: o.torque_demand,
            stimulation: o.stimulation,
        };
        each(&point, c);
        plant.change(|p| {
            p.stimulation = point.stimulation;
            p.reset = c.runtime.holds_plant();
        });
        match controller_steps.as_deref_mut() {
            Some(times) => {
                let started = std::time::Instant::now();
                controller.do_step(t, h, &mut events)?;
                times.push(started.elapsed().as_secs_f64());
            }
            None => controller.do_step(t, h, &mut events)?,
        }
        plant.do_step(t, h, &mut events)?;
    }
    Ok((controller.state().clone(), plant.state().clone()))
}

/// The default plant and a controller configured by `configure`, both initialised.
pub fn initialised(
    configure: impl FnOnce(&mut FesController),
) -> Result<(FesController, FesPlant), String> {
    initialised_pair(configure, |_| {})
}

/// A controller and a plant configured by `configure` and `configure_plant`, both
/// initialised.
pub fn initialised_pair(
    configure: impl FnOnce(&mut FesController),
    configure_plant: impl FnOnce(&mut FesPlant),
) -> Result<(FesController, FesPlant), String> {
    let mut controller = FesController::default();
    configure(&mut controller);
    let mut plant = FesPlant::default();
    configure_plant(&mut plant);
    plant.exit_initialization(0.0, None)?;
    controller.exit_initialization(0.0, None)?;
    Ok((controller, plant))
}
