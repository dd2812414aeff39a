//! `fes-ilc session`: a therapy session with a muscle that tires. The session system
//! (`orchestrator/systems/session-fatigue.toml`: the Hill muscle with fatigue behind the
//! controller's linearisation, a rest after each trial) runs once with PD alone and once
//! with PD + P-ILC; per trial (rest points excluded) the tracking RMSE, the peak
//! stimulation and torque demand, the fitness, and the points at the stimulation's bound.

use crate::plots::{self, PALETTE, Series};
use cosim::master::Ordering;
use cosim::metrics;
use cosim::simulation::{LoadedSystem, RunOptions};
use cosim::system::{System, Value};
use cosim::{Error, write_atomically};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The signals the session reads.
pub const SESSION_SIGNALS: [&str; 7] = [
    "controller.trial",
    "controller.resting",
    "controller.reference",
    "plant.position",
    "controller.stimulation",
    "controller.torqueDemand",
    "plant.fitness",
];

#[derive(Debug, Clone)]
pub struct SessionOptions {
    pub system: PathBuf,
    pub out: PathBuf,
    /// the P-ILC gain of the learning run
    pub gain: f64,
    pub ordering: Ordering,
    pub max_unpacked_bytes: u64,
    /// each run paced to the wall clock: timing-pd.csv / timing-pilc.csv and their
    /// summaries (timing.json)
    pub real_time: Option<crate::run::RealTime>,
}

/// One trial of a session run.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct SessionTrial {
    /// 1-based
    pub trial: usize,
    pub rmse: f64,
    /// the largest stimulation (the pulse width, with the linearisation on)
    pub peak_stimulation: f64,
    /// the largest W_PD the linearised muscle was asked for (N.m)
    pub peak_torque_demand: f64,
    /// the fitness at the trial's first and last points
    pub fitness_start: f64,
    pub fitness_end: f64,
    /// the trial's points at which the stimulation is at its bound
    pub points_at_bound: usize,
}

#[derive(Debug, Clone, Serialize)]
pub struct SessionRun {
    pub name: String,
    pub mode: i64,
    #[serde(rename = "L")]
    pub gain: Option<f64>,
    pub trials: Vec<SessionTrial>,
}

#[derive(Debug, Clone, Serialize)]
pub struct Session {
    pub system: String,
    pub step: f64,
    /// the stimulation's bound: min(1, maxStimulation) with the linearisation, else
    /// maxStimulation
    pub bound: f64,
    pub runs: Vec<SessionRun>,
}

/// Per-trial numbers from a recording: points of a rest are left out, and a trial the
/// run did not finish (the stop time's point opens one) is dropped. The RMSE, the peaks
/// and the trials kept are `cosim::metrics`' over the points that are not rest.
#[allow(clippy::too_many_arguments)]
pub fn per_trial(
    trial: &[f64],
    resting: &[f64],
    reference: &[f64],
    position: &[f64],
    stimulation: &[f64],
    torque_demand: &[f64],
    fitness: &[f64],
    bound: f64,
) -> Vec<SessionTrial> {
    let kept: Vec<usize> = (0..trial.len()).filter(|n| resting[*n] == 0.0).collect();
    let pick = |c: &[f64]| kept.iter().map(|n| c[*n]).collect::<Vec<f64>>();
    let (trial, stimulation, fitness) = (pick(trial), pick(stimulation), pick(fitness));
    let errors = metrics::complete_trials(metrics::per_trial(
        &trial,
        &pick(reference),
        &pick(position),
    ));
    let peak_stimulation = metrics::peaks(&trial, &stimulation);
    let peak_torque_demand = metrics::peaks(&trial, &pick(torque_demand));
    let mut out = Vec::with_capacity(errors.len());
    let mut start = 0;
    for (k, m) in errors.iter().enumerate() {
        let points = start..start + m.samples;
        start = points.end;
        out.push(SessionTrial {
            trial: m.trial,
            rmse: m.rmse,
            peak_stimulation: peak_stimulation[k],
            peak_torque_demand: peak_torque_demand[k],
            fitness_start: fitness[points.start],
            fitness_end: fitness[points.end - 1],
            points_at_bound: stimulation[points]
                .iter()
                .filter(|s| s.abs() >= bound * (1.0 - 1e-9))
                .count(),
        });
    }
    out
}

