//! `fes-ilc paper`: the paper's three scenarios on the paper's system, with
//! summary.json, one CSV per scenario, SVG figures and report.md.

use crate::paper_tables::PaperTables;
use crate::plots::{self, PALETTE, Series};
use cosim::master::{Ordering, Recording, RunEnd};
use cosim::metrics;
use cosim::simulation::{LoadedSystem, RunOptions};
use cosim::system::{System, Value};
use cosim::{Error, write_atomically};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The instants at which the paper evaluates RMSE (its sampling time).
pub const PAPER_SAMPLING: f64 = 0.05;
pub const TRIALS: usize = 16;

#[derive(Debug, Clone)]
pub struct PaperOptions {
    pub system: PathBuf,
    pub out: PathBuf,
    pub step: f64,
    pub ordering: Ordering,
    pub tables: Option<PathBuf>,
    pub feedthrough: Feedthrough,
    pub progress: bool,
    pub logging_on: bool,
    pub max_unpacked_bytes: u64,
}

/// The controller's `feedthrough` parameter: when `stimulation` is computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Feedthrough {
    /// from the position at the same communication point (the paper's loop; needs
    /// dependency (Gauss-Seidel) ordering)
    Direct,
    /// at the end of each step, with a one-step position prediction by the controller's
    /// nominal plant model (ordering-independent)
    Predicted,
    /// at the end of each step, from the step's start: a one-sample computation delay
    /// (ordering-independent)
    Delayed,
}

impl Feedthrough {
    /// The FMU parameter's value.
    pub fn index(self) -> i64 {
        match self {
            Feedthrough::Direct => 0,
            Feedthrough::Predicted => 1,
            Feedthrough::Delayed => 2,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Feedthrough::Direct => "direct",
            Feedthrough::Predicted => "predicted",
            Feedthrough::Delayed => "delayed",
        }
    }
}

/// One scenario: a run of the paper system with these controller settings.
#[derive(Debug, Clone)]
pub struct Scenario {
    pub name: String,
    pub mode: &'static str,
    pub gain: Option<f64>,
    pub update: Option<&'static str>,
    pub feedthrough: Feedthrough,
    /// a run beside the paper's scenarios (scenario 2 with the delayed feedthrough),
    /// reported in its own table and left out of the paper's figures
    pub extra: bool,
    /// the controller's learningLaw (0 P-ILC; 1 norm-optimal; 3 constrained)
    pub law: i32,
}

impl Scenario {
    pub fn constrained(&self) -> bool {
        self.mode == "pilc_constraint"
    }

    fn overrides(&self, step: f64) -> Vec<(String, String, Value)> {
        let c = |name: &str, v: Value| ("controller".to_string(), name.to_string(), v);
        let mode = match self.mode {
            "pd" => 0,
            "pilc" => 1,
            _ => 2,
        };
        let mut out = vec![
            c("mode", Value::Integer(mode)),
            c("communicationStep", Value::Real(step)),
            c("feedthrough", Value::Integer(self.feedthrough.index())),
        ];
        if let Some(l) = self.gain {
            out.push(c("L", Value::Real(l)));
        }
        if self.law != 0 {
            out.push(c("learningLaw", Value::Integer(self.law as i64)));
        }
        if let Some(u) = self.update {
            out.push(c(
                "constraintUpdate",
                Value::Integer(if u == "paper" { 1 } else { 0 }),
            ));
        }
        out
    }
}

/// The scenarios of the paper, in order, with the controller's feedthrough; then, unless
/// that is already `delayed`, scenario 2 again with the delayed feedthrough.
pub fn scenarios(feedthrough: Feedthrough) -> Vec<Scenario> {
    let scenario = |name: String, mode, gain, update| Scenario {
        name,
        mode,
        gain,
        update,
        feedthrough,
        extra: false,
        law: 0,
    };
    let mut s = vec![scenario("scenario1_pd".into(), "pd", None, None)];
    for l in [0.1, 0.2, 0.8, 0.9] {
        s.push(scenario(
            format!("scenario2_pilc_L{l}"),
            "pilc",
            Some(l),
            None,
        ));
    }
    for l in [0.1, 0.8] {
        s.push(scenario(
            format!("scenario3_peak_L{l}"),
            "pilc_constraint",
            Some(l),
            Some("peak"),
        ));
    }
    s.push(scenario(
        "scenario3_paper_L0.1".into(),
        "pilc_constraint",
        Some(0.1),
        Some("paper"),
    ));
    if feedthrough != Feedthrough::Delayed {
        for l in [0.1, 0.2, 0.8, 0.9] {
            s.push(Scenario {
                name: format!("scenario2_pilc_L{l}_delayed"),
                mode: "pilc",
                gain: Some(l),
                update: None,
                feedthrough: Feedthrough::Delayed,
                extra: true,
                law: 0,
            });
        }
        // beside the paper (Table 4b): the model-based laws of the lifted nominal model
        for (name, law) in [("scenario4_norm_optimal", 1), ("scenario4_constrained", 3)] {
            s.push(Scenario {
                name: name.into(),
                mode: "pilc",
                gain: None,
                update: None,
                feedthrough,
                extra: true,
                law,
            });
        }
    }
    s
}

