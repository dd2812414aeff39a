//! `fes-ilc bench`'s real-time items (issue 23):
//!
//! 10. every controller step's cost per mode and learning law, trial boundaries
//!     included, against its budget of 10 % of h;
//! 11. the constrained law's update on the Table 4b run's problems: the active-set
//!     solver (warm-started as in the FMU, and cold) beside Clarabel as the FMU used it
//!     before (default settings), in the same run;
//! 12. pacing: `run --real-time` on the paper system at h = 0.05 s and at h = 0.001 s,
//!     each beside a plain absolute-deadline sleep loop of the same length and step;
//! 13. the peak memory of `run --real-time` (streaming) and of an offline run
//!     (recorded in memory) over 1 and 10 hours of simulated time, at a high
//!     real-time factor, each a child process whose VmHWM is read while it runs;
//! 14. the live page beside the loop: `run --real-time --monitor` at h = 0.05 s with
//!     no page open and with five streams (one of them stalled: it never reads), side
//!     by side in the same run.

use crate::Error;
use cosim::realtime::{self, PacingOptions, RecordStream, TimingSummary};
use cosim::simulation::{LoadedSystem, RunOptions};
use cosim::system::System;
use fes_controller::FesController;
use fes_controller::closed_loop::{self, Ordering};
use fes_controller::lifted::{ConstrainedProblem, Law, ModelBasedLaw};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Item 10: one configuration's controller steps over a 16-trial run.
#[derive(Debug, Clone, Serialize)]
pub struct ControllerStepCost {
    pub mode: i32,
    pub learning_law: i32,
    pub steps: usize,
    /// seconds
    pub median: f64,
    pub p999: f64,
    pub max: f64,
    /// the largest trial-boundary step (the learning update's)
    pub boundary_max: f64,
    /// steps over 10 % of h
    pub over_budget: usize,
    /// identifyPatient on (trial 0 with the multisine): the fit runs on its own thread
    /// during trial 1, whose ten seconds at the rig are stood in for by a pause of
    /// `pause` seconds in its middle; the fit's own seconds, measured on trial 0's data
    pub identify_patient: bool,
    pub pause: f64,
    pub fit_seconds: Option<f64>,
    /// learningModel 1 (the patient's model, mode 2 and the constrained law, as
    /// orchestrator/systems/patient.toml and rig.toml): a fit on its own thread over
    /// every trial, never waited for (updateDeadline set, as at the rig); every trial's
    /// ten seconds stood in for by a pause of `pause` seconds in its middle; the last
    /// fit's seconds (4 trials) measured alone
    #[serde(default)]
    pub learning_model: bool,
    /// learningModel 1: the updates that used a fit not finished in time (kept the
    /// model in force)
    #[serde(default)]
    pub fits_not_ready: usize,
    /// patient.toml's scheme: the whole muscle behind the linearisation, mode 1, the
    /// constrained law bounded by what the muscle can give, multisine 0.3
    pub whole_muscle: bool,
}

/// Item 11: seconds per constrained update, over the run's updates.
#[derive(Debug, Clone, Serialize)]
pub struct ConstrainedUpdateCost {
    pub updates: usize,
    pub warm_median: f64,
    pub warm_max: f64,
    pub cold_median: f64,
    pub cold_max: f64,
    pub clarabel_median: f64,
    pub clarabel_max: f64,
    /// the most solver steps and active bounds of an update
    pub max_solver_steps: u32,
    pub max_active_bounds: usize,
    /// the most multiply-adds of an update (the budget is CONSTRAINED_WORK_BUDGET)
    pub max_work: u64,
    /// the worst case: an update that spends the whole budget, its seconds, work, steps
    pub budget_case_seconds: f64,
    pub budget_case_work: u64,
    pub budget_case_steps: u32,
}

/// Item 12.
#[derive(Debug, Clone, Serialize)]
pub struct PacingCost {
    pub step: f64,
    pub seconds: f64,
    pub paced: TimingSummary,
    pub plain_sleep: TimingSummary,
}