pub fn run(options: &SessionOptions) -> Result<Session, Error> {
    let mut monitor = None;
    let result = run_with(options, &mut monitor);
    if let Some(m) = monitor.take() {
        let (how, words) = match &result {
            Ok(_) => ("completed", "the session finished".to_string()),
            Err(e @ Error::Stopped { .. }) => ("stopped", e.to_string()),
            Err(e) => ("failed", e.to_string()),
        };
        m.close(how, &words, crate::monitor::LINGER);
    }
    result
}

/// The session's report from its numbers (a failure to write it is said, not fatal).
fn write_report(
    folder: &Path,
    facts: &crate::report::RunFacts,
    session: &Session,
    how: &str,
    words: &str,
) {
    let runs: Vec<crate::report::SessionRunRows> = session
        .runs
        .iter()
        .map(|r| crate::report::SessionRunRows {
            name: r.name.clone(),
            trials: r
                .trials
                .iter()
                .map(|t| {
                    (
                        t.trial,
                        t.rmse,
                        t.peak_stimulation,
                        t.fitness_end,
                        t.points_at_bound,
                    )
                })
                .collect(),
        })
        .collect();
    if let Err(e) = crate::report::write_session(folder, facts, &runs, how, words) {
        log::warn!(
            "{}: the session's report could not be written: {e}",
            folder.display()
        );
    }
}