#[derive(Debug, Clone, Serialize)]
pub struct TrialSummary {
    pub trial: usize,
    pub rmse: f64,
    pub nrmse: f64,
    pub peak_velocity: f64,
    pub peak_pd_output: f64,
    pub peak_stimulation: f64,
    pub constraint: Option<f64>,
}

#[derive(Debug, Clone, Serialize)]
pub struct ScenarioSummary {
    pub name: String,
    pub mode: String,
    pub feedthrough: Feedthrough,
    #[serde(rename = "L")]
    pub gain: Option<f64>,
    pub update: Option<String>,
    pub constrained: bool,
    pub csv: String,
    pub trials: Vec<TrialSummary>,
    pub velocity_limit: Option<f64>,
    pub initial_constraint: Option<f64>,
}

#[derive(Debug, Clone, Serialize)]
pub struct Configuration {
    pub step: f64,
    pub ordering: String,
    pub feedthrough: Feedthrough,
    pub kp: f64,
    pub kd: f64,
    pub varpi: f64,
    pub lead_discretisation: String,
    pub q_filter: String,
    pub psi: f64,
    pub trials: usize,
    /// the controller's trialDuration (s)
    pub trial_duration: f64,
    pub rmse_instants: String,
}

#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    pub configuration: Configuration,
    pub scenarios: Vec<ScenarioSummary>,
}

/// The signals of one scenario run, restricted to its complete trials.
pub struct ScenarioRun {
    pub scenario: Scenario,
    pub recording: Recording,
    pub rows: usize,
    pub points_per_trial: usize,
}

impl ScenarioRun {
    pub fn column(&self, name: &str) -> &[f64] {
        &self
            .recording
            .column(name)
            .unwrap_or_else(|| panic!("the paper system records {name}"))[..self.rows]
    }

    /// Rows of trial k (0-based).
    pub fn trial_rows(&self, k: usize) -> std::ops::Range<usize> {
        k * self.points_per_trial..((k + 1) * self.points_per_trial).min(self.rows)
    }
}

fn summarise(run: &ScenarioRun, step: f64) -> ScenarioSummary {
    let trial = run.column("controller.trial");
    let reference = run.column("controller.reference");
    let position = run.column("plant.position");
    // RMSE at the paper's instants t = 0, 0.05, ..., the trial duration of each trial
    let stride = ((PAPER_SAMPLING / step).round() as usize).max(1);
    let keep: Vec<usize> = (0..run.rows)
        .filter(|n| (n % run.points_per_trial) % stride == 0)
        .collect();
    let pick = |c: &[f64]| keep.iter().map(|n| c[*n]).collect::<Vec<f64>>();
    let per_trial = metrics::per_trial(&pick(trial), &pick(reference), &pick(position));
    let velocity = metrics::peaks(trial, run.column("plant.velocity"));
    let pd = metrics::peaks(trial, run.column("controller.pdOutput"));
    let stimulation = metrics::peaks(trial, run.column("controller.stimulation"));
    let applied = run.column("controller.constraintApplied");
    let constraint = run.column("controller.constraint");
    let trials = per_trial
        .iter()
        .enumerate()
        .map(|(k, m)| {
            let first = run.trial_rows(k).start;
            TrialSummary {
                trial: m.trial,
                rmse: m.rmse,
                nrmse: m.nrmse,
                peak_velocity: velocity[k],
                peak_pd_output: pd[k],
                peak_stimulation: stimulation[k],
                constraint: (applied[first] != 0.0).then_some(constraint[first]),
            }
        })
        .collect();
    let last = run.rows - 1;
    let limit = run.column("controller.identifiedVelocityLimit")[last];
    let initial = run.column("controller.initialConstraint")[last];
    ScenarioSummary {
        name: run.scenario.name.clone(),
        mode: run.scenario.mode.to_string(),
        feedthrough: run.scenario.feedthrough,
        gain: run.scenario.gain,
        update: run.scenario.update.map(str::to_string),
        constrained: run.scenario.constrained(),
        csv: format!("{}.csv", run.scenario.name),
        trials,
        velocity_limit: (run.scenario.constrained() && limit > 0.0).then_some(limit),
        initial_constraint: (run.scenario.constrained() && initial > 0.0).then_some(initial),
    }
}

