//! The arm-robot interaction model of eqs 2 to 4.

use serde::{Deserialize, Serialize};

/// Eq 4's printed inertia term b_a3 + K_M2 (kg m^2).
pub const PAPER_TOTAL_INERTIA: f64 = 0.5571;
/// The smallest total inertia b_a3 + K_M2 accepted (kg m^2): a thousandth of the
/// paper's 0.5571. Below it the arm's time constant J / K_B2 would be far faster than
/// any communication step.
pub const MIN_TOTAL_INERTIA: f64 = 1e-3;

/// Eq 4's printed damping term K_B2.
pub const PAPER_DAMPING: f64 = 5.78;

/// Table 1's anthropometric data, the elbow angle at which eq 3 is evaluated and the
/// robot's virtual mass and damping gains.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ArmRobotParameters {
    /// m_f: mass of forearm (kg)
    pub forearm_mass: f64,
    /// l_f1: olecranon joint to forearm centre of gravity (m)
    pub forearm_length_to_centre: f64,
    /// l_f2: forearm centre of gravity to thumb web (m)
    pub forearm_length_from_centre: f64,
    /// l_u1: shoulder joint to upper-arm centre of gravity (m); not in eq 3
    pub upper_arm_length_to_centre: f64,
    /// l_u2: upper-arm centre of gravity to olecranon (m); not in eq 3
    pub upper_arm_length_from_centre: f64,
    /// I_f: inertia of forearm (kg m^2)
    pub forearm_inertia: f64,
    /// I_e: moment of forearm (kg m^2)
    pub forearm_moment: f64,
    /// gamma: constrained forearm elevation angle (rad)
    pub elevation_angle: f64,
    /// elbow angle theta_f at which eq 3's c_f is evaluated (rad)
    pub elbow_angle: f64,
    /// K_M2: the robot end-effector's virtual mass gain (kg m^2)
    pub virtual_mass: f64,
    /// K_B2: the robot end-effector's virtual damping gain (N m s)
    pub virtual_damping: f64,
}

impl ArmRobotParameters {
    /// Eq 3: b_a3 = m_f l_f1^2 + I_f + I_e (s_gamma / (1 - c_f^2 c_gamma^2))^2.
    pub fn b_a3(&self) -> f64 {
        let c_f = self.elbow_angle.cos();
        let c_gamma = self.elevation_angle.cos();
        let s_gamma = self.elevation_angle.sin();
        let region = s_gamma / (1.0 - c_f * c_f * c_gamma * c_gamma);
        self.forearm_mass * self.forearm_length_to_centre.powi(2)
            + self.forearm_inertia
            + self.forearm_moment * region * region
    }

    /// The s^2 coefficient of eq 2's denominator, b_a3 + K_M2.
    pub fn total_inertia(&self) -> f64 {
        self.b_a3() + self.virtual_mass
    }

    /// Parameter check for fmi2ExitInitializationMode; names the parameter.
    pub fn validate(&self) -> Result<(), String> {
        self.validate_as("")
    }

    /// The same, naming each parameter with `prefix` (the controller's copy of these
    /// parameters is `plantModel.*`).
    pub fn validate_as(&self, prefix: &str) -> Result<(), String> {
        let non_negative = [
            ("m_f", self.forearm_mass),
            ("I_f", self.forearm_inertia),
            ("I_e", self.forearm_moment),
            ("K_B2", self.virtual_damping),
        ];
        for (name, value) in non_negative {
            if !(value >= 0.0) {
                return Err(format!(
                    "parameter {prefix}{name} must be >= 0, got {value}"
                ));
            }
        }
        for (name, value) in [
            ("l_f1", self.forearm_length_to_centre),
            ("l_f2", self.forearm_length_from_centre),
            ("l_u1", self.upper_arm_length_to_centre),
            ("l_u2", self.upper_arm_length_from_centre),
        ] {
            if !(value > 0.0) {
                return Err(format!("parameter {prefix}{name} must be > 0, got {value}"));
            }
        }
        let c = self.elbow_angle.cos() * self.elevation_angle.cos();
        if (1.0 - c * c).abs() < 1e-12 {
            return Err(format!(
                "parameters {prefix}elbowAngle = {} and {prefix}gamma = {} make eq 3's 1 - c_f^2 c_gamma^2 zero",
                self.elbow_angle, self.elevation_angle
            ));
        }
        let inertia = self.total_inertia();
        if !(inertia >= MIN_TOTAL_INERTIA) {
            return Err(format!(
                "the total inertia b_a3 + K_M2 must be >= {MIN_TOTAL_INERTIA} kg m^2, got {inertia} (b_a3 = {}, parameter {prefix}K_M2 = {})",
                self.b_a3(),
                self.virtual_mass
            ));
        }
        Ok(())
    }
}

impl Default for ArmRobotParameters {
    /// Table 1 at elbow angle 0, with K_M2 and K_B2 chosen so that eq 2 becomes eq 4
    /// exactly: b_a3 = 0.84 * 0.203^2 + 0.12 + 0.15 * (sin 1.0472 / (1 - cos^2 1.0472))^2
    /// = 0.3546..., so K_M2 = 0.5571 - b_a3 = 0.2024... and K_B2 = 5.78.
    fn default() -> Self {
        let mut p = ArmRobotParameters {
            forearm_mass: 0.84,
            forearm_length_to_centre: 0.203,
            forearm_length_from_centre: 0.203,
            upper_arm_length_to_centre: 0.154,
            upper_arm_length_from_centre: 0.154,
            forearm_inertia: 0.12,
            forearm_moment: 0.15,
            elevation_angle: 1.0472,
            elbow_angle: 0.0,
            virtual_mass: 0.0,
            virtual_damping: PAPER_DAMPING,
        };
        p.virtual_mass = PAPER_TOTAL_INERTIA - p.b_a3();
        p
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_reproduce_eq_4() {
        let p = ArmRobotParameters::default();
        // b_a3 by hand: 0.84 * 0.041209 + 0.12 + 0.15 * (0.8660254 / 0.75)^2
        let by_hand = 0.84 * 0.203 * 0.203
            + 0.12
            + 0.15 * ((1.0472f64).sin() / (1.0 - (1.0472f64).cos().powi(2))).powi(2);
        assert!((p.b_a3() - by_hand).abs() < 1e-15);
        assert!((p.b_a3() - 0.35461).abs() < 1e-4, "b_a3 = {}", p.b_a3());
        assert!((p.total_inertia() - 0.5571).abs() < 1e-15);
        assert_eq!(p.virtual_damping, 5.78);
    }

    #[test]
    fn refuses_non_positive_inertia() {
        let p = ArmRobotParameters {
            virtual_mass: -1.0,
            ..Default::default()
        };
        let e = p.validate().unwrap_err();
        assert!(e.contains("K_M2"), "{e}");
    }
}
