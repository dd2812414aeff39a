//! Per-trial metrics: RMSE and NRMSE (eqs 23, 24) and peaks, of a recorded run or, as
//! the run goes, by an observer ([`TrialObserver`]) that keeps no series.

use crate::observer::{Observed, Observer};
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

/// The signals the per-trial metrics read, by name.
#[derive(Debug, Clone, Default)]
pub struct TrialSignals {
    pub trial: String,
    pub reference: String,
    pub output: String,
    /// the velocity whose peak per trial is kept
    pub velocity: Option<String>,
    /// a signal whose last value is kept (an identified velocity limit)
    pub last_value: Option<String>,
    /// a signal that is non-zero during the rest between trials: such points are skipped
    pub rest: Option<String>,
    /// signals whose values at each trial's end (the first point after it: what the
    /// trial boundary decided) are said with the trial's RMSE, on stderr as the run goes
    pub at_trial_end: Vec<String>,
}

/// Per-trial metrics computed as the run goes: the same numbers as [`per_trial`] and
/// [`peaks`] over the recorded series (the same sums in the same order), without
/// keeping the series.
#[derive(Debug, Clone, Default)]
pub struct TrialObserver {
    pub signals: TrialSignals,
    at: Option<(usize, usize, usize, Option<usize>, Option<usize>)>,
    rest_at: Option<usize>,
    at_trial_end: Vec<usize>,
    /// the lines said at each trial's end (kept, so that a caller can show them too)
    pub said: Vec<String>,
    /// the values of `at_trial_end` said with each complete trial (trial number, values)
    pub said_values: Vec<(usize, Vec<f64>)>,
    /// keep the lines without saying them on stderr (a second observer of the same run)
    pub quiet: bool,
    /// a name the run does not observe (reported by [`TrialObserver::finish`])
    missing: Option<String>,
    current: Option<f64>,
    sum: f64,
    samples: usize,
    range: (f64, f64),
    peak: f64,
    pub trials: Vec<TrialMetrics>,
    pub peaks: Vec<f64>,
    pub last_value: Option<f64>,
}

impl TrialObserver {
    pub fn new(signals: TrialSignals) -> TrialObserver {
        TrialObserver {
            signals,
            ..Default::default()
        }
    }

    fn close(&mut self, values: Option<Observed<'_>>) {
        if let Some(k) = self.current {
            let rmse = (self.sum / self.samples as f64).sqrt();
            let range = self.range.1 - self.range.0;
            // (at the run's end, the point that opens a next trial is no trial)
            let complete = self
                .trials
                .first()
                .is_none_or(|t| self.samples >= t.samples);
            if !self.at_trial_end.is_empty() && complete {
                let mut line = format!("trial {}: RMSE {:.3} mm", k as usize + 1, rmse * 1e3);
                match values {
                    Some(v) => {
                        for (name, i) in self.signals.at_trial_end.iter().zip(&self.at_trial_end) {
                            line.push_str(&format!(", {} {:.6}", name.trim(), v.get(*i)));
                        }
                        let said = self.at_trial_end.iter().map(|i| v.get(*i)).collect();
                        self.said_values.push((k as usize + 1, said));
                    }
                    None => line.push_str(" (the run ended)"),
                }
                if !self.quiet {
                    eprintln!("{line}");
                }
                self.said.push(line);
            }
            self.trials.push(TrialMetrics {
                trial: k as usize + 1,
                rmse,
                nrmse: if range > 0.0 { rmse / range } else { f64::NAN },
                samples: self.samples,
            });
            self.peaks.push(self.peak);
        }
    }

    /// The complete trials (see [`complete_trials`]), their peaks, the last value; or
    /// the name of a signal the run did not observe.
    pub fn finish(mut self) -> Result<(Vec<TrialMetrics>, Vec<f64>, Option<f64>), String> {
        if let Some(name) = self.missing {
            return Err(format!("[metrics] uses {name}, which is not recorded"));
        }
        self.close(None);
        let trials = complete_trials(self.trials);
        let mut peaks = self.peaks;
        peaks.truncate(trials.len());
        Ok((trials, peaks, self.last_value))
    }
}

impl Observer for TrialObserver {
    fn start(&mut self, names: &[String], _points: u64) {
        let find = |name: &str| names.iter().position(|n| n == name.trim());
        let s = &self.signals;
        let required = [&s.trial, &s.reference, &s.output];
        if let Some(missing) = required.iter().find(|n| find(n).is_none()) {
            self.missing = Some(missing.trim().to_string());
            return;
        }
        for optional in [&s.velocity, &s.last_value, &s.rest].into_iter().flatten() {
            if find(optional).is_none() {
                self.missing = Some(optional.trim().to_string());
                return;
            }
        }
        self.at = Some((
            find(&s.trial).unwrap_or(0),
            find(&s.reference).unwrap_or(0),
            find(&s.output).unwrap_or(0),
            s.velocity.as_deref().and_then(find),
            s.last_value.as_deref().and_then(find),
        ));
        self.rest_at = s.rest.as_deref().and_then(find);
        let mut at_trial_end = Vec::new();
        for name in &s.at_trial_end {
            match find(name) {
                Some(i) => at_trial_end.push(i),
                None => {
                    self.missing = Some(name.trim().to_string());
                    self.at = None;
                    return;
                }
            }
        }
        self.at_trial_end = at_trial_end;
    }

