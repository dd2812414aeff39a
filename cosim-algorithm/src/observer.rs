//! Observers in libcosim's sense: the master hands every communication point (after
//! its exchange) to each observer, which keeps what it needs: the whole series
//! ([`Recorder`]), per-trial metrics ([`crate::metrics::TrialObserver`]), or progress.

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

/// Recorded signals, kept as the master observed them: one row a communication point
/// (`time[n]`), which holds every value the exchange read at that point, the signals
/// among them. A signal's series is a strided view over the rows ([`Recording::column`],
/// as fmpy's result arrays are); [`Recording::columns`] copies the series out.
#[derive(Debug, Clone, Default)]
pub struct Recording {
    pub time: Vec<f64>,
    pub names: Vec<String>,
    /// the rows one after another, `width` values a row
    rows: Vec<f64>,
    width: usize,
    /// where each signal sits in a row
    positions: Vec<usize>,
}

impl Recording {
    /// A recording of `columns` (signal by signal, each as long as `time`).
    /// Panics if the lengths differ.
    pub fn from_columns(names: Vec<String>, time: Vec<f64>, columns: &[Vec<f64>]) -> Recording {
        assert_eq!(names.len(), columns.len(), "a name for every column");
        assert!(
            columns.iter().all(|c| c.len() == time.len()),
            "every column as long as the time"
        );
        let width = columns.len();
        let mut rows = Vec::with_capacity(width * time.len());
        for n in 0..time.len() {
            rows.extend(columns.iter().map(|c| c[n]));
        }
        Recording {
            time,
            names,
            rows,
            width,
            positions: (0..width).collect(),
        }
    }

    /// Communication points recorded.
    pub fn points(&self) -> usize {
        self.time.len()
    }

    /// Signal `signal` (in the order of `names`) at point `n`.
    pub fn value(&self, n: usize, signal: usize) -> f64 {
        self.signal(signal)[n]
    }

    /// The series of signal `signal` (in the order of `names`).
    pub fn signal(&self, signal: usize) -> Column<'_> {
        Column {
            rows: &self.rows,
            width: self.width,
            position: self.positions[signal],
            len: self.time.len(),
        }
    }

    /// The series of the signal named `name`.
    pub fn column(&self, name: &str) -> Option<Column<'_>> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|i| self.signal(i))
    }

    /// Every signal's series, copied out of the rows.
    pub fn columns(&self) -> Vec<Vec<f64>> {
        (0..self.names.len())
            .map(|i| self.signal(i).to_vec())
            .collect()
    }
}

/// One signal's series in a [`Recording`]: point n is `column[n]`.
#[derive(Clone, Copy)]
pub struct Column<'a> {
    rows: &'a [f64],
    width: usize,
    position: usize,
    len: usize,
}

impl<'a> Column<'a> {
    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Point `n`, if recorded.
    pub fn get(&self, n: usize) -> Option<f64> {
        (n < self.len).then(|| self.rows[n * self.width + self.position])
    }

    /// The values in order of the points.
    pub fn iter(&self) -> impl Iterator<Item = f64> + 'a {
        let (rows, width, position) = (self.rows, self.width, self.position);
        (0..self.len).map(move |n| rows[n * width + position])
    }

    pub fn to_vec(&self) -> Vec<f64> {
        self.iter().collect()
    }
}

/// The values, as a list.
impl std::fmt::Debug for Column<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list().entries(self.iter()).finish()
    }
}

/// A series equals the values it holds, in order.
impl PartialEq<[f64]> for Column<'_> {
    fn eq(&self, other: &[f64]) -> bool {
        self.len == other.len() && self.iter().zip(other).all(|(a, b)| a == *b)
    }
}

impl PartialEq<&[f64]> for Column<'_> {
    fn eq(&self, other: &&[f64]) -> bool {
        *self == **other
    }
}

impl<const N: usize> PartialEq<&[f64; N]> for Column<'_> {
    fn eq(&self, other: &&[f64; N]) -> bool {
        *self == other[..]
    }
}

impl PartialEq<Vec<f64>> for Column<'_> {
    fn eq(&self, other: &Vec<f64>) -> bool {
        *self == other[..]
    }
}

impl std::ops::Index<usize> for Column<'_> {
    type Output = f64;
    /// Panics if point `n` was not recorded.
    fn index(&self, n: usize) -> &f64 {
        assert!(n < self.len, "point {n} of a series of {}", self.len);
        &self.rows[n * self.width + self.position]
    }
}

/// Keeps every observed signal at every point: each point's read buffer is copied
/// whole, as a row of the [`Recording`] (one copy a point, nothing to sort out after).
#[derive(Debug, Default)]
pub struct Recorder {
    pub recording: Recording,
}

impl Observer for Recorder {
    fn start(&mut self, names: &[String], points: u64) {
        // until the first point, a recording of no rows whose signals are in order (a
        // run that fails at point 0 is an empty recording, not one without positions)
        self.recording = Recording {
            time: Vec::with_capacity(points as usize),
            names: names.to_vec(),
            width: names.len(),
            positions: (0..names.len()).collect(),
            ..Recording::default()
        };
    }

    fn observe(&mut self, _n: u64, time: f64, values: Observed<'_>) {
        let r = &mut self.recording;
        if r.time.is_empty() {
            r.positions = values.positions().to_vec();
            r.width = values.buffer().len();
            r.rows = Vec::with_capacity(r.time.capacity() * r.width);
        }
        r.time.push(time);
        r.rows.extend_from_slice(values.buffer());
    }
}

/// A closure called with the index of each point (for a progress bar).
pub struct Progress<F: FnMut(u64)>(pub F);

impl<F: FnMut(u64)> Observer for Progress<F> {
    fn observe(&mut self, n: u64, _time: f64, _values: Observed<'_>) {
        (self.0)(n)
    }
}
