//! `fes-ilc run SYSTEM`: run any system description (TOML or SSP) once and write its
//! observed signals (signals.csv) and, where the system names them, its per-trial
//! metrics (trials.json), both through observers of the one run.
//!
//! With `--real-time` the run is paced to the wall clock ([`cosim::realtime`]): the
//! record streams to disk as it goes (signals.csv, timing.csv) in `OUT.unfinished`, and
//! the run's timing summary goes to timing.json and stderr.

use cosim::master::{Observer, Ordering, Recorder};
use cosim::metrics::{TrialObserver, TrialSignals};
use cosim::output::ResultsFolder;
use cosim::realtime::{self, PacingOptions, RecordStream};
use cosim::simulation::{LoadedSystem, RunOptions};
use cosim::system::System;
use cosim::{Error, write_atomically};
use std::path::{Path, PathBuf};

pub struct RunCommand {
    pub system: PathBuf,
    pub out: PathBuf,
    pub step: Option<f64>,
    /// `--set fmu.variable=value`, as `simulate --set` and `ssp export --set` take them
    pub set: Vec<String>,
    pub ordering: Ordering,
    pub logging_on: bool,
    pub max_unpacked_bytes: u64,
    pub real_time: Option<RealTime>,
}

/// A run paced to the wall clock.
#[derive(Debug, Clone)]
pub struct RealTime {
    pub pacing: PacingOptions,
    /// lock the memory and take the real-time scheduler where the process may
    pub priority: bool,
    /// serve the live page of the run (`--monitor`)
    pub monitor: Option<crate::monitor::MonitorRequest>,
}

/// Say once what the process may not do for `--real-time-priority`.
pub fn raise_priority() {
    for refused in realtime::raise_priority() {
        log::warn!("--real-time-priority: {refused}");
    }
}

/// The timing summary on stderr and in `folder`/`name`.
pub fn write_timing_summary(
    folder: &Path,
    name: &str,
    summary: &realtime::TimingSummary,
) -> Result<(), Error> {
    cosim::say(&format!("{}", summary.describe()));
    let json = serde_json::to_string_pretty(summary).map_err(|e| Error::Input(e.to_string()))?;
    write_atomically(&folder.join(name), json.as_bytes())
}

pub fn run(command: &RunCommand) -> Result<(), Error> {
    let system = System::load_any(&command.system, command.max_unpacked_bytes)?;
    let loaded = LoadedSystem::load(system, command.max_unpacked_bytes)?;
    let mut overrides = Vec::new();
    for s in &command.set {
        overrides.extend(loaded.parse_overrides(s)?);
    }
    if let Some(real_time) = &command.real_time {
        return run_real_time(command, real_time, &loaded, overrides);
    }
    loaded.refuse_devices_unpaced("run without --real-time")?;
    // the results folder is written whole when the run has succeeded, or not at all
    let inputs = loaded.input_files();
    let folder = ResultsFolder::begin(
        &command.out,
        &format!("run {}", command.system.display()),
        &inputs,
    )?;
    let options = RunOptions {
        ordering: Some(command.ordering),
        step: command.step,
        logging_on: command.logging_on,
        overrides,
        ..Default::default()
    };
    let reported = loaded.system.spec.metrics.is_some();
    if reported {
        crate::report::write_run_facts(folder.path(), &loaded, &options, &command.system)?;
    }
    let mut recorder = Recorder::default();
    let mut trials = trial_observer(&loaded);
    let result = {
        let mut observers: Vec<&mut dyn Observer> = vec![&mut recorder];
        if let Some(t) = trials.as_mut() {
            observers.push(t);
        }
        loaded.run_observed(&options, &mut observers)?
    };
    let out = folder.path();
    let r = &recorder.recording;
    let mut header = vec!["time"];
    header.extend(r.names.iter().map(String::as_str));
    // row by row, as recorded
    let value = |n: usize, c: usize| if c == 0 { r.time[n] } else { r.value(n, c - 1) };
    cosim::csv::write_table(&out.join("signals.csv"), &header, r.points(), value, false)?;
    if let Some(observer) = trials {
        write_trials(&loaded, observer, out)?;
    }
    if reported {
        crate::report::write_end(out, &crate::report::RunEndFacts::of(&result.end));
        write_report(out);
    }
    if let Some((time, message, what)) = result.end.cut_short() {
        // the folder's earlier results stay; what was recorded up to the failure goes
        // beside it, in <out>.failed
        let kept = match folder.commit_failed() {
            Some(failed) => format!(
                "; the signals recorded up to the failure are in {}",
                failed.display()
            ),
            None => format!(
                "; the record up to the failure was not kept: {}.failed holds files fes-ilc did not write",
                command.out.display()
            ),
        };
        // a step given on the command line reaches the master, not an FMU's own step
        // parameter: say so when the run fails at its first step
        let start = loaded.system.spec.start_time.unwrap_or(0.0);
        let hint = step_hint(command.step, time == start);
        return Err(Error::of_run(format!(
            "the run {what} at t = {time}: {message} ({} was left as it was{kept}){hint}",
            command.out.display()
        )));
    }
    folder.commit()?;
    Ok(())
}