/// Item 13: peak resident memory (bytes) of a child `fes-ilc run`.
#[derive(Debug, Clone, Serialize)]
pub struct MemoryCost {
    pub simulated_hours: f64,
    pub trials: u64,
    pub real_time_factor: f64,
    pub real_time_peak: Option<u64>,
    pub offline_peak: Option<u64>,
}

/// Item 14: a paced run with the monitor serving `streams` pages.
#[derive(Debug, Clone, Serialize)]
pub struct MonitorCost {
    pub streams: usize,
    /// of them, the ones that never read
    pub stalled: usize,
    pub seconds: f64,
    pub paced: TimingSummary,
    /// bytes the reading streams received, each
    pub received: Vec<u64>,
}

#[derive(Debug, Clone, Serialize)]
pub struct RealTimeReport {
    pub controller_steps: Vec<ControllerStepCost>,
    pub constrained_update: ConstrainedUpdateCost,
    pub pacing: Vec<PacingCost>,
    pub memory: Vec<MemoryCost>,
    pub monitor: Vec<MonitorCost>,
}

/// Item 14 with `streams` pages open, `stalled` of them never reading.
pub fn monitor_streams(
    loaded: &LoadedSystem,
    step: f64,
    seconds: f64,
    streams: usize,
    stalled: usize,
) -> Result<MonitorCost, Error> {
    use std::io::{Read, Write};
    let (folder, system, trials) = paper_system(loaded, step, seconds)?;
    let signals = cosim_monitor::MonitorSignals {
        trial: "controller.trial".into(),
        reference: "controller.reference".into(),
        position: "plant.position".into(),
        velocity: Some("plant.velocity".into()),
        stimulation: Some("controller.stimulation".into()),
        step,
        trial_duration: Some(10.0),
        trials: Some(trials),
        system: "bench".into(),
        ..Default::default()
    };
    let (monitor, side) = cosim_monitor::Monitor::start(
        signals,
        &cosim_monitor::MonitorOptions {
            address: "127.0.0.1:0".parse().expect("an address"),
            allow_remote: false,
        },
        std::sync::Arc::new(|| {}),
    )?;
    let address = monitor.address();
    let request = format!(
        "GET /events?token={} HTTP/1.1\r\nHost: {address}\r\n\r\n",
        monitor.token()
    );
    let done = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let mut readers = Vec::new();
    let mut held = Vec::new();
    for i in 0..streams {
        let mut s = std::net::TcpStream::connect(address)
            .map_err(|e| Error::Simulation(format!("bench 14: a stream: {e}")))?;
        s.write_all(request.as_bytes())
            .map_err(|e| Error::Simulation(format!("bench 14: a stream: {e}")))?;
        if i < stalled {
            // connected and asked, never read: its socket's buffers fill, then its queue
            held.push(s);
            continue;
        }
        let done = done.clone();
        readers.push(std::thread::spawn(move || {
            let _ = s.set_read_timeout(Some(std::time::Duration::from_millis(200)));
            let mut buffer = [0u8; 16384];
            let mut received = 0u64;
            while !done.load(std::sync::atomic::Ordering::Relaxed) {
                match s.read(&mut buffer) {
                    Ok(0) => break,
                    Ok(n) => received += n as u64,
                    Err(_) => continue,
                }
            }
            received
        }));
    }
    let mut feed = side.feed;
    let paced = paced_run(&system, folder.path(), &mut [&mut feed], Some(side.tap));
    monitor.close(
        "completed",
        "the bench's run finished",
        std::time::Duration::ZERO,
    );
    done.store(true, std::sync::atomic::Ordering::Relaxed);
    let received = readers.into_iter().map(|r| r.join().unwrap_or(0)).collect();
    drop(held);
    let paced = paced?;
    Ok(MonitorCost {
        streams,
        stalled,
        seconds: trials as f64 * (10.0 + step),
        paced,
        received,
    })
}

fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let rank = ((q * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
    sorted[rank - 1]
}

/// Item 10 for one mode and law: a warm-up run, then the measured one.
pub fn controller_steps(
    mode: i32,
    learning_law: i32,
    identify_patient: bool,
) -> Result<ControllerStepCost, Error> {
    controller_steps_with(mode, learning_law, identify_patient, false, false)
}

/// Item 10 with learningModel 1 (mode 2, the constrained law).
pub fn controller_steps_learning_model() -> Result<ControllerStepCost, Error> {
    controller_steps_with(2, 3, false, true, false)
}

/// Item 10 with patient.toml's and rig.toml's scheme: the whole muscle, learningModel 1,
/// the constrained law with the muscle's bounds.
pub fn controller_steps_whole_muscle() -> Result<ControllerStepCost, Error> {
    controller_steps_with(1, 3, false, true, true)
}

/// rig.toml's restDuration (s)
const RIG_REST: f64 = 2.0;

fn controller_steps_with(
    mode: i32,
    learning_law: i32,
    identify_patient: bool,
    learning_model: bool,
    whole_muscle: bool,
) -> Result<ControllerStepCost, Error> {
    let configure = |c: &mut FesController| {
        c.parameters.mode = mode;
        c.parameters.learning_law = learning_law;
        if identify_patient || learning_model {
            c.parameters.identify_patient = identify_patient;
            c.parameters.identification_excitation = 1.0;
            c.parameters.excitation_lowest_frequency = 4.0;
        }
        if learning_model {
            c.parameters.learning_model = 1;
            // the rig's: the fit is never waited for
            c.parameters.update_deadline = 0.0025;
        }
        if whole_muscle {
            // rig.toml's controller: each update on the fit of the trial just ended,
            // taken in the rest that follows the trial
            c.parameters.linearisation = true;
            c.parameters.identification_excitation = 0.3;
            c.parameters.weights.change = 3e-6;
            c.parameters.weights.stimulation_change = 3e-5;
            c.parameters.fit_before_update = true;
            c.parameters.rest_duration = RIG_REST;
        }
    };
    let configure_plant = |p: &mut fes_plant::FesPlant| {
        if whole_muscle {
            p.muscle_model = 1;
        }
    };
    // a pause that stands in for part of trial 1's ten seconds at the rig (every
    // trial's with learningModel)
    let pause = if identify_patient {
        2.0
    } else if learning_model {
        0.5
    } else {
        0.0
    };
    let mut fits_not_ready = 0;
    let fail =
        |e: String| Error::Simulation(format!("mode {mode}, learningLaw {learning_law}: {e}"));
    let mut measured = (Vec::new(), Vec::new(), 0.0);
    let mut fit_seconds = None;
    for _ in 0..2 {
        let (controller, plant) =
            closed_loop::initialised_pair(configure, configure_plant).map_err(fail)?;
        let h = controller.parameters.communication_step;
        let (mut times, mut boundary) = (Vec::new(), Vec::new());
        let mut trial_0 = (Vec::new(), Vec::new());
        let mut n = 0usize;
        let (last, _) = closed_loop::run_timed(
            controller,
            plant,
            Ordering::GaussSeidel,
            16,
            |point, _| {
                boundary.push(point.reset_step);
                if identify_patient && n < 201 {
                    trial_0.1.push(if point.sample == 0 {
                        0.0
                    } else {
                        point.position
                    });
                    if point.sample < 200 {
                        trial_0.0.push(point.torque_demand);
                    }
                }
                if identify_patient && n == 201 + 100 {
                    std::thread::sleep(std::time::Duration::from_secs_f64(pause));
                }
                // mid-trial, and (fitBeforeUpdate) at the rest's first point, where the
                // fit of the trial just ended runs
                if learning_model
                    && ((point.sample == 100 && !point.resting)
                        || (whole_muscle && point.resting && point.sample == 201))
                {
                    std::thread::sleep(std::time::Duration::from_secs_f64(pause));
                }
                n += 1;
            },
            Some(&mut times),
        )
        .map_err(|e| fail(format!("{e:?}")))?;
        if identify_patient {
            let data = fes_plant::identification::TrialData {
                step: h,
                stimulation: trial_0.0,
                position: trial_0.1,
            };
            let started = std::time::Instant::now();
            let _ = fes_plant::identification::identify(
                &data,
                crate::identify::nominal(),
                &fes_plant::identification::Settings::default(),
            );
            fit_seconds = Some(started.elapsed().as_secs_f64());
        }
        if learning_model {
            let r = &last.runtime;
            fits_not_ready = r.patient_model.not_ready as usize;
            // the fit under way, or (fitBeforeUpdate: every fit is taken in its rest) the
            // last window's, from the model in force
            let job = r.patient_model.job.clone().or_else(|| {
                Some(fes_controller::patient_model::Job {
                    trial_numbers: r.patient_model.window.iter().map(|(k, _)| *k).collect(),
                    trials: r
                        .patient_model
                        .window
                        .iter()
                        .map(|(_, t)| t.clone())
                        .collect(),
                    start: r.patient_model.current.as_ref().map(|c| c.start.clone()),
                })
                .filter(|j| !j.trials.is_empty())
            });
            if let Some(job) = &job {
                let started = std::time::Instant::now();
                let _ = fes_controller::patient_model::compute(
                    job,
                    &last.parameters,
                    r.learning_law,
                    r.samples,
                    h,
                );
                fit_seconds = Some(started.elapsed().as_secs_f64());
            }
        }
        measured = (times, boundary, h);
    }
    let (times, boundary, h) = measured;
    let boundary_max = times
        .iter()
        .zip(&boundary)
        .filter(|(_, b)| **b)
        .fold(0.0f64, |m, (t, _)| m.max(*t));
    let over_budget = times.iter().filter(|t| **t > 0.1 * h).count();
    let mut sorted = times.clone();
    sorted.sort_by(f64::total_cmp);
    Ok(ControllerStepCost {
        mode,
        learning_law,
        steps: times.len(),
        median: quantile(&sorted, 0.5),
        p999: quantile(&sorted, 0.999),
        max: *sorted.last().unwrap_or(&0.0),
        boundary_max,
        over_budget,
        identify_patient,
        pause,
        fit_seconds,
        learning_model,
        fits_not_ready,
        whole_muscle,
    })
}

/// Item 11: the Table 4b run's constrained problems, captured at each trial boundary,
/// then solved by each method in turn (5 repetitions, the fastest of each kept).
pub fn constrained_update() -> Result<ConstrainedUpdateCost, Error> {
    let (controller, plant) = closed_loop::initialised(|c| {
        c.parameters.mode = 1;
        c.parameters.learning_law = 3;
    })
    .map_err(Error::Simulation)?;
    let p = controller.parameters.clone();
    let law = ModelBasedLaw::new(Law::Constrained, &p, controller.runtime.samples, p.weights)
        .map_err(Error::Simulation)?;
    let mut problems: Vec<(Vec<f64>, Vec<f64>, Vec<f64>, f64)> = Vec::new();
    let mut after_reset = false;
    closed_loop::run(controller, plant, Ordering::GaussSeidel, 16, |point, c| {
        let r = &c.runtime;
        if after_reset {
            problems.push((
                r.errors.clone(),
                r.stimulations.clone(),
                r.velocities.clone(),
                r.law_velocity_limit.unwrap_or(0.0),
            ));
        }
        after_reset = point.reset_step;
    })
    .map_err(|e| Error::Simulation(format!("{e:?}")))?;
    let m = p.max_stimulation;
    let time = |f: &mut dyn FnMut()| {
        let mut best = f64::INFINITY;
        for _ in 0..5 {
            let started = Instant::now();
            f();
            best = best.min(started.elapsed().as_secs_f64());
        }
        best
    };
    let (mut warm, mut cold, mut clarabel) = (Vec::new(), Vec::new(), Vec::new());
    let (mut max_steps, mut max_active, mut max_work) = (0, 0, 0);
    let budget =
        fes_controller::active_set::Budget::work(fes_controller::lifted::CONSTRAINED_WORK_BUDGET);
    let mut previous = Vec::new();
    for (e, s, v, limit) in &problems {
        let problem = ConstrainedProblem {
            error: e,
            stimulation: s,
            velocity: v,
            stimulation_limit: m,
            velocity_limit: *limit,
        };
        let (_, outcome) = law.constrained_change(&problem, &previous, budget);
        max_steps = max_steps.max(outcome.steps);
        max_active = max_active.max(outcome.active.len());
        max_work = max_work.max(outcome.work);
        warm.push(time(&mut || {
            std::hint::black_box(law.constrained_change(&problem, &previous, budget));
        }));
        cold.push(time(&mut || {
            std::hint::black_box(law.constrained_change(&problem, &[], budget));
        }));
        clarabel.push(time(&mut || {
            std::hint::black_box(law.clarabel_change_as_before(&problem));
        }));
        previous = outcome.active;
    }
    // the worst case: a problem that spends the whole work budget (the first update's
    // with its bounds at a fifth, so that many are active), timed at that budget
    let (e, s, v, limit) = &problems[0];
    let mut full = (0.0, 0u64, 0u32);
    for _ in 0..3 {
        let started = Instant::now();
        let tight = ConstrainedProblem {
            error: e,
            stimulation: s,
            velocity: v,
            stimulation_limit: 0.2 * m,
            velocity_limit: 0.2 * limit,
        };
        let (_, outcome) = law.constrained_change(&tight, &[], budget);
        let seconds = started.elapsed().as_secs_f64();
        if full.1 == 0 || seconds < full.0 {
            full = (seconds, outcome.work, outcome.steps);
        }
    }
    let stats = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        (quantile(&v, 0.5), *v.last().unwrap_or(&0.0))
    };
    let ((warm_median, warm_max), (cold_median, cold_max), (clarabel_median, clarabel_max)) =
        (stats(warm), stats(cold), stats(clarabel));
    Ok(ConstrainedUpdateCost {
        updates: problems.len(),
        warm_median,
        warm_max,
        cold_median,
        cold_max,
        clarabel_median,
        clarabel_max,
        max_solver_steps: max_steps,
        max_work,
        budget_case_seconds: full.0,
        budget_case_work: full.1,
        budget_case_steps: full.2,
        max_active_bounds: max_active,
    })
}

