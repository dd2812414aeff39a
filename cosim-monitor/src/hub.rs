//! The monitor's thread: it drains the loop's rings every [`TICK`], keeps what a page
//! that opens late needs (the current and the previous trial, the finished trials'
//! bars, the timing so far), and hands each page's stream a message through a bounded
//! queue of its own. A page that does not keep up loses messages (counted, and said to
//! it when it reads again); the loop never learns of it.

use crate::feed::{Row, Shared, Timing};
use crate::signals::MonitorSignals;
use cosim::master::{Observed, Observer};
use cosim::metrics::{TrialObserver, TrialSignals};
use cosim::realtime::Histogram;
use serde_json::{Value, json};
use std::sync::atomic::Ordering;
use std::sync::mpsc::{Receiver, SyncSender, TrySendError, sync_channel};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// How often the monitor's thread looks at the rings and sends what came (20 times a
/// second: the page is redrawn at that rate).
pub const TICK: Duration = Duration::from_millis(50);

/// Messages a page's queue holds (5 s of ticks) before its stream loses them.
pub const CLIENT_QUEUE: usize = 100;

/// A page's stream, as the hub sees it.
struct Client {
    queue: SyncSender<Arc<str>>,
    /// not yet sent its snapshot: it is sent nothing else until the hub's next turn
    /// sends it one
    fresh: bool,
    /// messages this page lost since it last received one
    lost: u64,
    lost_total: u64,
}

/// The clients' registry, shared by the HTTP side (which adds streams) and the hub.
#[derive(Default)]
pub struct Clients {
    clients: Mutex<Vec<Client>>,
}

impl Clients {
    /// A new page's stream: its queue's receiving end. Its first message is the
    /// snapshot of the hub's next turn.
    pub fn add(&self) -> Receiver<Arc<str>> {
        let (queue, receiver) = sync_channel(CLIENT_QUEUE);
        self.lock().push(Client {
            queue,
            fresh: true,
            lost: 0,
            lost_total: 0,
        });
        receiver
    }

