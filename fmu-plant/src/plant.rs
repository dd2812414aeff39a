//! Muscle and arm-robot in series, exact over each communication step.

use crate::arm_robot::ArmRobotParameters;
use crate::hill::{FatigueParameters, HillParameters, deliverable};
use crate::muscle::MuscleParameters;
use crate::patient::{PatientParameters, PatientState};
use fmi_boundary::model::{DefaultExperiment, Events, Model, StepError, Unit, Variable};
use linear_dynamics::{Discretisation, StateSpace};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// Index of each state in the plant's state vector.
pub const TORQUE: usize = 0;
pub const TORQUE_RATE: usize = 1;
pub const POSITION: usize = 2;
pub const VELOCITY: usize = 3;

/// Two communication steps that differ by less than this (relative) share one
/// discretisation: masters that compute the step as a difference of time points pass
/// 0.05 as anything from 0.04999999999998 to 0.05000000000001, and the error of reusing
/// the matrix exponential over such a difference is below the rounding of the state.
pub const STEP_REUSE_TOLERANCE: f64 = 1e-9;

/// The plant's dynamics discretised for one step size (exact for a held stimulation),
/// as fixed arrays for the hot path. The controller's position predictor uses the same
/// type, so that with the nominal parameters its prediction is the plant's next state
/// to the last bit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DiscretePlant {
    pub step: f64,
    a: [[f64; 4]; 4],
    b: [f64; 4],
}

impl DiscretePlant {
    pub fn new(
        arm_robot: &ArmRobotParameters,
        muscle: &MuscleParameters,
        step: f64,
    ) -> Result<Self, String> {
        let d = dynamics(arm_robot, muscle)
            .discretise(step, Discretisation::ZeroOrderHold)
            .map_err(|e| {
                format!(
                    "the plant (inertia b_a3 + K_M2 = {}, K_B2 = {}, wn = {}, zeta = {}) cannot be discretised: {e}",
                    arm_robot.total_inertia(),
                    arm_robot.virtual_damping,
                    muscle.natural_frequency,
                    muscle.damping_ratio
                )
            })?;
        let mut a = [[0.0; 4]; 4];
        for (i, row) in a.iter_mut().enumerate() {
            for (j, entry) in row.iter_mut().enumerate() {
                *entry = d.a[(i, j)];
            }
        }
        let b = [d.b[0], d.b[1], d.b[2], d.b[3]];
        Ok(DiscretePlant { step, a, b })
    }

    /// Whether this discretisation serves a step of `step` (equal within
    /// [`STEP_REUSE_TOLERANCE`], relative).
    pub fn serves(&self, step: f64) -> bool {
        (self.step - step).abs() <= STEP_REUSE_TOLERANCE * self.step
    }

    /// The transition matrix and the stimulation's input column.
    pub fn matrices(&self) -> ([[f64; 4]; 4], [f64; 4]) {
        (self.a, self.b)
    }

    /// The state one step later with the stimulation `w` held over the step.
    pub fn next(&self, x: &[f64; 4], w: f64) -> [f64; 4] {
        let mut next = [0.0; 4];
        for (i, out) in next.iter_mut().enumerate() {
            *out = self.a[i][0] * x[0]
                + self.a[i][1] * x[1]
                + self.a[i][2] * x[2]
                + self.a[i][3] * x[3]
                + self.b[i] * w;
        }
        next
    }
}

/// How a torque held over one step of `step` seconds at the arm (the patient's own, beside
/// the muscle's) moves the state: the zero-order-hold input column of
/// J p'' + K_B2 p' = tau, for the state [T_beta, dT_beta/dt, position, velocity].
pub fn torque_input_column(
    arm_robot: &ArmRobotParameters,
    muscle: &MuscleParameters,
    step: f64,
) -> Result<[f64; 4], String> {
    let mut model = dynamics(arm_robot, muscle);
    model.b = DVector::from_row_slice(&[0.0, 0.0, 0.0, 1.0 / arm_robot.total_inertia()]);
    let d = model
        .discretise(step, Discretisation::ZeroOrderHold)
        .map_err(|e| format!("the patient's torque input cannot be discretised: {e}"))?;
    Ok([d.b[0], d.b[1], d.b[2], d.b[3]])
}

/// Continuous-time model of muscle and arm-robot in series, from W_PD to
/// [position, velocity, torque]: T'' = wn^2 (W - T) - 2 zeta wn T', J p'' + K_B2 p' = T.
pub fn dynamics(arm_robot: &ArmRobotParameters, muscle: &MuscleParameters) -> StateSpace {
    let wn = muscle.natural_frequency;
    let zeta = muscle.damping_ratio;
    let j = arm_robot.total_inertia();
    let damping = arm_robot.virtual_damping;
    #[rustfmt::skip]
    let a = DMatrix::from_row_slice(4, 4, &[
        0.0,      1.0,               0.0, 0.0,
        -wn * wn, -2.0 * zeta * wn,  0.0, 0.0,
        0.0,      0.0,               0.0, 1.0,
        1.0 / j,  0.0,               0.0, -damping / j,
    ]);
    let b = DVector::from_row_slice(&[0.0, wn * wn, 0.0, 0.0]);
    #[rustfmt::skip]
    let c = DMatrix::from_row_slice(3, 4, &[
        0.0, 0.0, 1.0, 0.0,
        0.0, 0.0, 0.0, 1.0,
        1.0, 0.0, 0.0, 0.0,
    ]);
    StateSpace::new(a, b, c, DVector::zeros(3))
}

