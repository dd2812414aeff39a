//! Real-time runs: the communication points paced to the wall clock, with their
//! lateness and compute time measured, and the run's record streamed to disk as it goes.
//!
//! * The schedule is absolute: point k is due at start + (t_k - t_0) / F on the
//!   monotonic clock (F the real-time factor), never a chain of relative sleeps, which
//!   drift. The pacer sleeps (`clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)` on
//!   Unix) to `spin` before the deadline (1 ms, at most half the period) and waits out
//!   the rest on the clock, which
//!   takes the kernel's wake-up latency out of the lateness at the cost of that much
//!   CPU per point (`fes-ilc bench` measures both).
//! * Per point: the lateness (when the point began against its deadline) and the
//!   compute time (the exchange, the observers and every fmi2DoStep); an overrun is a
//!   point whose compute ends after the next point's deadline. Quantiles come from
//!   fixed histograms (1 us bins up to 100 ms, the maximum exact), so memory stays flat
//!   over a session of any length.
//! * [`RecordStream`]: signals.csv and timing.csv written by a thread of their own, so
//!   that no write or fsync lies inside a point; every point is on disk (written,
//!   flushed and fsynced) within `flush_interval` plus one write, and the folder's
//!   [`UNFINISHED`] file names the last point on disk until the run has finished.

use cosim_algorithm::{Observed, Observer, Pacer};
use cosim_base::error::{Error, io_error};
use serde::Serialize;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::Duration;

/// The file that names the last point on disk until the run has finished (kept with
/// the results folders, which refuse to replace a folder holding it).
pub use crate::output::UNFINISHED;

/// Every point of a real-time run is on disk within this long (plus one write).
pub const FLUSH_INTERVAL: Duration = Duration::from_millis(500);

/// The monotonic clock in nanoseconds, and an absolute sleep on it.
#[allow(unsafe_code)]
pub mod clock {
    #[cfg(unix)]
    pub fn now() -> u64 {
        let mut t = libc::timespec {
            tv_sec: 0,
            tv_nsec: 0,
        };
        // SAFETY: clock_gettime writes the timespec it is given; CLOCK_MONOTONIC exists
        // on every Unix this builds for
        unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut t) };
        t.tv_sec as u64 * 1_000_000_000 + t.tv_nsec as u64
    }

    /// Sleep until `deadline` (of [`now`]); returns at once if it has passed.
    #[cfg(unix)]
    pub fn sleep_until(deadline: u64) {
        let t = libc::timespec {
            tv_sec: (deadline / 1_000_000_000) as libc::time_t,
            tv_nsec: (deadline % 1_000_000_000) as libc::c_long,
        };
        // an absolute sleep: a signal that interrupts it just sleeps again to the same time
        // SAFETY: clock_nanosleep reads the timespec and writes no remainder (null) with
        // TIMER_ABSTIME
        while unsafe {
            libc::clock_nanosleep(
                libc::CLOCK_MONOTONIC,
                libc::TIMER_ABSTIME,
                &t,
                std::ptr::null_mut(),
            )
        } == libc::EINTR
        {}
    }

    #[cfg(not(unix))]
    fn origin() -> std::time::Instant {
        static ORIGIN: std::sync::OnceLock<std::time::Instant> = std::sync::OnceLock::new();
        *ORIGIN.get_or_init(std::time::Instant::now)
    }

    #[cfg(not(unix))]
    pub fn now() -> u64 {
        origin().elapsed().as_nanos() as u64
    }

    #[cfg(not(unix))]
    pub fn sleep_until(deadline: u64) {
        let now = now();
        if deadline > now {
            std::thread::sleep(std::time::Duration::from_nanos(deadline - now));
        }
    }

    /// Ask the kernel to end this thread's sleeps on time: Linux lets a normal thread's
    /// timer fire up to 50 us late ("timer slack") unless told otherwise.
    #[cfg(target_os = "linux")]
    pub fn tighten_timer_slack() {
        // SAFETY: prctl(PR_SET_TIMERSLACK) takes a value and changes only this thread
        unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, 1 as libc::c_ulong, 0, 0, 0) };
    }

    #[cfg(not(target_os = "linux"))]
    pub fn tighten_timer_slack() {}

    /// The CPU time this process has used (s), for what waiting costs.
    #[cfg(unix)]
    pub fn process_cpu_seconds() -> f64 {
        let mut t = libc::timespec {
            tv_sec: 0,
            tv_nsec: 0,
        };
        // SAFETY: as in `now`
        unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut t) };
        t.tv_sec as f64 + t.tv_nsec as f64 / 1e9
    }

    #[cfg(not(unix))]
    pub fn process_cpu_seconds() -> f64 {
        f64::NAN
    }
}

