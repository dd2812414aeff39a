//! The therapist's view of a real-time run: a page served by the running process that
//! shows the movement, the stimulation, the velocity against its limit, each finished
//! trial's RMSE and the loop's timing as they happen, with a stop button.
//!
//! Three parts, each on threads of its own beside the real-time loop:
//! * [`feed`]: on the loop's thread, an observer and a pacer's tap that copy each point
//!   into wait-free ring buffers (no lock, no allocation; a full ring loses the point);
//! * [`hub`]: the monitor's thread, which drains the rings every 50 ms and hands every
//!   page's stream its messages through a bounded queue (a slow page loses messages,
//!   never the loop);
//! * [`http`]: the server (loopback unless told otherwise, a per-run token on every
//!   request, bounded requests and connections), whose stop button asks the run to stop
//!   as a signal does ([`cosim::master::stop`]).
//!
//! Nothing here knows FMI: the signals are named by the program that starts the monitor.

pub mod assets;
pub mod feed;
pub mod http;
pub mod hub;
pub mod signals;

use cosim::Error;
use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

pub use feed::MonitorFeed;
pub use signals::MonitorSignals;

/// Where the server listens and what it may do.
#[derive(Debug, Clone)]
pub struct MonitorOptions {
    pub address: SocketAddr,
    /// serve on an address other than loopback (the caller has warned the user)
    pub allow_remote: bool,
}

/// A running monitor: its server and its hub, until [`Monitor::close`].
pub struct Monitor {
    url: String,
    address: SocketAddr,
    token: Arc<str>,
    hub: Arc<std::sync::Mutex<hub::Hub>>,
    closing: Arc<AtomicBool>,
    hub_thread: Option<std::thread::JoinHandle<()>>,
    server: http::Server,
}

/// What the run's loop is given: the observer and the pacer's tap.
pub struct LoopSide {
    pub feed: MonitorFeed,
    /// for the pacer ([`cosim::realtime::RealTimePacer::tapped`])
    pub tap: cosim::realtime::TimingTap,
}

impl Monitor {
    /// Bind the server and start the hub; `on_stop` is what the stop button does (the
    /// program's stop, the one its signals get).
    pub fn start(
        signals: MonitorSignals,
        options: &MonitorOptions,
        on_stop: Arc<dyn Fn() + Send + Sync>,
    ) -> Result<(Monitor, LoopSide), Error> {
        if !options.address.ip().is_loopback() && !options.allow_remote {
            return Err(Error::Input(format!(
                "--monitor {}: not a loopback address; serving the page (and its stop button) to the network needs --monitor-remote",
                options.address
            )));
        }
        let clients = Arc::new(hub::Clients::default());
        let (hub, side) = new_run(signals, clients.clone())?;
        let token: Arc<str> = new_token()?.into();
        let hub = Arc::new(std::sync::Mutex::new(hub));
        let server = http::Server::start(options.address, token.clone(), clients, on_stop)?;
        let address = server.address();
        let closing = Arc::new(AtomicBool::new(false));
        let hub_thread = {
            let hub = hub.clone();
            let closing = closing.clone();
            std::thread::Builder::new()
                .name("monitor hub".into())
                .spawn(move || {
                    while !closing.load(Ordering::Acquire) {
                        std::thread::sleep(hub::TICK);
                        hub.lock().unwrap_or_else(|e| e.into_inner()).tick();
                    }
                })
                .map_err(|e| Error::Simulation(format!("--monitor: no thread for the hub: {e}")))?
        };
        let host = if address.ip().is_unspecified() {
            "127.0.0.1".to_string()
        } else {
            address.ip().to_string()
        };
        let host = if address.is_ipv6() {
            format!("[{host}]")
        } else {
            host
        };
        let url = format!("http://{host}:{}/?token={token}", address.port());
        Ok((
            Monitor {
                url,
                address,
                token,
                hub,
                closing,
                hub_thread: Some(hub_thread),
                server,
            },
            side,
        ))
    }

    /// The next run of the same command (a session's second run) on the same page: a
    /// new feed for its loop; every open page is sent the new run's snapshot and starts
    /// over from it.
    pub fn next_run(&self, signals: MonitorSignals) -> Result<LoopSide, Error> {
        let mut hub = self.hub.lock().unwrap_or_else(|e| e.into_inner());
        let (next, side) = new_run(signals, hub.clients())?;
        *hub = next;
        hub.announce();
        Ok(side)
    }

    /// The page's address with its token.
    pub fn url(&self) -> &str {
        &self.url
    }

    pub fn address(&self) -> SocketAddr {
        self.address
    }

    pub fn token(&self) -> &str {
        &self.token
    }

    /// Say the run's end to every page (`how`: completed, stopped or failed), let the
    /// pages read it for `linger`, and close the server.
    pub fn close(mut self, how: &str, words: &str, linger: std::time::Duration) {
        {
            let mut hub = self.hub.lock().unwrap_or_else(|e| e.into_inner());
            hub.tick();
            hub.end(words, how);
        }
        std::thread::sleep(linger);
        self.closing.store(true, Ordering::Release);
        if let Some(t) = self.hub_thread.take() {
            let _ = t.join();
        }
        self.server.close();
    }
}

/// A run's hub and its loop's side, joined by two new rings (the pages' registry kept).
fn new_run(
    signals: MonitorSignals,
    clients: Arc<hub::Clients>,
) -> Result<(hub::Hub, LoopSide), Error> {
    if signals.slots().len() > feed::MAX_SIGNALS {
        return Err(Error::Input(format!(
            "--monitor: the page shows at most {} signals; [metrics] at_trial_end names {}",
            feed::MAX_SIGNALS - 8,
            signals.at_trial_end.len()
        )));
    }
    let (rows_in, rows_out) = rtrb::RingBuffer::new(feed::RING_CAPACITY);
    let (timings_in, timings_out) = rtrb::RingBuffer::new(feed::RING_CAPACITY);
    let shared = Arc::new(feed::Shared::default());
    let feed = MonitorFeed::new(signals.slots(), rows_in, shared.clone());
    let tap = feed::timing_tap(timings_in, shared.clone());
    let hub = hub::Hub::new(signals, rows_out, timings_out, shared, clients);
    Ok((hub, LoopSide { feed, tap }))
}

/// 128 random bits from the operating system, as 32 hex digits.
fn new_token() -> Result<String, Error> {
    let mut bytes = [0u8; 16];
    getrandom::fill(&mut bytes).map_err(|e| {
        Error::Simulation(format!(
            "--monitor: no random token from the operating system: {e}"
        ))
    })?;
    Ok(bytes.iter().map(|b| format!("{b:02x}")).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokens_are_128_bits_and_differ() {
        let a = new_token().unwrap();
        let b = new_token().unwrap();
        assert_eq!(a.len(), 32);
        assert!(a.chars().all(|c| c.is_ascii_hexdigit()));
        assert_ne!(a, b);
    }
}