/// The paper system with its FMUs by absolute path, `trials` trials at step `step`.
fn paper_system_text(loaded: &LoadedSystem, step: f64, trials: u64) -> Result<String, Error> {
    let path = |name: &str| -> Result<String, Error> {
        let i = loaded
            .system
            .fmu_named(name)
            .ok_or_else(|| Error::Input(format!("the bench's system has no FMU named {name}")))?;
        let p = &loaded.fmus[i].path;
        Ok(p.canonicalize()
            .map_err(|e| cosim::io_error(p, &e))?
            .display()
            .to_string())
    };
    Ok(format!(
        r#"step = {step}
trials = {trials}
trial_duration = 10.0
connections = [
    "plant.position -> controller.position",
    "plant.velocity -> controller.velocity",
    "controller.stimulation -> plant.stimulation",
    "controller.resetPlant -> plant.reset",
]
record = ["controller.trial", "controller.reference", "plant.position", "plant.velocity", "controller.stimulation", "controller.learnedOffset"]
safe_inputs = {{ "plant.stimulation" = 0.0 }}

[[fmu]]
name = "plant"
path = {:?}

[[fmu]]
name = "controller"
path = {:?}
parameters = {{ mode = 1, L = 0.1, communicationStep = {step}, trialDuration = 10.0 }}
"#,
        path("plant")?,
        path("controller")?
    ))
}