/// What a point that overruns does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum OnOverrun {
    /// count it and go on
    Continue,
    /// end the run as a fault does (the safe inputs set, every FMU terminated)
    Stop,
}

#[derive(Debug, Clone)]
pub struct PacingOptions {
    /// F: simulated seconds per wall-clock second
    pub factor: f64,
    pub on_overrun: OnOverrun,
    /// how long before a deadline the sleep ends and the wait on the clock begins (at
    /// most half the period)
    pub spin: Duration,
}

impl Default for PacingOptions {
    fn default() -> Self {
        PacingOptions {
            factor: 1.0,
            on_overrun: OnOverrun::Continue,
            spin: Duration::from_micros(1000),
        }
    }
}

/// The real-time factors a run may be paced at: from 100 wall-clock seconds per
/// simulated second to 10,000 simulated seconds per wall-clock second. Within it no
/// deadline can wrap ([`RealTimePacer`] computes deadlines in saturating nanoseconds).
pub const FACTOR_RANGE: (f64, f64) = (0.01, 10_000.0);

impl PacingOptions {
    pub fn check(&self) -> Result<(), Error> {
        let (low, high) = FACTOR_RANGE;
        if !(self.factor.is_finite() && self.factor >= low && self.factor <= high) {
            return Err(Error::Input(format!(
                "--real-time-factor: expected a number from {low} to {high} (simulated seconds per wall-clock second), got {}",
                fmi_boundary::model::short_number(self.factor)
            )));
        }
        Ok(())
    }
}

/// Durations in 1 us bins up to 100 ms, and the exact maximum.
#[derive(Debug, Clone)]
pub struct Histogram {
    bins: Vec<u64>,
    overflow: u64,
    count: u64,
    max: u64,
}

const BIN_NS: u64 = 1_000;
const BINS: usize = 100_000;

impl Default for Histogram {
    fn default() -> Self {
        Histogram {
            bins: vec![0; BINS],
            overflow: 0,
            count: 0,
            max: 0,
        }
    }
}

impl Histogram {
    pub fn record(&mut self, ns: u64) {
        let bin = (ns / BIN_NS) as usize;
        match self.bins.get_mut(bin) {
            Some(b) => *b += 1,
            None => self.overflow += 1,
        }
        self.count += 1;
        self.max = self.max.max(ns);
    }

    pub fn count(&self) -> u64 {
        self.count
    }

    /// The q-quantile (s): the upper edge of its bin, at most the maximum; the maximum
    /// when it falls beyond 100 ms.
    pub fn quantile(&self, q: f64) -> f64 {
        if self.count == 0 {
            return 0.0;
        }
        let rank = ((q * self.count as f64).ceil() as u64).clamp(1, self.count);
        let mut seen = 0;
        for (i, b) in self.bins.iter().enumerate() {
            seen += b;
            if seen >= rank {
                return (((i as u64 + 1) * BIN_NS).min(self.max)) as f64 / 1e9;
            }
        }
        self.max as f64 / 1e9
    }

    /// The largest value recorded (s).
    pub fn max(&self) -> f64 {
        self.max as f64 / 1e9
    }

    pub fn quantiles(&self) -> Quantiles {
        Quantiles {
            p50: self.quantile(0.5),
            p99: self.quantile(0.99),
            p999: self.quantile(0.999),
            max: self.max as f64 / 1e9,
        }
    }
}

/// Seconds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Quantiles {
    pub p50: f64,
    pub p99: f64,
    #[serde(rename = "p99.9")]
    pub p999: f64,
    pub max: f64,
}

/// What a real-time run achieved.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TimingSummary {
    pub points: u64,
    pub requested_factor: f64,
    /// simulated time over wall-clock time, from point 0's start to the last point's end
    pub achieved_factor: f64,
    pub lateness: Quantiles,
    pub compute: Quantiles,
    pub overruns: u64,
    pub first_overrun: Option<u64>,
    /// CPU time of the process over the run's wall time (the waiting's cost included)
    pub cpu_load: f64,
    /// the record's writer failed (a full disk): what it said; the run was stopped
    #[serde(skip_serializing_if = "Option::is_none")]
    pub record_error: Option<String>,
}

impl TimingSummary {
    pub fn describe(&self) -> String {
        let us = |s: f64| format!("{:.1} us", s * 1e6);
        let q = |x: &Quantiles| {
            format!(
                "p50 {}, p99 {}, p99.9 {}, max {}",
                us(x.p50),
                us(x.p99),
                us(x.p999),
                us(x.max)
            )
        };
        format!(
            "real time: {} points at factor {} (achieved {:.4}); lateness {}; compute {}; {} overruns{}; CPU {:.0} % of one core",
            self.points,
            self.requested_factor,
            self.achieved_factor,
            q(&self.lateness),
            q(&self.compute),
            self.overruns,
            self.first_overrun
                .map_or(String::new(), |n| format!(" (the first at point {n})")),
            100.0 * self.cpu_load
        )
    }
}

