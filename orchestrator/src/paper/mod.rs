//! `fes-ilc paper`: the paper's three scenarios on the paper's system, with
//! summary.json, one CSV per scenario, SVG figures and report.md.

use crate::paper_tables::PaperTables;
use cosim::master::{Ordering, RunEnd};
use cosim::simulation::{LoadedSystem, RunOptions};
use cosim::system::System;
use cosim::{Error, write_atomically};

mod figures;
mod hill;
mod report;
mod scenarios;
mod settings;
mod summary;

pub use figures::FIGURES;
use figures::*;
use report::*;
pub use report::{scenario3_checks, tables_text};
pub use scenarios::{Mode, Scenario, scenarios};
pub use settings::*;
use summary::*;
pub use summary::{Configuration, ScenarioRun, ScenarioSummary, Summary, TrialSummary};

/// What `run` produced.
pub struct PaperOutcome {
    pub summary: Summary,
    /// Tables 2, 3 and 4 as markdown
    pub tables: String,
    /// seconds spent stepping the FMUs, over all scenarios
    pub stepping_seconds: f64,
}

/// A system given to `paper` must be the paper's: two FMUs named plant and controller,
/// at least 16 trials, and every signal the report reads recorded. Checked before any
/// run, with a message naming the file and what is missing.
fn check_paper_system(system: &System) -> Result<(), Error> {
    let file = system.file.display();
    for name in ["plant", "controller"] {
        if !system.spec.fmu.iter().any(|f| f.name.get_ref() == name) {
            return Err(Error::Input(format!(
                "{file}: the paper's scenarios need an FMU named {name:?}"
            )));
        }
    }
    match system.spec.trials {
        Some(n) if n >= TRIALS as u64 => {}
        other => {
            return Err(Error::Input(format!(
                "{file}: the paper's scenarios need trials >= {TRIALS}, the system gives {}",
                other.map_or("none".to_string(), |n| n.to_string())
            )));
        }
    }
    let missing = system.unrecorded(&REQUIRED_SIGNALS);
    if !missing.is_empty() {
        return Err(Error::Input(format!(
            "{file}: the paper's report needs these signals recorded: {}",
            missing.join(", ")
        )));
    }
    Ok(())
}

