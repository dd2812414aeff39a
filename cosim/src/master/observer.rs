//! Observers in libcosim's sense: the master hands every communication point (after
//! its exchange) to each observer, which keeps what it needs: the whole series
//! ([`Recorder`]), per-trial metrics (`crate::metrics::TrialObserver`), or progress.

/// What the master calls at each communication point.
pub trait Observer {
    /// Once before the first point: the observed signals, in the order of `values`.
    fn start(&mut self, _names: &[String], _points: u64) {}
    /// Communication point `n` at `time`, after the exchange: the observed values.
    fn observe(&mut self, n: u64, time: f64, values: &[f64]);
    /// Once after the last point the run reached, however it ended.
    fn finish(&mut self) {}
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

/// Keeps every observed signal at every point. During the run the points are kept
/// row by row (one copy of the row a point); [`Observer::finish`] turns them into the
/// recording's columns.
#[derive(Debug, Default)]
pub struct Recorder {
    pub recording: Recording,
    rows: Vec<f64>,
}

impl Observer for Recorder {
    fn start(&mut self, names: &[String], points: u64) {
        let capacity = points as usize;
        self.recording = Recording {
            time: Vec::with_capacity(capacity),
            names: names.to_vec(),
            columns: vec![Vec::new(); names.len()],
        };
        self.rows = Vec::with_capacity(capacity * names.len());
    }

    fn observe(&mut self, _n: u64, time: f64, values: &[f64]) {
        self.recording.time.push(time);
        self.rows.extend_from_slice(values);
    }

    fn finish(&mut self) {
        let width = self.recording.columns.len();
        if width == 0 {
            return;
        }
        let rows = std::mem::take(&mut self.rows);
        for (j, column) in self.recording.columns.iter_mut().enumerate() {
            column.extend(rows.iter().skip(j).step_by(width));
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