fn write_csv(run: &ScenarioRun, path: &Path) -> Result<(), Error> {
    let time = &run.recording.time[..run.rows];
    let sample: Vec<f64> = (0..run.rows)
        .map(|n| (n % run.points_per_trial) as f64)
        .collect();
    let columns: Vec<&[f64]> = vec![
        time,
        run.column("controller.trial"),
        &sample,
        run.column("controller.reference"),
        run.column("plant.position"),
        run.column("plant.velocity"),
        run.column("controller.pdOutput"),
        run.column("controller.stimulation"),
        run.column("controller.learnedOffset"),
        run.column("controller.constraint"),
    ];
    let header = [
        "time",
        "trial",
        "sample",
        "reference",
        "position",
        "velocity",
        "pd_output",
        "stimulation",
        "learned_offset",
        "constraint",
    ];
    cosim::csv::write_columns(path, &header, &columns, false)
}

/// What `run` produced.
pub struct PaperOutcome {
    pub summary: Summary,
    /// Tables 2, 3 and 4 as markdown
    pub tables: String,
    /// seconds spent stepping the FMUs, over all scenarios
    pub stepping_seconds: f64,
}

/// The signals the report, the CSVs and the figures read.
pub const REQUIRED_SIGNALS: [&str; 15] = [
    "controller.trial",
    "controller.reference",
    "plant.position",
    "plant.velocity",
    "controller.pdOutput",
    "controller.stimulation",
    "controller.learnedOffset",
    "controller.constraint",
    "controller.constraintApplied",
    "controller.identifiedVelocityLimit",
    "controller.initialConstraint",
    "controller.referenceX",
    "controller.referenceY",
    "controller.plantX",
    "controller.plantY",
];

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
    let recorded: Vec<&str> = system
        .spec
        .record
        .iter()
        .map(|r| r.get_ref().as_str())
        .collect();
    let missing: Vec<&str> = REQUIRED_SIGNALS
        .iter()
        .copied()
        .filter(|s| !recorded.contains(s))
        .collect();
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
    let system = System::load(&options.system)?;
    check_paper_system(&system)?;
    let loaded = LoadedSystem::load(system, options.max_unpacked_bytes)?;
    // the trial structure is the controller's: its trialDuration in force, at the step
    // of this run; the system's own trial_duration (which sets the stop time) must agree
    let controller = loaded
        .system
        .spec
        .fmu
        .iter()
        .position(|f| f.name.get_ref() == "controller")
        .ok_or_else(|| {
            Error::Input(format!(
                "{}: no FMU named controller",
                options.system.display()
            ))
        })?;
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
    std::fs::create_dir_all(&options.out)
        .map_err(|e| Error::Input(format!("{}: {e}", options.out.display())))?;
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
            recording: result.recording,
            rows,
            points_per_trial,
        };
        if let RunEnd::Failed { time, message } = &result.end {
            // keep what was recorded, then stop
            if rows > 0 {
                write_csv(&run, &options.out.join(format!("{}.csv", scenario.name)))?;
            }
            bar.finish_and_clear();
            return Err(Error::Simulation(format!(
                "{}: the run failed at t = {time}: {message}",
                scenario.name
            )));
        }
        write_csv(&run, &options.out.join(format!("{}.csv", scenario.name)))?;
        runs.push(run);
    }
    bar.finish_and_clear();
    log::info!("stepping the FMUs took {stepping:.3} s in all");
    // scenario 2 at L = 0.1 as an SSP archive, for other tools
    if let Some(scenario) = list
        .iter()
        .find(|s| !s.extra && s.mode == "pilc" && s.gain == Some(0.1))
    {
        let run_options = RunOptions {
            step: Some(options.step),
            overrides: scenario.overrides(options.step),
            ..Default::default()
        };
        cosim::ssp::export(&loaded, &run_options, &options.out.join(PAPER_SSP))?;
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
    write_atomically(&options.out.join("summary.json"), json.as_bytes())?;
    draw_figures(&runs, &summary, &tables, &options.out)?;
    let text = tables_text(&summary, &tables);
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
        crate::convergence::plot(&analysis, &options.out.join(CONVERGENCE_FIGURE))?;
        crate::convergence::paper_section(&analysis, CONVERGENCE_FIGURE)
    } else {
        format!(
            "Not made at this step: a trial has {points_per_trial} samples, more than the {MODEL_BASED_SAMPLES} the report's lifted-model analysis and Table 4b are made for (run `fes-ilc convergence` for it).\n"
        )
    };
    let report = report(&summary, &tables, &text, &convergence);
    write_atomically(&options.out.join("report.md"), report.as_bytes())?;
    Ok(PaperOutcome {
        summary,
        tables: text,
        stepping_seconds: stepping,
    })
}