/// One row of timing.csv.
#[derive(Debug, Clone, Copy)]
pub struct PointTiming {
    pub point: u64,
    /// seconds from point 0's start
    pub deadline: f64,
    pub lateness: f64,
    pub compute: f64,
}

/// The clock a pacer waits on and reads: the system's monotonic clock
/// ([`SystemClock`]), or in a test a clock that moves only when the test moves it, so that
/// a schedule's overruns and lateness are asserted exactly whatever else the machine does.
pub trait Clock {
    /// Nanoseconds from an origin of this clock's own.
    fn now(&self) -> u64;
    /// Return at `deadline` (ns of [`Clock::now`]) or at once when it has passed.
    fn sleep_until(&self, deadline: u64);
}

/// The monotonic clock ([`clock::now`], absolute sleeps with [`clock::sleep_until`]).
#[derive(Debug, Clone, Copy, Default)]
pub struct SystemClock;

impl Clock for SystemClock {
    fn now(&self) -> u64 {
        clock::now()
    }

    fn sleep_until(&self, deadline: u64) {
        clock::sleep_until(deadline)
    }
}

/// Paces the master to the wall clock ([`Pacer`]), measuring every point.
pub struct RealTimePacer<C: Clock = SystemClock> {
    clock: C,
    options: PacingOptions,
    start: Option<(u64, f64)>,
    deadline: u64,
    began: u64,
    last_begin_time: f64,
    measured: Measurement,
    stream: Option<mpsc::Sender<StreamMessage>>,
    failure: Option<StreamFailure>,
    tap: Option<TimingTap>,
}

/// What a pacer hands on of every point besides the record: its timing and whether it
/// overran, on the loop's thread (a live view's feed, which must neither lock nor
/// allocate there).
pub type TimingTap = Box<dyn FnMut(&PointTiming, bool) + Send>;

/// What the record's writer thread failed with, shared with the pacer, which stops the
/// run at the next point.
#[derive(Clone, Default)]
pub struct StreamFailure(std::sync::Arc<std::sync::Mutex<Option<String>>>);

impl StreamFailure {
    fn set(&self, message: String) {
        let mut m = self.0.lock().unwrap_or_else(|e| e.into_inner());
        m.get_or_insert(message);
    }

    pub fn get(&self) -> Option<String> {
        self.0.lock().unwrap_or_else(|e| e.into_inner()).clone()
    }
}

impl RealTimePacer {
    pub fn new(options: PacingOptions) -> RealTimePacer {
        RealTimePacer::with_clock(options, SystemClock)
    }
}

impl<C: Clock> RealTimePacer<C> {
    /// A pacer on another clock than the system's (a test's).
    pub fn with_clock(options: PacingOptions, clock: C) -> RealTimePacer<C> {
        RealTimePacer {
            clock,
            options,
            start: None,
            deadline: 0,
            began: 0,
            last_begin_time: 0.0,
            measured: Measurement::default(),
            stream: None,
            failure: None,
            tap: None,
        }
    }

    /// Hand every point's timing to `tap` as well (after the point's end).
    pub fn tapped(mut self, tap: Option<TimingTap>) -> RealTimePacer<C> {
        self.tap = tap;
        self
    }

    /// Stream every point's timing to `stream`'s timing.csv.
    pub fn streaming_to(mut self, stream: &RecordStream) -> RealTimePacer<C> {
        self.stream = Some(stream.sender());
        self.failure = Some(stream.failure.clone());
        self
    }

    /// When a point at simulated `time` is due (ns of [`clock::now`]): saturating, so
    /// that no span and factor can wrap a deadline into the past.
    fn due(&self, time: f64) -> u64 {
        let (start, t0) = self.start.unwrap_or((0, time));
        let offset = ((time - t0) / self.options.factor * 1e9).round();
        // NaN and negative offsets are the start; beyond u64 (centuries) saturates
        let offset = if offset > 0.0 {
            offset.min(u64::MAX as f64) as u64
        } else {
            0
        };
        start.saturating_add(offset)
    }

    pub fn summary(&self) -> TimingSummary {
        self.measured.summary(
            self.options.factor,
            self.failure.as_ref().and_then(|f| f.get()),
        )
    }
}

/// What a paced loop measures at its points, and the summary made of it: the pacer's and
/// the plain-sleep baseline's ([`plain_sleep_loop`]) through the same code.
#[derive(Default)]
struct Measurement {
    /// the loop's start and its last point's end, on [`clock::now`]
    start: u64,
    ended: u64,
    /// the simulated times of the first point and of the last one ended
    first_time: f64,
    last_time: f64,
    cpu_at_start: f64,
    lateness: Histogram,
    compute: Histogram,
    overruns: u64,
    first_overrun: Option<u64>,
}

