//! The muscle's parameters: the linearised Hill-type muscle of eqs 5.7 and 5.8, and the
//! whole Hill-type model of eq 5 ([`HillParameters`]).

use crate::hill::HillParameters;

use serde::{Deserialize, Serialize};

/// Parameters of T_beta / W_PD = wn^2 / (s^2 + 2 zeta wn s + wn^2).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MuscleParameters {
    /// wn (rad/s); eq 5.8: wn^2 = 7.129
    pub natural_frequency: f64,
    /// zeta; eq 5.8: 2 zeta wn = 5.34 with wn^2 = 7.129 gives zeta = 1 (critically damped, eq 5.3)
    pub damping_ratio: f64,
    /// eqs 5.2, 5.4 and 5.5 (the Hill muscle, `muscleModel = 1`, and the controller's
    /// inverse-dynamics linearisation)
    pub hill: HillParameters,
}

impl Default for MuscleParameters {
    fn default() -> Self {
        MuscleParameters {
            natural_frequency: 7.129f64.sqrt(),
            damping_ratio: 1.0,
            hill: HillParameters::default(),
        }
    }
}

impl MuscleParameters {
    pub fn validate(&self) -> Result<(), String> {
        self.validate_as("")
    }

    /// The same, naming each parameter with `prefix`.
    pub fn validate_as(&self, prefix: &str) -> Result<(), String> {
        if !(self.natural_frequency > 0.0) {
            return Err(format!(
                "parameter {prefix}wn must be > 0, got {}",
                self.natural_frequency
            ));
        }
        if !(self.damping_ratio > 0.0) {
            return Err(format!(
                "parameter {prefix}zeta must be > 0, got {}",
                self.damping_ratio
            ));
        }
        self.hill.validate_as(prefix)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_reproduce_eq_5_8() {
        let m = MuscleParameters::default();
        assert!((m.natural_frequency.powi(2) - 7.129).abs() < 1e-12);
        // 2 zeta wn = 5.34 as printed (to the paper's 3 significant figures)
        assert!((2.0 * m.damping_ratio * m.natural_frequency - 5.34).abs() < 0.005);
    }
}