/// A controller parameter as the runs used it: the system file's value, else the
/// FMU's start value (NaN when neither exists).
fn controller_setting(loaded: &LoadedSystem, name: &str) -> f64 {
    let Some(i) = loaded
        .system
        .spec
        .fmu
        .iter()
        .position(|f| f.name.get_ref() == "controller")
    else {
        return f64::NAN;
    };
    loaded.value_in_force(i, name).unwrap_or(f64::NAN)
}

fn find<'a>(summary: &'a Summary, name: &str) -> &'a ScenarioSummary {
    summary
        .scenarios
        .iter()
        .find(|s| s.name == name)
        .unwrap_or_else(|| panic!("scenario {name} is run"))
}

fn signed(v: f64) -> String {
    format!("{v:+.4}")
}

/// Table 3's rows, paper / ours / difference per trial and gain, for the scenario 2 runs
/// named `scenario2_pilc_L<gain><suffix>`.
fn table3_rows(t: &mut String, summary: &Summary, tables: &PaperTables, suffix: &str) {
    let gains = ["0.1", "0.2", "0.8", "0.9"];
    let _ = writeln!(
        t,
        "| trial | {} |",
        gains.map(|g| format!("L = {g}")).join(" | ")
    );
    let _ = writeln!(t, "|---|{}", "---|".repeat(gains.len()));
    for k in 0..TRIALS {
        let mut row = format!("| {} |", k + 1);
        for g in gains {
            let ours = find(summary, &format!("scenario2_pilc_L{g}{suffix}"))
                .trials
                .get(k)
                .map(|x| x.rmse);
            let paper = tables.table3_rmse(g).get(k).copied();
            let cell = match (paper, ours) {
                (Some(p), Some(o)) => format!(" {p:.4} / {o:.4} / {} |", signed(o - p)),
                (None, Some(o)) => format!(" - / {o:.4} |"),
                _ => " |".into(),
            };
            row.push_str(&cell);
        }
        let _ = writeln!(t, "{row}");
    }
}

/// Tables 2, 3 and 4 with the paper's values beside ours (markdown).
pub fn tables_text(summary: &Summary, tables: &PaperTables) -> String {
    let mut t = String::new();
    let pd = find(summary, "scenario1_pd");
    let _ = writeln!(t, "Table 2: PD only, RMSE (NRMSE) per trial\n");
    let _ = writeln!(
        t,
        "| trial | paper RMSE | ours RMSE | difference | paper NRMSE | ours NRMSE |"
    );
    let _ = writeln!(t, "|---|---|---|---|---|---|");
    let paper_rmse = &tables.table2_pd_only.rmse;
    let paper_nrmse = &tables.table2_pd_only.nrmse;
    for (k, trial) in pd.trials.iter().enumerate() {
        let (p, pn) = (paper_rmse.get(k), paper_nrmse.get(k));
        let _ = writeln!(
            t,
            "| {} | {} | {:.4} | {} | {} | {:.4} |",
            trial.trial,
            p.map_or("-".into(), |v| format!("{v:.4}")),
            trial.rmse,
            p.map_or("".into(), |v| signed(trial.rmse - v)),
            pn.map_or("-".into(), |v| format!("{v:.4}")),
            trial.nrmse
        );
    }
    let _ = writeln!(
        t,
        "\nTable 3: PD + P-ILC, RMSE per trial at learning gain L (paper / ours / difference)\n"
    );
    table3_rows(&mut t, summary, tables, "");
    if summary.configuration.feedthrough != Feedthrough::Delayed {
        let _ = writeln!(
            t,
            "\nTable 3 with the delayed feedthrough (`feedthrough = 2`: the stimulation at each point is computed from the \
             previous point's measurement, a real controller's one-sample computation delay; any master ordering), \
             RMSE per trial (paper / ours delayed / difference)\n"
        );
        table3_rows(&mut t, summary, tables, "_delayed");
    }
    let peak = find(summary, "scenario3_peak_L0.1");
    let paper_rule = find(summary, "scenario3_paper_L0.1");
    let unconstrained = find(summary, "scenario2_pilc_L0.1");
    let _ = writeln!(
        t,
        "\nTable 4: P-ILC (L = 0.1) + PD + learning velocity constraint. The paper's velocity and 'PD energy' units are not \
         defined well enough to reproduce; compare shapes. Ours: peak |PD output| before SAT, constraint V applied, peak |velocity| (m/s), \
         for the `peak` rule (and the `paper` rule).\n"
    );
    let _ = writeln!(
        t,
        "Identification (trial 1 = our trial 0, PD alone): paper PD energy 0.4615, velocity 0.4791; ours V_0 = {}, r_max = {} m/s.\n",
        peak.initial_constraint
            .map_or("-".into(), |v| format!("{v:.4}")),
        peak.velocity_limit
            .map_or("-".into(), |v| format!("{v:.5}"))
    );
    let _ = writeln!(
        t,
        "| trial | paper PD with P-ILC | ours PD (peak rule) | paper constraint | ours V (peak) | ours V (paper rule) | paper velocity | ours velocity (peak) | ours velocity (paper rule) | ours velocity (unconstrained) |"
    );
    let _ = writeln!(t, "|---|---|---|---|---|---|---|---|---|---|");
    let paper_rows = &tables.table4_d_ilc_bea.trials;
    for k in 1..TRIALS {
        let p = paper_rows.iter().find(|r| r.trial == k);
        let f = |value: fn(&crate::paper_tables::Table4Row) -> f64| {
            p.map_or("-".into(), |r| format!("{:.4}", value(r)))
        };
        let o = &peak.trials[k];
        let r = &paper_rule.trials[k];
        let u = &unconstrained.trials[k];
        let v = |c: Option<f64>| c.map_or("-".into(), |v| format!("{v:.4}"));
        let _ = writeln!(
            t,
            "| {} | {} | {:.4} | {} | {} | {} | {} | {:.5} | {:.5} | {:.5} |",
            k,
            f(|r| r.pd_energy_with_pilc),
            o.peak_pd_output,
            f(|r| r.applied_constraint),
            v(o.constraint),
            v(r.constraint),
            f(|r| r.resulting_velocity),
            o.peak_velocity,
            r.peak_velocity,
            u.peak_velocity
        );
    }
    if summary
        .scenarios
        .iter()
        .any(|s| s.name == "scenario4_constrained")
    {
        table4b(&mut t, summary);
    }
    t
}

