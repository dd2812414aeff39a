//! Observers in libcosim's sense: the master hands every communication point (after
//! its exchange) to each observer, which keeps what it needs: the whole series
//! ([`Recorder`]), per-trial metrics (`crate::metrics::TrialObserver`), or progress.

/// What the master calls at each communication point.
pub trait Observer {
    /// Once before the first point: the observed signals; signal i is `values.get(i)`.
    fn start(&mut self, _names: &[String], _points: u64) {}
    /// Communication point `n` at `time`, after the exchange: the observed values.
    fn observe(&mut self, n: u64, time: f64, values: Observed<'_>);
    /// Once after the last point the run reached, however it ended.
    fn finish(&mut self) {}
}

/// The observed values at one communication point, where the exchange read them:
/// signal i (of the names given to [`Observer::start`]) is `buffer[positions[i]]`. An
/// observer that keeps whole points copies the buffer and sorts the signals out once
/// at the end (the [`Recorder`]); one that needs a few signals reads them by index.
#[derive(Debug, Clone, Copy)]
pub struct Observed<'a> {
    buffer: &'a [f64],
    positions: &'a [usize],
}

impl<'a> Observed<'a> {
    /// Panics if a position is outside the buffer.
    pub fn new(buffer: &'a [f64], positions: &'a [usize]) -> Observed<'a> {
        assert!(
            positions.iter().all(|p| *p < buffer.len()),
            "an observed position lies outside the buffer"
        );
        Observed { buffer, positions }
    }

    /// Positions the master's plan laid out inside the buffer, so not checked again.
    #[inline]
    pub(crate) fn planned(buffer: &'a [f64], positions: &'a [usize]) -> Observed<'a> {
        Observed { buffer, positions }
    }

    /// Signal i.
    #[inline]
    pub fn get(&self, signal: usize) -> f64 {
        self.buffer[self.positions[signal]]
    }

    pub fn len(&self) -> usize {
        self.positions.len()
    }

    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// The signals in order.
    pub fn iter(&self) -> impl Iterator<Item = f64> + 'a {
        let buffer = self.buffer;
        self.positions.iter().map(move |p| buffer[*p])
    }

    /// Every value the exchange read at this point, the signals among them.
    pub fn buffer(&self) -> &'a [f64] {
        self.buffer
    }

    /// Where each signal sits in [`Observed::buffer`] (the same at every point of a run).
    pub fn positions(&self) -> &'a [usize] {
        self.positions
    }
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

/// Keeps every observed signal at every point. During the run each point's read
/// buffer is copied whole (one copy a point); [`Observer::finish`] picks the signals
/// out of the rows into the recording's columns.
#[derive(Debug, Default)]
pub struct Recorder {
    pub recording: Recording,
    rows: Vec<f64>,
    /// where each signal sits in a row, and a row's length (from the first point)
    positions: Vec<usize>,
    width: usize,
}

impl Observer for Recorder {
    fn start(&mut self, names: &[String], points: u64) {
        let capacity = points as usize;
        self.recording = Recording {
            time: Vec::with_capacity(capacity),
            names: names.to_vec(),
            columns: vec![Vec::new(); names.len()],
        };
        self.rows = Vec::new();
        self.positions.clear();
        self.width = 0;
    }

    fn observe(&mut self, _n: u64, time: f64, values: Observed<'_>) {
        if self.width == 0 {
            self.positions = values.positions().to_vec();
            self.width = values.buffer().len();
            self.rows = Vec::with_capacity(self.recording.time.capacity() * self.width);
        }
        self.recording.time.push(time);
        self.rows.extend_from_slice(values.buffer());
    }

    fn finish(&mut self) {
        if self.width == 0 {
            return;
        }
        let rows = std::mem::take(&mut self.rows);
        let width = self.width;
        for (column, p) in self.recording.columns.iter_mut().zip(&self.positions) {
            let p = *p;
            assert!(p < width, "an observed position lies outside the row");
            let mut values = Vec::with_capacity(rows.len() / width);
            values.extend(rows.chunks_exact(width).map(|row| row[p]));
            *column = values;
        }
    }
}

/// A closure called with the index of each point (for a progress bar).
pub struct Progress<F: FnMut(u64)>(pub F);

impl<F: FnMut(u64)> Observer for Progress<F> {
    fn observe(&mut self, n: u64, _time: f64, _values: Observed<'_>) {
        (self.0)(n)
    }
}
