//! What the page shows, named by the run's observed signals.

/// What the page shows, by the run's observed names (None: the run has no such signal).
#[derive(Debug, Clone, Default)]
pub struct MonitorSignals {
    pub trial: String,
    pub reference: String,
    pub position: String,
    pub velocity: Option<String>,
    pub velocity_limit: Option<String>,
    pub stimulation: Option<String>,
    pub pulse_width: Option<String>,
    pub device_state: Option<String>,
    /// the device state's words by value (from the stimulator's own description)
    pub device_states: Vec<(i64, String)>,
    /// said with each finished trial's bar (the identified parameters)
    pub at_trial_end: Vec<String>,
    /// true at the points of the rest between trials ([metrics] rest): not part of a
    /// trial's RMSE, as in trials.json
    pub rest: Option<String>,
    /// the communication step and a trial's duration (s)
    pub step: f64,
    pub trial_duration: Option<f64>,
    pub trials: Option<u64>,
    /// the system's file, as the page's title
    pub system: String,
}

impl MonitorSignals {
    /// The names in the order of a [`feed::Row`]'s values: trial, reference, position,
    /// velocity, velocity limit, stimulation, pulse width, device state, then
    /// `at_trial_end`, then the rest (if any). A signal the run does not have gets a name
    /// no run observes.
    pub fn slots(&self) -> Vec<String> {
        let absent = |i: usize| format!("\u{0}absent {i}");
        let mut slots = vec![
            self.trial.clone(),
            self.reference.clone(),
            self.position.clone(),
        ];
        for (i, s) in [
            &self.velocity,
            &self.velocity_limit,
            &self.stimulation,
            &self.pulse_width,
            &self.device_state,
        ]
        .into_iter()
        .enumerate()
        {
            slots.push(s.clone().unwrap_or_else(|| absent(i)));
        }
        slots.extend(self.at_trial_end.iter().cloned());
        slots.extend(self.rest.iter().cloned());
        slots
    }

    /// Words for each value from a description of the form "0 ready, 1 stimulating, 2
    /// stopped (...), ..." (FesStimulator's deviceState).
    pub fn device_states_from(description: &str) -> Vec<(i64, String)> {
        let mut states = Vec::new();
        let mut depth = 0i32;
        let mut part = String::new();
        let mut parts = Vec::new();
        for c in description.chars() {
            match c {
                '(' => depth += 1,
                ')' => depth -= 1,
                ',' if depth == 0 => {
                    parts.push(std::mem::take(&mut part));
                    continue;
                }
                _ => {}
            }
            part.push(c);
        }
        parts.push(part);
        for p in parts {
            let p = p.trim();
            let Some((number, words)) = p.split_once(' ') else {
                continue;
            };
            if let Ok(n) = number.parse::<i64>() {
                // the words without their parenthesised detail
                let words = words.split(" (").next().unwrap_or(words).trim();
                states.push((n, words.to_string()));
            }
        }
        states
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_device_states_words_come_from_the_description() {
        let d = "0 ready, 1 stimulating, 2 stopped (enable false, a refused input, fmi2Terminate, fmi2Reset), 3 no answer, 7 not connected (before fmi2ExitInitializationMode)";
        let states = MonitorSignals::device_states_from(d);
        assert_eq!(
            states,
            vec![
                (0, "ready".to_string()),
                (1, "stimulating".to_string()),
                (2, "stopped".to_string()),
                (3, "no answer".to_string()),
                (7, "not connected".to_string()),
            ]
        );
    }
}