/// Table 4b (ours): the constrained norm-optimal law beside the paper's BEA + SAT and
/// the unconstrained runs, against the velocity limit identified in trial 1 (PD alone).
fn table4b(t: &mut String, summary: &Summary) {
    let limit = find(summary, "scenario1_pd").trials[0].peak_velocity;
    let _ = writeln!(
        t,
        "\nTable 4b (ours, beside the paper): model-based learning on the lifted nominal model against the paper's BEA + SAT (`peak` rule) and the unconstrained runs. \
         Velocity limit r_max = {limit:.5} m/s (trial 1's peak, PD alone, as the constraint learner identifies it).\n"
    );
    let _ = writeln!(
        t,
        "| run | trial 2 RMSE | trial 8 RMSE | trial 16 RMSE | worst peak velocity / r_max | trials above r_max by > 1 % |"
    );
    let _ = writeln!(t, "|---|---|---|---|---|---|");
    for (name, label) in [
        ("scenario2_pilc_L0.1", "P-ILC L = 0.1, unconstrained"),
        ("scenario2_pilc_L0.8", "P-ILC L = 0.8, unconstrained"),
        (
            "scenario3_peak_L0.1",
            "P-ILC L = 0.1 + BEA + SAT (peak rule)",
        ),
        (
            "scenario3_peak_L0.8",
            "P-ILC L = 0.8 + BEA + SAT (peak rule)",
        ),
        (
            "scenario4_norm_optimal",
            "norm-optimal ILC (learningLaw 1), unconstrained",
        ),
        (
            "scenario4_constrained",
            "constrained norm-optimal ILC (learningLaw 3)",
        ),
    ] {
        let Some(s) = summary.scenarios.iter().find(|s| s.name == name) else {
            continue;
        };
        let rmse = |k: usize| s.trials.get(k).map_or(f64::NAN, |x| x.rmse);
        let ratios: Vec<f64> = s.trials.iter().map(|x| x.peak_velocity / limit).collect();
        let worst = ratios.iter().copied().fold(0.0, f64::max);
        let above = ratios.iter().filter(|r| **r > 1.01).count();
        let _ = writeln!(
            t,
            "| {label} | {:.4} | {:.4} | {:.4} | {worst:.4} | {above} |",
            rmse(1),
            rmse(7),
            rmse(s.trials.len() - 1)
        );
    }
}

