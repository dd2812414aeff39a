//! The paper's whole muscle (section 3.2): the Hill-type model of eq 5,
//! T_beta = g(W_PD) F_ma(v) + F_mp(l), with g the Hammerstein model of eq 5.1 (the
//! isometric recruitment curve H_irc of eq 5.2 followed by the linear activation
//! dynamics H_lad of eq 5.3), the force-velocity factor F_ma of eq 5.4 and the
//! force-length term F_mp of eq 5.5; and the muscle fitness of Riener and Veltink's
//! fatigue model. Plain functions of numbers: the plant integrates them, the
//! controller's inverse-dynamics linearisation (eq 5.6) inverts them.
//!
//! Readings of the printed equations (documented in the FMU's index.html):
//! * Stimulation is the pulse width, normalised by the stimulator's largest
//!   (0 = no pulse, 1 = the largest); the frequency and amplitude are fixed (50 Hz, 5 mA,
//!   section 4). A negative W_PD stimulates nothing (one stimulated muscle, no
//!   antagonist channel); values above 1 deliver 1.
//! * Eq 5.4's "normalised velocity", printed as a displacement ratio, is read as the
//!   muscle's lengthening velocity over its maximum shortening velocity. The printed
//!   coefficients confirm the reading: F_ma(0) = 0.99967 (isometric) and
//!   F_ma(-1) = -0.00025 (no force at the maximum shortening velocity). The stimulated
//!   muscle shortens as the arm moves forward along the task line, so
//!   v = -velocity / maxVelocity.
//! * Eq 5.5's normalised length is the muscle length over the length of peak force,
//!   l = (restLength - position) / maxLength. Eq 5 adds F_mp, a number between 0 and 1,
//!   to a torque: it is given a scale, `passiveTorque` (N.m), 0 by default.

use serde::{Deserialize, Serialize};

/// F_ma is kept at or above this where the controller divides by it (eq 5.6): at the
/// maximum shortening velocity the muscle has no force left to ask for.
pub const MIN_FORCE_VELOCITY_FACTOR: f64 = 0.05;

/// Eqs 5.2, 5.4 and 5.5's parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HillParameters {
    /// a1 (N.m): the recruitment curve's asymptote, the largest isometric torque
    pub a1: f64,
    /// a2: the curve's rate per unit normalised pulse width
    pub a2: f64,
    /// a3: the curve's shape (> 1 gives a sigmoid with an inflection at ln(a3) / a2)
    pub a3: f64,
    /// eq 5.4's 0.54, 5.69, 0.51 and 0.745
    pub force_velocity_gain: f64,
    pub force_velocity_slope: f64,
    pub force_velocity_shift: f64,
    pub force_velocity_offset: f64,
    /// the arm velocity along the task line at which the muscle shortens at its
    /// maximum velocity (m/s)
    pub max_velocity: f64,
    /// epsilon of eq 5.5, the shape factor of the force-length relation
    pub epsilon: f64,
    /// the muscle length at the start of the task line (m)
    pub rest_length: f64,
    /// the length at which eq 5.5 peaks, which normalises the length (m)
    pub max_length: f64,
    /// the torque F_mp = 1 stands for (N.m)
    pub passive_torque: f64,
}

/// The small-signal gain of the default recruitment curve times F_ma(0): the
/// defaults make dT_beta/dW_PD at rest 1, eq 5.8's static gain.
pub const DEFAULT_A1: f64 = 2.0;
pub const DEFAULT_A3: f64 = 4.0;

impl Default for HillParameters {
    fn default() -> Self {
        let mut p = HillParameters {
            a1: DEFAULT_A1,
            a2: 0.0,
            a3: DEFAULT_A3,
            force_velocity_gain: 0.54,
            force_velocity_slope: 5.69,
            force_velocity_shift: 0.51,
            force_velocity_offset: 0.745,
            max_velocity: 1.0,
            // Thelen (2003)'s active force-length curve exp(-(l - 1)^2 / 0.45)
            epsilon: 0.45f64.sqrt(),
            rest_length: 0.44,
            max_length: 0.3,
            passive_torque: 0.0,
        };
        // a1 a2 / (1 + a3) F_ma(0) = 1
        p.a2 = (1.0 + p.a3) / (p.a1 * p.force_velocity(0.0));
        p
    }
}

