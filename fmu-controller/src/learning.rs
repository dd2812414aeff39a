//! The feed-forward P-ILC of eq 10: U_{k+1}(t) = Q(U_k(t) + L e_k(t + m h)),
//! applied between trials over the stored samples of the whole trial.

use linear_dynamics::{Discretisation, StateSpace};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// The Q filter of eq 10.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum QFilter {
    /// Q = 1 (the paper's Table 3).
    None,
    /// Eq 13's first-order low-pass wc / (s + wc), bilinear at h, run forward in time.
    Causal,
    /// The same filter run forward then backward: zero phase, squared magnitude.
    ZeroPhase,
}

impl QFilter {
    pub fn from_index(index: i32) -> QFilter {
        match index {
            1 => QFilter::Causal,
            2 => QFilter::ZeroPhase,
            _ => QFilter::None,
        }
    }
}

/// Learning settings of eq 10.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LearningLaw {
    /// L, the proportional learning gain
    pub gain: f64,
    pub q_filter: QFilter,
    /// eq 13's cutoff f (Hz), wc = 2 pi f; 0.40 Hz from eq 12
    pub cutoff: f64,
    /// m: learn from the error m samples ahead (phase-lead ILC)
    pub phase_lead: usize,
}

impl Default for LearningLaw {
    fn default() -> Self {
        LearningLaw {
            gain: 0.1,
            q_filter: QFilter::None,
            cutoff: 0.4,
            phase_lead: 0,
        }
    }
}

/// One pass of the first-order low-pass over `signal`, starting from the steady
/// state of its first sample (so a constant signal passes unchanged).
fn low_pass_pass(signal: &mut [f64], cutoff: f64, step: f64) {
    let wc = 2.0 * std::f64::consts::PI * cutoff;
    let filter = StateSpace::new(
        DMatrix::from_element(1, 1, -wc),
        DVector::from_element(1, wc),
        DMatrix::from_element(1, 1, 1.0),
        DVector::from_element(1, 0.0),
    )
    .discretise(step, Discretisation::Tustin);
    // validate() bounds the cutoff, so the bilinear form of a stable first-order filter
    // always exists; were it refused, the signal is left unfiltered rather than lost
    let Ok(filter) = filter else {
        return;
    };
    let (a, b, c, d) = (filter.a[(0, 0)], filter.b[0], filter.c[(0, 0)], filter.d[0]);
    let Some(first) = signal.first().copied() else {
        return;
    };
    let mut x = b * first / (1.0 - a);
    for value in signal.iter_mut() {
        let u = *value;
        *value = c * x + d * u;
        x = a * x + b * u;
    }
}

impl LearningLaw {
    pub fn validate(&self, samples: usize) -> Result<(), String> {
        if !(0.0..=2.0).contains(&self.gain) {
            return Err(format!("parameter L must be in [0, 2], got {}", self.gain));
        }
        if self.q_filter != QFilter::None && !(self.cutoff > 0.0) {
            return Err(format!(
                "parameter qCutoff must be > 0 Hz, got {}",
                self.cutoff
            ));
        }
        if self.phase_lead >= samples {
            return Err(format!(
                "parameter phaseLead must be less than the {samples} samples of a trial, got {}",
                self.phase_lead
            ));
        }
        Ok(())
    }

    /// U_{k+1} from U_k and e_k (same length), in place in `offset`. Beyond the end of
    /// the trial the phase-lead error holds the last sample.
    pub fn update(&self, offset: &mut [f64], error: &[f64], step: f64) {
        let last = error.len().saturating_sub(1);
        for (i, u) in offset.iter_mut().enumerate() {
            *u += self.gain * error[(i + self.phase_lead).min(last)];
        }
        match self.q_filter {
            QFilter::None => {}
            QFilter::Causal => low_pass_pass(offset, self.cutoff, step),
            QFilter::ZeroPhase => {
                low_pass_pass(offset, self.cutoff, step);
                offset.reverse();
                low_pass_pass(offset, self.cutoff, step);
                offset.reverse();
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn proportional_update_without_filter() {
        let law = LearningLaw {
            gain: 0.5,
            ..Default::default()
        };
        let mut u = vec![1.0, 2.0, 3.0];
        law.update(&mut u, &[2.0, -2.0, 4.0], 0.05);
        assert_eq!(u, vec![2.0, 1.0, 5.0]);
    }

    #[test]
    fn phase_lead_learns_from_later_error_and_holds_the_end() {
        let law = LearningLaw {
            gain: 1.0,
            phase_lead: 2,
            ..Default::default()
        };
        let mut u = vec![0.0; 4];
        law.update(&mut u, &[1.0, 2.0, 3.0, 4.0], 0.05);
        assert_eq!(u, vec![3.0, 4.0, 4.0, 4.0]);
    }

    #[test]
    fn low_pass_keeps_constants_and_attenuates_high_frequency() {
        let h = 0.05;
        for q in [QFilter::Causal, QFilter::ZeroPhase] {
            let law = LearningLaw {
                gain: 1.0,
                q_filter: q,
                ..Default::default()
            };
            let mut u = vec![0.0; 201];
            law.update(&mut u, &vec![0.7; 201], h);
            assert!(
                u.iter().all(|v| (v - 0.7).abs() < 1e-12),
                "{q:?} changed a constant"
            );
            // Nyquist-rate alternation (10 Hz) is far above the 0.4 Hz cutoff;
            // the bilinear filter has a zero at Nyquist, so it all but vanishes.
            let mut u = vec![0.0; 201];
            let alternating: Vec<f64> = (0..201)
                .map(|i| if i % 2 == 0 { 1.0 } else { -1.0 })
                .collect();
            law.update(&mut u, &alternating, h);
            let tail = u[100..].iter().fold(0.0f64, |m, v| m.max(v.abs()));
            assert!(tail < 1e-4, "{q:?}: {tail}");
        }
    }

    #[test]
    fn zero_phase_has_no_lag_on_a_sine() {
        // 0.1 Hz sine, well inside the passband: zero phase keeps the peak in place,
        // the causal pass delays it.
        let h = 0.05;
        let sine: Vec<f64> = (0..401)
            .map(|i| (2.0 * std::f64::consts::PI * 0.1 * i as f64 * h).sin())
            .collect();
        let peak_of = |v: &[f64]| (100..300).max_by(|a, b| v[*a].total_cmp(&v[*b])).unwrap();
        let mut zero_phase = vec![0.0; 401];
        LearningLaw {
            gain: 1.0,
            q_filter: QFilter::ZeroPhase,
            ..Default::default()
        }
        .update(&mut zero_phase, &sine, h);
        let mut causal = vec![0.0; 401];
        LearningLaw {
            gain: 1.0,
            q_filter: QFilter::Causal,
            ..Default::default()
        }
        .update(&mut causal, &sine, h);
        assert_eq!(peak_of(&zero_phase), peak_of(&sine));
        assert!(peak_of(&causal) > peak_of(&sine));
    }
}
