//! fes-ilc: the command line.
#![forbid(unsafe_code)]

// stdout may be a closed pipe (`fes-ilc paper | head`): what is printed is a courtesy,
// never a reason for a finished command to panic
macro_rules! println {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($t)*);
    }};
}
macro_rules! print {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = write!(std::io::stdout(), $($t)*);
    }};
}

use clap::{Args, Parser, Subcommand};
use cosim::master::Ordering;
use cosim::output::ResultsFolder;
use cosim::simulate::{self, SimulateOptions};
use cosim::simulation::{LoadedSystem, RunOptions};
use cosim::system::System;
use cosim::{Error, info};
use orchestrator::paper::{self, PaperOptions};
use std::io::IsTerminal;
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "fes-ilc",
    version,
    about = "An FMI 2.0 and FMI 3.0 co-simulation master for the FES + ILC rehabilitation scheme"
)]
struct Cli {
    #[command(flatten)]
    verbosity: Verbosity,
    /// Refuse FMU archives whose unpacked size exceeds this many bytes
    #[arg(long, global = true, default_value_t = cosim::archive::DEFAULT_MAX_UNPACKED_BYTES)]
    max_unpacked_bytes: u64,
    #[command(subcommand)]
    command: Command,
}

#[derive(Args)]
struct Verbosity {
    /// More log output (-v info, -vv debug); FMU log categories are switched on with -vv
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    verbose: u8,
    /// Only errors
    #[arg(short, long, global = true)]
    quiet: bool,
}