/// Scenario 3's acceptance figures, measured.
pub fn scenario3_checks(summary: &Summary) -> String {
    let mut t = String::new();
    let pd_rmse = find(summary, "scenario1_pd").trials[0].rmse;
    let free = find(summary, "scenario2_pilc_L0.8");
    let best = free
        .trials
        .iter()
        .map(|x| x.rmse)
        .fold(f64::INFINITY, f64::min);
    let last = free.trials.last().map_or(f64::NAN, |x| x.rmse);
    let _ = writeln!(
        t,
        "- Unconstrained P-ILC at L = 0.8: best RMSE {best:.4} m, trial 16 RMSE {last:.4} m, ratio {:.1} (transient growth).",
        last / best
    );
    for name in [
        "scenario3_peak_L0.1",
        "scenario3_peak_L0.8",
        "scenario3_paper_L0.1",
    ] {
        let s = find(summary, name);
        let limit = s.velocity_limit.unwrap_or(f64::NAN);
        let worst = s
            .trials
            .iter()
            .skip(7)
            .map(|x| x.peak_velocity / limit)
            .fold(0.0, f64::max);
        let _ = writeln!(
            t,
            "- {name}: r_max = {limit:.5} m/s; worst peak velocity over trials 8-16 = {:.2} % of r_max; trial 16 RMSE {:.4} m (PD only {pd_rmse:.4} m).",
            100.0 * worst,
            s.trials.last().map_or(f64::NAN, |x| x.rmse)
        );
    }
    t
}

/// The most samples a trial may have for the report's model-based runs (Table 4b) and
/// convergence analysis: 401 (h = 0.025 s).
pub const MODEL_BASED_SAMPLES: usize = 401;

/// The convergence analysis figure of the report.
pub const CONVERGENCE_FIGURE: &str = "fig16_convergence.svg";

fn report(summary: &Summary, tables: &PaperTables, tables_text: &str, convergence: &str) -> String {
    let c = &summary.configuration;
    let mut r = String::new();
    let _ = writeln!(
        r,
        "# FES + ILC rehabilitation scheme: the paper's scenarios, reproduced\n"
    );
    let _ = writeln!(
        r,
        "Produced by `fes-ilc paper` with the FMUs FesPlant and FesController.\n"
    );
    let _ = writeln!(r, "## Configuration\n");
    let _ = writeln!(
        r,
        "- communication step h = {} s, {} trials per scenario (a trial is {} s + one reset step)",
        c.step, c.trials, c.trial_duration
    );
    let _ = writeln!(r, "- master ordering: {}", c.ordering);
    let _ = writeln!(
        r,
        "- controller feedthrough: {} (`feedthrough = {}`){}",
        c.feedthrough.name(),
        c.feedthrough.index(),
        match c.feedthrough {
            Feedthrough::Direct =>
                ": stimulation from the position at the same communication point, the paper's loop when the master orders the exchange by the declared dependency",
            Feedthrough::Predicted =>
                ": stimulation fixed at the end of each step from a one-step position prediction by the controller's nominal plant model; the same in any master ordering",
            Feedthrough::Delayed =>
                ": stimulation fixed at the end of each step from the previous point's measurement (a one-sample delay); the same in any master ordering",
        }
    );
    let _ = writeln!(
        r,
        "- lead compensator Kp = {}, Kd = {}, varpi = {} (eq 9 gives 10, 2, 0.05), {}",
        c.kp, c.kd, c.varpi, c.lead_discretisation
    );
    let _ = writeln!(
        r,
        "- Q filter: {}; constraint learning gain psi = {} (the paper gives none)",
        c.q_filter, c.psi
    );
    let _ = writeln!(
        r,
        "- constraint update rule: `peak` (scalar, tightens when the limit is exceeded) unless the scenario says `paper` (eqs 15, 17, 18 as printed)"
    );
    let _ = writeln!(
        r,
        "- RMSE and NRMSE (eqs 23, 24) at {}; NRMSE is RMSE over the reference range (0.2828 m)\n",
        c.rmse_instants
    );
    let _ = writeln!(r, "The paper: {}.\n", tables.reference);
    let _ = writeln!(r, "## Tables\n\n{tables_text}");
    let _ = writeln!(
        r,
        "## Convergence predicted from the controller's model (`fes-ilc convergence`)\n\n{convergence}"
    );
    let _ = writeln!(
        r,
        "The paper's NRMSE for L = 0.1 at trial 5 reads 0.4066, a typo for 0.0406 (0.0115 / 0.2828).\n"
    );
    let _ = writeln!(
        r,
        "## Scenario 3, measured\n\n{}",
        scenario3_checks(summary)
    );
    let _ = writeln!(r, "## Figures\n");
    for (file, caption) in FIGURES {
        let _ = writeln!(r, "### {caption}\n\n![{caption}]({file})\n");
    }
    let _ = writeln!(
        r,
        "## Files\n\n- `summary.json`: every scenario's per-trial metrics\n- one CSV of signals per scenario: {}",
        summary
            .scenarios
            .iter()
            .map(|s| format!("`{}`", s.csv))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let _ = writeln!(
        r,
        "- `{PAPER_SSP}`: scenario 2 at L = 0.1 (feedthrough {}) as an SSP 1.0 system, FMUs and parameter set included, to open in other tools. \
         `fes-ilc run {PAPER_SSP}` gives `scenario2_pilc_L0.1.csv`'s signals; libcosim (`CosimExecution.from_ssp_file`) reads the step from its \
         `osp:FixedStepAlgorithm` annotation; fmpy's `simulate_ssp` must be given `step_size={}`, `stop_time` and the parameter set (see the README). \
         Both are Jacobi masters: with feedthrough 0 they run the loop `fes-ilc run --jacobi` runs, with feedthrough 1 the paper's.",
        c.feedthrough.index(),
        c.step
    );
    r
}

/// The SSP archive of scenario 2 at L = 0.1 that `fes-ilc paper` writes.
pub const PAPER_SSP: &str = "paper.ssp";

pub const FIGURES: [(&str, &str); 7] = [
    (
        "fig09_pd_task_plane.svg",
        "Fig. 9: PD only, reference and plant in the task plane (trial 1; dots every second)",
    ),
    (
        "fig10_rmse_per_trial.svg",
        "Fig. 10: RMSE per trial for each learning gain (dashed: the paper's Table 3)",
    ),
    (
        "fig11_pilc_task_plane.svg",
        "Fig. 11: PD + P-ILC at L = 0.1, task plane, trials 1, 2 and 16 (dots every second)",
    ),
    (
        "fig12_pd_output_trial2.svg",
        "Fig. 12: PD output at trial 2, L = 0.8: unconstrained, and constrained by SAT",
    ),
    (
        "fig13_pd_output_trial13.svg",
        "Fig. 13: PD output at trial 13, L = 0.1: unconstrained, and constrained by SAT",
    ),
    (
        "fig14_velocity_limit.svg",
        "Fig. 14: peak velocity per trial against the identified limit (constrained runs and unconstrained P-ILC at L = 0.1)",
    ),
    (
        "fig15_constrained_task_plane.svg",
        "Fig. 15: PD + P-ILC + constraint at L = 0.1, task plane, trials 1 and 16 (dots every second)",
    ),
];

fn run_named<'a>(runs: &'a [ScenarioRun], name: &str) -> &'a ScenarioRun {
    runs.iter()
        .find(|r| r.scenario.name == name)
        .unwrap_or_else(|| panic!("scenario {name} is run"))
}