/// The longest internal step of the Hill muscle's integration (s): the fastest dynamics
/// are the arm's, J / K_B2 = 0.096 s, and H_lad's, 1 / wn = 0.37 s.
pub const HILL_INTEGRATION_STEP: f64 = 0.005;

/// The longest communication step the Hill muscle takes (s): 20,000 internal steps.
pub const MAX_HILL_STEP: f64 = 100.0;

/// Which muscle the plant runs (`muscleModel`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum MuscleModel {
    /// eq 5.8: T_beta = H_lad(W_PD), linear, integrated exactly
    Linear,
    /// eq 5: T_beta = g(W_PD) F_ma + F_mp, integrated by Runge-Kutta
    Hill,
}

impl MuscleModel {
    pub fn from_index(index: i32) -> Result<MuscleModel, String> {
        match index {
            0 => Ok(MuscleModel::Linear),
            1 => Ok(MuscleModel::Hill),
            other => Err(format!(
                "parameter muscleModel must be 0 (linear, eq 5.8) or 1 (Hill, eq 5), got {other}"
            )),
        }
    }
}

/// The FesPlant model: parameters, inputs and the state [T_beta, dT_beta/dt, position,
/// velocity] (for the Hill muscle the first two are H_lad's output and its rate), and
/// the muscle's fitness.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct FesPlant {
    pub arm_robot: ArmRobotParameters,
    pub muscle: MuscleParameters,
    /// 0 linear (eq 5.8), 1 Hill (eq 5)
    pub muscle_model: i32,
    pub fatigue: FatigueParameters,
    /// the muscle fitness, which scales the active torque; not reset by `reset`
    pub fitness: f64,
    /// the stimulation held over the last step, whose recruitment is `activation`
    pub last_stimulation: f64,
    /// the step the Hill muscle integrates over: the first one, kept for every later
    /// step equal to it within [`STEP_REUSE_TOLERANCE`] (as the linear muscle keeps its
    /// discretisation), so that a master's rounding of t_{n+1} - t_n changes nothing
    pub hill_step: Option<f64>,
    /// W_PD, the stimulation input, held over each step
    pub stimulation: f64,
    /// while true over a step, the arm is back at rest at the start of the line at its end
    pub reset: bool,
    pub state: [f64; 4],
    /// the virtual patient's noise, effort and disturbance (all off by default)
    pub patient: PatientParameters,
    /// their generator, torque, trial clock and the measured outputs
    pub patient_state: PatientState,
    #[serde(skip)]
    discrete: Option<DiscretePlant>,
    /// the patient's torque input column for the discretisation's step
    #[serde(skip)]
    torque_column: Option<(f64, [f64; 4])>,
    #[serde(skip)]
    discretisations: u64,
}

impl Default for FesPlant {
    fn default() -> Self {
        FesPlant {
            arm_robot: ArmRobotParameters::default(),
            muscle: MuscleParameters::default(),
            muscle_model: 0,
            fatigue: FatigueParameters::default(),
            fitness: 1.0,
            last_stimulation: 0.0,
            hill_step: None,
            stimulation: 0.0,
            reset: false,
            state: [0.0; 4],
            patient: PatientParameters::default(),
            patient_state: PatientState::default(),
            discrete: None,
            torque_column: None,
            discretisations: 0,
        }
    }
}

impl FesPlant {
    /// Continuous-time model from W_PD to [position, velocity, torque] ([`dynamics`]).
    pub fn state_space(&self) -> StateSpace {
        dynamics(&self.arm_robot, &self.muscle)
    }

    fn discrete_for(&mut self, step: f64) -> Result<&DiscretePlant, String> {
        if !self.discrete.as_ref().is_some_and(|d| d.serves(step)) {
            self.discrete = None;
            self.discrete = Some(DiscretePlant::new(&self.arm_robot, &self.muscle, step)?);
            self.discretisations += 1;
        }
        self.discrete
            .as_ref()
            .ok_or_else(|| "no discretisation".to_string())
    }

    /// How many times the discretisation was computed since initialisation (for the
    /// bench and the tests of step reuse).
    pub fn discretisations(&self) -> u64 {
        self.discretisations
    }