#[derive(Subcommand)]
enum Command {
    /// Run the paper's three scenarios (16 trials each) and write tables, CSV, figures and a report
    #[command(
        after_help = "Example:\n  fes-ilc paper --out results/paper\n  fes-ilc paper --step 0.01 --out results/paper-h0.01"
    )]
    Paper {
        /// Output folder
        #[arg(long, default_value = "results/paper")]
        out: PathBuf,
        /// Communication step (s); must divide the 10 s trial
        #[arg(long, default_value_t = 0.05)]
        step: f64,
        /// The system description to run (default: orchestrator/systems/paper.toml of
        /// this checkout, found from the working folder or from the fes-ilc binary)
        #[arg(long)]
        system: Option<PathBuf>,
        /// Take every input from the previous step's outputs (as libcosim does)
        #[arg(long)]
        jacobi: bool,
        /// The paper's tables as JSON, in the layout of orchestrator/data/paper-tables.json (default: that file, compiled in)
        #[arg(long)]
        tables: Option<PathBuf>,
        /// When the controller computes the stimulation: direct (the paper's loop, needs
        /// dependency ordering), predicted or delayed (both ordering-independent)
        #[arg(long, value_enum, default_value = "direct")]
        feedthrough: paper::Feedthrough,
    },
    /// Run any system description; write its recorded signals (and per-trial metrics)
    #[command(
        after_help = "Example:\n  fes-ilc run orchestrator/systems/paper.toml --out results/run"
    )]
    Run {
        /// The system description: this program's TOML (see orchestrator/systems/paper.toml
        /// and the format in cosim/src/system.rs), an .ssp, an .ssd or a folder holding
        /// SystemStructure.ssd
        system: PathBuf,
        /// Output folder: signals.csv (time and the recorded signals) and, with [metrics],
        /// trials.json; written whole when the run succeeds (a failed run's record goes
        /// to OUT.failed)
        #[arg(long, default_value = "results/run")]
        out: PathBuf,
        /// Override the communication step (s); an FMU with a step parameter of its own
        /// (FesController's communicationStep) must be given the same value in the system
        #[arg(long)]
        step: Option<f64>,
        /// Take every input from the previous step's outputs (Jacobi, as libcosim does)
        /// instead of the dependency order (Gauss-Seidel)
        #[arg(long)]
        jacobi: bool,
        /// fmu.variable=value: a parameter of any FMU of the system for this run
        /// (repeatable; an array whole as "fmu.gains=1 0.5 -2"); structural parameters
        /// are refused (set them in the system file)
        #[arg(long = "set")]
        set: Vec<String>,
        #[command(flatten)]
        real_time: RealTimeArgs,
    },
    /// Simulate one FMU alone, as fmpy's simulate_fmu does
    #[command(
        after_help = "Example:\n  fes-ilc simulate target/fmu/FesPlant.fmu --stop 10 --step 0.05 --set K_B2=4.0 --input stimulation.csv --out plant.csv"
    )]
    Simulate {
        /// The FMU (.fmu) to simulate
        fmu: PathBuf,
        /// Start time (s; default: the FMU's default experiment, else 0)
        #[arg(long)]
        start: Option<f64>,
        /// Stop time (s; default: the FMU's default experiment, else start + 1)
        #[arg(long)]
        stop: Option<f64>,
        /// Communication step (s; default: the FMU's default experiment, else 1/500 of the run)
        #[arg(long)]
        step: Option<f64>,
        /// name=value, a parameter or start value (repeatable)
        #[arg(long = "set")]
        set: Vec<String>,
        /// CSV with a header `time,<input>,...` and one row per time (non-decreasing):
        /// Real inputs are interpolated linearly, others held
        #[arg(long)]
        input: Option<PathBuf>,
        /// Comma-separated variables to record (default: all outputs)
        #[arg(long, value_delimiter = ',')]
        output: Option<Vec<String>>,
        /// Output CSV (default: <model>_out.csv)
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Measure the cost of a step: models in process, fes-ilc through the C API, an fmpy master
    #[command(
        after_help = "Example:\n  fes-ilc bench --python .venv/bin/python --out results/bench"
    )]
    Bench {
        #[arg(long, default_value = "orchestrator/systems/paper.toml")]
        system: PathBuf,
        /// Python with fmpy, for the fmpy master
        #[arg(long, default_value = ".venv/bin/python")]
        python: PathBuf,
        /// The fmpy master script timed against fes-ilc (the same loop, in Python)
        #[arg(long, default_value = "tests/python/fmpy_master.py")]
        fmpy_master: PathBuf,
        /// Samples per measurement (the median is reported)
        #[arg(long, default_value_t = 7)]
        repeats: usize,
        /// The sweep timed on 1 and on 2 threads (item 8)
        #[arg(long, default_value = "orchestrator/sweeps/scale_1000.toml")]
        sweep: PathBuf,
        /// Pairs of sweep runs, 1 thread and 2 threads back to back; 0 leaves item 8 out
        #[arg(long, default_value_t = 5)]
        sweep_pairs: usize,
        /// Items 12 and 14's paced runs at h = 0.05 s last this many seconds (and a sixth of it
        /// at h = 0.001 s); 0 leaves the real-time items (10 to 14) out
        #[arg(long, default_value_t = 60.0)]
        real_time_seconds: f64,
        /// Run the real-time items (10 to 14) only
        #[arg(long)]
        real_time_only: bool,
        /// Write bench.json here
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Run a parameter sweep (grid or Monte-Carlo) of a system, in parallel; or merge shards
    #[command(
        args_conflicts_with_subcommands = true,
        after_help = "Examples:\n  fes-ilc sweep orchestrator/sweeps/gain_psi.toml --out results/sweep-gain-psi\n  \
                      fes-ilc sweep orchestrator/sweeps/gain_psi.toml --shard 0/4 --out results/shard0\n  \
                      fes-ilc sweep merge results/shard0 results/shard1 results/shard2 results/shard3 --out results/merged"
    )]
    Sweep {
        #[command(subcommand)]
        action: Option<SweepAction>,
        /// The sweep description (TOML; see orchestrator/sweeps/ and orchestrator/src/sweep/mod.rs)
        file: Option<PathBuf>,
        /// Output folder: sweep.csv, sweep.fingerprint, summary.txt and the figures; a
        /// second run into it resumes (skips what is done)
        #[arg(long, default_value = "results/sweep")]
        out: PathBuf,
        /// Worker threads (default: one per core)
        #[arg(long)]
        threads: Option<usize>,
        /// Run only every N-th configuration starting at I (0-based): I/N
        #[arg(long)]
        shard: Option<orchestrator::sweep::Shard>,
    },
    /// Show an FMU's variables, default experiment and capabilities
    #[command(after_help = "Example:\n  fes-ilc info target/fmu/FesController.fmu")]
    Info { fmu: PathBuf },
    /// Write the session's report (report.html: one self-contained page to open, print
    /// or attach to a record) from a run's results folder, also a stopped or killed
    /// run's (OUT.failed, OUT.unfinished)
    #[command(after_help = "Example:\n  fes-ilc report results/rig.failed")]
    Report { folder: PathBuf },
    /// Predict from the controller's nominal model whether a learning law converges: spectral radius, 2-norm, frequency map, trials
    #[command(
        after_help = "Examples:\n  fes-ilc convergence --gains 0.1,0.2,0.8,0.9 --out results/convergence\n  fes-ilc convergence --law gradient --gains 0.5,1,1.5\n  fes-ilc convergence --range 0.05:1:20"
    )]
    Convergence {
        /// The system whose controller (FesController) is analysed (default: the paper's)
        #[arg(long)]
        system: Option<PathBuf>,
        /// p-ilc (gains are L), norm-optimal (the controller's weights), gradient (gains are beta)
        #[arg(long, value_enum, default_value = "p-ilc")]
        law: LawArg,
        /// Comma-separated gains
        #[arg(long, value_delimiter = ',')]
        gains: Option<Vec<f64>>,
        /// FROM:TO:COUNT, evenly spaced gains
        #[arg(long)]
        range: Option<String>,
        /// Trials of the finite-horizon prediction
        #[arg(long, default_value_t = 16)]
        trials: usize,
        /// A patient's parameter file (patient.toml from fes-ilc identify): its
        /// [parameters] set the controller's nominal model before the analysis
        #[arg(long)]
        patient: Option<PathBuf>,
        /// Write convergence.json, convergence.md and convergence.svg here
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// How well one trial identifies a population of virtual patients, for each first-trial design (PD alone, PD + multisine): errors, interval coverage, prediction of an unseen trial, peak velocity, time
    #[command(
        after_help = "Example:\n  fes-ilc identification-study --patients 300 --hill-patients 100 --out docs/sweeps/patients"
    )]
    IdentificationStudy {
        /// Virtual patients of the linear population
        #[arg(long, default_value_t = 300)]
        patients: usize,
        /// Hill patients (a1, a2, a3 +-30 % on top), identified with the chosen design
        #[arg(long = "hill-patients", default_value_t = 100)]
        hill_patients: usize,
        /// The population's seed
        #[arg(long, default_value_t = 7)]
        seed: u64,
        /// Write identification.md and identification.json here
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Identify the patient's linear model (inertia, K_B2, wn, zeta) from one recorded trial: estimates, standard errors, 95 % intervals, the fit on unseen data, a whiteness test; writes patient.toml (a parameter file for the controller) and patient.json
    #[command(
        after_help = "Examples:\n  fes-ilc identify results/run/signals.csv --trial 1 --out results/patient\n  fes-ilc identify trial.csv --stimulation controller.stimulation --position plant.position\n\nRefused with exit status 2, naming why: a trial too short, a constant or saturated stimulation, non-finite samples, a reset inside the trial, a parameter the trial does not determine (its 95 % interval wider than its value)."
    )]
    Identify {
        /// A signals.csv (a run's record) with a time column, the stimulation and the measured position
        signals: PathBuf,
        /// The trial to fit (1-based; needed when the file holds several)
        #[arg(long)]
        trial: Option<usize>,
        /// The stimulation column (default: controller.stimulation, else stimulation)
        #[arg(long)]
        stimulation: Option<String>,
        /// The measured position column (default: plant.position, else position)
        #[arg(long)]
        position: Option<String>,
        /// The trial-index column (default: controller.trial, else trial)
        #[arg(long = "trial-column")]
        trial_column: Option<String>,
        /// Also predict this trial of the file (1-based) with the identified model
        #[arg(long = "predict-trial")]
        predict_trial: Option<usize>,
        /// The column the prediction is compared with (default: the position column;
        /// for a virtual patient plant.truePosition)
        #[arg(long)]
        truth: Option<String>,
        /// The random torque the fit assumes at least (N.m, standard deviation): one trial
        /// cannot tell a smaller one's drift from the parameters, so the intervals are
        /// honest only for patients with at least this much (0: the likelihood chooses)
        #[arg(long = "random-torque", default_value_t = fes_plant::identification::DEFAULT_RANDOM_TORQUE_FLOOR)]
        random_torque: f64,
        /// Its corner frequency (Hz): the floor is on the power below it
        #[arg(long = "random-torque-bandwidth", default_value_t = fes_plant::identification::DEFAULT_RANDOM_TORQUE_FLOOR_BANDWIDTH)]
        random_torque_bandwidth: f64,
        /// The muscle model fitted: linear (eq 5.8, from W_PD; the stimulation column) or
        /// whole (eq 5, also a2 and a3 of the recruitment curve, a1 held; from the pulse
        /// width the muscle received, the stimulation column of a Hill run)
        #[arg(long, value_enum, default_value = "linear")]
        muscle: orchestrator::identify::Muscle,
        /// Write patient.toml and patient.json here
        #[arg(long, default_value = "results/patient")]
        out: PathBuf,
    },
    /// A therapy session with a tiring muscle: the session system with PD alone and with PD + P-ILC, per-trial RMSE, peak stimulation and fitness
    #[command(
        after_help = "Example:\n  fes-ilc session --out results/session\n  fes-ilc session --system orchestrator/systems/session-fatigue.toml --gain 0.2"
    )]
    Session {
        /// The session system (default: orchestrator/systems/session-fatigue.toml of this checkout)
        #[arg(long)]
        system: Option<PathBuf>,
        /// Write session.md, session.csv, session.json and the figures here
        #[arg(long, default_value = "results/session")]
        out: PathBuf,
        /// The P-ILC gain L of the learning run
        #[arg(long, default_value_t = 0.1)]
        gain: f64,
        /// Take every input from the previous step's outputs (as libcosim does)
        #[arg(long)]
        jacobi: bool,
        #[command(flatten)]
        real_time: RealTimeArgs,
    },
    /// Systems in SSP 1.0, the format other co-simulation tools read (fes-ilc run reads .ssp too)
    #[command(
        after_help = "Example:\n  fes-ilc ssp export orchestrator/systems/paper.toml --set controller.feedthrough=1 --out results/paper.ssp\n  fes-ilc run results/paper.ssp --out results/run-ssp"
    )]
    Ssp {
        #[command(subcommand)]
        action: SspAction,
    },
}