impl HillParameters {
    /// Eq 5.2 with W_PD clamped to the pulse widths a stimulator delivers, [0, 1]:
    /// a1 (e^{a2 u} - 1) / (e^{a2 u} + a3), in N.m.
    pub fn recruitment(&self, stimulation: f64) -> f64 {
        let u = deliverable(stimulation);
        let e = (self.a2 * u).exp();
        self.a1 * (e - 1.0) / (e + self.a3)
    }

    /// The largest torque the recruitment curve gives (at u = 1).
    pub fn max_recruitment(&self) -> f64 {
        self.recruitment(1.0)
    }

    /// The recruitment as the fraction of the muscle recruited, H_irc / a1, in [0, 1).
    pub fn activation(&self, stimulation: f64) -> f64 {
        self.recruitment(stimulation) / self.a1
    }

    /// H_irc^-1: the pulse width that recruits `torque` (N.m), with
    /// e^{a2 u} = (1 + a3 y) / (1 - y), y = torque / a1. Outside [0, H_irc(1)] no
    /// deliverable pulse width gives it: an error naming the range.
    pub fn inverse_recruitment(&self, torque: f64) -> Result<f64, String> {
        let top = self.max_recruitment();
        if !(torque >= 0.0 && torque <= top) {
            return Err(format!(
                "H_irc^-1({torque}): the recruitment curve reaches [0, {top}] N.m over pulse widths 0 to 1"
            ));
        }
        let y = torque / self.a1;
        let u = ((1.0 + self.a3 * y) / (1.0 - y)).ln() / self.a2;
        Ok(u.clamp(0.0, 1.0))
    }

    /// Eq 5.4: F_ma(v) = 0.54 atan(5.69 v + 0.51) + 0.745, v the normalised lengthening
    /// velocity.
    pub fn force_velocity(&self, normalised_velocity: f64) -> f64 {
        self.force_velocity_gain
            * (self.force_velocity_slope * normalised_velocity + self.force_velocity_shift).atan()
            + self.force_velocity_offset
    }

    /// Eq 5.5: F_mp(l) = exp(-((l - 1) / epsilon)^2), l the normalised length.
    pub fn force_length(&self, normalised_length: f64) -> f64 {
        (-((normalised_length - 1.0) / self.epsilon).powi(2)).exp()
    }

    /// The muscle's normalised lengthening velocity at the arm velocity `velocity`.
    pub fn normalised_velocity(&self, velocity: f64) -> f64 {
        -velocity / self.max_velocity
    }

    /// The muscle's normalised length at the arm position `position`.
    pub fn normalised_length(&self, position: f64) -> f64 {
        (self.rest_length - position) / self.max_length
    }

    /// F_ma at the arm velocity, never below 0 (past the maximum shortening velocity
    /// the muscle pushes nothing).
    pub fn active_factor(&self, velocity: f64) -> f64 {
        self.force_velocity(self.normalised_velocity(velocity))
            .max(0.0)
    }

    /// passiveTorque F_mp at the arm position (N.m).
    pub fn passive(&self, position: f64) -> f64 {
        self.passive_torque * self.force_length(self.normalised_length(position))
    }

    /// Eq 5: T_beta = fitness g F_ma + F_mp, for the activated torque `activated` (the
    /// output of H_lad, N.m) at the arm's position and velocity.
    pub fn torque(&self, activated: f64, fitness: f64, position: f64, velocity: f64) -> f64 {
        fitness * activated * self.active_factor(velocity) + self.passive(position)
    }

