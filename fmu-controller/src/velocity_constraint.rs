//! The learning velocity constraint of section 3.3.3: a D-ILC on the constraint V
//! (eq 15) switched by the bounded error algorithm (eqs 17, 18), applied to the PD
//! output by SAT (eq 19).

use serde::{Deserialize, Serialize};

/// Which update of V between trials.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum UpdateRule {
    /// Scalar: V_{k+1} = V_k + psi (r_max - max_i r_k(i)). Tightens V when the limit
    /// is exceeded and relaxes it while below. The default.
    Peak,
    /// Eqs 15, 17, 18 as printed: vector V, elementwise V_{k+1}(i) = V_k(i) +/- psi e_k(i)
    /// with e_k(i) = r_max - r_k(i), the sign chosen by eq 17; SAT at max(V_{k+1}).
    /// As printed, eq 18 loosens the bound when it is violated (e_k < 0 there).
    Paper,
}

impl UpdateRule {
    pub fn from_index(index: i32) -> UpdateRule {
        if index == 1 {
            UpdateRule::Paper
        } else {
            UpdateRule::Peak
        }
    }
}

/// Eq 17 read for r_min = 0 (no movement): the bound holds when every speed is
/// strictly below r_max and none is below r_min. The lower side is taken as
/// non-strict, r_i >= r_min: the arm starts each trial at rest (r = 0 at t = 0), so a
/// strict reading would declare every trial violated.
pub fn bound_holds(speeds: &[f64], velocity_limit: f64) -> bool {
    let minimum_speed = 0.0;
    speeds
        .iter()
        .all(|r| *r < velocity_limit && *r >= minimum_speed)
}

/// The constraint learner's memory, carried from trial to trial.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VelocityConstraint {
    pub rule: UpdateRule,
    /// psi, the slow derivative learning gain (ours: 10, the paper gives none)
    pub psi: f64,
    /// r_max: the identified (or given) patient-specific maximum velocity
    pub velocity_limit: f64,
    /// V_0: the initial constraint
    pub initial_constraint: f64,
    /// The SAT level in force (max of `profile` for the paper rule)
    pub level: f64,
    /// V as a vector over the trial's samples (the paper rule's; the peak rule's level at
    /// every sample)
    pub profile: Vec<f64>,
}

impl VelocityConstraint {
    pub fn new(
        rule: UpdateRule,
        psi: f64,
        velocity_limit: f64,
        initial_constraint: f64,
        samples: usize,
    ) -> Self {
        VelocityConstraint {
            rule,
            psi,
            velocity_limit,
            initial_constraint,
            level: initial_constraint.max(0.0),
            profile: vec![initial_constraint.max(0.0); samples],
        }
    }

    /// Update V from the speeds |velocity| of the trial just run.
    pub fn update(&mut self, speeds: &[f64]) {
        match self.rule {
            UpdateRule::Peak => {
                let peak = speeds.iter().fold(0.0f64, |m, r| m.max(*r));
                self.level = (self.level + self.psi * (self.velocity_limit - peak)).max(0.0);
                // V over the samples is the level at each (read by FMI 3.0's trialConstraint)
                self.profile.fill(self.level);
            }
            UpdateRule::Paper => {
                let sign = if bound_holds(speeds, self.velocity_limit) {
                    1.0
                } else {
                    -1.0
                };
                for (v, r) in self.profile.iter_mut().zip(speeds) {
                    *v = (*v + sign * self.psi * (self.velocity_limit - r)).max(0.0);
                }
                self.level = self.profile.iter().fold(0.0f64, |m, v| m.max(*v));
            }
        }
    }

    /// Eq 19: SAT of the PD output at the level in force.
    pub fn saturate(&self, pd_output: f64) -> f64 {
        pd_output.clamp(-self.level, self.level)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn peak_rule_tightens_when_violated_and_relaxes_below() {
        let mut c = VelocityConstraint::new(UpdateRule::Peak, 10.0, 0.5, 0.4, 3);
        c.update(&[0.0, 0.52, 0.3]);
        assert!((c.level - (0.4 - 10.0 * 0.02)).abs() < 1e-12);
        c.update(&[0.0, 0.49, 0.3]);
        assert!((c.level - (0.2 + 10.0 * 0.01)).abs() < 1e-12);
        // never below zero
        c.update(&[0.0, 5.0, 0.3]);
        assert_eq!(c.level, 0.0);
    }

    #[test]
    fn paper_rule_as_printed() {
        // bound holds (all below 0.5, at rest at t = 0): eq 15, V(i) + psi (r_max - r(i))
        let mut c = VelocityConstraint::new(UpdateRule::Paper, 1.0, 0.5, 0.4, 3);
        c.update(&[0.0, 0.45, 0.3]);
        let expected = [0.4 + 0.5, 0.4 + 0.05, 0.4 + 0.2];
        for (v, e) in c.profile.iter().zip(expected) {
            assert!((v - e).abs() < 1e-12);
        }
        assert!((c.level - 0.9).abs() < 1e-12);
        // violated (0.6 > 0.5): eq 18, V(i) - psi (r_max - r(i)), which raises V where r > r_max
        let mut c = VelocityConstraint::new(UpdateRule::Paper, 1.0, 0.5, 0.4, 3);
        c.update(&[0.0, 0.6, 0.3]);
        let expected: [f64; 3] = [0.4 - 0.5, 0.4 + 0.1, 0.4 - 0.2];
        for (v, e) in c.profile.iter().zip(expected) {
            assert!((v - e.max(0.0)).abs() < 1e-12);
        }
        assert!((c.level - 0.5).abs() < 1e-12);
    }

    #[test]
    fn eq_17_reading() {
        assert!(bound_holds(&[0.0, 0.2, 0.49], 0.5));
        assert!(!bound_holds(&[0.0, 0.5], 0.5));
    }

    #[test]
    fn saturation_is_symmetric() {
        let c = VelocityConstraint::new(UpdateRule::Peak, 1.0, 0.5, 0.3, 1);
        assert_eq!(c.saturate(0.7), 0.3);
        assert_eq!(c.saturate(-0.7), -0.3);
        assert_eq!(c.saturate(0.1), 0.1);
    }
}
