//! Muscle and arm-robot in series, exact over each communication step.

use crate::arm_robot::ArmRobotParameters;
use crate::muscle::MuscleParameters;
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

/// The FesPlant model: parameters, inputs and the state [T_beta, dT_beta/dt, position, velocity].
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct FesPlant {
    pub arm_robot: ArmRobotParameters,
    pub muscle: MuscleParameters,
    /// W_PD, the stimulation input, held over each step
    pub stimulation: f64,
    /// while true over a step, the arm is back at rest at the start of the line at its end
    pub reset: bool,
    pub state: [f64; 4],
    #[serde(skip)]
    discrete: Option<DiscretePlant>,
    #[serde(skip)]
    discretisations: u64,
}

impl Default for FesPlant {
    fn default() -> Self {
        FesPlant {
            arm_robot: ArmRobotParameters::default(),
            muscle: MuscleParameters::default(),
            stimulation: 0.0,
            reset: false,
            state: [0.0; 4],
            discrete: None,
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

    /// Advance the state over `step` with the stimulation held (or reset to rest).
    pub fn advance(&mut self, step: f64) -> Result<(), String> {
        if self.reset {
            self.state = [0.0; 4];
            return Ok(());
        }
        let w = self.stimulation;
        let x = self.state;
        self.state = self.discrete_for(step)?.next(&x, w);
        Ok(())
    }

    pub fn position(&self) -> f64 {
        self.state[POSITION]
    }
    pub fn velocity(&self) -> f64 {
        self.state[VELOCITY]
    }
    pub fn torque(&self) -> f64 {
        self.state[TORQUE]
    }
}

impl Model for FesPlant {
    const MODEL_NAME: &'static str = "FesPlant";
    const MODEL_IDENTIFIER: &'static str = "FesPlant";
    const DESCRIPTION: &'static str = "Linearised Hill-type muscle (eq 5.8) in series with the arm-robot interaction model (eqs 2-4) of the FES + PULSR rehabilitation scheme";
    const VARIABLE_STEP: bool = true;

    fn variables() -> &'static [Variable<Self>] {
        crate::variables::VARIABLES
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
        self.discrete = None;
        self.discretisations = 0;
        Ok(())
    }

    fn do_step(&mut self, _time: f64, step: f64, _events: &mut Events) -> Result<(), StepError> {
        self.advance(step).map_err(StepError::Error)?;
        if self.state.iter().all(|x| x.is_finite()) {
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