impl Measurement {
    fn begin(start: u64, time: f64) -> Measurement {
        Measurement {
            start,
            ended: start,
            first_time: time,
            last_time: time,
            cpu_at_start: clock::process_cpu_seconds(),
            ..Measurement::default()
        }
    }

    /// A point at simulated `time`, due at `deadline`, began at `began`, ended at
    /// `ended` (ns of [`clock::now`]).
    fn point(&mut self, time: f64, deadline: u64, began: u64, ended: u64) -> (u64, u64) {
        self.ended = ended;
        self.last_time = time;
        let lateness = began.saturating_sub(deadline);
        let compute = ended.saturating_sub(began);
        self.lateness.record(lateness);
        self.compute.record(compute);
        (lateness, compute)
    }

    fn overrun(&mut self, n: u64) {
        self.overruns += 1;
        self.first_overrun.get_or_insert(n);
    }

    fn summary(&self, requested_factor: f64, record_error: Option<String>) -> TimingSummary {
        let wall = self.ended.saturating_sub(self.start) as f64 / 1e9;
        let simulated = self.last_time - self.first_time;
        let cpu = clock::process_cpu_seconds() - self.cpu_at_start;
        TimingSummary {
            points: self.compute.count(),
            requested_factor,
            achieved_factor: if wall > 0.0 { simulated / wall } else { 0.0 },
            lateness: self.lateness.quantiles(),
            compute: self.compute.quantiles(),
            overruns: self.overruns,
            first_overrun: self.first_overrun,
            cpu_load: if wall > 0.0 { cpu / wall } else { 0.0 },
            record_error,
        }
    }
}

/// The longest a pacer sleeps before it looks at the stop request again.
pub const STOP_POLL: Duration = Duration::from_millis(2);

impl<C: Clock> Pacer for RealTimePacer<C> {
    fn begin_point(
        &mut self,
        n: u64,
        time: f64,
        next: Option<f64>,
        stop: Option<&cosim_algorithm::StopFlag>,
    ) -> Result<(), String> {
        if self.start.is_none() {
            clock::tighten_timer_slack();
            let now = self.clock.now();
            self.start = Some((now, time));
            self.last_begin_time = time;
            self.measured = Measurement::begin(now, time);
        }
        self.deadline = self.due(time);
        // the wait on the clock is at most half the period, so that a fast schedule
        // (1 kHz) does not become a busy loop
        let period =
            (self.options.factor.recip() * 1e9 * (time - self.last_begin_time).abs()) as u64;
        self.last_begin_time = time;
        let spin = (self.options.spin.as_nanos() as u64).min(period / 2);
        // the sleep in slices of at most STOP_POLL, so that a stop request is seen
        // within that long whatever the period
        let poll = STOP_POLL.as_nanos() as u64;
        loop {
            if stop.is_some_and(|s| s.is_requested()) {
                self.began = self.clock.now().max(self.deadline);
                return Ok(());
            }
            let now = self.clock.now();
            if now.saturating_add(spin) >= self.deadline {
                break;
            }
            self.clock
                .sleep_until((self.deadline - spin).min(now.saturating_add(poll)));
        }
        // no PAUSE instruction in this wait: a hypervisor takes a vCPU that spins on PAUSE
        // for a waiter on a lock and may deschedule it for milliseconds
        let mut now = self.clock.now();
        while now < self.deadline {
            now = self.clock.now();
        }
        self.began = now;
        // a point that begins after the next one is due has overrun before it began:
        // under --on-overrun stop it sends nothing
        // (point 0 begins the schedule: it is never late)
        let first = self.start.is_some_and(|(_, t0)| t0 == time);
        if let (OnOverrun::Stop, Some(next), false) = (self.options.on_overrun, next, first) {
            let next_deadline = self.due(next);
            if now > next_deadline {
                self.measured.overrun(n);
                return Err(format!(
                    "real-time overrun at point {n} (t = {time} s): it began {:.3} ms after its deadline, {:.3} ms after point {}'s, so nothing of it was exchanged or sent (--on-overrun stop)",
                    (now - self.deadline) as f64 * 1e-6,
                    (now - next_deadline) as f64 * 1e-6,
                    n + 1
                ));
            }
        }
        Ok(())
    }

