//! Per-trial metrics of a recorded run: RMSE and NRMSE (eqs 23, 24) and peaks.

use serde::Serialize;

#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct TrialMetrics {
    /// 1-based, as in the paper
    pub trial: usize,
    pub rmse: f64,
    pub nrmse: f64,
    pub samples: usize,
}

/// Eq 23 and eq 24 over the samples of each trial. `trial` holds the trial index at
/// each communication point; every point belongs to exactly one trial.
pub fn per_trial(trial: &[f64], reference: &[f64], output: &[f64]) -> Vec<TrialMetrics> {
    let mut out: Vec<TrialMetrics> = Vec::new();
    let mut start = 0;
    while start < trial.len() {
        let k = trial[start];
        let end = (start..trial.len())
            .find(|i| trial[*i] != k)
            .unwrap_or(trial.len());
        let n = end - start;
        let sum: f64 = (start..end)
            .map(|i| (reference[i] - output[i]).powi(2))
            .sum();
        let rmse = (sum / n as f64).sqrt();
        let (lo, hi) = reference[start..end]
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(*v), b.max(*v))
            });
        let range = hi - lo;
        out.push(TrialMetrics {
            trial: k as usize + 1,
            rmse,
            nrmse: if range > 0.0 { rmse / range } else { f64::NAN },
            samples: n,
        });
        start = end;
    }
    out
}

/// Drop a last trial that has fewer points than the first (the communication point
/// at the stop time opens the next trial).
pub fn complete_trials(mut trials: Vec<TrialMetrics>) -> Vec<TrialMetrics> {
    if trials.len() > 1 && trials.last().map(|t| t.samples) < trials.first().map(|t| t.samples) {
        trials.pop();
    }
    trials
}

/// Largest |value| over each trial's points.
pub fn peaks(trial: &[f64], values: &[f64]) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::new();
    let mut last = f64::NAN;
    for (k, v) in trial.iter().zip(values) {
        if *k != last {
            out.push(0.0);
            last = *k;
        }
        let p = out.last_mut().expect("pushed");
        *p = p.max(v.abs());
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rmse_by_hand() {
        let trial = [0.0, 0.0, 1.0, 1.0];
        let reference = [0.0, 2.0, 0.0, 2.0];
        let output = [1.0, 1.0, 0.0, 2.0];
        let m = per_trial(&trial, &reference, &output);
        assert_eq!(m.len(), 2);
        assert_eq!(m[0].rmse, 1.0);
        assert_eq!(m[0].nrmse, 0.5);
        assert_eq!(m[1].rmse, 0.0);
        assert_eq!(m[1].trial, 2);
        assert_eq!(peaks(&trial, &[-3.0, 1.0, 0.5, -0.25]), vec![3.0, 0.5]);
    }
}
