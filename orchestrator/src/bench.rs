//! `fes-ilc bench`: the cost of a co-simulation step, measured in one run against
//! its floor (the model code in process) and against an fmpy master.

use crate::Error;
use crate::paper::{self, PaperOptions};
use crate::simulation::{LoadedSystem, RunOptions};
use crate::system::{System, Value};
use fes_controller::FesController;
use fes_plant::FesPlant;
use fmi_boundary::model::{Events, Model};
use serde::Serialize;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Debug, Clone)]
pub struct BenchOptions {
    pub system: PathBuf,
    pub python: PathBuf,
    pub fmpy_master: PathBuf,
    pub repeats: usize,
    pub trials: usize,
    pub gain: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct BenchReport {
    pub machine: String,
    pub steps_per_run: u64,
    /// medians, seconds per co-simulation step
    pub floor_step: f64,
    pub orchestrator_step: f64,
    pub fmpy_step: Option<f64>,
    pub paper_wall: f64,
    pub paper_stepping: f64,
    pub orchestrator_over_floor: f64,
    pub fmpy_over_orchestrator: Option<f64>,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// The plant and controller models stepped in process, Gauss-Seidel order, no FFI.
/// Returns the number of steps and the final trial's squared-error sum (kept so the
/// work is not optimised away).
pub fn floor_run(trials: usize, gain: f64) -> (u64, f64) {
    let mut controller = FesController::default();
    controller.parameters.mode = 1;
    controller.parameters.learning_gain = gain;
    let mut plant = FesPlant::default();
    plant
        .exit_initialization(0.0, None)
        .expect("default plant parameters are valid");
    controller
        .exit_initialization(0.0, None)
        .expect("default controller parameters are valid");
    let h = controller.parameters.communication_step;
    let steps = (trials * controller.runtime.samples) as u64;
    let mut events = Events::default();
    let mut sum = 0.0;
    for n in 0..steps {
        let t = n as f64 * h;
        controller.position = plant.position();
        controller.velocity = plant.velocity();
        controller.refresh();
        let o = controller.cached.outputs;
        plant.stimulation = o.stimulation;
        plant.reset = controller.runtime.is_reset_step();
        sum += (o.reference - plant.position()).powi(2);
        let _ = controller.do_step(t, h, &mut events);
        let _ = plant.do_step(t, h, &mut events);
    }
    (steps, std::hint::black_box(sum))
}

fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    format!(
        "{cpu}, {cores} cores, {} {}",
        std::env::consts::OS,
        std::env::consts::ARCH
    )
}

pub fn run(options: &BenchOptions) -> Result<BenchReport, Error> {
    // 1. and 2., interleaved sample by sample so that drift in the machine's speed
    // affects both alike: the floor (many runs per sample, the timer is coarse
    // against 3216 steps) and the orchestrator through the C API with every signal
    // of the paper system recorded
    let system = System::load(&options.system)?;
    let loaded = LoadedSystem::load(system, crate::archive::DEFAULT_MAX_UNPACKED_BYTES)?;
    let run_options = RunOptions {
        overrides: vec![
            ("controller".into(), "mode".into(), Value::Integer(1)),
            ("controller".into(), "L".into(), Value::Real(options.gain)),
        ],
        ..Default::default()
    };
    let per_sample = 50;
    let mut floor = Vec::new();
    let mut orchestrator = Vec::new();
    let mut steps_per_run = 0;
    for _ in 0..options.repeats {
        let started = Instant::now();
        for _ in 0..per_sample {
            steps_per_run = floor_run(options.trials, options.gain).0;
        }
        floor.push(started.elapsed().as_secs_f64() / (per_sample as f64 * steps_per_run as f64));
        let result = loaded.run(&run_options, |_| {})?;
        orchestrator.push(result.stepping_seconds / result.steps as f64);
    }
    // 3. an fmpy master on the same FMUs, same order
    let plant = loaded.system.fmu_path(0);
    let controller = loaded.system.fmu_path(1);
    let mut fmpy = Vec::new();
    if options.python.exists() {
        for _ in 0..3 {
            let output = std::process::Command::new(&options.python)
                .arg(&options.fmpy_master)
                .args([plant.as_os_str(), controller.as_os_str()])
                .args([
                    "--mode",
                    "1",
                    "--L",
                    &options.gain.to_string(),
                    "--trials",
                    &options.trials.to_string(),
                ])
                .output()
                .map_err(|e| Error::Input(format!("{}: {e}", options.python.display())))?;
            if !output.status.success() {
                return Err(Error::Simulation(format!(
                    "the fmpy master failed: {}",
                    String::from_utf8_lossy(&output.stderr)
                )));
            }
            let text = String::from_utf8_lossy(&output.stdout);
            let per_step = text
                .split_whitespace()
                .skip_while(|w| *w != "per_step_us")
                .nth(1)
                .and_then(|v| v.parse::<f64>().ok())
                .ok_or_else(|| {
                    Error::Simulation(format!("unexpected fmpy master output: {text}"))
                })?;
            fmpy.push(per_step * 1e-6);
        }
    } else {
        log::warn!(
            "{} not found: the fmpy master is skipped (run scripts/setup-python)",
            options.python.display()
        );
    }
    // 4. fes-ilc paper as a whole
    let out = tempfile::tempdir().map_err(|e| Error::Input(e.to_string()))?;
    let mut wall = Vec::new();
    let mut stepping = Vec::new();
    for _ in 0..3 {
        let started = Instant::now();
        let outcome = paper::run(&PaperOptions {
            system: options.system.clone(),
            out: out.path().to_path_buf(),
            step: 0.05,
            ordering: crate::master::Ordering::GaussSeidel,
            tables: None,
            feedthrough: paper::Feedthrough::Direct,
            progress: false,
            logging_on: false,
            max_unpacked_bytes: crate::archive::DEFAULT_MAX_UNPACKED_BYTES,
        })?;
        wall.push(started.elapsed().as_secs_f64());
        stepping.push(outcome.stepping_seconds);
    }
    let floor_step = median(floor);
    let orchestrator_step = median(orchestrator);
    let fmpy_step = (!fmpy.is_empty()).then(|| median(fmpy));
    Ok(BenchReport {
        machine: machine(),
        steps_per_run,
        floor_step,
        orchestrator_step,
        fmpy_step,
        paper_wall: median(wall),
        paper_stepping: median(stepping),
        orchestrator_over_floor: orchestrator_step / floor_step,
        fmpy_over_orchestrator: fmpy_step.map(|f| f / orchestrator_step),
    })
}

pub fn describe(r: &BenchReport) -> String {
    let us = |s: f64| format!("{:.3} µs", s * 1e6);
    let mut t = format!(
        "machine: {}\nsteps per run: {} (16 trials of 201 steps, P-ILC L = 0.1, h = 0.05 s)\n\n",
        r.machine, r.steps_per_run
    );
    t.push_str(&format!(
        "1. floor, models in process, per step:          {}\n",
        us(r.floor_step)
    ));
    t.push_str(&format!(
        "2. fes-ilc through the FMI C API, per step:     {}\n",
        us(r.orchestrator_step)
    ));
    match r.fmpy_step {
        Some(f) => t.push_str(&format!(
            "3. fmpy FMU2Slave master, per step:            {}\n",
            us(f)
        )),
        None => t.push_str("3. fmpy FMU2Slave master:                     not run\n"),
    }
    t.push_str(&format!(
        "4. fes-ilc paper: {:.1} ms wall, {:.1} ms stepping FMUs\n\n",
        r.paper_wall * 1e3,
        r.paper_stepping * 1e3
    ));
    t.push_str(&format!(
        "ratio 2/1 (target <= 5):   {:.2}\n",
        r.orchestrator_over_floor
    ));
    if let Some(x) = r.fmpy_over_orchestrator {
        t.push_str(&format!("ratio 3/2 (target >= 50):  {x:.1}\n"));
    }
    t
}