    /// The inverse-dynamics linearisation of eq 5.6 as one static map: the pulse width
    /// for which the muscle, at this position and velocity, would give the torque
    /// `demand` once its activation dynamics settle: H_irc^-1((W_PD - F_mp) / F_ma).
    /// Demands beyond what it can give get the nearest deliverable pulse width (0 or 1).
    /// A non-finite demand or measurement gets no stimulation.
    pub fn linearise(&self, demand: f64, position: f64, velocity: f64) -> f64 {
        if !(demand.is_finite() && position.is_finite() && velocity.is_finite()) {
            return 0.0;
        }
        let factor = self.active_factor(velocity).max(MIN_FORCE_VELOCITY_FACTOR);
        let wanted = (demand - self.passive(position)) / factor;
        if !wanted.is_finite() {
            return 0.0;
        }
        let top = self.max_recruitment();
        self.inverse_recruitment(wanted.clamp(0.0, top))
            .unwrap_or(0.0)
    }

    /// The inverse of [`linearise`](Self::linearise): the torque demand W_PD that the
    /// pulse width `stimulation` stands for at this position and velocity,
    /// F_mp + F_ma H_irc(u). For a demand the muscle can give it is the demand itself; a
    /// demand below the passive torque (the muscle cannot push) or beyond the curve's top
    /// comes back as the nearest it can give. A non-finite measurement gives 0.
    pub fn delivered(&self, stimulation: f64, position: f64, velocity: f64) -> f64 {
        if !(position.is_finite() && velocity.is_finite()) {
            return 0.0;
        }
        let factor = self.active_factor(velocity).max(MIN_FORCE_VELOCITY_FACTOR);
        self.passive(position) + factor * self.recruitment(stimulation)
    }

    pub fn validate_as(&self, prefix: &str) -> Result<(), String> {
        let checks: [(&str, f64, bool, &str); 12] = [
            ("a1", self.a1, self.a1 > 0.0, "> 0"),
            ("a2", self.a2, self.a2 > 0.0, "> 0"),
            ("a3", self.a3, self.a3 > -1.0 && self.a3.is_finite(), "> -1"),
            (
                "forceVelocityGain",
                self.force_velocity_gain,
                self.force_velocity_gain.is_finite(),
                "finite",
            ),
            (
                "forceVelocitySlope",
                self.force_velocity_slope,
                self.force_velocity_slope.is_finite(),
                "finite",
            ),
            (
                "forceVelocityShift",
                self.force_velocity_shift,
                self.force_velocity_shift.is_finite(),
                "finite",
            ),
            (
                "forceVelocityOffset",
                self.force_velocity_offset,
                self.force_velocity_offset.is_finite(),
                "finite",
            ),
            (
                "maxVelocity",
                self.max_velocity,
                self.max_velocity > 0.0 && self.max_velocity.is_finite(),
                "> 0",
            ),
            (
                "epsilon",
                self.epsilon,
                self.epsilon > 0.0 && self.epsilon.is_finite(),
                "> 0",
            ),
            (
                "restLength",
                self.rest_length,
                self.rest_length.is_finite(),
                "finite",
            ),
            (
                "maxLength",
                self.max_length,
                self.max_length > 0.0 && self.max_length.is_finite(),
                "> 0",
            ),
            (
                "passiveTorque",
                self.passive_torque,
                self.passive_torque.is_finite(),
                "finite",
            ),
        ];
        for (name, value, ok, expected) in checks {
            if !ok {
                return Err(format!(
                    "parameter {prefix}{name} must be {expected}, got {value}"
                ));
            }
        }
        if !(self.a2 <= 700.0) {
            return Err(format!(
                "parameter {prefix}a2 must be <= 700 (e^a2 must be finite), got {}",
                self.a2
            ));
        }
        Ok(())
    }
}

/// A stimulator delivers pulse widths between none and its largest.
pub fn deliverable(stimulation: f64) -> f64 {
    if stimulation.is_finite() {
        stimulation.clamp(0.0, 1.0)
    } else {
        0.0
    }
}

