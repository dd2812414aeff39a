//! The loop's side of the live view: what the real-time loop hands over at each point.
//!
//! The loop owns the producing ends of two single-producer, single-consumer ring
//! buffers (rtrb: wait-free, fixed capacity, allocated before the run). A point is a
//! fixed-size row of copied values; pushing it neither locks nor allocates, and a full
//! ring (the monitor's thread starved of the CPU) loses the point and counts it, so that
//! nothing the view does can hold the loop up.

use cosim::master::{Observed, Observer};
use cosim::realtime::{PointTiming, TimingTap};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

/// The most signals a row carries.
pub const MAX_SIGNALS: usize = 32;

/// Points the rings hold: 20 s of a 100 Hz loop, far more than the monitor's thread
/// leaves in them between two of its turns (every 50 ms).
pub const RING_CAPACITY: usize = 2048;

/// One communication point as the loop saw it: the monitored signals in the order of
/// [`crate::MonitorSignals::slots`], NaN where the run does not observe one.
#[derive(Debug, Clone, Copy)]
pub struct Row {
    pub point: u64,
    pub time: f64,
    pub values: [f64; MAX_SIGNALS],
}

/// One point's timing as the pacer measured it, and whether it overran.
pub type Timing = (PointTiming, bool);

/// What the loop's side and the monitor's thread share: counters and flags only.
#[derive(Debug, Default)]
pub struct Shared {
    /// rows and timings the full rings refused
    pub lost_rows: AtomicU64,
    pub lost_timings: AtomicU64,
    /// the run's points, said by the master before the first
    pub points: AtomicU64,
    /// the master's last point has been observed (the run ended, however)
    pub finished: AtomicBool,
}

/// The observer the master calls at every point (on the loop's thread).
pub struct MonitorFeed {
    names: Vec<String>,
    /// where each slot's signal sits among the observed ones (None: not observed)
    at: Vec<Option<usize>>,
    rows: rtrb::Producer<Row>,
    shared: Arc<Shared>,
}

impl MonitorFeed {
    pub(crate) fn new(
        names: Vec<String>,
        rows: rtrb::Producer<Row>,
        shared: Arc<Shared>,
    ) -> MonitorFeed {
        MonitorFeed {
            at: vec![None; names.len()],
            names,
            rows,
            shared,
        }
    }
}

impl Observer for MonitorFeed {
    fn start(&mut self, names: &[String], points: u64) {
        for (slot, name) in self.names.iter().enumerate() {
            self.at[slot] = names.iter().position(|n| n == name);
        }
        self.shared.points.store(points, Ordering::Relaxed);
    }

    fn observe(&mut self, n: u64, time: f64, values: Observed<'_>) {
        let mut row = Row {
            point: n,
            time,
            values: [f64::NAN; MAX_SIGNALS],
        };
        for (value, at) in row.values.iter_mut().zip(&self.at) {
            if let Some(i) = at {
                *value = values.get(*i);
            }
        }
        if self.rows.push(row).is_err() {
            self.shared.lost_rows.fetch_add(1, Ordering::Relaxed);
        }
    }

    fn finish(&mut self) {
        self.shared.finished.store(true, Ordering::Release);
    }
}

/// The pacer's tap (on the loop's thread): every point's timing into its ring.
pub(crate) fn timing_tap(mut timings: rtrb::Producer<Timing>, shared: Arc<Shared>) -> TimingTap {
    Box::new(move |timing: &PointTiming, overran| {
        if timings.push((*timing, overran)).is_err() {
            shared.lost_timings.fetch_add(1, Ordering::Relaxed);
        }
    })
}