/// The paper system at `step` with the trials of about `seconds`, written to a temporary
/// folder (kept while the returned guard lives) and loaded; and its number of trials.
fn paper_system(
    loaded: &LoadedSystem,
    step: f64,
    seconds: f64,
) -> Result<(tempfile::TempDir, LoadedSystem, u64), Error> {
    let folder = tempfile::tempdir().map_err(|e| Error::Input(e.to_string()))?;
    let trials = (seconds / (10.0 + step)).ceil().max(1.0) as u64;
    let file = folder.path().join("system.toml");
    std::fs::write(&file, paper_system_text(loaded, step, trials)?)
        .map_err(|e| cosim::io_error(&file, &e))?;
    let limit = cosim::archive::DEFAULT_MAX_UNPACKED_BYTES;
    let system = LoadedSystem::load(System::load(&file)?, limit)?;
    Ok((folder, system, trials))
}

/// One run of `system` paced to the wall clock, its record streamed to `folder`/record as
/// `run --real-time` streams it, beside `observers` and the pacer's `tap`; a run that does
/// not complete is an error.
fn paced_run(
    system: &LoadedSystem,
    folder: &Path,
    observers: &mut [&mut dyn cosim::master::Observer],
    tap: Option<realtime::TimingTap>,
) -> Result<TimingSummary, Error> {
    let options = RunOptions::default();
    let slaves = system.initialise(&options)?;
    let stream_folder = folder.join("record");
    std::fs::create_dir(&stream_folder).map_err(|e| cosim::io_error(&stream_folder, &e))?;
    let stream = RecordStream::start(&stream_folder, realtime::FLUSH_INTERVAL)?;
    let (result, paced) = system.run_real_time_tapped(
        slaves,
        &options,
        &PacingOptions::default(),
        stream,
        true,
        observers,
        tap,
    )?;
    if !matches!(result.end, cosim::master::RunEnd::Completed) {
        return Err(Error::Simulation(format!(
            "the paced run at h = {} did not complete: {:?}",
            result.step, result.end
        )));
    }
    Ok(paced)
}