    pub fn count(&self) -> usize {
        self.lock().len()
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Vec<Client>> {
        self.clients.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Whether a page waits for its snapshot.
    fn any_fresh(&self) -> bool {
        self.lock().iter().any(|c| c.fresh)
    }

    /// Make every page start over from the next snapshot (a new run on the same page).
    fn all_fresh(&self) {
        for c in self.lock().iter_mut() {
            c.fresh = true;
        }
    }

    /// `message` to every page that has had its snapshot.
    fn broadcast(&self, message: &Arc<str>) {
        self.send(message, false);
    }

    /// `message` to the pages that wait for their snapshot (`fresh`) or to the others.
    fn send(&self, message: &Arc<str>, fresh: bool) {
        self.lock().retain_mut(|c| {
            if c.fresh != fresh {
                return true;
            }
            c.fresh = false;
            if c.lost > 0 {
                let note: Arc<str> =
                    json!({"type": "lost", "messages": c.lost, "total": c.lost_total})
                        .to_string()
                        .into();
                match c.queue.try_send(note) {
                    Ok(()) => c.lost = 0,
                    Err(TrySendError::Full(_)) => {}
                    Err(TrySendError::Disconnected(_)) => return false,
                }
            }
            match c.queue.try_send(message.clone()) {
                Ok(()) => true,
                Err(TrySendError::Full(_)) => {
                    c.lost += 1;
                    c.lost_total += 1;
                    true
                }
                // the page's connection ended
                Err(TrySendError::Disconnected(_)) => false,
            }
        });
    }

    /// The snapshot to every page that waits for one.
    fn send_snapshot(&self, snapshot: impl FnOnce() -> Value) {
        if self.any_fresh() {
            self.send(&snapshot().to_string().into(), true);
        }
    }
}

/// What the hub knows of the run.
pub struct Hub {
    signals: MonitorSignals,
    rows: rtrb::Consumer<Row>,
    timings: rtrb::Consumer<Timing>,
    shared: Arc<Shared>,
    clients: Arc<Clients>,
    trials: TrialObserver,
    slot_names: Vec<String>,
    positions: Vec<usize>,
    /// the current and the previous trial: (trial, [time in trial, reference,
    /// position, velocity, stimulation, pulse width] per point)
    current: (f64, f64, Vec<[f64; 6]>),
    previous: Option<(f64, Vec<[f64; 6]>)>,
    bars: Vec<Value>,
    /// the pacer's own histogram (1 us bins up to 100 ms, the maximum exact)
    lateness: Histogram,
    overruns: u64,
    last: Option<Row>,
    ended: Option<Value>,
}

impl Hub {
    pub(crate) fn new(
        signals: MonitorSignals,
        rows: rtrb::Consumer<Row>,
        timings: rtrb::Consumer<Timing>,
        shared: Arc<Shared>,
        clients: Arc<Clients>,
    ) -> Hub {
        let slot_names = signals.slots();
        let mut trials = TrialObserver::new(TrialSignals {
            trial: slot_names[0].clone(),
            reference: slot_names[1].clone(),
            output: slot_names[2].clone(),
            velocity: signals.velocity.clone().map(|_| slot_names[3].clone()),
            last_value: None,
            rest: signals.rest.clone(),
            at_trial_end: signals.at_trial_end.clone(),
        });
        trials.quiet = true;
        trials.start(&slot_names, 0);
        Hub {
            positions: (0..slot_names.len()).collect(),
            slot_names,
            signals,
            rows,
            timings,
            shared,
            clients,
            trials,
            current: (f64::NAN, f64::NAN, Vec::new()),
            previous: None,
            bars: Vec::new(),
            lateness: Histogram::default(),
            overruns: 0,
            last: None,
            ended: None,
        }
    }

    /// One turn: what came from the loop, sent to every page; a page opened since the
    /// last turn gets the snapshot instead (which holds it).
    pub fn tick(&mut self) {
        let finished = self.shared.finished.load(Ordering::Acquire);
        let mut points = Vec::new();
        while let Ok(row) = self.rows.pop() {
            self.take(&row, &mut points);
        }
        while let Ok((t, overran)) = self.timings.pop() {
            self.lateness.record((t.lateness * 1e9).round() as u64);
            if overran {
                self.overruns += 1;
            }
        }
        if !points.is_empty() || finished {
            let message: Arc<str> =
                json!({"type": "points", "points": points, "status": self.status()})
                    .to_string()
                    .into();
            self.clients.broadcast(&message);
        }
        self.clients.send_snapshot(|| self.snapshot());
    }

    /// The registry of the pages' streams.
    pub fn clients(&self) -> Arc<Clients> {
        self.clients.clone()
    }

    /// Every page starts over from this hub's snapshot (a new run on the same page).
    pub fn announce(&mut self) {
        self.clients.all_fresh();
        self.clients.send_snapshot(|| self.snapshot());
    }

    /// The run's end in words (from the master), said to every page.
    pub fn end(&mut self, words: &str, how: &str) {
        let value = json!({"type": "end", "how": how, "words": words, "status": self.status()});
        let message: Arc<str> = value.to_string().into();
        self.ended = Some(value);
        self.clients.broadcast(&message);
        self.clients.send_snapshot(|| self.snapshot());
    }

    fn status(&self) -> Value {
        let (trial, time) = self
            .last
            .map_or((f64::NAN, f64::NAN), |r| (r.values[0], r.time));
        let points = self.shared.points.load(Ordering::Relaxed);
        let point = self.last.map_or(0, |r| r.point);
        json!({
            "trial": finite(trial),
            "time": finite(time),
            "point": point,
            "points": points,
            "velocityLimit": finite(self.last.map_or(f64::NAN, |r| r.values[4])),
            "deviceState": finite(self.last.map_or(f64::NAN, |r| r.values[7])),
            "latenessP99": self.lateness.quantile(0.99),
            "latenessMax": self.lateness.max(),
            "overruns": self.overruns,
            "lostAtTheLoop": self.shared.lost_rows.load(Ordering::Relaxed)
                + self.shared.lost_timings.load(Ordering::Relaxed),
            "streams": self.clients.count(),
        })
    }

    fn snapshot(&self) -> Value {
        json!({
            "type": "snapshot",
            "layout": self.layout(),
            "current": {"trial": finite(self.current.0), "points": self.current.2},
            "previous": self.previous.as_ref().map(|(k, p)| json!({"trial": k, "points": p})),
            "bars": self.bars,
            "status": self.status(),
            "end": self.ended,
        })
    }

    fn layout(&self) -> Value {
        let s = &self.signals;
        json!({
            "reference": s.reference,
            "position": s.position,
            "velocity": s.velocity,
            "velocityLimit": s.velocity_limit,
            "stimulation": s.stimulation,
            "pulseWidth": s.pulse_width,
            "deviceState": s.device_state,
            "deviceStates": s.device_states,
            "atTrialEnd": s.at_trial_end,
            "step": s.step,
            "trialDuration": s.trial_duration,
            "trials": s.trials,
            "system": s.system,
        })
    }

    fn take(&mut self, row: &Row, points: &mut Vec<Value>) {
        let v = &row.values;
        let trial = v[0];
        if trial != self.current.0 {
            if !self.current.2.is_empty() {
                let done = std::mem::take(&mut self.current.2);
                self.previous = Some((self.current.0, done));
            }
            self.current = (trial, row.time, Vec::new());
        }
        let in_trial = row.time - self.current.1;
        // time in trial, reference, position, velocity, stimulation, pulse width
        let point = [in_trial, v[1], v[2], v[3], v[5], v[6]];
        self.current.2.push(point);
        points.push(json!([
            finite(trial),
            finite(row.time),
            finite(in_trial),
            finite(v[1]),
            finite(v[2]),
            finite(v[3]),
            finite(v[5]),
            finite(v[6]),
            finite(v[4]),
            finite(v[7])
        ]));
        let closed = self.trials.trials.len();
        self.trials.observe(
            row.point,
            row.time,
            Observed::new(&row.values[..self.slot_names.len()], &self.positions),
        );
        for k in closed..self.trials.trials.len() {
            let t = &self.trials.trials[k];
            let values = self
                .trials
                .said_values
                .iter()
                .find(|(trial, _)| *trial == t.trial)
                .map(|(_, v)| v.clone())
                .unwrap_or_default();
            let named: serde_json::Map<String, Value> = self
                .signals
                .at_trial_end
                .iter()
                .zip(values)
                .map(|(n, v)| (n.clone(), finite(v)))
                .collect();
            let bar = json!({
                "trial": t.trial,
                "rmse": t.rmse,
                "nrmse": finite(t.nrmse),
                "samples": t.samples,
                "peakVelocity": self.trials.peaks.get(k).copied().map(finite),
                "atTrialEnd": named,
            });
            self.bars.push(bar.clone());
            let message: Arc<str> = json!({"type": "trial", "bar": bar}).to_string().into();
            self.clients.broadcast(&message);
        }
        self.last = Some(*row);
    }
}

/// NaN and the infinities as JSON's null.
fn finite(x: f64) -> Value {
    if x.is_finite() { json!(x) } else { Value::Null }
}