/// Riener and Veltink (1998)'s muscle fitness: with a the activation,
/// dfitness/dt = (minimumFitness - fitness) a / fatigueTimeConstant
///             + (1 - fitness) (1 - a) / recoveryTimeConstant.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FatigueParameters {
    pub enabled: bool,
    pub minimum_fitness: f64,
    /// (s)
    pub fatigue_time_constant: f64,
    /// (s)
    pub recovery_time_constant: f64,
    /// the fitness at the start of the simulation
    pub initial_fitness: f64,
}

impl Default for FatigueParameters {
    fn default() -> Self {
        FatigueParameters {
            enabled: false,
            minimum_fitness: 0.2,
            fatigue_time_constant: 30.0,
            recovery_time_constant: 50.0,
            initial_fitness: 1.0,
        }
    }
}

impl FatigueParameters {
    /// dfitness/dt at this fitness and activation (a in [0, 1]).
    pub fn rate(&self, fitness: f64, activation: f64) -> f64 {
        (self.minimum_fitness - fitness) * activation / self.fatigue_time_constant
            + (1.0 - fitness) * (1.0 - activation) / self.recovery_time_constant
    }

    /// At a constant activation the ODE is linear in the fitness: its rate
    /// k = a / T_fat + (1 - a) / T_rec and its target
    /// f_inf = (f_min a / T_fat + (1 - a) / T_rec) / k.
    fn rate_and_target(&self, activation: f64) -> (f64, f64) {
        let a = activation.clamp(0.0, 1.0);
        let k = a / self.fatigue_time_constant + (1.0 - a) / self.recovery_time_constant;
        let target = (self.minimum_fitness * a / self.fatigue_time_constant
            + (1.0 - a) / self.recovery_time_constant)
            / k;
        (k, target)
    }

    /// The fitness after `duration` at a constant activation:
    /// fitness(t) = f_inf + (f_0 - f_inf) e^{-k t}.
    pub fn after(&self, fitness: f64, activation: f64, duration: f64) -> f64 {
        let (k, target) = self.rate_and_target(activation);
        target + (fitness - target) * (-k * duration).exp()
    }

    /// The mean fitness over `duration` from `fitness` at a constant activation (the
    /// integral of [`FatigueParameters::after`] over the step, divided by it).
    pub fn mean_over(&self, fitness: f64, activation: f64, duration: f64) -> f64 {
        let (k, target) = self.rate_and_target(activation);
        let x = k * duration;
        let share = if x > 1e-8 {
            -(-x).exp_m1() / x
        } else {
            1.0 - x / 2.0
        };
        target + (fitness - target) * share
    }