/// Item 12 at one step: the plain loop, then the paced run (streamed to a temporary
/// folder, as `run --real-time` does), over about `seconds`.
pub fn pacing(loaded: &LoadedSystem, step: f64, seconds: f64) -> Result<PacingCost, Error> {
    let (folder, system, trials) = paper_system(loaded, step, seconds)?;
    let points = (trials as f64 * (10.0 + step) / step).round() as u64 + 1;
    let plain_sleep = realtime::plain_sleep_loop(step, points);
    let paced = paced_run(&system, folder.path(), &mut [], None)?;
    Ok(PacingCost {
        step,
        seconds: trials as f64 * (10.0 + step),
        paced,
        plain_sleep,
    })
}

/// The peak resident memory of a child process (VmHWM, read every 20 ms while it runs;
/// None where /proc is not there), after it has exited successfully.
fn child_peak(mut command: std::process::Command) -> Result<Option<u64>, Error> {
    let mut child = command
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .map_err(|e| Error::Input(format!("could not start fes-ilc: {e}")))?;
    let status = format!("/proc/{}/status", child.id());
    let mut peak = None;
    loop {
        if let Ok(text) = std::fs::read_to_string(&status) {
            if let Some(kb) = text
                .lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|v| v.parse::<u64>().ok())
            {
                peak = Some(peak.unwrap_or(0u64).max(kb * 1024));
            }
        }
        if let Some(exit) = child.try_wait().map_err(|e| Error::Input(e.to_string()))? {
            if !exit.success() {
                let mut message = String::new();
                if let Some(mut e) = child.stderr.take() {
                    use std::io::Read;
                    let _ = e.read_to_string(&mut message);
                }
                return Err(Error::Simulation(format!(
                    "the measured run failed: {message}"
                )));
            }
            return Ok(peak);
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}

/// Item 13 for `hours` of simulated time.
pub fn memory(loaded: &LoadedSystem, hours: f64, factor: f64) -> Result<MemoryCost, Error> {
    let folder = tempfile::tempdir().map_err(|e| Error::Input(e.to_string()))?;
    let trials = (hours * 3600.0 / 10.05).round() as u64;
    let file = folder.path().join("system.toml");
    std::fs::write(&file, paper_system_text(loaded, 0.05, trials)?)
        .map_err(|e| cosim::io_error(&file, &e))?;
    let exe = std::env::current_exe().map_err(|e| Error::Input(e.to_string()))?;
    let run = |real_time: bool, out: PathBuf| {
        let mut c = std::process::Command::new(&exe);
        c.args(["-q", "run"]).arg(&file).arg("--out").arg(out);
        if real_time {
            c.args(["--real-time", "--real-time-factor", &factor.to_string()]);
        }
        child_peak(c)
    };
    let real_time_peak = run(true, folder.path().join("real-time"))?;
    let offline_peak = run(false, folder.path().join("offline"))?;
    Ok(MemoryCost {
        simulated_hours: hours,
        trials,
        real_time_factor: factor,
        real_time_peak,
        offline_peak,
    })
}

/// Items 10 to 13; `seconds` is item 12's run at h = 0.05 s (a sixth of it at 0.001 s).
pub fn run(system: &Path, seconds: f64) -> Result<RealTimeReport, Error> {
    let limit = cosim::archive::DEFAULT_MAX_UNPACKED_BYTES;
    let loaded = LoadedSystem::load(System::load(system)?, limit)?;
    let mut controller = Vec::new();
    controller.push(controller_steps(0, 0, false)?);
    for mode in [1, 2] {
        for law in 0..4 {
            controller.push(controller_steps(mode, law, false)?);
        }
    }
    controller.push(controller_steps(0, 0, true)?);
    controller.push(controller_steps_learning_model()?);
    controller.push(controller_steps_whole_muscle()?);
    let constrained_update = constrained_update()?;
    let pacing = vec![
        pacing(&loaded, 0.05, seconds)?,
        pacing(&loaded, 0.001, seconds / 6.0)?,
    ];
    let memory = vec![
        memory(&loaded, 1.0, 2000.0)?,
        memory(&loaded, 10.0, 2000.0)?,
    ];
    let monitor = vec![
        monitor_streams(&loaded, 0.05, seconds, 0, 0)?,
        monitor_streams(&loaded, 0.05, seconds, 5, 1)?,
    ];
    Ok(RealTimeReport {
        controller_steps: controller,
        constrained_update,
        pacing,
        memory,
        monitor,
    })
}

pub fn describe(r: &RealTimeReport) -> String {
    let us = |s: f64| format!("{:.1} us", s * 1e6);
    let ms = |s: f64| format!("{:.3} ms", s * 1e3);
    let law_name =
        |l: i32| ["P-ILC", "norm-optimal", "gradient", "constrained"][l.clamp(0, 3) as usize];
    let mode_name =
        |m: i32| ["PD", "PD + learning", "PD + learning + BEA/SAT"][m.clamp(0, 2) as usize];
    let mut t = String::from(
        "10. controller fmi2DoStep in process (16 trials, h = 0.05 s, budget 10 % of h = 5 ms):\n",
    );
    for c in &r.controller_steps {
        t.push_str(&format!(
            "    mode {} ({}), learningLaw {} ({}): median {}, p99.9 {}, max {}, trial boundary max {}; {} of {} steps over budget\n",
            c.mode,
            mode_name(c.mode),
            c.learning_law,
            if c.mode == 0 { "not used" } else { law_name(c.learning_law) },
            us(c.median),
            us(c.p999),
            us(c.max),
            us(c.boundary_max),
            c.over_budget,
            c.steps
        ));
        if c.whole_muscle {
            t.push_str(&format!("      (the row above: patient.toml's and rig.toml's scheme, the whole muscle behind the linearisation, the constrained law bounded by what the muscle can give, fitBeforeUpdate: each update taken in the {RIG_REST:.0} s rest after its trial, on the fit of that trial, the rest's first point a pause as long as the trial's; its steps, in max, are not reset steps)\n"));
        }
        if c.learning_model {
            t.push_str(&format!(
                "      (the row above with learningModel 1: a fit of the patient on its own thread over every trial, never waited for; each trial's ten seconds at the rig stood in for by a {:.1} s pause; {} of 15 boundaries kept the model in force for a fit not finished; the last fit (4 trials) and the law's rebuild alone took {})\n",
                c.pause,
                c.fits_not_ready,
                c.fit_seconds.map_or("-".into(), ms)
            ));
        }
        if c.identify_patient {
            t.push_str(&format!(
                "      (the row above with identifyPatient: the fit ran on its own thread during trial 1, whose ten seconds at the rig were stood in for by a {:.0} s pause; the fit alone took {})\n",
                c.pause,
                c.fit_seconds.map_or("-".into(), ms)
            ));
        }
    }
    let u = &r.constrained_update;
    t.push_str(&format!(
        "11. constrained update over the Table 4b run's {} updates: active set warm-started median {} max {}, cold median {} max {}; \
         Clarabel as before median {} max {}; ratio Clarabel / warm (medians) {:.0}; at most {} solver steps, {} active bounds, {} multiply-adds (budget {})\n",
        u.updates,
        ms(u.warm_median),
        ms(u.warm_max),
        ms(u.cold_median),
        ms(u.cold_max),
        ms(u.clarabel_median),
        ms(u.clarabel_max),
        u.clarabel_median / u.warm_median,
        u.max_solver_steps,
        u.max_active_bounds,
        u.max_work,
        fes_controller::lifted::CONSTRAINED_WORK_BUDGET
    ));
    t.push_str(&format!(
        "    worst case, an update with its bounds at a fifth: {} multiply-adds in {} steps, {} (the whole budget: {:.2} ns a multiply-add)\n",
        u.budget_case_work,
        u.budget_case_steps,
        ms(u.budget_case_seconds),
        1e9 * u.budget_case_seconds / u.budget_case_work.max(1) as f64
    ));
    for p in &r.pacing {
        let q = |s: &TimingSummary| {
            format!(
                "lateness p50 {}, p99 {}, p99.9 {}, max {}; CPU {:.0} %",
                us(s.lateness.p50),
                us(s.lateness.p99),
                us(s.lateness.p999),
                us(s.lateness.max),
                100.0 * s.cpu_load
            )
        };
        t.push_str(&format!(
            "12. real time at h = {} s over {:.1} s ({} points): paced run {}; compute p50 {}, p99.9 {}, max {}; {} overruns ({:.3} %); achieved factor {:.5}\n    \
             plain absolute sleep loop: {}\n",
            p.step,
            p.seconds,
            p.paced.points,
            q(&p.paced),
            us(p.paced.compute.p50),
            us(p.paced.compute.p999),
            us(p.paced.compute.max),
            p.paced.overruns,
            100.0 * p.paced.overruns as f64 / p.paced.points.max(1) as f64,
            p.paced.achieved_factor,
            q(&p.plain_sleep),
        ));
    }
    let mb = |b: Option<u64>| b.map_or("n/a".to_string(), |b| format!("{:.1} MB", b as f64 / 1e6));
    for m in &r.memory {
        t.push_str(&format!(
            "13. {} h simulated ({} trials): peak memory real time (streamed, factor {}) {}, offline (recorded in memory) {}\n",
            m.simulated_hours,
            m.trials,
            m.real_time_factor,
            mb(m.real_time_peak),
            mb(m.offline_peak)
        ));
    }
    for m in &r.monitor {
        let s = &m.paced;
        t.push_str(&format!(
            "14. --monitor at h = 0.05 s over {:.1} s with {} streams ({} stalled): lateness p50 {}, p99 {}, max {}; {} overruns; CPU {:.0} %{}\n",
            m.seconds,
            m.streams,
            m.stalled,
            us(s.lateness.p50),
            us(s.lateness.p99),
            us(s.lateness.max),
            s.overruns,
            100.0 * s.cpu_load,
            if m.received.is_empty() {
                String::new()
            } else {
                format!(
                    "; the reading streams received {} kB each",
                    m.received.iter().map(|b| format!("{:.0}", *b as f64 / 1e3)).collect::<Vec<_>>().join(", ")
                )
            }
        ));
    }
    if let [none, five] = &r.monitor[..] {
        t.push_str(&format!(
            "    p99 with five streams minus p99 with none: {:+.1} us (target within 10 us); max {:+.1} us\n",
            (five.paced.lateness.p99 - none.paced.lateness.p99) * 1e6,
            (five.paced.lateness.max - none.paced.lateness.max) * 1e6
        ));
    }
    t
}