/// Pacing to the wall clock (`run` and `session`).
#[derive(Args, Clone, Debug)]
struct RealTimeArgs {
    /// Pace the communication points to the wall clock: point k no earlier than
    /// start + k h / F; writes timing.csv (each point's deadline, lateness and compute
    /// time) and timing.json (p50, p99, p99.9 and max, overruns, the achieved factor)
    #[arg(long)]
    real_time: bool,
    /// F: simulated seconds per wall-clock second
    #[arg(long, default_value_t = 1.0, requires = "real_time")]
    real_time_factor: f64,
    /// What a point whose compute ends after the next point's deadline does: continue
    /// (counted), or stop the run as a fault does (the system's safe_inputs set, every
    /// FMU terminated, exit status 1 naming the point)
    #[arg(long, value_enum, default_value = "continue", requires = "real_time")]
    on_overrun: OverrunArg,
    /// Lock the memory and take the real-time scheduler (SCHED_FIFO 80) where the
    /// process may; where it may not, it says so once and goes on
    #[arg(long, requires = "real_time")]
    real_time_priority: bool,
    /// Serve the run's live page (the movement, the stimulation, the velocity against
    /// its limit, each trial's RMSE, the timing; a stop button) at ADDRESS:PORT,
    /// loopback unless --monitor-remote; its address with the run's token is printed
    #[arg(long, value_name = "ADDRESS:PORT", num_args = 0..=1, default_missing_value = orchestrator::monitor::DEFAULT_ADDRESS, requires = "real_time")]
    monitor: Option<String>,
    /// Let --monitor serve an address other than loopback (a tablet beside the rig):
    /// anyone on that network with the address and its token can watch and stop
    #[arg(long, requires = "monitor")]
    monitor_remote: bool,
}