    /// Advance the state over `step` with the stimulation held (or reset to rest). The
    /// fitness moves on in either case: the reset returns the arm to rest, not the muscle.
    pub fn advance(&mut self, step: f64) -> Result<(), String> {
        let model = MuscleModel::from_index(self.muscle_model)?;
        let w = self.stimulation;
        self.last_stimulation = w;
        // the recruitment drives the fitness only: computed when fatigue is on
        let activation = if self.fatigue.enabled {
            self.activation()
        } else {
            0.0
        };
        if model == MuscleModel::Hill
            && !self
                .hill_step
                .is_some_and(|h| (h - step).abs() <= STEP_REUSE_TOLERANCE * h)
        {
            self.hill_step = Some(step);
        }
        let step = match model {
            MuscleModel::Hill => self.hill_step.unwrap_or(step),
            MuscleModel::Linear => step,
        };
        let fatigue = self.fatigue.enabled.then_some(self.fatigue);
        let fitness = self.fitness;
        let mean_fitness = fatigue.map_or(1.0, |f| f.mean_over(fitness, activation, step));
        // the patient's own torque, held over the step (0 unless switched on)
        let patient_torque = if self.patient.torque_on() {
            self.patient_state.torque(&self.patient)
        } else {
            0.0
        };
        if self.reset {
            self.state = [0.0; 4];
        } else {
            let x = self.state;
            self.state = match model {
                MuscleModel::Linear => {
                    let mut next = self.discrete_for(step)?.next(&x, mean_fitness * w);
                    if patient_torque != 0.0 {
                        let column = self.torque_column_for(step)?;
                        for (n, c) in next.iter_mut().zip(column) {
                            *n += c * patient_torque;
                        }
                    }
                    next
                }
                MuscleModel::Hill => {
                    if !(step <= MAX_HILL_STEP) {
                        return Err(format!(
                            "communicationStepSize = {step} s: the Hill muscle (muscleModel = 1) integrates steps of at most {MAX_HILL_STEP} s"
                        ));
                    }
                    let fitness_at =
                        |t: f64| fatigue.map_or(1.0, |f| f.after(fitness, activation, t));
                    hill_step(
                        &self.arm_robot,
                        &self.muscle,
                        x,
                        deliverable(w),
                        fitness_at,
                        patient_torque,
                        step,
                    )
                }
            };
        }
        if let Some(f) = fatigue {
            self.fitness = f.after(fitness, activation, step);
        }
        let truth = [self.position(), self.velocity()];
        self.patient_state
            .after_step(&self.patient, step, self.reset, truth);
        Ok(())
    }

    fn torque_column_for(&mut self, step: f64) -> Result<[f64; 4], String> {
        match self.torque_column {
            Some((h, column)) if (h - step).abs() <= STEP_REUSE_TOLERANCE * h => Ok(column),
            _ => {
                let column = torque_input_column(&self.arm_robot, &self.muscle, step)?;
                self.torque_column = Some((step, column));
                Ok(column)
            }
        }
    }

    /// The measured position: the true one plus the sensor's noise.
    pub fn measured_position(&self) -> f64 {
        self.patient_state.measured[0]
    }
    /// The measured velocity: the true one plus the estimate's noise.
    pub fn measured_velocity(&self) -> f64 {
        self.patient_state.measured[1]
    }
    /// The patient's own torque (effort and random torque) at the current point, held
    /// over the coming step (N.m).
    pub fn patient_torque(&self) -> f64 {
        self.patient_state.torque(&self.patient)
    }

    pub fn position(&self) -> f64 {
        self.state[POSITION]
    }
    pub fn velocity(&self) -> f64 {
        self.state[VELOCITY]
    }
    /// The recruitment H_irc / a1 of the stimulation held over the last step (for the
    /// linear muscle, of |W_PD|: what tires it).
    pub fn activation(&self) -> f64 {
        match MuscleModel::from_index(self.muscle_model) {
            Ok(MuscleModel::Hill) => self.muscle.hill.activation(self.last_stimulation),
            _ => self.muscle.hill.activation(self.last_stimulation.abs()),
        }
    }

    /// T_beta: for the Hill muscle eq 5 at the current state.
    pub fn torque(&self) -> f64 {
        match MuscleModel::from_index(self.muscle_model) {
            Ok(MuscleModel::Hill) => self.muscle.hill.torque(
                self.state[TORQUE],
                self.fitness,
                self.position(),
                self.velocity(),
            ),
            _ => self.state[TORQUE],
        }
    }
}