    fn end_point(&mut self, n: u64, time: f64, next: Option<f64>) -> Result<(), String> {
        let now = self.clock.now();
        let (lateness, compute) = self.measured.point(time, self.deadline, self.began, now);
        let start = self.start.map_or(0, |s| s.0);
        let timing = PointTiming {
            point: n,
            deadline: (self.deadline - start) as f64 / 1e9,
            lateness: lateness as f64 / 1e9,
            compute: compute as f64 / 1e9,
        };
        if let Some(stream) = &self.stream {
            let _ = stream.send(StreamMessage::Timing(timing));
        }
        let next_deadline = next.map(|next| self.due(next));
        if let Some(tap) = self.tap.as_mut() {
            tap(&timing, next_deadline.is_some_and(|d| now > d));
        }
        if let Some(message) = self.failure.as_ref().and_then(StreamFailure::get) {
            return Err(format!(
                "the record could not be written at point {n} (t = {time} s): {message}; the run was stopped so that nothing goes unrecorded"
            ));
        }
        let Some(next_deadline) = next_deadline else {
            return Ok(());
        };
        if now > next_deadline {
            self.measured.overrun(n);
            if self.options.on_overrun == OnOverrun::Stop {
                return Err(format!(
                    "real-time overrun at point {n} (t = {time} s): its compute took {:.3} ms and ended {:.3} ms after point {}'s deadline (--on-overrun stop)",
                    compute as f64 * 1e-6,
                    (now - next_deadline) as f64 * 1e-6,
                    n + 1
                ));
            }
        }
        Ok(())
    }
}

/// The baseline the pacer is measured against: a plain loop of absolute sleeps
/// (`clock_nanosleep(TIMER_ABSTIME)` on Unix) to start + k `step`, nothing computed,
/// the lateness of each wake-up measured and summarised by the pacer's own code (a point
/// that computes nothing: its compute is the time from waking to looking at the clock).
pub fn plain_sleep_loop(step: f64, points: u64) -> TimingSummary {
    let start = clock::now();
    let mut measured = Measurement::begin(start, 0.0);
    for k in 0..points {
        let deadline = start + (k as f64 * step * 1e9).round() as u64;
        clock::sleep_until(deadline);
        let woke = clock::now();
        measured.point(k as f64 * step, deadline, woke, clock::now());
    }
    measured.summary(1.0, None)
}

/// Lock the process's memory and ask for the real-time scheduler (SCHED_FIFO); what the
/// process may not do is said once, and the run goes on.
#[allow(unsafe_code)]
pub fn raise_priority() -> Vec<String> {
    let mut refused = Vec::new();
    #[cfg(target_os = "linux")]
    {
        // SAFETY: plain system calls with valid arguments
        if unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) } != 0 {
            refused.push(format!(
                "could not lock the process's memory (mlockall: {}); pages may be swapped out during the run",
                std::io::Error::last_os_error()
            ));
        }
        let param = libc::sched_param { sched_priority: 80 };
        // SAFETY: as above
        if unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) } != 0 {
            refused.push(format!(
                "could not take the real-time scheduler (sched_setscheduler SCHED_FIFO 80: {}); the run goes on at normal priority",
                std::io::Error::last_os_error()
            ));
        }
    }
    #[cfg(not(target_os = "linux"))]
    refused.push(
        "--real-time-priority is only implemented on Linux; the run goes on at normal priority"
            .to_string(),
    );
    refused
}

enum StreamMessage {
    Header(Vec<String>),
    Point(f64, Vec<f64>),
    Timing(PointTiming),
}

/// signals.csv and timing.csv of a real-time run, written by a thread of their own.
pub struct RecordStream {
    sender: Option<mpsc::Sender<StreamMessage>>,
    writer: Option<std::thread::JoinHandle<Result<(), Error>>>,
    folder: PathBuf,
    failure: StreamFailure,
}

struct StreamFiles {
    folder: PathBuf,
    signals: Option<std::io::BufWriter<std::fs::File>>,
    timing: std::io::BufWriter<std::fs::File>,
    /// the last point written to each file
    last_signal: Option<f64>,
    last_timing: Option<u64>,
    /// bytes handed to each file, and on disk at the last sync (whole lines)
    signal_bytes: u64,
    timing_bytes: u64,
    synced: (u64, u64),
}

fn create(path: &Path) -> Result<std::io::BufWriter<std::fs::File>, Error> {
    std::fs::File::create(path)
        .map(|f| std::io::BufWriter::with_capacity(1 << 16, f))
        .map_err(|e| io_error(path, &e))
}