/// report.html in `out`: a failure is said, and the run's record stands without it.
fn write_report(out: &Path) {
    if let Err(e) = crate::report::write(out) {
        log::warn!(
            "{}: the session's report could not be written: {e}",
            out.display()
        );
    }
}

/// A step given on the command line reaches the master, not an FMU's own step
/// parameter: said when a run fails at its first step.
fn step_hint(step: Option<f64>, at_start: bool) -> String {
    match step {
        Some(h) if at_start => format!(
            "; --step {h} sets the master's step only: an FMU with a step parameter of its own (FesController's communicationStep) must be given the same value in the system (or with --set)"
        ),
        _ => String::new(),
    }
}

fn trial_observer(loaded: &LoadedSystem) -> Option<TrialObserver> {
    loaded.system.spec.metrics.as_ref().map(|m| {
        TrialObserver::new(TrialSignals {
            trial: m.trial.get_ref().trim().to_string(),
            reference: m.reference.get_ref().trim().to_string(),
            output: m.output.get_ref().trim().to_string(),
            rest: m.rest.as_ref().map(|v| v.get_ref().trim().to_string()),
            at_trial_end: m
                .at_trial_end
                .iter()
                .flatten()
                .map(|v| v.get_ref().trim().to_string())
                .collect(),
            ..Default::default()
        })
    })
}

fn write_trials(loaded: &LoadedSystem, observer: TrialObserver, out: &Path) -> Result<(), Error> {
    let (trials, _, _) = observer
        .finish()
        .map_err(|e| Error::Input(format!("{}: {e}", loaded.system.file.display())))?;
    let json = serde_json::to_string_pretty(&trials).map_err(|e| Error::Input(e.to_string()))?;
    write_atomically(&out.join("trials.json"), json.as_bytes())?;
    for t in &trials {
        log::info!(
            "trial {}: RMSE {:.6} NRMSE {:.6} ({} samples)",
            t.trial,
            t.rmse,
            t.nrmse,
            t.samples
        );
    }
    Ok(())
}