    fn observe(&mut self, _n: u64, _time: f64, values: Observed<'_>) {
        let Some((t, r, o, v, l)) = self.at else {
            return;
        };
        if self.rest_at.is_some_and(|i| values.get(i) != 0.0) {
            return;
        }
        let k = values.get(t);
        if self.current != Some(k) {
            self.close(Some(values));
            self.current = Some(k);
            self.sum = -0.0;
            self.samples = 0;
            self.range = (f64::INFINITY, f64::NEG_INFINITY);
            self.peak = 0.0;
        }
        let reference = values.get(r);
        self.sum += (reference - values.get(o)).powi(2);
        self.samples += 1;
        self.range = (self.range.0.min(reference), self.range.1.max(reference));
        if let Some(v) = v {
            self.peak = self.peak.max(values.get(v).abs());
        }
        if let Some(l) = l {
            self.last_value = Some(values.get(l));
        }
    }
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

    #[test]
    fn the_observer_gives_the_recorded_metrics_exactly() {
        // three trials of 5 points and the point that opens a fourth
        let n = 16;
        let trial: Vec<f64> = (0..n).map(|i| (i / 5) as f64).collect();
        let reference: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
        let output: Vec<f64> = (0..n).map(|i| (i as f64 * 0.21).cos() * 0.3).collect();
        let velocity: Vec<f64> = (0..n).map(|i| (i as f64 * 1.3).sin() - 0.2).collect();
        let names: Vec<String> = ["t", "r", "y", "v"].iter().map(|s| s.to_string()).collect();
        let mut o = TrialObserver::new(TrialSignals {
            trial: "t".into(),
            reference: "r".into(),
            output: "y".into(),
            velocity: Some("v".into()),
            last_value: Some("r".into()),
            rest: None,
            at_trial_end: vec!["v".into()],
        });
        o.start(&names, n as u64);
        for i in 0..n {
            o.observe(
                i as u64,
                0.0,
                Observed::new(
                    &[trial[i], reference[i], output[i], velocity[i]],
                    &[0, 1, 2, 3],
                ),
            );
        }
        let o_said = o.said.clone();
        let (trials, peaks_seen, last) = o.finish().unwrap();
        assert_eq!(
            trials,
            complete_trials(per_trial(&trial, &reference, &output))
        );
        assert_eq!(peaks_seen, peaks(&trial, &velocity)[..3].to_vec());
        assert_eq!(last, Some(reference[n - 1]));
        // each trial's line has its RMSE and the value at the first point after it
        assert_eq!(o_said.len(), 3);
        for (k, line) in o_said.iter().take(3).enumerate() {
            let expected = format!(
                "trial {}: RMSE {:.3} mm, v {:.6}",
                k + 1,
                trials[k].rmse * 1e3,
                velocity[5 * (k + 1)]
            );
            assert_eq!(line, &expected);
        }
        // rest points (the 4th and 5th of each trial) are left out: the metrics of the
        // series without them
        let rest: Vec<f64> = (0..n).map(|i| if i % 5 >= 3 { 1.0 } else { 0.0 }).collect();
        let kept: Vec<usize> = (0..n).filter(|i| rest[*i] == 0.0).collect();
        let pick = |c: &[f64]| kept.iter().map(|i| c[*i]).collect::<Vec<f64>>();
        let names5: Vec<String> = ["t", "r", "y", "v", "rest"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        let mut o = TrialObserver::new(TrialSignals {
            trial: "t".into(),
            reference: "r".into(),
            output: "y".into(),
            velocity: Some("v".into()),
            rest: Some("rest".into()),
            ..Default::default()
        });
        o.start(&names5, n as u64);
        for i in 0..n {
            o.observe(
                i as u64,
                0.0,
                Observed::new(
                    &[trial[i], reference[i], output[i], velocity[i], rest[i]],
                    &[0, 1, 2, 3, 4],
                ),
            );
        }
        let (trials, peaks_seen, _) = o.finish().unwrap();
        assert_eq!(
            trials,
            complete_trials(per_trial(&pick(&trial), &pick(&reference), &pick(&output)))
        );
        assert_eq!(trials[0].samples, 3);
        assert_eq!(
            peaks_seen,
            peaks(&pick(&trial), &pick(&velocity))[..3].to_vec()
        );
        // a signal the run does not observe is named
        let mut o = TrialObserver::new(TrialSignals {
            trial: "t".into(),
            reference: "r".into(),
            output: "missing".into(),
            ..Default::default()
        });
        o.start(&names, 1);
        assert!(o.finish().unwrap_err().contains("missing"));
    }
}