impl StreamFiles {
    fn write(&mut self, message: StreamMessage) -> Result<(), Error> {
        let signals_path = || self.folder.join("signals.csv");
        match message {
            StreamMessage::Header(names) => {
                let mut file = create(&self.folder.join("signals.csv"))?;
                let mut line = String::from("time");
                for n in &names {
                    line.push(',');
                    line.push_str(&csv_field(n));
                }
                line.push('\n');
                file.write_all(line.as_bytes())
                    .map_err(|e| io_error(&signals_path(), &e))?;
                self.signal_bytes = line.len() as u64;
                self.signals = Some(file);
            }
            StreamMessage::Point(time, values) => {
                let mut line = fmi_boundary::model::short_number(time);
                for v in values {
                    line.push(',');
                    line.push_str(&fmi_boundary::model::short_number(v));
                }
                line.push('\n');
                let path = signals_path();
                if let Some(file) = self.signals.as_mut() {
                    file.write_all(line.as_bytes())
                        .map_err(|e| io_error(&path, &e))?;
                    self.signal_bytes += line.len() as u64;
                }
                self.last_signal = Some(time);
            }
            StreamMessage::Timing(t) => {
                let line = format!(
                    "{},{},{},{}\n",
                    t.point,
                    fmi_boundary::model::short_number(t.deadline),
                    fmi_boundary::model::short_number(t.lateness),
                    fmi_boundary::model::short_number(t.compute)
                );
                self.timing
                    .write_all(line.as_bytes())
                    .map_err(|e| io_error(&self.folder.join("timing.csv"), &e))?;
                self.timing_bytes += line.len() as u64;
                self.last_timing = Some(t.point);
            }
        }
        Ok(())
    }

    /// Everything written so far onto the disk, and the marker naming it.
    fn sync(&mut self) -> Result<(), Error> {
        let timing_path = self.folder.join("timing.csv");
        self.timing
            .flush()
            .and_then(|_| self.timing.get_ref().sync_data())
            .map_err(|e| io_error(&timing_path, &e))?;
        if let Some(s) = self.signals.as_mut() {
            let path = self.folder.join("signals.csv");
            s.flush()
                .and_then(|_| s.get_ref().sync_data())
                .map_err(|e| io_error(&path, &e))?;
        }
        let text = format!(
            "This real-time run has not finished (or was killed): signals.csv holds the points up to t = {} s and timing.csv up to point {}, each on disk; there is no timing.json summary.\n",
            self.last_signal
                .map_or("(none)".to_string(), fmi_boundary::model::short_number),
            self.last_timing
                .map_or("(none)".to_string(), |p| p.to_string()),
        );
        cosim_base::atomic::write_file(&self.folder.join(UNFINISHED), text.as_bytes())?;
        self.synced = (self.signal_bytes, self.timing_bytes);
        Ok(())
    }

    /// After a failed write: each file cut back to what the last sync put on disk, so
    /// that it ends in a whole line and the UNFINISHED file of that sync is true; what
    /// is still buffered is dropped (a full disk would only tear it).
    fn cut_back(self) {
        let (signals, timing) = self.synced;
        if let Some(s) = self.signals {
            let (file, _) = s.into_parts();
            let _ = file.set_len(signals);
            let _ = file.sync_all();
        }
        let (file, _) = self.timing.into_parts();
        let _ = file.set_len(timing);
        let _ = file.sync_all();
    }
}

fn csv_field(name: &str) -> String {
    if name.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", name.replace('"', "\"\""))
    } else {
        name.to_string()
    }
}

impl RecordStream {
    /// Start streaming into `folder` (which exists): timing.csv at once, signals.csv
    /// when a [`StreamingRecorder`] starts; every `flush_interval` all is made durable.
    pub fn start(folder: &Path, flush_interval: Duration) -> Result<RecordStream, Error> {
        let mut timing = create(&folder.join("timing.csv"))?;
        timing
            .write_all(b"point,deadline,lateness,compute\n")
            .map_err(|e| io_error(&folder.join("timing.csv"), &e))?;
        let mut files = StreamFiles {
            folder: folder.to_path_buf(),
            signals: None,
            timing,
            last_signal: None,
            last_timing: None,
            signal_bytes: 0,
            timing_bytes: "point,deadline,lateness,compute\n".len() as u64,
            synced: (0, 0),
        };
        files.sync()?;
        let (sender, receiver) = mpsc::channel::<StreamMessage>();
        let failure = StreamFailure::default();
        let failed = failure.clone();
        let writer = std::thread::Builder::new()
            .name("record-stream".into())
            .spawn(move || {
                let mut last_sync = std::time::Instant::now();
                let result: Result<(), Error> = (|| loop {
                    let wait = flush_interval.saturating_sub(last_sync.elapsed());
                    match receiver.recv_timeout(wait) {
                        Ok(message) => files.write(message)?,
                        Err(mpsc::RecvTimeoutError::Timeout) => {}
                        Err(mpsc::RecvTimeoutError::Disconnected) => {
                            files.sync()?;
                            return Ok(());
                        }
                    }
                    if last_sync.elapsed() >= flush_interval {
                        files.sync()?;
                        last_sync = std::time::Instant::now();
                    }
                })();
                if let Err(e) = &result {
                    // the run stops at its next point; the files end in whole lines
                    failed.set(e.to_string());
                    files.cut_back();
                    // what is still sent goes nowhere (the senders must not block)
                    while receiver.recv().is_ok() {}
                }
                result
            })
            .map_err(|e| Error::Input(format!("could not start the record's writer: {e}")))?;
        Ok(RecordStream {
            sender: Some(sender),
            writer: Some(writer),
            folder: folder.to_path_buf(),
            failure,
        })
    }