/// A run paced to the wall clock, its record streamed to `OUT.unfinished` as it goes:
/// a finished run is swapped in for OUT, a failed or stopped one goes to OUT.failed,
/// and a killed one stays in OUT.unfinished with its UNFINISHED file.
fn run_real_time(
    command: &RunCommand,
    real_time: &RealTime,
    loaded: &LoadedSystem,
    overrides: Vec<(String, String, cosim::system::Value)>,
) -> Result<(), Error> {
    real_time.pacing.check()?;
    let options = RunOptions {
        ordering: Some(command.ordering),
        step: command.step,
        logging_on: command.logging_on,
        overrides,
        ..Default::default()
    };
    let inputs = loaded.input_files();
    // the page's signals are checked before anything is written or opened
    let monitor_signals = match &real_time.monitor {
        Some(_) => Some(crate::monitor::signals(loaded, loaded.step(&options)?)?),
        None => None,
    };
    // the folder's refusals (a stale OUT.unfinished, a user's folder) before anything
    // is instantiated, so before a stimulator opens its port; a run refused at
    // initialisation (its parameters) takes its folder back
    let folder = ResultsFolder::begin_streaming(
        &command.out,
        &format!("run {} --real-time", command.system.display()),
        &inputs,
    )?;
    // the page is up before the stimulator's port opens, so that it can be opened
    // (and the run stopped from it) from the first point
    let (monitor, loop_side) = match (&real_time.monitor, monitor_signals) {
        (Some(request), Some(signals)) => match crate::monitor::start(request, signals) {
            Ok((m, side)) => (Some(m), Some(side)),
            Err(e) => {
                folder.discard();
                return Err(e);
            }
        },
        _ => (None, None),
    };
    crate::report::write_run_facts(folder.path(), loaded, &options, &command.system)?;
    let slaves = match loaded.initialise(&options) {
        Ok(slaves) => slaves,
        Err(e) => {
            if let Some(m) = monitor {
                m.close("failed", &e.to_string(), std::time::Duration::ZERO);
            }
            folder.discard();
            return Err(e);
        }
    };
    let stream = match RecordStream::start(folder.path(), realtime::FLUSH_INTERVAL) {
        Ok(s) => s,
        Err(e) => {
            folder.discard();
            return Err(e);
        }
    };
    if real_time.priority {
        raise_priority();
    }
    let mut trials = trial_observer(loaded);
    let (mut feed, tap) = loop_side.map(|s| (s.feed, s.tap)).unzip();
    let keys = crate::operator_keys::listen();
    // the record is on disk before anything else is said of the run
    let ran = {
        let mut observers: Vec<&mut dyn Observer> = Vec::new();
        if let Some(t) = trials.as_mut() {
            observers.push(t);
        }
        if let Some(f) = feed.as_mut() {
            observers.push(f);
        }
        loaded.run_real_time_tapped(
            slaves,
            &options,
            &real_time.pacing,
            stream,
            true,
            &mut observers,
            tap,
        )
    };
    drop(keys);
    let out = folder.path();
    let end = match &ran {
        Ok((result, _)) => crate::report::RunEndFacts::of(&result.end),
        Err(e) => crate::report::RunEndFacts::failed(e),
    };
    crate::report::write_end(out, &end);
    if let Some(m) = monitor {
        m.close(&end.how, &end.words, crate::monitor::LINGER);
    }
    let (result, summary) = ran?;
    if let Some(error) = &summary.record_error {
        // nothing more is written onto a disk that refused the record: it stays in
        // OUT.unfinished as its last sync left it
        cosim::say(&summary.describe());
        let (time, message) = result
            .end
            .cut_short()
            .map_or((f64::NAN, error.as_str()), |(time, message, _)| {
                (time, message)
            });
        return Err(Error::of_run(format!(
            "the real-time run ended at t = {time}: {message}; its record up to the last point on disk is in {} (its {} file names that point)",
            out.display(),
            cosim::realtime::UNFINISHED
        )));
    }
    write_timing_summary(out, "timing.json", &summary)?;
    if let Some(observer) = trials {
        write_trials(loaded, observer, out)?;
    }
    if loaded.system.spec.metrics.is_some() {
        write_report(out);
    }
    let Some((time, message, _)) = result.end.cut_short() else {
        folder.commit()?;
        return Ok(());
    };
    let unfinished = folder.path().to_path_buf();
    let kept = match folder.commit_failed() {
        Some(failed) => format!("; its record up to then is in {}", failed.display()),
        // OUT.failed holds files of the user's: the record stays where it streamed
        None => format!(
            "; its record up to then stays in {} ({}.failed holds files fes-ilc did not write)",
            unfinished.display(),
            command.out.display()
        ),
    };
    let start = loaded.system.spec.start_time.unwrap_or(0.0);
    let hint = step_hint(command.step, time == start);
    Err(Error::of_run(format!(
        "the real-time run ended at t = {time}: {message} ({} was left as it was{kept}){hint}",
        command.out.display()
    )))
}