/// The Hill muscle and the arm over one step, the pulse width `u` held, by classical
/// Runge-Kutta over internal steps of at most [`HILL_INTEGRATION_STEP`]. The state is
/// [z, dz/dt, position, velocity], z = H_lad(H_irc(u)) (N.m):
/// z'' = wn^2 (H_irc(u) - z) - 2 zeta wn z',
/// J p'' + K_B2 p' = fitness z F_ma(v) + F_mp(p) + patient_torque (held).
pub fn hill_step(
    arm_robot: &ArmRobotParameters,
    muscle: &MuscleParameters,
    x: [f64; 4],
    u: f64,
    fitness_at: impl Fn(f64) -> f64,
    patient_torque: f64,
    step: f64,
) -> [f64; 4] {
    let hill: &HillParameters = &muscle.hill;
    let recruited = hill.recruitment(u);
    let (wn, zeta) = (muscle.natural_frequency, muscle.damping_ratio);
    let j = arm_robot.total_inertia();
    let damping = arm_robot.virtual_damping;
    let derivative = |t: f64, s: &[f64; 4]| -> [f64; 4] {
        let muscle_torque = hill.torque(s[0], fitness_at(t), s[2], s[3]);
        // added only when there is one, so that the patient's absence changes no bit
        let torque = if patient_torque != 0.0 {
            muscle_torque + patient_torque
        } else {
            muscle_torque
        };
        [
            s[1],
            wn * wn * (recruited - s[0]) - 2.0 * zeta * wn * s[1],
            s[3],
            (torque - damping * s[3]) / j,
        ]
    };
    let substeps = (step / HILL_INTEGRATION_STEP).ceil().max(1.0) as usize;
    let dt = step / substeps as f64;
    let mut s = x;
    for n in 0..substeps {
        let t = n as f64 * dt;
        let along = |s: &[f64; 4], k: &[f64; 4], c: f64| -> [f64; 4] {
            [
                s[0] + c * k[0],
                s[1] + c * k[1],
                s[2] + c * k[2],
                s[3] + c * k[3],
            ]
        };
        let k1 = derivative(t, &s);
        let k2 = derivative(t + dt / 2.0, &along(&s, &k1, dt / 2.0));
        let k3 = derivative(t + dt / 2.0, &along(&s, &k2, dt / 2.0));
        let k4 = derivative(t + dt, &along(&s, &k3, dt));
        for i in 0..4 {
            s[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }
    s
}

/// The plant's variable table, the single truth for its modelDescription.
static VARIABLES: &[Variable<FesPlant>] =
    crate::variables::variable_table!(FesPlant, position: POSITION, velocity: VELOCITY);

impl Model for FesPlant {
    const MODEL_NAME: &'static str = "FesPlant";
    const MODEL_IDENTIFIER: &'static str = "FesPlant";
    const DESCRIPTION: &'static str = "Hill-type muscle, linearised (eq 5.8, the default) or whole (eq 5, muscleModel = 1, with optional fatigue), in series with the arm-robot interaction model (eqs 2-4) of the FES + PULSR rehabilitation scheme";
    const VARIABLE_STEP: bool = true;

    fn variables() -> &'static [Variable<Self>] {
        VARIABLES
    }

    fn units() -> &'static [Unit] {
        crate::variables::UNITS
    }

    fn default_experiment() -> DefaultExperiment {
        DefaultExperiment {
            start_time: 0.0,
            stop_time: 10.0,
            step_size: 0.05,
        }
    }

    fn exit_initialization(
        &mut self,
        _start_time: f64,
        _stop_time: Option<f64>,
    ) -> Result<(), String> {
        self.arm_robot.validate()?;
        self.muscle.validate()?;
        MuscleModel::from_index(self.muscle_model)?;
        self.fatigue.validate()?;
        self.patient.validate()?;
        self.fitness = if self.fatigue.enabled {
            self.fatigue.initial_fitness
        } else {
            1.0
        };
        self.last_stimulation = 0.0;
        self.hill_step = None;
        self.discrete = None;
        self.torque_column = None;
        self.discretisations = 0;
        self.patient_state = PatientState::start(&self.patient, [self.position(), self.velocity()]);
        Ok(())
    }

    fn do_step(&mut self, _time: f64, step: f64, _events: &mut Events) -> Result<(), StepError> {
        self.advance(step).map_err(StepError::Error)?;
        if self.state.iter().all(|x| x.is_finite()) && self.fitness.is_finite() {
            Ok(())
        } else {
            Err(StepError::Error("the plant state became non-finite".into()))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Closed-form unit-step response of position for zeta = 1:
    /// Y(s) = K / (s^2 (s + a)^2 (s + b)), K = wn^2 / J, a = wn, b = K_B2 / J,
    /// by partial fractions.
    fn step_position(t: f64, wn: f64, j: f64, damping: f64) -> f64 {
        let k = wn * wn / j;
        let (a, b) = (wn, damping / j);
        let c1 = k / (a * a * b);
        let c2 = k * (-2.0 / (a * a * a * b) - 1.0 / (a * a * b * b));
        let d1 = k / (a * a * (b - a));
        let d2 = k * (2.0 / (a * a * a * (b - a)) - 1.0 / (a * a * (b - a) * (b - a)));
        let f = k / (b * b * (a - b) * (a - b));
        c1 * t + c2 + d1 * t * (-a * t).exp() + d2 * (-a * t).exp() + f * (-b * t).exp()
    }

    /// Its derivative, the velocity.
    fn step_velocity(t: f64, wn: f64, j: f64, damping: f64) -> f64 {
        let k = wn * wn / j;
        let (a, b) = (wn, damping / j);
        let c1 = k / (a * a * b);
        let d1 = k / (a * a * (b - a));
        let d2 = k * (2.0 / (a * a * a * (b - a)) - 1.0 / (a * a * (b - a) * (b - a)));
        let f = k / (b * b * (a - b) * (a - b));
        c1 + d1 * (1.0 - a * t) * (-a * t).exp() - a * d2 * (-a * t).exp() - b * f * (-b * t).exp()
    }

    #[test]
    fn unit_step_matches_closed_form() {
        let mut plant = FesPlant::default();
        let (wn, j, damping) = (
            plant.muscle.natural_frequency,
            plant.arm_robot.total_inertia(),
            plant.arm_robot.virtual_damping,
        );
        plant.stimulation = 1.0;
        let h = 0.05;
        let mut worst: f64 = 0.0;
        for n in 1..=400 {
            plant.advance(h).unwrap();
            let t = n as f64 * h;
            worst = worst.max((plant.position() - step_position(t, wn, j, damping)).abs());
            worst = worst.max((plant.velocity() - step_velocity(t, wn, j, damping)).abs());
        }
        assert!(worst < 1e-12, "worst deviation {worst:e}");
    }

    #[test]
    fn held_ramp_matches_superposition_of_closed_form_steps() {
        // Input W(t_k) = 0.3 t_k held over each step: a staircase, whose exact response
        // is the sum of closed-form step responses of height 0.3 h delayed by t_k.
        let mut plant = FesPlant::default();
        let (wn, j, damping) = (
            plant.muscle.natural_frequency,
            plant.arm_robot.total_inertia(),
            plant.arm_robot.virtual_damping,
        );
        let h = 0.05;
        let slope = 0.3;
        let mut worst: f64 = 0.0;
        for n in 0..200 {
            plant.stimulation = slope * n as f64 * h;
            plant.advance(h).unwrap();
            let t = (n + 1) as f64 * h;
            // steps of height slope*h at t_k = k h for k = 1..=n (the k = 0 step has height 0)
            let expected: f64 = (1..=n)
                .map(|k| slope * h * step_position(t - k as f64 * h, wn, j, damping))
                .sum();
            worst = worst.max((plant.position() - expected).abs());
        }
        assert!(worst < 1e-12, "worst deviation {worst:e}");
    }

    #[test]
    fn steps_equal_to_the_last_bits_share_one_discretisation() {
        // libcosim passes h as a difference of integer-nanosecond time points converted to
        // seconds: steps between 0.04999999999998 and 0.05000000000001
        let jittered = [
            0.05,
            0.04999999999998,
            0.05000000000001,
            0.049999999999999989,
            0.05,
        ];
        let mut plant = FesPlant::default();
        let mut reference = FesPlant::default();
        plant.stimulation = 1.0;
        reference.stimulation = 1.0;
        for n in 0..400 {
            plant.advance(jittered[n % jittered.len()]).unwrap();
            reference.advance(0.05).unwrap();
        }
        assert_eq!(plant.discretisations(), 1);
        assert_eq!(plant.state, reference.state);
        // a step that really differs gets its own discretisation
        plant.advance(0.05 * (1.0 + 1e-6)).unwrap();
        assert_eq!(plant.discretisations(), 2);
    }

    #[test]
    fn hill_muscle_with_small_signals_is_eq_5_8() {
        // at small pulse widths the recruitment curve is its tangent a1 a2 / (1 + a3) and
        // F_ma stays at F_ma(0); the defaults make the product 1, so the Hill plant's
        // response is the linear plant's (exact, closed form above) to within O(u)
        let u = 1e-4;
        let mut hill = FesPlant {
            muscle_model: 1,
            ..FesPlant::default()
        };
        let mut linear = FesPlant::default();
        hill.stimulation = u;
        linear.stimulation = u;
        let mut worst: f64 = 0.0;
        let mut largest: f64 = 0.0;
        for _ in 0..200 {
            hill.advance(0.05).unwrap();
            linear.advance(0.05).unwrap();
            worst = worst.max((hill.position() - linear.position()).abs());
            largest = largest.max(linear.position().abs());
        }
        assert!(
            worst < 1e-3 * largest,
            "relative deviation {:e}",
            worst / largest
        );
        // and at half the pulse width range it is not linear: the model is really eq 5.
        // (At the steady velocity the recruitment's convexity, +33 % of torque, and the
        // force-velocity loss, -25 %, nearly cancel: the positions differ by about 1 %;
        // the torque is checked against eq 5 at the state.)
        let mut hill = FesPlant {
            muscle_model: 1,
            ..FesPlant::default()
        };
        let mut linear = FesPlant::default();
        hill.stimulation = 0.5;
        linear.stimulation = 0.5;
        for _ in 0..200 {
            hill.advance(0.05).unwrap();
            linear.advance(0.05).unwrap();
        }
        let relative = (hill.position() - linear.position()).abs() / linear.position();
        assert!(relative > 0.005, "relative deviation {relative}");
        let p = &hill.muscle.hill;
        let e = (p.a2 * 0.5).exp();
        let recruited = p.a1 * (e - 1.0) / (e + p.a3);
        assert!(
            (hill.state[TORQUE] - recruited).abs() < 1e-6,
            "H_lad has settled"
        );
        let v = -hill.velocity() / p.max_velocity;
        let eq_5 = hill.state[TORQUE] * (0.54 * (5.69 * v + 0.51f64).atan() + 0.745);
        assert!((hill.torque() - eq_5).abs() < 1e-15);
        assert!(
            (recruited / 0.5 - 1.0).abs() > 0.3,
            "the recruitment is nonlinear there"
        );
    }

    #[test]
    fn hill_integration_converges() {
        // the same run with internal steps 8 times shorter: RK4's error falls by 8^4
        let run = |step: f64, n: usize| {
            let mut plant = FesPlant {
                muscle_model: 1,
                ..FesPlant::default()
            };
            plant.muscle.hill.passive_torque = 0.2;
            let mut out = Vec::new();
            for k in 0..n {
                plant.stimulation = 0.4 + 0.3 * (k as f64 * step).sin();
                plant.advance(step).unwrap();
                out.push(plant.state);
            }
            out
        };
        let coarse = run(0.05, 200);
        let fine: Vec<[f64; 4]> = {
            // 0.05 split into 8 communication steps of 0.00625 with the input held over 0.05
            let mut plant = FesPlant {
                muscle_model: 1,
                ..FesPlant::default()
            };
            plant.muscle.hill.passive_torque = 0.2;
            let mut out = Vec::new();
            for k in 0..200 {
                plant.stimulation = 0.4 + 0.3 * (k as f64 * 0.05).sin();
                for _ in 0..8 {
                    plant.advance(0.05 / 8.0).unwrap();
                }
                out.push(plant.state);
            }
            out
        };
        let worst = coarse
            .iter()
            .zip(&fine)
            .map(|(a, b)| (0..4).map(|i| (a[i] - b[i]).abs()).fold(0.0, f64::max))
            .fold(0.0, f64::max);
        assert!(worst < 1e-9, "worst {worst:e}");
    }

    #[test]
    fn fitness_falls_under_held_stimulation_and_survives_the_reset() {
        let mut plant = FesPlant {
            muscle_model: 1,
            ..FesPlant::default()
        };
        plant.fatigue.enabled = true;
        plant.exit_initialization(0.0, None).unwrap();
        let u = 0.6;
        plant.stimulation = u;
        let p = &plant.muscle.hill;
        let e = (p.a2 * u).exp();
        let a = (e - 1.0) / (e + p.a3);
        // the exponential solution, written out: rate k, target f_inf
        let k = a / 30.0 + (1.0 - a) / 50.0;
        let target = (0.2 * a / 30.0 + (1.0 - a) / 50.0) / k;
        for n in 1..=600 {
            plant.advance(0.05).unwrap();
            let exact = target + (1.0 - target) * (-k * n as f64 * 0.05).exp();
            assert!(
                (plant.fitness - exact).abs() < 1e-12,
                "{n}: {} vs {exact}",
                plant.fitness
            );
        }
        assert!((plant.activation() - a).abs() < 1e-15);
        // a tired muscle pushes less than a fresh one for the same stimulation
        let tired = plant.fitness;
        assert!(tired < 0.8, "{tired}");
        plant.reset = true;
        plant.advance(0.05).unwrap();
        assert_eq!(plant.state, [0.0; 4]);
        assert!(plant.fitness < tired, "the reset does not rest the muscle");
        // at rest (no stimulation) it recovers towards 1 with the recovery time constant
        plant.reset = false;
        plant.stimulation = 0.0;
        let start = plant.fitness;
        for _ in 0..200 {
            plant.advance(0.05).unwrap();
        }
        let exact = 1.0 - (1.0 - start) * (-10.0f64 / 50.0).exp();
        assert!((plant.fitness - exact).abs() < 1e-12);
    }

    #[test]
    fn the_hill_muscle_ignores_a_masters_rounding_of_the_step() {
        let jittered = [
            0.05,
            0.04999999999998,
            0.05000000000001,
            0.049999999999999989,
        ];
        let mut plant = FesPlant {
            muscle_model: 1,
            ..FesPlant::default()
        };
        let mut reference = FesPlant {
            muscle_model: 1,
            ..FesPlant::default()
        };
        for n in 0..400 {
            let u = 0.3 + 0.2 * (n as f64 * 0.1).sin();
            plant.stimulation = u;
            reference.stimulation = u;
            plant.advance(jittered[n % jittered.len()]).unwrap();
            reference.advance(0.05).unwrap();
        }
        assert_eq!(plant.state, reference.state);
    }

    #[test]
    fn fatigue_scales_the_linear_muscle() {
        // constant fitness (tiny stimulation, slow fatigue): the response is fitness times
        let mut plant = FesPlant::default();
        plant.fatigue.enabled = true;
        plant.fatigue.initial_fitness = 0.5;
        plant.fatigue.fatigue_time_constant = 1e12;
        plant.fatigue.recovery_time_constant = 1e12;
        plant.exit_initialization(0.0, None).unwrap();
        let mut fresh = FesPlant::default();
        plant.stimulation = 0.2;
        fresh.stimulation = 0.2;
        for _ in 0..100 {
            plant.advance(0.05).unwrap();
            fresh.advance(0.05).unwrap();
        }
        assert!((plant.position() - 0.5 * fresh.position()).abs() < 1e-9 * fresh.position());
        // a step too long to integrate is refused, not attempted
        let mut long = FesPlant {
            muscle_model: 1,
            ..FesPlant::default()
        };
        assert!(long.advance(1e300).unwrap_err().contains("at most 100 s"));
        assert!(long.advance(f64::NAN).is_err());
        // an unknown muscle model is named
        let mut bad = FesPlant {
            muscle_model: 2,
            ..FesPlant::default()
        };
        assert!(
            bad.exit_initialization(0.0, None)
                .unwrap_err()
                .contains("muscleModel")
        );
    }

    fn virtual_patient() -> PatientParameters {
        PatientParameters {
            position_noise: 0.0005,
            velocity_noise: 0.005,
            noise_seed: 17,
            effort_torque: 0.05,
            effort_duration: 10.0,
            disturbance_torque: 0.005,
            disturbance_bandwidth: 1.0,
        }
    }

    /// A run of `points` steps of 0.05 s with a sinusoidal stimulation and a reset every
    /// 201st step: [measured position, measured velocity, true position, true velocity].
    fn run_patient(plant: &mut FesPlant, points: usize) -> Vec<[f64; 4]> {
        plant.exit_initialization(0.0, None).unwrap();
        let mut out = Vec::new();
        for k in 0..points {
            plant.reset = k % 201 == 200;
            plant.stimulation = 0.3 + 0.2 * (k as f64 * 0.05).sin();
            plant.advance(0.05).unwrap();
            out.push([
                plant.measured_position(),
                plant.measured_velocity(),
                plant.position(),
                plant.velocity(),
            ]);
        }
        out
    }

    #[test]
    fn a_constant_torque_at_the_arm_moves_it_as_the_closed_form_says() {
        // from rest with no stimulation, J p'' + K_B2 p' = tau:
        // p(t) = tau / K_B2 (t - J / K_B2 (1 - exp(-K_B2 t / J)))
        let plant = FesPlant::default();
        let (j, k) = (
            plant.arm_robot.total_inertia(),
            plant.arm_robot.virtual_damping,
        );
        let discrete = DiscretePlant::new(&plant.arm_robot, &plant.muscle, 0.05).unwrap();
        let column = torque_input_column(&plant.arm_robot, &plant.muscle, 0.05).unwrap();
        let tau = 0.05;
        let mut x = [0.0; 4];
        let mut worst: f64 = 0.0;
        for n in 1..=200 {
            let next = discrete.next(&x, 0.0);
            x = [0.0, 1.0, 2.0, 3.0].map(|i: f64| next[i as usize] + column[i as usize] * tau);
            let t = n as f64 * 0.05;
            let exact = tau / k * (t - j / k * (1.0 - (-k * t / j).exp()));
            let exact_velocity = tau / k * (1.0 - (-k * t / j).exp());
            worst = worst
                .max((x[POSITION] - exact).abs())
                .max((x[VELOCITY] - exact_velocity).abs());
        }
        assert!(worst < 1e-13, "worst {worst:e}");
    }

    #[test]
    fn both_muscles_carry_the_patients_effort_alike() {
        // with no stimulation and no passive torque the Hill muscle pulls nothing, so both
        // plants are the arm under the patient's effort: the linear one exact, the Hill one
        // by Runge-Kutta
        let patient = PatientParameters {
            effort_torque: -0.05,
            ..PatientParameters::default()
        };
        let mut linear = FesPlant {
            patient,
            ..FesPlant::default()
        };
        let mut hill = FesPlant {
            patient,
            muscle_model: 1,
            ..FesPlant::default()
        };
        for plant in [&mut linear, &mut hill] {
            plant.exit_initialization(0.0, None).unwrap();
        }
        let mut largest: f64 = 0.0;
        for _ in 0..200 {
            linear.advance(0.05).unwrap();
            hill.advance(0.05).unwrap();
            assert!((linear.position() - hill.position()).abs() < 1e-9);
            largest = largest.max(linear.position().abs());
        }
        // the resisting effort moved the arm backwards
        assert!(largest > 0.01 && linear.position() < 0.0, "{largest}");
        // with fatigue on as well, the run is finite and the effort still acts
        let mut tired = FesPlant {
            patient: virtual_patient(),
            muscle_model: 1,
            ..FesPlant::default()
        };
        tired.fatigue.enabled = true;
        let series = run_patient(&mut tired, 600);
        assert!(series.iter().flatten().all(|x| x.is_finite()));
        assert!(tired.fitness < 1.0);
    }

    #[test]
    fn the_same_seed_gives_the_same_patient_and_noise_is_as_large_as_asked() {
        let mut a = FesPlant {
            patient: virtual_patient(),
            ..FesPlant::default()
        };
        let mut b = a.clone();
        let first = run_patient(&mut a, 2000);
        let second = run_patient(&mut b, 2000);
        assert_eq!(first, second);
        // a state saved mid-run (as fmi2SerializeFMUstate does, through JSON) and
        // restored repeats the same numbers
        let mut c = FesPlant {
            patient: virtual_patient(),
            ..FesPlant::default()
        };
        c.exit_initialization(0.0, None).unwrap();
        let mut continued = Vec::new();
        let mut saved = None;
        for k in 0..400 {
            if k == 150 {
                saved = Some(serde_json_roundtrip(&c));
            }
            c.reset = k % 201 == 200;
            c.stimulation = 0.3 + 0.2 * (k as f64 * 0.05).sin();
            c.advance(0.05).unwrap();
            if k >= 150 {
                continued.push(c.measured_position());
            }
        }
        let mut restored = saved.unwrap();
        let mut again = Vec::new();
        for k in 150..400 {
            restored.reset = k % 201 == 200;
            restored.stimulation = 0.3 + 0.2 * (k as f64 * 0.05).sin();
            restored.advance(0.05).unwrap();
            again.push(restored.measured_position());
        }
        assert_eq!(continued, again);
        // another seed, another patient
        let mut other = FesPlant {
            patient: PatientParameters {
                noise_seed: 18,
                ..virtual_patient()
            },
            ..FesPlant::default()
        };
        assert_ne!(run_patient(&mut other, 10)[0], first[0]);
        // the noise's standard deviations, from the measured minus the true outputs
        let n = first.len() as f64;
        let sd =
            |i: usize| (first.iter().map(|r| (r[i] - r[i + 2]).powi(2)).sum::<f64>() / n).sqrt();
        // 2000 samples: the sample standard deviation is within 3 % (2 sigma) of the true one
        assert!((sd(0) / 0.0005 - 1.0).abs() < 0.05, "{}", sd(0));
        assert!((sd(1) / 0.005 - 1.0).abs() < 0.05, "{}", sd(1));
    }

    fn serde_json_roundtrip(plant: &FesPlant) -> FesPlant {
        let text = serde_json::to_string(plant).unwrap();
        serde_json::from_str(&text).unwrap()
    }

    #[test]
    fn the_effort_repeats_in_every_trial_and_the_disturbance_does_not() {
        let mut plant = FesPlant {
            patient: PatientParameters {
                position_noise: 0.0,
                velocity_noise: 0.0,
                ..virtual_patient()
            },
            ..FesPlant::default()
        };
        plant.exit_initialization(0.0, None).unwrap();
        // two trials of 200 steps, each followed by a reset step
        let mut torques = vec![Vec::new(), Vec::new()];
        for trial in 0..2 {
            for k in 0..=200 {
                plant.reset = k == 200;
                if k < 200 {
                    torques[trial].push(plant.patient_torque());
                }
                plant.advance(0.05).unwrap();
            }
        }
        let effort = |k: usize| {
            0.05 * (std::f64::consts::PI * k as f64 * 0.05 / 10.0)
                .sin()
                .powi(2)
        };
        let differences: Vec<f64> = (0..200).map(|k| torques[0][k] - torques[1][k]).collect();
        // the effort is the same in both, the random torques differ
        assert!(differences.iter().any(|d| d.abs() > 1e-3));
        let mean_0 = (0..200).map(|k| torques[0][k] - effort(k)).sum::<f64>() / 200.0;
        assert!(mean_0.abs() < 0.005, "{mean_0}");
    }

    #[test]
    fn reset_returns_to_rest_and_cache_follows_step_size() {
        let mut plant = FesPlant::default();
        plant.stimulation = 1.0;
        plant.advance(0.05).unwrap();
        plant.advance(0.1).unwrap();
        assert!(plant.position() > 0.0);
        plant.reset = true;
        plant.advance(0.05).unwrap();
        assert_eq!(plant.state, [0.0; 4]);
    }
}