    fn sender(&self) -> mpsc::Sender<StreamMessage> {
        self.sender
            .clone()
            .expect("the stream is open until finish")
    }

    /// An observer that streams every point into signals.csv.
    pub fn recorder(&self) -> StreamingRecorder {
        StreamingRecorder {
            sender: self.sender(),
        }
    }

    /// Wait for everything to be on disk. With `finished`, the run is complete: the
    /// UNFINISHED marker goes.
    pub fn finish(mut self, finished: bool) -> Result<(), Error> {
        self.sender.take();
        let result = match self.writer.take().map(|w| w.join()) {
            Some(Ok(r)) => r,
            Some(Err(_)) => Err(Error::Input("the record's writer thread panicked".into())),
            None => Ok(()),
        };
        result?;
        if finished {
            let marker = self.folder.join(UNFINISHED);
            std::fs::remove_file(&marker).map_err(|e| io_error(&marker, &e))?;
        }
        Ok(())
    }
}

/// Streams every observed point to a [`RecordStream`]'s signals.csv.
pub struct StreamingRecorder {
    sender: mpsc::Sender<StreamMessage>,
}

impl Observer for StreamingRecorder {
    fn start(&mut self, names: &[String], _points: u64) {
        let _ = self.sender.send(StreamMessage::Header(names.to_vec()));
    }

