//! Observers in libcosim's sense: the master hands every communication point (after
//! its exchange) to each observer, which keeps what it needs: the whole series
//! ([`Recorder`]), per-trial metrics (`crate::metrics::TrialObserver`), or progress.

/// What the master calls at each communication point.
pub trait Observer {
    /// Once before the first point: the observed signals, in the order of `values`.
    fn start(&mut self, _names: &[String], _points: u64) {}
    /// Communication point `n` at `time`, after the exchange: the observed values.
    fn observe(&mut self, n: u64, time: f64, values: &[f64]);
}

/// Recorded signals, column by column; row n is the communication point n.
#[derive(Debug, Clone, Default)]
pub struct Recording {
    pub time: Vec<f64>,
    pub names: Vec<String>,
    pub columns: Vec<Vec<f64>>,
}

impl Recording {
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|i| self.columns[i].as_slice())
    }
}

/// Keeps every observed signal at every point.
#[derive(Debug, Default)]
pub struct Recorder {
    pub recording: Recording,
}

impl Observer for Recorder {
    fn start(&mut self, names: &[String], points: u64) {
        let capacity = points as usize;
        self.recording = Recording {
            time: Vec::with_capacity(capacity),
            names: names.to_vec(),
            columns: names.iter().map(|_| Vec::with_capacity(capacity)).collect(),
        };
    }

    fn observe(&mut self, _n: u64, time: f64, values: &[f64]) {
        self.recording.time.push(time);
        for (column, value) in self.recording.columns.iter_mut().zip(values) {
            column.push(*value);
        }
    }
}

/// A closure called with the index of each point (for a progress bar).
pub struct Progress<F: FnMut(u64)>(pub F);

impl<F: FnMut(u64)> Observer for Progress<F> {
    fn observe(&mut self, n: u64, _time: f64, _values: &[f64]) {
        (self.0)(n)
    }
}