#[derive(Clone, Copy, Debug, clap::ValueEnum)]
enum OverrunArg {
    Continue,
    Stop,
}

impl RealTimeArgs {
    fn options(&self) -> Option<orchestrator::run::RealTime> {
        self.real_time.then(|| orchestrator::run::RealTime {
            pacing: cosim::realtime::PacingOptions {
                factor: self.real_time_factor,
                on_overrun: match self.on_overrun {
                    OverrunArg::Continue => cosim::realtime::OnOverrun::Continue,
                    OverrunArg::Stop => cosim::realtime::OnOverrun::Stop,
                },
                ..Default::default()
            },
            priority: self.real_time_priority,
            monitor: self
                .monitor
                .clone()
                .map(|address| orchestrator::monitor::MonitorRequest {
                    address,
                    allow_remote: self.monitor_remote,
                }),
        })
    }
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum LawArg {
    PIlc,
    NormOptimal,
    Gradient,
}

#[derive(Subcommand)]
enum SspAction {
    /// Write a system (TOML or SSP) as an .ssp: SystemStructure.ssd, the FMUs and one parameter set per component
    Export {
        system: PathBuf,
        /// The .ssp to write
        #[arg(long)]
        out: PathBuf,
        /// Override the communication step (s); an FMU with a step parameter of its own
        /// (FesController's communicationStep) must be given the same value with --set
        #[arg(long)]
        step: Option<f64>,
        /// fmu.variable=value, a parameter to set in the exported parameter set (repeatable)
        #[arg(long = "set")]
        set: Vec<String>,
    },
}

#[derive(Subcommand)]
enum SweepAction {
    /// Join shard folders into the file a single run would have written
    Merge {
        /// The shard folders (each written by `fes-ilc sweep --shard I/N`)
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Output folder for the merged sweep.csv (none of the shard folders)
        #[arg(long, default_value = "results/sweep")]
        out: PathBuf,
        /// The sweep description, to draw its figures
        #[arg(long)]
        sweep: Option<PathBuf>,
    },
}

/// The paper's system description of this checkout: relative to the working folder if
/// it is the checkout, else relative to the binary (target/<profile>/fes-ilc).
fn default_paper_system() -> PathBuf {
    let relative = PathBuf::from("orchestrator/systems/paper.toml");
    if relative.exists() {
        return relative;
    }
    std::env::current_exe()
        .ok()
        .and_then(|exe| {
            exe.parent()?
                .parent()?
                .parent()
                .map(|root| root.join(&relative))
        })
        .filter(|p| p.exists())
        .unwrap_or(relative)
}

fn ordering(jacobi: bool) -> Ordering {
    if jacobi {
        Ordering::Jacobi
    } else {
        Ordering::GaussSeidel
    }
}

fn run(cli: Cli) -> Result<(), Error> {
    let logging_on = cli.verbosity.verbose >= 2;
    match cli.command {
        Command::Paper {
            out,
            step,
            system,
            jacobi,
            tables,
            feedthrough,
        } => {
            if !(step.is_finite() && step > 0.0) {
                return Err(Error::Input(format!(
                    "--step must be a positive number of seconds, got {step}"
                )));
            }
            // the tables compare RMSEs at the paper's instants, t = 0, 0.05, ..., 10 s:
            // a coarser step has no sample at most of them (and at 10 s, one a trial)
            let per_sampling = paper::PAPER_SAMPLING / step;
            if (per_sampling - per_sampling.round()).abs() > 1e-9 || per_sampling.round() < 1.0 {
                return Err(Error::Input(format!(
                    "--step {step}: the step must divide the paper's sampling interval of {} s (0.05, 0.025, 0.01, ...), so that the RMSE is taken at the paper's instants",
                    paper::PAPER_SAMPLING
                )));
            }
            let options = PaperOptions {
                system: system.unwrap_or_else(default_paper_system),
                out: out.clone(),
                step,
                ordering: ordering(jacobi),
                tables,
                feedthrough,
                progress: std::io::stderr().is_terminal() && !cli.verbosity.quiet,
                logging_on,
                max_unpacked_bytes: cli.max_unpacked_bytes,
            };
            let started = std::time::Instant::now();
            let outcome = paper::run(&options)?;
            if !cli.verbosity.quiet {
                println!("{}", outcome.tables);
                println!("Scenario 3:\n{}", paper::scenario3_checks(&outcome.summary));
                println!(
                    "Wrote {} ({:.2} s)",
                    out.display(),
                    started.elapsed().as_secs_f64()
                );
            }
            Ok(())
        }
        Command::Run {
            system,
            out,
            step,
            jacobi,
            set,
            real_time,
        } => orchestrator::run::run(&orchestrator::run::RunCommand {
            system,
            out,
            step,
            set,
            ordering: ordering(jacobi),
            logging_on,
            max_unpacked_bytes: cli.max_unpacked_bytes,
            real_time: real_time.options(),
        }),
        Command::Simulate {
            fmu,
            start,
            stop,
            step,
            set,
            input,
            output,
            out,
        } => simulate::simulate(&SimulateOptions {
            fmu,
            start,
            stop,
            step,
            set,
            input,
            output,
            out,
            logging_on,
            max_unpacked_bytes: cli.max_unpacked_bytes,
        })
        .map(|_| ()),
        Command::Bench {
            system,
            python,
            fmpy_master,
            repeats,
            sweep,
            sweep_pairs,
            real_time_seconds,
            real_time_only,
            out,
        } => {
            // refused before the benchmark runs, not after
            let folder = out
                .as_ref()
                .map(|out| ResultsFolder::begin(out, "bench", cosim::output::NO_INPUTS))
                .transpose()?;
            if !(real_time_seconds.is_finite() && real_time_seconds >= 0.0) {
                return Err(Error::Input(format!(
                    "--real-time-seconds: expected a finite number >= 0, got {real_time_seconds}"
                )));
            }
            let real_time = (real_time_seconds > 0.0 || real_time_only)
                .then(|| orchestrator::bench_real_time::run(&system, real_time_seconds.max(6.0)))
                .transpose()?;
            let report = if real_time_only {
                None
            } else {
                Some(orchestrator::bench::run(
                    &orchestrator::bench::BenchOptions {
                        system,
                        python,
                        fmpy_master,
                        repeats: repeats.max(1),
                        trials: 16,
                        gain: 0.1,
                        sweep: (sweep_pairs > 0).then_some(sweep),
                        sweep_pairs,
                    },
                )?)
            };
            if let Some(report) = &report {
                println!("{}", orchestrator::bench::describe(report));
            }
            if let Some(r) = &real_time {
                println!("{}", orchestrator::bench_real_time::describe(r));
            }
            if let Some(folder) = folder {
                let json = serde_json::to_string_pretty(&serde_json::json!({
                    "bench": report,
                    "real_time": real_time,
                }))
                .map_err(|e| Error::Input(e.to_string()))?;
                orchestrator::write_atomically(&folder.path().join("bench.json"), json.as_bytes())?;
                folder.commit()?;
            }
            Ok(())
        }
        Command::Sweep {
            action: Some(SweepAction::Merge { dirs, out, sweep }),
            ..
        } => {
            // the merged folder is written whole; it is none of the shard folders
            let folder = ResultsFolder::begin(&out, "sweep merge", &dirs)?;
            let sweep = sweep
                .map(|file| orchestrator::sweep::Sweep::load(&file, cli.max_unpacked_bytes))
                .transpose()?;
            let (csv, n) = orchestrator::sweep::merge(&dirs, folder.path())?;
            let figures = match &sweep {
                Some(sweep) => orchestrator::sweep::figures(
                    sweep,
                    &csv,
                    folder.path(),
                    &folder.target().join("sweep.csv"),
                )?,
                None => String::new(),
            };
            let out = folder.commit()?;
            println!(
                "merged {n} configurations into {}",
                out.join("sweep.csv").display()
            );
            print!("{figures}");
            Ok(())
        }
        Command::Sweep {
            action: None,
            file,
            out,
            threads,
            shard,
        } => {
            let file = file.ok_or_else(|| {
                Error::Input("sweep: give a sweep file (or: sweep merge DIR...)".into())
            })?;
            if let Some(n) = threads {
                if n == 0 || n > cosim::limits::MAX_THREADS {
                    return Err(Error::Input(format!(
                        "--threads {n}: give 1 to {} worker threads",
                        cosim::limits::MAX_THREADS
                    )));
                }
            }
            let sweep = orchestrator::sweep::Sweep::load(&file, cli.max_unpacked_bytes)?;
            let outcome = orchestrator::sweep::run(
                &sweep,
                &orchestrator::sweep::SweepOptions {
                    out: out.clone(),
                    threads,
                    shard,
                    progress: std::io::stderr().is_terminal() && !cli.verbosity.quiet,
                },
            )?;
            let figures = match shard {
                None => orchestrator::sweep::figures(&sweep, &outcome.csv, &out, &outcome.csv)?,
                Some(_) => String::new(),
            };
            if !cli.verbosity.quiet {
                println!(
                    "{} configurations: {} run ({} failed), {} already done, in {:.2} s{}",
                    outcome.configurations,
                    outcome.ran,
                    outcome.failed,
                    outcome.skipped,
                    outcome.seconds,
                    outcome.peak_memory.map_or(String::new(), |m| format!(
                        ", peak memory {:.1} MB",
                        m as f64 / 1e6
                    ))
                );
                print!("{figures}");
            }
            Ok(())
        }
        Command::Ssp {
            action:
                SspAction::Export {
                    system,
                    out,
                    step,
                    set,
                },
        } => {
            let system = System::load_any(&system, cli.max_unpacked_bytes)?;
            let loaded = LoadedSystem::load(system, cli.max_unpacked_bytes)?;
            let mut overrides = Vec::new();
            for s in &set {
                overrides.extend(loaded.parse_overrides(s)?);
            }
            let options = RunOptions {
                step,
                overrides,
                ..Default::default()
            };
            let exported = cosim::ssp::export(&loaded, &options, &out)?;
            if !cli.verbosity.quiet {
                println!(
                    "Wrote {}: {} components, {} connections, {} parameters, step {} s, stop time {} s",
                    out.display(),
                    exported.components,
                    exported.connections,
                    exported.parameters,
                    exported.step,
                    exported.stop_time
                );
            }
            Ok(())
        }
        Command::Session {
            system,
            out,
            gain,
            jacobi,
            real_time,
        } => {
            let system = system
                .unwrap_or_else(|| default_paper_system().with_file_name("session-fatigue.toml"));
            let session = orchestrator::session::run(&orchestrator::session::SessionOptions {
                system,
                out: out.clone(),
                gain,
                ordering: ordering(jacobi),
                max_unpacked_bytes: cli.max_unpacked_bytes,
                real_time: real_time.options(),
            })?;
            print!("{}", orchestrator::session::report(&session));
            println!("wrote {}", out.display());
            Ok(())
        }
        Command::Convergence {
            system,
            law,
            gains,
            range,
            trials,
            patient,
            out,
        } => {
            let system = system.unwrap_or_else(default_paper_system);
            let loaded = LoadedSystem::load(
                System::load_any(&system, cli.max_unpacked_bytes)?,
                cli.max_unpacked_bytes,
            )?;
            let patient_parameters = match &patient {
                Some(file) => orchestrator::identify::read_parameters(file)?,
                None => Vec::new(),
            };
            let controller =
                orchestrator::convergence::controller_of(&loaded, &patient_parameters)?;
            let mut inputs = loaded.input_files();
            inputs.extend(patient.iter().cloned());
            let folder = out
                .as_ref()
                .map(|out| ResultsFolder::begin(out, "convergence", &inputs))
                .transpose()?;
            let gains = match (gains, range) {
                (Some(g), None) => g,
                (None, Some(r)) => {
                    let parts: Vec<&str> = r.split(':').collect();
                    let bad = || Error::Input(format!("--range {r}: expected FROM:TO:COUNT"));
                    if parts.len() != 3 {
                        return Err(bad());
                    }
                    let (a, b): (f64, f64) = (
                        parts[0].parse().map_err(|_| bad())?,
                        parts[1].parse().map_err(|_| bad())?,
                    );
                    let n: usize = parts[2].parse().map_err(|_| bad())?;
                    if !(a.is_finite() && b.is_finite()) || n < 1 || n > 10_000 {
                        return Err(bad());
                    }
                    (0..n)
                        .map(|i| {
                            if n == 1 {
                                a
                            } else {
                                a + (b - a) * i as f64 / (n - 1) as f64
                            }
                        })
                        .collect()
                }
                (None, None) => vec![0.1, 0.2, 0.8, 0.9],
                (Some(_), Some(_)) => {
                    return Err(Error::Input("give --gains or --range, not both".into()));
                }
            };
            if gains.iter().any(|g| !(g.is_finite() && *g >= 0.0)) {
                return Err(Error::Input(format!(
                    "gains must be finite and >= 0, got {gains:?}"
                )));
            }
            if !(1..=1000).contains(&trials) {
                return Err(Error::Input(format!(
                    "--trials must be 1 to 1000, got {trials}"
                )));
            }
            let law = match law {
                LawArg::PIlc => fes_controller::lifted::Law::Proportional,
                LawArg::NormOptimal => fes_controller::lifted::Law::NormOptimal,
                LawArg::Gradient => fes_controller::lifted::Law::Gradient,
            };
            let mut analysis =
                orchestrator::convergence::analyse(&controller, law, &gains, trials)?;
            analysis.update_seconds = Some(orchestrator::convergence::update_cost(&controller)?);
            // an identified patient with its intervals: the worst case over them
            if let Some(file) = &patient {
                if let Some((low, high)) = orchestrator::identify::read_intervals(file)? {
                    analysis.robust = Some(orchestrator::convergence::robust(
                        &controller,
                        low,
                        high,
                        &[1.0, 0.75, 0.5, 0.25, 0.1],
                    )?);
                }
            }
            let text = orchestrator::convergence::table(&analysis);
            if !cli.verbosity.quiet {
                println!("{text}");
            }
            if let Some(folder) = folder {
                let json = serde_json::to_string_pretty(&analysis)
                    .map_err(|e| Error::Input(e.to_string()))?;
                let staging = folder.path();
                orchestrator::write_atomically(&staging.join("convergence.json"), json.as_bytes())?;
                orchestrator::write_atomically(&staging.join("convergence.md"), text.as_bytes())?;
                if law == fes_controller::lifted::Law::Proportional {
                    orchestrator::convergence::plot(&analysis, &staging.join("convergence.svg"))?;
                }
                folder.commit()?;
            }
            Ok(())
        }
        Command::IdentificationStudy {
            patients,
            hill_patients,
            seed,
            out,
        } => {
            if !(1..=100_000).contains(&patients) || hill_patients > 100_000 {
                return Err(Error::Input(format!(
                    "--patients must be 1 to 100000 and --hill-patients at most 100000, got {patients} and {hill_patients}"
                )));
            }
            let summaries = orchestrator::identification_study::run(patients, hill_patients, seed)?;
            let text = orchestrator::identification_study::table(&summaries);
            if !cli.verbosity.quiet {
                println!("{text}");
            }
            if let Some(out) = out {
                std::fs::create_dir_all(&out)
                    .map_err(|e| Error::Input(format!("{}: {e}", out.display())))?;
                let json = serde_json::to_string_pretty(&summaries)
                    .map_err(|e| Error::Input(e.to_string()))?;
                orchestrator::write_atomically(&out.join("identification.json"), json.as_bytes())?;
                orchestrator::write_atomically(&out.join("identification.md"), text.as_bytes())?;
            }
            Ok(())
        }
        Command::Identify {
            signals,
            trial,
            stimulation,
            position,
            trial_column,
            predict_trial,
            truth,
            random_torque,
            random_torque_bandwidth,
            muscle,
            out,
        } => {
            let columns = orchestrator::identify::Columns {
                stimulation,
                position,
                trial: trial_column,
            };
            let (_, _, text) = orchestrator::identify::run(
                &signals,
                &columns,
                trial,
                predict_trial,
                truth.as_deref(),
                orchestrator::identify::RandomTorqueFloor {
                    torque: random_torque,
                    bandwidth: random_torque_bandwidth,
                },
                muscle,
                &out,
            )?;
            if !cli.verbosity.quiet {
                println!("{text}");
                println!("wrote {}", out.join("patient.toml").display());
            }
            Ok(())
        }
        Command::Report { folder } => {
            let path = orchestrator::report::write(&folder)?;
            if !cli.verbosity.quiet {
                println!("wrote {}", path.display());
            }
            Ok(())
        }
        Command::Info { fmu } => {
            print!("{}", info::info(&fmu, cli.max_unpacked_bytes)?);
            Ok(())
        }
    }
}

/// What a signal (SIGINT, SIGTERM, SIGHUP; Ctrl-C and Ctrl-Break on Windows) does:
/// the command's one stop ([`orchestrator::stopping`]), which the live page's button
/// and the terminal's stop key ask for too; the process exits 128 + the signal's number.
fn on_signal(signal: i32) {
    orchestrator::stopping::request(cosim::master::StopReason::Signal(signal));
}

#[cfg(unix)]
fn catch_signals() {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
    match signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP]) {
        Ok(mut signals) => {
            std::thread::spawn(move || {
                for signal in signals.forever() {
                    on_signal(signal);
                }
            });
        }
        Err(e) => log::warn!("could not catch SIGINT, SIGTERM and SIGHUP: {e}"),
    }
}

#[cfg(not(unix))]
fn catch_signals() {
    // Ctrl-C, Ctrl-Break and the console's close, all as SIGINT (2)
    let _ = ctrlc::set_handler(|| on_signal(2));
}

fn main() {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            std::process::exit(code);
        }
    };
    let verbosity = if cli.verbosity.quiet {
        -1
    } else {
        cli.verbosity.verbose as i32
    };
    orchestrator::logging::init(verbosity);
    catch_signals();
    let stale = cosim::archive::remove_stale_folders();
    if stale > 0 {
        log::info!("removed {stale} temporary FMU folders left by processes that no longer run");
    }
    // these commands stop their run on a signal and keep its record (see on_signal)
    let _armed = matches!(
        cli.command,
        Command::Run { .. } | Command::Session { .. } | Command::Simulate { .. }
    )
    .then(cosim::master::stop::arm);
    let code = match run(cli) {
        Ok(()) => 0,
        Err(e) => {
            cosim::say(&format!("error: {e}"));
            e.exit_code()
        }
    };
    orchestrator::terminal::restore();
    // the FMUs are freed and every output is written: the loaded FMU libraries' own
    // teardown at exit is not run (see the function)
    cosim::archive::exit_without_library_teardown(code);
}
