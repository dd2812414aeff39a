//! `fes-ilc run --real-time --monitor`: the live page of the run ([`cosim_monitor`]),
//! its signals taken from the system: the trial, reference and output of `[metrics]`,
//! its velocity and velocity limit, and among the recorded signals the stimulation
//! (an output named `stimulation`), the stimulator's `pulseWidth` and `deviceState`
//! (with its words from the stimulator's own description).

use crate::stopping;
use cosim::Error;
use cosim::master::{OperatorControl, StopReason};
use cosim::simulation::LoadedSystem;
use cosim_monitor::{Monitor, MonitorOptions, MonitorSignals};
use std::net::SocketAddr;
use std::sync::Arc;

/// Where the page is served unless told otherwise.
pub const DEFAULT_ADDRESS: &str = "127.0.0.1:8765";

/// How long the server stays after the run, so that every page reads how it ended.
pub const LINGER: std::time::Duration = std::time::Duration::from_millis(1500);

/// `--monitor [ADDR:PORT]` and `--monitor-remote`.
#[derive(Debug, Clone)]
pub struct MonitorRequest {
    pub address: String,
    pub allow_remote: bool,
}

/// The page's signals from the system (bad input if it has no `[metrics]`).
pub fn signals(loaded: &LoadedSystem, step: f64) -> Result<MonitorSignals, Error> {
    if loaded.system.spec.metrics.is_none() {
        return Err(Error::Input(format!(
            "--monitor: {} has no [metrics] section; the page draws its trial, reference and output (trial = ..., reference = ..., output = ...)",
            loaded.system.file.display()
        )));
    }
    signals_or(loaded, step, ["", "", ""])
}

/// A session's page: its system's `[metrics]` where it has them, else the session's
/// own signals (controller.trial, controller.reference, plant.position); the run's
/// name in the title.
pub fn session_signals(
    loaded: &LoadedSystem,
    step: f64,
    run: &str,
) -> Result<MonitorSignals, Error> {
    let mut s = signals_or(
        loaded,
        step,
        ["controller.trial", "controller.reference", "plant.position"],
    )?;
    s.system = format!("{} (session: {run})", s.system);
    Ok(s)
}

fn signals_or(
    loaded: &LoadedSystem,
    step: f64,
    fallback: [&str; 3],
) -> Result<MonitorSignals, Error> {
    let spec = &loaded.system.spec;
    let fallback_metrics;
    let metrics = match &spec.metrics {
        Some(m) => m,
        None => {
            let spanned = |s: &str| toml::Spanned::new(0..0, s.to_string());
            fallback_metrics = cosim::system::TrialMetrics {
                trial: spanned(fallback[0]),
                reference: spanned(fallback[1]),
                output: spanned(fallback[2]),
                velocity: None,
                velocity_limit: None,
                rest: None,
                at_trial_end: None,
            };
            &fallback_metrics
        }
    };
    let observed: Vec<&str> = loaded
        .resolved
        .observed
        .iter()
        .map(|(n, _)| n.as_str())
        .collect();
    let descriptions = loaded.descriptions();
    // the first recorded output of that variable name, with its variable's description
    let find = |variable: &str| -> Option<(String, Option<String>)> {
        loaded.resolved.observed.iter().find_map(|(name, r)| {
            let (_, v) = name.split_once('.')?;
            if v != variable {
                return None;
            }
            let description = descriptions.get(r.slave)?;
            let scalar = description.variables.iter().find(|s| s.name == v)?;
            (scalar.causality == fmi_boundary::model::Causality::Output)
                .then(|| (name.clone(), scalar.description.clone()))
        })
    };
    let recorded = |s: &Option<toml::Spanned<String>>| {
        s.as_ref()
            .map(|s| s.get_ref().trim().to_string())
            .filter(|s| observed.contains(&s.as_str()))
    };
    let device = find("deviceState");
    Ok(MonitorSignals {
        trial: metrics.trial.get_ref().trim().to_string(),
        reference: metrics.reference.get_ref().trim().to_string(),
        position: metrics.output.get_ref().trim().to_string(),
        velocity: recorded(&metrics.velocity),
        velocity_limit: recorded(&metrics.velocity_limit)
            .or_else(|| find("identifiedVelocityLimit").map(|f| f.0)),
        stimulation: find("stimulation").map(|f| f.0),
        pulse_width: find("pulseWidth").map(|f| f.0),
        device_states: device
            .as_ref()
            .and_then(|d| d.1.as_deref())
            .map(MonitorSignals::device_states_from)
            .unwrap_or_default(),
        device_state: device.map(|d| d.0),
        at_trial_end: metrics
            .at_trial_end
            .iter()
            .flatten()
            .map(|s| s.get_ref().trim().to_string())
            .collect(),
        rest: recorded(&metrics.rest),
        step,
        trial_duration: spec.trial_duration,
        trials: spec.trials,
        system: loaded.system.file.display().to_string(),
    })
}

/// Start the page; says its address (with the token) and, for a non-loopback one, why
/// it needs care.
pub fn start(
    request: &MonitorRequest,
    signals: MonitorSignals,
) -> Result<(Monitor, cosim_monitor::LoopSide), Error> {
    let address: SocketAddr = request.address.parse().map_err(|_| {
        Error::Input(format!(
            "--monitor {}: expected ADDRESS:PORT (127.0.0.1:8765, or [::1]:8765)",
            request.address
        ))
    })?;
    if !address.ip().is_loopback() && request.allow_remote {
        log::warn!(
            "--monitor {address}: the page and its stop button are served beyond this machine, over plain HTTP: anyone on that network who learns the address with its token can watch the run and stop it; use a network of the rig's own"
        );
    }
    let on_stop: Arc<dyn Fn() + Send + Sync> =
        Arc::new(|| stopping::request(StopReason::Operator(OperatorControl::Page)));
    let (monitor, side) = Monitor::start(
        signals,
        &MonitorOptions {
            address,
            allow_remote: request.allow_remote,
        },
        on_stop,
    )?;
    cosim::say(&format!(
        "the run's page (watch it, stop it): {}",
        monitor.url()
    ));
    Ok((monitor, side))
}