fn run_with(
    options: &SessionOptions,
    monitor: &mut Option<cosim_monitor::Monitor>,
) -> Result<Session, Error> {
    let system = System::load_any(&options.system, options.max_unpacked_bytes)?;
    let file = system.file.display().to_string();
    let missing = system.unrecorded(&SESSION_SIGNALS);
    if !missing.is_empty() {
        return Err(Error::Input(format!(
            "{file}: the session needs these signals recorded: {}",
            missing.join(", ")
        )));
    }
    let loaded = LoadedSystem::load(system, options.max_unpacked_bytes)?;
    if options.real_time.is_none() {
        loaded.refuse_devices_unpaced("session without --real-time")?;
    }
    let controller = loaded
        .system
        .fmu_named("controller")
        .ok_or_else(|| Error::Input(format!("{file}: no FMU named controller")))?;
    let setting = |name: &str| loaded.value_in_force(controller, name);
    let max_stimulation = setting("maxStimulation").unwrap_or(f64::NAN);
    let bound = if setting("linearisation").unwrap_or(0.0) != 0.0 {
        max_stimulation.min(1.0)
    } else {
        max_stimulation
    };
    // written whole when both runs have completed, or not at all
    let inputs = loaded.input_files();
    let folder = cosim::output::ResultsFolder::begin(&options.out, "session", &inputs)?;
    let mut runs = Vec::new();
    let mut timings = Vec::new();
    if options.real_time.as_ref().is_some_and(|r| r.priority) {
        crate::run::raise_priority();
    }
    let mut step = f64::NAN;
    let facts = crate::report::run_facts(&loaded, &RunOptions::default(), &options.system)?;
    let _keys = options
        .real_time
        .as_ref()
        .and_then(|_| crate::operator_keys::listen());
    for (name, mode, gain) in [("pd", 0i64, None), ("pilc", 1, Some(options.gain))] {
        let mut overrides = vec![(
            "controller".to_string(),
            "mode".to_string(),
            Value::Integer(mode),
        )];
        if let Some(l) = gain {
            overrides.push(("controller".into(), "L".into(), Value::Real(l)));
        }
        // the session compares PD alone with P-ILC whatever law the system's controller
        // has (rig.toml learns with the patient's model: learningLaw 1, learningModel 1)
        overrides.push(("controller".into(), "learningLaw".into(), Value::Integer(0)));
        overrides.push((
            "controller".into(),
            "learningModel".into(),
            Value::Integer(0),
        ));
        let run_options = RunOptions {
            ordering: Some(options.ordering),
            overrides,
            ..Default::default()
        };
        let side = match options.real_time.as_ref().and_then(|r| r.monitor.as_ref()) {
            Some(request) => {
                let signals =
                    crate::monitor::session_signals(&loaded, loaded.step(&run_options)?, name)?;
                match monitor.as_ref() {
                    Some(m) => Some(m.next_run(signals)?),
                    None => {
                        let (m, side) = crate::monitor::start(request, signals)?;
                        *monitor = Some(m);
                        Some(side)
                    }
                }
            }
            None => None,
        };
        let outcome = match &options.real_time {
            None => loaded.run(&run_options, |_| {}),
            Some(real_time) => {
                paced_run(&loaded, &run_options, real_time, folder.path(), name, side).map(
                    |(result, summary)| {
                        timings.push((name, summary));
                        result
                    },
                )
            }
        };
        let outcome = outcome.and_then(|result| match result.end.cut_short() {
            Some((time, message, what)) => Err(Error::of_run(format!(
                "{file} ({name}): the run {what} at t = {time}: {message}"
            ))),
            None => Ok(result),
        });
        let result = match outcome {
            Ok(result) => result,
            // a finished run's results are never thrown away: they go to OUT.failed
            Err(e) if !runs.is_empty() => {
                let session = Session {
                    system: file.clone(),
                    step,
                    bound,
                    runs,
                };
                let how = if matches!(e, Error::Stopped { .. }) {
                    "stopped"
                } else {
                    "failed"
                };
                write_report(folder.path(), &facts, &session, how, &e.to_string());
                let kept = write_outputs(&session, folder.path())
                    .ok()
                    .and_then(|_| folder.commit_failed());
                let kept = match kept {
                    Some(failed) => format!(
                        "; the finished run's results ({}) are in {}",
                        session
                            .runs
                            .iter()
                            .map(|r| r.name.as_str())
                            .collect::<Vec<_>>()
                            .join(", "),
                        failed.display()
                    ),
                    None => String::new(),
                };
                return Err(e.with_suffix(&format!(
                    " ({} was left as it was{kept})",
                    options.out.display()
                )));
            }
            Err(e) => return Err(e),
        };
        step = result.step;
        let r = &result.recording;
        let columns = r.columns();
        let column = |n: &str| {
            r.names
                .iter()
                .position(|name| name == n)
                .map_or(&[][..], |i| columns[i].as_slice())
        };
        let trials = per_trial(
            column("controller.trial"),
            column("controller.resting"),
            column("controller.reference"),
            column("plant.position"),
            column("controller.stimulation"),
            column("controller.torqueDemand"),
            column("plant.fitness"),
            bound,
        );
        runs.push(SessionRun {
            name: name.into(),
            mode,
            gain,
            trials,
        });
    }
    let session = Session {
        system: file,
        step,
        bound,
        runs,
    };
    write_outputs(&session, folder.path())?;
    if !timings.is_empty() {
        let json = serde_json::to_string_pretty(
            &timings
                .into_iter()
                .collect::<std::collections::BTreeMap<_, _>>(),
        )
        .map_err(|e| Error::Input(e.to_string()))?;
        write_atomically(&folder.path().join("timing.json"), json.as_bytes())?;
    }
    write_report(
        folder.path(),
        &facts,
        &session,
        "completed",
        "the session finished",
    );
    folder.commit()?;
    Ok(session)
}

/// One run of the session paced to the wall clock; its points' timing streams to
/// `timing-<name>.csv` (in the session's folder, written whole at the end as the rest).
fn paced_run(
    loaded: &LoadedSystem,
    options: &RunOptions,
    real_time: &crate::run::RealTime,
    folder: &Path,
    name: &str,
    monitor: Option<cosim_monitor::LoopSide>,
) -> Result<(cosim::simulation::RunResult, cosim::realtime::TimingSummary), Error> {
    use cosim::master::{Observer, Recorder};
    real_time.pacing.check()?;
    let slaves = loaded.initialise(options)?;
    let run_folder = folder.join(format!("timing-{name}"));
    std::fs::create_dir(&run_folder).map_err(|e| cosim::io_error(&run_folder, &e))?;
    let stream =
        cosim::realtime::RecordStream::start(&run_folder, cosim::realtime::FLUSH_INTERVAL)?;
    let mut recorder = Recorder::default();
    let (mut feed, tap) = monitor.map(|s| (s.feed, s.tap)).unzip();
    let mut observers: Vec<&mut dyn Observer> = vec![&mut recorder];
    if let Some(f) = feed.as_mut() {
        observers.push(f);
    }
    let (mut result, summary) = loaded.run_real_time_tapped(
        slaves,
        options,
        &real_time.pacing,
        stream,
        false,
        &mut observers,
        tap,
    )?;
    drop(observers);
    // timing-<name>/timing.csv -> timing-<name>.csv
    let csv = folder.join(format!("timing-{name}.csv"));
    std::fs::rename(run_folder.join("timing.csv"), &csv).map_err(|e| cosim::io_error(&csv, &e))?;
    std::fs::remove_dir_all(&run_folder).map_err(|e| cosim::io_error(&run_folder, &e))?;
    cosim::say(&format!("{name}: {}", summary.describe()));
    if let Some(error) = &summary.record_error {
        return Err(Error::Simulation(format!(
            "{} ({name}): the real-time run's timing could not be written: {error}",
            loaded.system.file.display()
        )));
    }
    result.recording = recorder.recording;
    Ok((result, summary))
}