    pub fn validate(&self) -> Result<(), String> {
        if !(self.minimum_fitness >= 0.0 && self.minimum_fitness <= 1.0) {
            return Err(format!(
                "parameter minimumFitness must be in [0, 1], got {}",
                self.minimum_fitness
            ));
        }
        for (name, value) in [
            ("fatigueTimeConstant", self.fatigue_time_constant),
            ("recoveryTimeConstant", self.recovery_time_constant),
        ] {
            if !(value > 0.0 && value.is_finite()) {
                return Err(format!("parameter {name} must be > 0 s, got {value}"));
            }
        }
        if !(self.initial_fitness >= self.minimum_fitness && self.initial_fitness <= 1.0) {
            return Err(format!(
                "parameter initialFitness must be in [minimumFitness, 1] = [{}, 1], got {}",
                self.minimum_fitness, self.initial_fitness
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_give_eq_5_8s_gain_at_rest() {
        let p = HillParameters::default();
        // dH_irc/du at 0 = a1 a2 / (1 + a3), by hand
        let slope = p.a1 * p.a2 / (1.0 + p.a3);
        assert!((slope * p.force_velocity(0.0) - 1.0).abs() < 1e-12);
        // and numerically, by a central difference of the curve itself
        let h = 1e-6;
        let numeric = (p.recruitment(h) - p.recruitment(0.0)) / h;
        assert!(
            (numeric - slope).abs() < 1e-5 * slope,
            "{numeric} vs {slope}"
        );
    }

    #[test]
    fn recruitment_curve_closed_form_and_its_inverse() {
        let p = HillParameters {
            a1: 3.0,
            a2: 4.0,
            a3: 10.0,
            ..HillParameters::default()
        };
        for i in 0..=100 {
            let u = i as f64 / 100.0;
            let e = (4.0 * u).exp();
            assert!((p.recruitment(u) - 3.0 * (e - 1.0) / (e + 10.0)).abs() < 1e-14);
        }
        // H_irc(H_irc^-1(v)) = v over the whole reachable range
        let top = p.max_recruitment();
        let mut worst: f64 = 0.0;
        for i in 0..=1000 {
            let v = top * i as f64 / 1000.0;
            let u = p.inverse_recruitment(v).unwrap();
            assert!((0.0..=1.0).contains(&u));
            worst = worst.max((p.recruitment(u) - v).abs());
        }
        assert!(worst < 1e-12, "worst {worst:e}");
        // outside it, a clear error naming the range
        for v in [-0.1, top * 1.0001, f64::NAN, 3.0] {
            let e = p.inverse_recruitment(v).unwrap_err();
            assert!(
                e.contains("H_irc^-1") && e.contains(&format!("{top}")),
                "{e}"
            );
        }
        // a negative pulse width stimulates nothing, above 1 delivers 1
        assert_eq!(p.recruitment(-0.5), 0.0);
        assert_eq!(p.recruitment(2.0), p.recruitment(1.0));
        assert_eq!(p.recruitment(f64::NAN), 0.0);
    }

    #[test]
    fn force_velocity_and_force_length_closed_forms() {
        let p = HillParameters::default();
        // eq 5.4 by hand at a few points
        for v in [-1.0, -0.3, 0.0, 0.2, 1.0] {
            let expected = 0.54 * (5.69 * v + 0.51f64).atan() + 0.745;
            assert!((p.force_velocity(v) - expected).abs() < 1e-15);
        }
        // the reading: isometric ~1, no force at maximum shortening
        assert!((p.force_velocity(0.0) - 1.0).abs() < 5e-4);
        assert!(p.force_velocity(-1.0).abs() < 5e-4);
        assert_eq!(p.active_factor(2.0 * p.max_velocity), 0.0);
        // eq 5.5: 1 at l = 1, e^-1 one epsilon away
        assert_eq!(p.force_length(1.0), 1.0);
        assert!((p.force_length(1.0 + p.epsilon) - (-1.0f64).exp()).abs() < 1e-15);
        assert!((p.force_length(1.0 - p.epsilon) - (-1.0f64).exp()).abs() < 1e-15);
        // the normalisations
        assert!((p.normalised_length(p.rest_length - p.max_length) - 1.0).abs() < 1e-15);
        assert_eq!(p.normalised_velocity(p.max_velocity), -1.0);
    }

    #[test]
    fn linearisation_inverts_the_static_muscle() {
        let p = HillParameters {
            passive_torque: 0.3,
            ..HillParameters::default()
        };
        // with the activation settled (H_lad's static gain is 1), the torque the
        // muscle gives for the linearised pulse width is the demand
        for (demand, position, velocity) in [
            (0.2, 0.0, 0.0),
            (0.5, 0.1, 0.03),
            (0.35, 0.25, -0.02),
            (0.9, 0.14, 0.1),
        ] {
            let u = p.linearise(demand, position, velocity);
            let torque = p.torque(p.recruitment(u), 1.0, position, velocity);
            assert!((torque - demand).abs() < 1e-12, "{demand}: {torque}");
        }
        // demands it cannot give: the nearest deliverable pulse width, finite
        assert!((p.linearise(100.0, 0.0, 0.0) - 1.0).abs() < 1e-12);
        assert_eq!(p.linearise(-5.0, 0.0, 0.0), 0.0);
        assert_eq!(p.linearise(f64::NAN, 0.0, 0.0), 0.0);
        assert_eq!(p.linearise(0.2, 0.0, f64::INFINITY), 0.0);
        assert_eq!(p.linearise(0.2, f64::NAN, 0.0), 0.0);
    }

    #[test]
    fn delivered_demand_is_what_the_linearised_pulse_width_gives() {
        let p = HillParameters {
            passive_torque: 0.3,
            ..HillParameters::default()
        };
        for (position, velocity) in [(0.0, 0.0), (0.1, 0.03), (0.25, -0.02), (0.14, 0.1)] {
            let passive = p.passive(position);
            let top = passive + p.active_factor(velocity) * p.max_recruitment();
            for demand in [
                -1.0,
                passive - 0.01,
                passive,
                passive + 0.05,
                0.5 * (passive + top),
                top,
                top + 1.0,
            ] {
                let u = p.linearise(demand, position, velocity);
                let delivered = p.delivered(u, position, velocity);
                // a demand the muscle can give comes back; below or above, the nearest bound
                let expected = demand.clamp(passive, top);
                assert!(
                    (delivered - expected).abs() < 1e-12,
                    "{demand} at ({position}, {velocity}): {delivered}, not {expected}"
                );
                // and it is the torque eq 5 gives for u once the activation settles
                let torque = p.torque(p.recruitment(u), 1.0, position, velocity);
                assert!((torque - delivered).abs() < 1e-12);
            }
        }
        assert_eq!(p.delivered(0.5, f64::NAN, 0.0), 0.0);
    }

    #[test]
    fn fitness_under_constant_activation_is_the_exponential() {
        let f = FatigueParameters::default();
        // integrate the ODE by small explicit steps and compare with the closed form
        for a in [0.0, 0.3, 1.0] {
            let mut fitness: f64 = 0.9;
            let dt = 1e-4;
            for _ in 0..(60.0 / dt) as usize {
                // midpoint rule
                let mid = fitness + 0.5 * dt * f.rate(fitness, a);
                fitness += dt * f.rate(mid, a);
            }
            let exact = f.after(0.9, a, 60.0);
            assert!(
                (fitness - exact).abs() < 1e-9,
                "a = {a}: {fitness} vs {exact}"
            );
        }
        // full activation: towards 0.2 with time constant 30 s
        let exact = 0.2 + (1.0 - 0.2) * (-60.0f64 / 30.0).exp();
        assert!((f.after(1.0, 1.0, 60.0) - exact).abs() < 1e-15);
        // rest: back towards 1 with time constant 50 s
        let exact = 1.0 - (1.0 - 0.4) * (-20.0f64 / 50.0).exp();
        assert!((f.after(0.4, 0.0, 20.0) - exact).abs() < 1e-15);
        // the mean over a step is the integral of the closed form
        let n = 100_000;
        let mean: f64 = (0..n)
            .map(|i| f.after(0.7, 0.5, 2.0 * (i as f64 + 0.5) / n as f64))
            .sum::<f64>()
            / n as f64;
        assert!((f.mean_over(0.7, 0.5, 2.0) - mean).abs() < 1e-10);
    }

    #[test]
    fn bad_parameters_are_named() {
        let p = HillParameters {
            a2: -1.0,
            ..HillParameters::default()
        };
        assert!(
            p.validate_as("plantModel.")
                .unwrap_err()
                .contains("plantModel.a2 must be > 0")
        );
        let p = HillParameters {
            a3: -1.0,
            ..HillParameters::default()
        };
        assert!(p.validate_as("").unwrap_err().contains("a3 must be > -1"));
        let f = FatigueParameters {
            initial_fitness: 0.1,
            ..FatigueParameters::default()
        };
        assert!(f.validate().unwrap_err().contains("initialFitness"));
        assert!(HillParameters::default().validate_as("").is_ok());
    }
}
