//! `fes-ilc run SYSTEM`: run any system description (TOML or SSP) once and write its
//! observed signals (signals.csv) and, where the system names them, its per-trial
//! metrics (trials.json), both through observers of the one run.

use cosim::master::{Observer, Ordering, Recorder, RunEnd};
use cosim::metrics::{TrialObserver, TrialSignals};
use cosim::output::ResultsFolder;
use cosim::simulation::{LoadedSystem, RunOptions};
use cosim::system::System;
use cosim::{Error, write_atomically};
use std::path::PathBuf;

pub struct RunCommand {
    pub system: PathBuf,
    pub out: PathBuf,
    pub step: Option<f64>,
    pub ordering: Ordering,
    pub logging_on: bool,
    pub max_unpacked_bytes: u64,
}

pub fn run(command: &RunCommand) -> Result<(), Error> {
    let system = System::load_any(&command.system, command.max_unpacked_bytes)?;
    let loaded = LoadedSystem::load(system, command.max_unpacked_bytes)?;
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
        ..Default::default()
    };
    let mut recorder = Recorder::default();
    let mut trials = loaded.system.spec.metrics.as_ref().map(|m| {
        TrialObserver::new(TrialSignals {
            trial: m.trial.get_ref().trim().to_string(),
            reference: m.reference.get_ref().trim().to_string(),
            output: m.output.get_ref().trim().to_string(),
            rest: m.rest.as_ref().map(|v| v.get_ref().trim().to_string()),
            ..Default::default()
        })
    });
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
        let (trials, _, _) = observer
            .finish()
            .map_err(|e| Error::Input(format!("{}: {e}", loaded.system.file.display())))?;
        let json =
            serde_json::to_string_pretty(&trials).map_err(|e| Error::Input(e.to_string()))?;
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
    }
    if let RunEnd::Failed { time, message } = &result.end {
        // the folder's earlier results stay; what was recorded up to the failure goes
        // beside it, in <out>.failed
        let kept = match folder.commit_failed() {
            Some(failed) => format!(
                "; the signals recorded up to the failure are in {}",
                failed.display()
            ),
            None => String::new(),
        };
        // a step given on the command line reaches the master, not an FMU's own step
        // parameter: say so when the run fails at its first step
        let start = loaded.system.spec.start_time.unwrap_or(0.0);
        let hint = match command.step {
            Some(h) if *time == start => format!(
                "; --step {h} sets the master's step only: an FMU with a step parameter of its own (FesController's communicationStep) must be given the same value in the system"
            ),
            _ => String::new(),
        };
        return Err(Error::Simulation(format!(
            "the run failed at t = {time}: {message} ({} was left as it was{kept}){hint}",
            command.out.display()
        )));
    }
    folder.commit()?;
    Ok(())
}