    fn observe(&mut self, _n: u64, time: f64, values: Observed<'_>) {
        let _ = self
            .sender
            .send(StreamMessage::Point(time, values.iter().collect()));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A clock that moves only when told: by `advance` (a point's compute) and by a
    /// pacer's sleep to a later deadline.
    #[derive(Clone, Default)]
    struct TestClock(std::rc::Rc<std::cell::Cell<u64>>);

    impl TestClock {
        fn advance(&self, ns: u64) {
            self.0.set(self.0.get() + ns);
        }
    }

    impl Clock for TestClock {
        fn now(&self) -> u64 {
            self.0.get()
        }

        fn sleep_until(&self, deadline: u64) {
            self.0.set(self.0.get().max(deadline));
        }
    }

    #[test]
    fn quantiles_of_the_histogram_are_the_upper_edges_of_their_bins() {
        let mut h = Histogram::default();
        for us in 1..=1000u64 {
            h.record(us * 1000 - 500);
        }
        let q = h.quantiles();
        assert!((q.p50 - 500e-6).abs() <= 1e-6, "{}", q.p50);
        assert!((q.p99 - 990e-6).abs() <= 1e-6, "{}", q.p99);
        assert!((q.p999 - 999e-6).abs() <= 1e-6, "{}", q.p999);
        assert_eq!(q.max, 999_500e-9);
        // beyond the bins: the exact maximum
        h.record(2_000_000_000);
        assert_eq!(h.quantile(1.0), 2.0);
    }

    #[test]
    fn the_pacer_keeps_an_absolute_schedule() {
        // on a test clock that moves only when a point computes or the pacer sleeps, so
        // that the schedule is asserted exactly however loaded the machine is: 40 points
        // 5 ms apart, one of which computes for 12 ms: it overruns (ends at 62 ms, after
        // point 11's deadline at 55 ms), point 11 begins 7 ms late at 62 ms and its 1 ms
        // of compute ends at 63 ms, after point 12's deadline at 60 ms: an overrun too;
        // point 12 is back on the schedule (no drift)
        let clock = TestClock::default();
        let mut pacer = RealTimePacer::with_clock(
            PacingOptions {
                spin: Duration::ZERO,
                ..PacingOptions::default()
            },
            clock.clone(),
        );
        let h = 0.005;
        let ms = 1_000_000;
        for n in 0..40u64 {
            let t = n as f64 * h;
            pacer.begin_point(n, t, Some(t + h), None).unwrap();
            clock.advance(if n == 10 { 12 * ms } else { ms });
            pacer.end_point(n, t, Some(t + h)).unwrap();
        }
        let s = pacer.summary();
        assert_eq!(s.points, 40);
        assert_eq!(s.overruns, 2);
        assert_eq!(s.first_overrun, Some(10));
        assert_eq!(s.lateness.max, 0.007, "{:?}", s.lateness);
        // the last point began at 39 h exactly and computed 1 ms
        assert_eq!(clock.now(), 39 * 5 * ms + ms);
        // stopping on an overrun names the point
        let mut pacer = RealTimePacer::with_clock(
            PacingOptions {
                on_overrun: OnOverrun::Stop,
                spin: Duration::ZERO,
                ..Default::default()
            },
            clock.clone(),
        );
        pacer.begin_point(0, 0.0, Some(h), None).unwrap();
        clock.advance(8 * ms);
        let e = pacer.end_point(0, 0.0, Some(h)).unwrap_err();
        assert!(e.contains("overrun at point 0"), "{e}");
    }

    #[test]
    fn the_pacer_on_the_system_clock_waits_for_its_schedule() {
        // on the real clock, only what a machine twice as loaded keeps: a point that
        // computes for 12 ms of a 5 ms period overruns, and the run never ends before its
        // schedule (the exact schedule is the test above's, the measurements fes-ilc
        // bench's)
        let mut pacer = RealTimePacer::new(PacingOptions::default());
        let h = 0.005;
        let started = std::time::Instant::now();
        for n in 0..20u64 {
            let t = n as f64 * h;
            pacer.begin_point(n, t, Some(t + h), None).unwrap();
            if n == 10 {
                std::thread::sleep(Duration::from_millis(12));
            }
            pacer.end_point(n, t, Some(t + h)).unwrap();
        }
        let wall = started.elapsed().as_secs_f64();
        let s = pacer.summary();
        assert_eq!(s.points, 20);
        assert!(s.overruns >= 1, "{}", s.overruns);
        assert!(wall >= 19.0 * h, "{wall}");
    }

    #[test]
    fn factors_outside_the_range_are_refused_and_deadlines_cannot_wrap() {
        for factor in [
            1e-300,
            2e-12,
            0.009,
            10_001.0,
            1e300,
            f64::NAN,
            f64::INFINITY,
            0.0,
            -1.0,
        ] {
            let e = PacingOptions {
                factor,
                ..Default::default()
            }
            .check()
            .unwrap_err()
            .to_string();
            assert!(e.contains("from 0.01 to 10000"), "{factor}: {e}");
            // a short message: no 301 digits
            assert!(e.len() < 160, "{e}");
        }
        for factor in [0.01, 0.04, 1.0, 10_000.0] {
            PacingOptions {
                factor,
                ..Default::default()
            }
            .check()
            .unwrap();
        }
        // at the slowest factor, a span of centuries saturates instead of wrapping into
        // the past: every later point is due later
        let mut pacer = RealTimePacer::new(PacingOptions {
            factor: 0.01,
            ..Default::default()
        });
        pacer.start = Some((clock::now(), 0.0));
        let mut last = 0;
        for t in [0.0, 1.0, 1e6, 1e9, 1e12, 1e300] {
            let due = pacer.due(t);
            assert!(due >= last, "{t}: {due} < {last}");
            last = due;
        }
        assert_eq!(pacer.due(1e300), u64::MAX);
    }

    #[test]
    fn a_stop_request_ends_the_wait_and_a_late_point_is_refused_before_its_exchange() {
        // a period of 10 s: the wait for point 1 ends when the stop is requested
        let mut pacer = RealTimePacer::new(PacingOptions::default());
        let flag = cosim_algorithm::StopFlag::new();
        pacer.begin_point(0, 0.0, Some(10.0), Some(&flag)).unwrap();
        pacer.end_point(0, 0.0, Some(10.0)).unwrap();
        let requester = flag.clone();
        let started = std::time::Instant::now();
        let thread = std::thread::spawn(move || {
            std::thread::sleep(Duration::from_millis(50));
            requester.request(cosim_algorithm::StopReason::Signal(2));
        });
        pacer.begin_point(1, 10.0, Some(20.0), Some(&flag)).unwrap();
        thread.join().unwrap();
        // not the 10 s of the schedule (a generous bound for a loaded machine)
        assert!(
            started.elapsed() < Duration::from_secs(5),
            "{:?}",
            started.elapsed()
        );
        // under --on-overrun stop, a point that begins after the next one's deadline
        // is refused before anything of it happens
        let mut pacer = RealTimePacer::new(PacingOptions {
            on_overrun: OnOverrun::Stop,
            ..Default::default()
        });
        let h = 0.005;
        pacer.begin_point(0, 0.0, Some(h), None).unwrap();
        pacer.end_point(0, 0.0, Some(h)).unwrap();
        std::thread::sleep(Duration::from_millis(15));
        let e = pacer.begin_point(1, h, Some(2.0 * h), None).unwrap_err();
        assert!(
            e.contains("overrun at point 1") && e.contains("nothing of it was exchanged or sent"),
            "{e}"
        );
    }
}