fn write_outputs(session: &Session, out: &Path) -> Result<(), Error> {
    let json = serde_json::to_string_pretty(session).map_err(|e| Error::Input(e.to_string()))?;
    write_atomically(&out.join("session.json"), json.as_bytes())?;
    let mut csv = String::from(
        "run,trial,rmse,peak_stimulation,peak_torque_demand,fitness_start,fitness_end,points_at_bound\n",
    );
    for r in &session.runs {
        for t in &r.trials {
            let _ = writeln!(
                csv,
                "{},{},{},{},{},{},{},{}",
                r.name,
                t.trial,
                t.rmse,
                t.peak_stimulation,
                t.peak_torque_demand,
                t.fitness_start,
                t.fitness_end,
                t.points_at_bound
            );
        }
    }
    write_atomically(&out.join("session.csv"), csv.as_bytes())?;
    let label = |r: &SessionRun| match r.gain {
        Some(l) => format!("PD + P-ILC, L = {l}"),
        None => "PD only".to_string(),
    };
    let figure = |file: &str, title: &str, y: &str, value: &dyn Fn(&SessionTrial) -> f64| {
        let series: Vec<Series> = session
            .runs
            .iter()
            .enumerate()
            .map(|(i, r)| {
                Series::line(
                    label(r),
                    r.trials
                        .iter()
                        .map(|t| (t.trial as f64, value(t)))
                        .collect(),
                    PALETTE[i],
                )
            })
            .collect();
        plots::line_chart(
            &out.join(file),
            title,
            "trial",
            y,
            &series,
            plots::SeriesLabelPosition::UpperRight,
        )
    };
    figure(
        "session_rmse.svg",
        "Tracking RMSE per trial, tiring muscle",
        "RMSE (m)",
        &|t| t.rmse,
    )?;
    figure(
        "session_peak_stimulation.svg",
        "Peak stimulation per trial (pulse width)",
        "peak stimulation",
        &|t| t.peak_stimulation,
    )?;
    figure(
        "session_fitness.svg",
        "Muscle fitness at the end of each trial",
        "fitness",
        &|t| t.fitness_end,
    )?;
    write_atomically(&out.join("session.md"), report(session).as_bytes())?;
    Ok(())
}

