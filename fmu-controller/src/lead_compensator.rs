//! The feedback controller: lead compensator of eqs 6 to 8,
//! W_PD / U = Kp (tau s + 1) / (varpi tau s + 1), tau = Kd / Kp.

use linear_dynamics::{Discretisation, StateSpace};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// Gains of the lead compensator. The paper omits them; eq 9 pins them down:
/// its numerator 14.26 s + 71.29 = 7.129 (2 s + 10) gives Kp = 10, Kd = 2, and its
/// s^5 coefficient 0.005571 = 0.5571 varpi tau gives varpi tau = 0.01, varpi = 0.05.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LeadGains {
    pub kp: f64,
    pub kd: f64,
    pub varpi: f64,
}

impl Default for LeadGains {
    fn default() -> Self {
        LeadGains {
            kp: 10.0,
            kd: 2.0,
            varpi: 0.05,
        }
    }
}

impl LeadGains {
    pub fn tau(&self) -> f64 {
        self.kd / self.kp
    }

    pub fn validate(&self) -> Result<(), String> {
        if !(self.kp > 0.0) {
            return Err(format!("parameter Kp must be > 0, got {}", self.kp));
        }
        if !(self.kd > 0.0) {
            return Err(format!("parameter Kd must be > 0, got {}", self.kd));
        }
        if !(self.varpi > 0.0 && self.varpi < 1.0) {
            return Err(format!(
                "parameter varpi must be in (0, 1) (eq 7), got {}",
                self.varpi
            ));
        }
        Ok(())
    }

    /// Continuous-time state space: with T = varpi tau,
    /// (tau s + 1)/(T s + 1) = tau/T + (1 - tau/T)/(T s + 1).
    pub fn state_space(&self) -> StateSpace {
        let tau = self.tau();
        let t = self.varpi * tau;
        StateSpace::new(
            DMatrix::from_element(1, 1, -1.0 / t),
            DVector::from_element(1, 1.0 / t),
            DMatrix::from_element(1, 1, self.kp * (1.0 - tau / t)),
            DVector::from_element(1, self.kp * tau / t),
        )
    }

    /// Numerator and denominator of eq 6, highest power first.
    pub fn transfer_function(&self) -> (Vec<f64>, Vec<f64>) {
        let tau = self.tau();
        (vec![self.kp * tau, self.kp], vec![self.varpi * tau, 1.0])
    }
}

/// The lead compensator discretised at the communication step, with its one state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LeadCompensator {
    a: f64,
    b: f64,
    c: f64,
    d: f64,
    pub state: f64,
}

impl LeadCompensator {
    pub fn new(gains: &LeadGains, step: f64, method: Discretisation) -> Result<Self, String> {
        let discrete = gains.state_space().discretise(step, method).map_err(|e| {
            format!(
                "the lead compensator (parameters Kp = {}, Kd = {}, varpi = {}) cannot be discretised: {e}",
                gains.kp, gains.kd, gains.varpi
            )
        })?;
        let (a, b, c, d) = (
            discrete.a[(0, 0)],
            discrete.b[0],
            discrete.c[(0, 0)],
            discrete.d[0],
        );
        // Kp = Kd = 1e308 overflow here: the stimulation would be 0 for the whole run
        if ![a, b, c, d].iter().all(|x| x.is_finite()) {
            return Err(format!(
                "the lead compensator (parameters Kp = {}, Kd = {}, varpi = {}) at the step {step} s has coefficients that are not finite numbers (A = {a}, B = {b}, C = {c}, D = {d}); give smaller gains",
                fmi_boundary::model::short_number(gains.kp),
                fmi_boundary::model::short_number(gains.kd),
                fmi_boundary::model::short_number(gains.varpi)
            ));
        }
        Ok(LeadCompensator {
            a,
            b,
            c,
            d,
            state: 0.0,
        })
    }

    /// W_PD at the current sample for the error input u (direct feedthrough).
    pub fn output(&self, u: f64) -> f64 {
        self.c * self.state + self.d * u
    }

    /// Advance one step with u held.
    pub fn advance(&mut self, u: f64) {
        self.state = self.a * self.state + self.b * u;
    }

    pub fn clear(&mut self) {
        self.state = 0.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use linear_dynamics::{Polynomial, unity_feedback};

    #[test]
    fn closed_loop_with_paper_plant_gives_eq_9() {
        let gains = LeadGains::default();
        let (lead_num, lead_den) = gains.transfer_function();
        // Paper plant: muscle 7.129/(s^2 + 5.34 s + 7.129) (eq 5.8), arm-robot 1/(0.5571 s^2 + 5.78 s) (eq 4)
        let muscle_num = Polynomial::new(&[7.129]);
        let muscle_den = Polynomial::new(&[1.0, 2.0 * 7.129f64.sqrt(), 7.129]);
        let arm_den = Polynomial::new(&[0.5571, 5.78, 0.0]);
        let forward_num = Polynomial::new(&lead_num).multiply(&muscle_num);
        let forward_den = Polynomial::new(&lead_den)
            .multiply(&muscle_den)
            .multiply(&arm_den);
        let (num, den) = unity_feedback(&forward_num, &forward_den);
        let paper_num = [14.26, 71.29];
        let paper_den = [0.005571, 0.6447, 9.103, 35.25, 55.46, 71.29];
        assert_eq!(num.0.len(), 2);
        assert_eq!(den.0.len(), 6);
        // the paper prints four significant figures: agree to 0.1 %
        for (ours, paper) in num
            .0
            .iter()
            .zip(paper_num)
            .chain(den.0.iter().zip(paper_den))
        {
            assert!(
                ((ours - paper) / paper).abs() < 1e-3,
                "ours {ours} vs paper {paper}"
            );
        }
    }

    #[test]
    fn discretised_lead_keeps_dc_gain_kp() {
        for method in [Discretisation::Tustin, Discretisation::ZeroOrderHold] {
            let lead = LeadCompensator::new(&LeadGains::default(), 0.05, method).unwrap();
            let dc = lead.c * lead.b / (1.0 - lead.a) + lead.d;
            assert!((dc - 10.0).abs() < 1e-12, "{method:?}: {dc}");
        }
    }

    #[test]
    fn gains_whose_discretisation_overflows_are_refused_naming_them() {
        let gains = LeadGains {
            kp: 1e308,
            kd: 1e308,
            varpi: 0.05,
        };
        assert!(gains.validate().is_ok());
        let e = LeadCompensator::new(&gains, 0.05, Discretisation::Tustin).unwrap_err();
        assert!(
            e.contains("Kp = 1e308, Kd = 1e308, varpi = 0.05") && e.contains("not finite numbers"),
            "{e}"
        );
        // the paper's gains are fine
        let paper = LeadGains {
            kp: 10.0,
            kd: 2.0,
            varpi: 0.05,
        };
        assert!(LeadCompensator::new(&paper, 0.05, Discretisation::Tustin).is_ok());
    }
}