/// Run every scenario and write the outputs.
pub fn run(options: &PaperOptions) -> Result<PaperOutcome, Error> {
    // the tables first: a bad --tables file stops the run before anything is written
    let tables = PaperTables::load(options.tables.as_deref())?;
    let mut system = System::load(&options.system)?;
    check_paper_system(&system)?;
    for signal in system.unrecorded(&HILL_SIGNALS) {
        system
            .spec
            .record
            .push(toml::Spanned::new(0..0, signal.to_string()));
    }
    let loaded = LoadedSystem::load(system, options.max_unpacked_bytes)?;
    // written whole into the output folder when every scenario has run, or not at all
    let mut inputs = loaded.input_files();
    inputs.extend(options.tables.iter().cloned());
    let folder = cosim::output::ResultsFolder::begin(&options.out, "paper", &inputs)?;
    let out = folder.path().to_path_buf();
    // the trial structure is the controller's: its trialDuration in force, at the step
    // of this run; the system's own trial_duration (which sets the stop time) must agree
    let controller = loaded.system.fmu_named("controller").ok_or_else(|| {
        Error::Input(format!(
            "{}: no FMU named controller",
            options.system.display()
        ))
    })?;
    // the convergence analysis finds the controller by its model: the one named
    // controller must be it
    let model = &loaded.fmus[controller].description.model_name;
    if model != "FesController" {
        return Err(Error::Input(format!(
            "{}: the FMU named controller has modelName {model:?}; the paper's scenarios need a FesController",
            options.system.display()
        )));
    }
    let trial_duration = loaded
        .value_in_force(controller, "trialDuration")
        .ok_or_else(|| {
            Error::Input(format!(
                "{}: the controller has no numeric trialDuration",
                options.system.display()
            ))
        })?;
    if let Some(d) = loaded.system.spec.trial_duration {
        if (d - trial_duration).abs() > 1e-9 * trial_duration {
            return Err(Error::Input(format!(
                "{}: trial_duration = {d} but the controller's trialDuration is {trial_duration}: the trials the master counts would not be the controller's",
                options.system.display()
            )));
        }
    }
    let points_per_trial = (trial_duration / options.step).round() as usize + 1;
    let mut list = scenarios(options.feedthrough);
    // the model-based laws' lifted model and quadratic programme grow with the samples
    // of a trial (N x N matrices, 4 N constraints): Table 4b and the convergence
    // analysis are made at steps giving at most MODEL_BASED_SAMPLES samples a trial
    let model_based = points_per_trial <= MODEL_BASED_SAMPLES;
    if !model_based {
        list.retain(|s| s.law == 0);
    }
    let bar = if options.progress {
        let bar = indicatif::ProgressBar::new((list.len() * TRIALS) as u64);
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{msg:28} [{bar:40}] {pos}/{len} trials, {elapsed} elapsed, eta {eta}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        bar
    } else {
        indicatif::ProgressBar::hidden()
    };
    let mut runs = Vec::new();
    let mut stepping = 0.0;
    for (i, scenario) in list.iter().enumerate() {
        bar.set_message(scenario.name.clone());
        let run_options = RunOptions {
            ordering: Some(options.ordering),
            step: Some(options.step),
            overrides: scenario.overrides(options.step),
            logging_on: options.logging_on,
            record_only: None,
        };
        let base = (i * TRIALS) as u64;
        let result = loaded.run(&run_options, |n| {
            if n % points_per_trial as u64 == 0 {
                bar.set_position(base + n / points_per_trial as u64);
            }
        })?;
        stepping += result.stepping_seconds;
        let rows = (TRIALS * points_per_trial).min(result.recording.time.len());
        let run = ScenarioRun {
            scenario: scenario.clone(),
            columns: result.recording.columns(),
            recording: result.recording,
            rows,
            points_per_trial,
        };
        if let RunEnd::Failed { time, message } = &result.end {
            // keep what was recorded, then stop
            if rows > 0 {
                write_csv(&run, &out.join(format!("{}.csv", scenario.name)))?;
            }
            bar.finish_and_clear();
            return Err(Error::Simulation(format!(
                "{}: the run failed at t = {time}: {message}",
                scenario.name
            )));
        }
        write_csv(&run, &out.join(format!("{}.csv", scenario.name)))?;
        runs.push(run);
    }
    bar.finish_and_clear();
    log::info!("stepping the FMUs took {stepping:.3} s in all");
    // scenario 2 at L = 0.1 as an SSP archive, for other tools
    if let Some(scenario) = list
        .iter()
        .find(|s| !s.extra && s.mode == Mode::Pilc && s.gain == Some(0.1))
    {
        let run_options = RunOptions {
            step: Some(options.step),
            overrides: scenario.overrides(options.step),
            ..Default::default()
        };
        cosim::ssp::export(&loaded, &run_options, &out.join(PAPER_SSP))?;
    }
    let summary = Summary {
        configuration: Configuration {
            step: options.step,
            ordering: match options.ordering {
                Ordering::GaussSeidel => "Gauss-Seidel (dependency order)".into(),
                Ordering::Jacobi => "Jacobi".into(),
            },
            feedthrough: options.feedthrough,
            kp: controller_setting(&loaded, "Kp"),
            kd: controller_setting(&loaded, "Kd"),
            varpi: controller_setting(&loaded, "varpi"),
            lead_discretisation: match controller_setting(&loaded, "leadDiscretisation") as i64 {
                1 => "exact zero-order hold".into(),
                _ => "bilinear (Tustin) at the communication step".into(),
            },
            q_filter: match controller_setting(&loaded, "qFilter") as i64 {
                1 => format!(
                    "causal first-order low-pass, cutoff {} Hz",
                    controller_setting(&loaded, "qCutoff")
                ),
                2 => format!(
                    "zero-phase first-order low-pass, cutoff {} Hz",
                    controller_setting(&loaded, "qCutoff")
                ),
                _ => "none (Q = 1)".into(),
            },
            psi: controller_setting(&loaded, "psi"),
            trials: TRIALS,
            trial_duration,
            rmse_instants: format!(
                "t = 0, {PAPER_SAMPLING}, ..., {trial_duration} s of each trial"
            ),
        },
        scenarios: runs.iter().map(|r| summarise(r, options.step)).collect(),
    };
    let json = serde_json::to_string_pretty(&summary).map_err(|e| Error::Input(e.to_string()))?;
    write_atomically(&out.join("summary.json"), json.as_bytes())?;
    draw_figures(&runs, &summary, &tables, &out)?;
    let text = tables_text(&summary, &tables);
    // the whole muscle beside the linear one, and how far from exact its linearisation is
    let residuals: Option<Vec<(String, Vec<f64>)>> = (options.ordering == Ordering::GaussSeidel
        || options.feedthrough != Feedthrough::Direct)
        .then(|| {
            let plant = loaded.system.fmu_named("plant");
            let setting = |name: &str, default: f64| {
                plant
                    .and_then(|p| loaded.value_in_force(p, name))
                    .unwrap_or(default)
            };
            let muscle = fes_plant::muscle::MuscleParameters::default();
            let (wn, zeta) = (
                setting("wn", muscle.natural_frequency),
                setting("zeta", muscle.damping_ratio),
            );
            runs.iter()
                .filter(|r| r.scenario.hill)
                .map(|r| {
                    (
                        r.scenario.name.clone(),
                        hill::residuals(r, options.step, wn, zeta),
                    )
                })
                .collect()
        });
    let saturation: Vec<(String, (f64, f64))> = runs
        .iter()
        .filter(|r| r.scenario.hill)
        .map(|r| (r.scenario.name.clone(), hill::saturated_share(r)))
        .collect();
    let hill_section = hill::section(&summary, &tables, residuals.as_deref(), &saturation);
    // what the controller's nominal model predicts of P-ILC at the paper's gains
    let convergence = if model_based {
        let controller = crate::convergence::controller_of(
            &loaded,
            &[("communicationStep".into(), options.step)],
        )?;
        let analysis = crate::convergence::analyse(
            &controller,
            fes_controller::lifted::Law::Proportional,
            &[0.1, 0.2, 0.8, 0.9],
            TRIALS,
        )?;
        crate::convergence::plot(&analysis, &out.join(CONVERGENCE_FIGURE))?;
        crate::convergence::paper_section(&analysis, CONVERGENCE_FIGURE)
    } else {
        format!(
            "Not made at this step: a trial has {points_per_trial} samples, more than the {MODEL_BASED_SAMPLES} the report's lifted-model analysis and Table 4b are made for (run `fes-ilc convergence` for it).\n"
        )
    };
    let report = report(&summary, &tables, &text, &convergence, &hill_section);
    write_atomically(&out.join("report.md"), report.as_bytes())?;
    folder.commit()?;
    Ok(PaperOutcome {
        summary,
        tables: text,
        stepping_seconds: stepping,
    })
}

/// A controller parameter as the runs used it: the system file's value, else the
/// FMU's start value (NaN when neither exists).
fn controller_setting(loaded: &LoadedSystem, name: &str) -> f64 {
    let Some(i) = loaded.system.fmu_named("controller") else {
        return f64::NAN;
    };
    loaded.value_in_force(i, name).unwrap_or(f64::NAN)
}