/// The session's answers: does the learning compensate the fatigue, at what stimulation
/// cost, and when does the stimulation reach its bound.
pub fn report(session: &Session) -> String {
    let mut r = String::new();
    let _ = writeln!(r, "# A therapy session with a tiring muscle\n");
    let _ = writeln!(
        r,
        "System `{}`, h = {} s; RMSE over each trial's points (the rests excluded). The stimulation's bound is {}.\n",
        session.system, session.step, session.bound
    );
    let _ = writeln!(
        r,
        "| run | RMSE trial 1 / best / last (m) | peak stimulation trial 1 / last | peak W_PD trial 1 / last (N.m) | fitness at the end of trial 1 / last | first trial at the bound |"
    );
    let _ = writeln!(r, "|---|---|---|---|---|---|");
    for run in &session.runs {
        let (Some(first), Some(last)) = (run.trials.first(), run.trials.last()) else {
            continue;
        };
        let best = run
            .trials
            .iter()
            .map(|t| t.rmse)
            .fold(f64::INFINITY, f64::min);
        let at_bound = run
            .trials
            .iter()
            .find(|t| t.points_at_bound > 0)
            .map_or("never".to_string(), |t| {
                format!("{} ({} points)", t.trial, t.points_at_bound)
            });
        let _ = writeln!(
            r,
            "| {} | {:.4} / {:.4} / {:.4} | {:.3} / {:.3} | {:.3} / {:.3} | {:.3} / {:.3} | {} |",
            match run.gain {
                Some(l) => format!("PD + P-ILC (L = {l})"),
                None => "PD only".into(),
            },
            first.rmse,
            best,
            last.rmse,
            first.peak_stimulation,
            last.peak_stimulation,
            first.peak_torque_demand,
            last.peak_torque_demand,
            first.fitness_end,
            last.fitness_end,
            at_bound
        );
    }
    if let (Some(pd), Some(pilc)) = (
        session.runs.iter().find(|r| r.mode == 0),
        session.runs.iter().find(|r| r.mode == 1),
    ) {
        if let (Some(a), Some(b), Some(b0)) =
            (pd.trials.last(), pilc.trials.last(), pilc.trials.first())
        {
            let _ = writeln!(
                r,
                "\nIn the last trial (fitness {:.3} with PD alone, {:.3} with P-ILC) P-ILC tracks with an RMSE of {:.4} m against PD's {:.4} m ({:.0} %), \
                 asking {:.2} times the torque demand of its first trial; the pulse width reaches its bound {}.",
                a.fitness_end,
                b.fitness_end,
                b.rmse,
                a.rmse,
                100.0 * b.rmse / a.rmse,
                b.peak_torque_demand / b0.peak_torque_demand,
                pilc.trials.iter().find(|t| t.points_at_bound > 0).map_or(
                    "in no trial".to_string(),
                    |t| format!("from trial {} on", t.trial)
                )
            );
        }
    }
    let _ = writeln!(
        r,
        "\nFigures: `session_rmse.svg`, `session_peak_stimulation.svg`, `session_fitness.svg`. Per trial: `session.csv`, `session.json`."
    );
    r
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn per_trial_leaves_out_the_rest_and_the_unfinished_trial() {
        // two trials of 3 points, each followed by 2 rest points, and the point that
        // opens a third
        let trial = [0., 0., 0., 0., 0., 1., 1., 1., 1., 1., 2.];
        let resting = [0., 0., 0., 1., 1., 0., 0., 0., 1., 1., 0.];
        let reference = [0., 1., 2., 9., 9., 0., 1., 2., 9., 9., 0.];
        let position = [0., 0., 0., 0., 0., 0., 1., 1., 0., 0., 0.];
        let stimulation = [0.2, 1.0, 0.5, 0., 0., 0.1, 0.3, 0.2, 0., 0., 0.];
        let demand = [0.2, 2.0, 0.5, 0., 0., 0.1, -0.4, 0.2, 0., 0., 0.];
        let fitness = [1.0, 0.9, 0.8, 0.85, 0.9, 0.9, 0.8, 0.7, 0.75, 0.8, 0.8];
        let t = per_trial(
            &trial,
            &resting,
            &reference,
            &position,
            &stimulation,
            &demand,
            &fitness,
            1.0,
        );
        assert_eq!(t.len(), 2);
        // trial 1: errors 0, 1, 2 -> sqrt(5 / 3); the rest's 9s are not counted
        assert!((t[0].rmse - (5.0f64 / 3.0).sqrt()).abs() < 1e-15);
        assert!((t[1].rmse - (1.0f64 / 3.0).sqrt()).abs() < 1e-15);
        assert_eq!(
            (
                t[0].peak_stimulation,
                t[0].peak_torque_demand,
                t[0].points_at_bound
            ),
            (1.0, 2.0, 1)
        );
        assert_eq!((t[1].peak_torque_demand, t[1].points_at_bound), (0.4, 0));
        // fitness at the trial's first and last points (the rest's recovery shows in the
        // next trial's start)
        assert_eq!((t[0].fitness_start, t[0].fitness_end), (1.0, 0.8));
        assert_eq!((t[1].fitness_start, t[1].fitness_end), (0.9, 0.7));
    }
}