fn draw_figures(
    runs: &[ScenarioRun],
    summary: &Summary,
    tables: &PaperTables,
    out: &Path,
) -> Result<(), Error> {
    let step = summary.configuration.step;
    let per_second = (1.0 / step).round() as usize;
    let plane = |run: &ScenarioRun, k: usize, color_index: usize, label: &str| {
        let rows = run.trial_rows(k);
        let (x, y) = (
            run.column("controller.plantX"),
            run.column("controller.plantY"),
        );
        let mut s = Series::line(
            label,
            rows.map(|n| (x[n], y[n])).collect(),
            PALETTE[color_index],
        );
        s.markers_every = Some(per_second);
        s
    };
    let reference_plane = |run: &ScenarioRun| {
        let rows = run.trial_rows(0);
        let (x, y) = (
            run.column("controller.referenceX"),
            run.column("controller.referenceY"),
        );
        let mut s = Series::dashed(
            "reference",
            rows.map(|n| (x[n], y[n])).collect(),
            plots::RGBColor(0, 0, 0),
        );
        s.markers_every = Some(per_second);
        s
    };
    let pd = run_named(runs, "scenario1_pd");
    plots::line_chart(
        &out.join(FIGURES[0].0),
        "PD only: task plane",
        "x (m)",
        "y (m)",
        &[reference_plane(pd), plane(pd, 0, 0, "plant, trial 1")],
        plots::SeriesLabelPosition::UpperLeft,
    )?;

    let mut rmse = Vec::new();
    for (i, s) in summary
        .scenarios
        .iter()
        .filter(|s| s.mode != "pilc_constraint" && !s.name.ends_with("_delayed"))
        .enumerate()
    {
        let label = match s.gain {
            Some(l) => format!("P-ILC L = {l}"),
            None => "PD only".into(),
        };
        rmse.push(Series::line(
            label,
            s.trials.iter().map(|t| (t.trial as f64, t.rmse)).collect(),
            PALETTE[i],
        ));
    }
    for (i, g) in ["0.1", "0.2", "0.8", "0.9"].iter().enumerate() {
        rmse.push(Series::dashed(
            format!("paper L = {g}"),
            tables
                .table3_rmse(g)
                .iter()
                .enumerate()
                .map(|(k, v)| ((k + 1) as f64, *v))
                .collect(),
            PALETTE[i + 1],
        ));
    }
    plots::line_chart(
        &out.join(FIGURES[1].0),
        "RMSE per trial",
        "trial",
        "RMSE (m)",
        &rmse,
        plots::SeriesLabelPosition::UpperLeft,
    )?;

    let pilc = run_named(runs, "scenario2_pilc_L0.1");
    plots::line_chart(
        &out.join(FIGURES[2].0),
        "PD + P-ILC (L = 0.1): task plane",
        "x (m)",
        "y (m)",
        &[
            reference_plane(pilc),
            plane(pilc, 0, 0, "trial 1"),
            plane(pilc, 1, 1, "trial 2"),
            plane(pilc, 15, 2, "trial 16"),
        ],
        plots::SeriesLabelPosition::UpperLeft,
    )?;

    let over_time =
        |run: &ScenarioRun, k: usize, column: &str, label: &str, color: usize, dashed: bool| {
            let rows = run.trial_rows(k);
            let t0 = run.recording.time[rows.start];
            let c = run.column(column);
            let points = rows.map(|n| (run.recording.time[n] - t0, c[n])).collect();
            if dashed {
                Series::dashed(label, points, PALETTE[color])
            } else {
                Series::line(label, points, PALETTE[color])
            }
        };
    for (figure, k, free, constrained, gain) in [
        (3, 1, "scenario2_pilc_L0.8", "scenario3_peak_L0.8", "0.8"),
        (4, 12, "scenario2_pilc_L0.1", "scenario3_peak_L0.1", "0.1"),
    ] {
        let (a, b) = (run_named(runs, free), run_named(runs, constrained));
        let limit = b.column("controller.constraint")[b.trial_rows(k).start];
        let rows = b.trial_rows(k);
        let duration = b.recording.time[rows.end - 1] - b.recording.time[rows.start];
        plots::line_chart(
            &out.join(FIGURES[figure].0),
            &format!("PD output, trial {}, L = {gain}", k + 1),
            "time in trial (s)",
            "PD output",
            &[
                over_time(
                    a,
                    k,
                    "controller.pdOutput",
                    "unconstrained P-ILC: PD output",
                    1,
                    false,
                ),
                over_time(
                    b,
                    k,
                    "controller.pdOutput",
                    "constrained: PD output before SAT",
                    0,
                    false,
                ),
                over_time(
                    b,
                    k,
                    "controller.stimulation",
                    "constrained: stimulation after SAT",
                    2,
                    false,
                ),
                Series::dashed(
                    format!("constraint V = {limit:.4}"),
                    vec![(0.0, limit), (duration, limit)],
                    plots::RGBColor(0, 0, 0),
                ),
            ],
            plots::SeriesLabelPosition::LowerRight,
        )?;
    }

    let mut velocity = Vec::new();
    // the unconstrained L = 0.8 run grows twentyfold and would flatten the rest: it is
    // in summary.json; the unconstrained L = 0.1 run shows the growth the constraint stops
    let names = [
        "scenario3_peak_L0.1",
        "scenario3_peak_L0.8",
        "scenario3_paper_L0.1",
        "scenario2_pilc_L0.1",
    ];
    for (i, name) in names.iter().enumerate() {
        let s = find(summary, name);
        velocity.push(Series::line(
            *name,
            s.trials
                .iter()
                .map(|t| (t.trial as f64, t.peak_velocity))
                .collect(),
            PALETTE[i],
        ));
    }
    if let Some(limit) = find(summary, "scenario3_peak_L0.1").velocity_limit {
        velocity.push(Series::dashed(
            "identified limit r_max",
            vec![(1.0, limit), (TRIALS as f64, limit)],
            plots::RGBColor(0, 0, 0),
        ));
        velocity.push(Series::dashed(
            "r_max + 2 %",
            vec![(1.0, 1.02 * limit), (TRIALS as f64, 1.02 * limit)],
            plots::RGBColor(128, 128, 128),
        ));
    }
    plots::line_chart(
        &out.join(FIGURES[5].0),
        "Peak velocity per trial",
        "trial",
        "peak |velocity| (m/s)",
        &velocity,
        plots::SeriesLabelPosition::UpperLeft,
    )?;

    let constrained = run_named(runs, "scenario3_peak_L0.1");
    plots::line_chart(
        &out.join(FIGURES[6].0),
        "PD + P-ILC + constraint (L = 0.1): task plane",
        "x (m)",
        "y (m)",
        &[
            reference_plane(constrained),
            plane(constrained, 0, 0, "trial 1"),
            plane(constrained, 15, 2, "trial 16"),
        ],
        plots::SeriesLabelPosition::UpperLeft,
    )?;
    Ok(())
}
