//! `fes-ilc bench`: the cost of a co-simulation step, measured in one run against
//! its floor (the model code in process) and against an fmpy master.

use crate::Error;
use crate::paper::{self, PaperOptions};
use cosim::simulation::{LoadedSystem, RunOptions};
use cosim::system::{System, Value};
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
    /// the sweep timed on 1 and on 2 threads (item 8); not run when None
    pub sweep: Option<PathBuf>,
    /// pairs of sweep runs (1 thread, 2 threads)
    pub sweep_pairs: usize,
}

/// Item 8: a sweep run on 1 and on 2 threads, pair by pair.
#[derive(Debug, Clone, Serialize)]
pub struct SweepScaling {
    pub sweep: PathBuf,
    pub configurations: usize,
    /// medians, seconds per sweep
    pub one_thread: f64,
    pub two_threads: f64,
    /// median of the pairs' ratios (1 thread over 2 threads), and each pair's
    pub speedup: f64,
    pub pair_speedups: Vec<f64>,
    /// whether every run wrote the same sweep.csv, byte for byte
    pub identical_results: bool,
}

#[derive(Debug, Clone, Serialize)]
pub struct BenchReport {
    pub machine: String,
    pub steps_per_run: u64,
    /// medians, seconds per co-simulation step
    pub floor_step: f64,
    pub orchestrator_step: f64,
    pub fmpy_step: Option<f64>,
    /// ecos (ecospy) on the same FMUs, seconds per step
    pub ecos_step: Option<f64>,
    pub ecos_over_orchestrator: Option<f64>,
    pub paper_wall: f64,
    pub paper_stepping: f64,
    pub orchestrator_over_floor: f64,
    pub fmpy_over_orchestrator: Option<f64>,
    /// the plant model alone, seconds per step: constant h, a libcosim-like sequence
    /// of steps (differences of time points), and that sequence with the
    /// discretisation recomputed whenever the step changes in any bit (as before)
    pub plant_constant_step: f64,
    pub plant_libcosim_steps: f64,
    pub plant_libcosim_steps_recomputed: f64,
    /// distinct step values in the libcosim-like sequence
    pub libcosim_distinct_steps: usize,
    /// seconds to parse a modelDescription of 100,000 variables (target < 1 s)
    pub description_100k_parse: f64,
    /// seconds for one between-trial update of each model-based learning law, and for
    /// one co-simulated trial (item 2 x the samples of a trial), for comparison
    pub update_norm_optimal: f64,
    pub update_gradient: f64,
    pub update_constrained: f64,
    pub cosimulated_trial: f64,
    pub sweep_scaling: Option<SweepScaling>,
    /// item 9: loading a system of N instances of one FMU (TOML and SSP), N = 1,000 and
    /// 10,000, seconds (medians of 3)
    pub system_loading: Vec<SystemLoading>,
}

/// Item 9: the seconds to load (read, unpack, check and resolve) a system of
/// `components` instances of the plant FMU, as TOML and as an exported SSP.
#[derive(Debug, Clone, Serialize)]
pub struct SystemLoading {
    pub components: usize,
    pub toml: f64,
    pub ssp: f64,
}

/// Time loading systems of each size in `sizes`: `components` instances of `fmu`, no
/// connections, a TOML file and the SSP that `ssp export` makes of it.
pub fn system_loading(fmu: &std::path::Path, sizes: &[usize]) -> Result<Vec<SystemLoading>, Error> {
    let folder = tempfile::tempdir().map_err(|e| Error::Input(e.to_string()))?;
    let limit = cosim::archive::DEFAULT_MAX_UNPACKED_BYTES;
    // the systems are written elsewhere: the FMU by its absolute path
    let fmu = fmu.canonicalize().map_err(|e| cosim::io_error(fmu, &e))?;
    let mut out = Vec::new();
    for &n in sizes {
        let mut text =
            String::from("step = 0.05\nstop_time = 0.1\nconnections = []\nrecord = []\n");
        for i in 0..n {
            text.push_str(&format!(
                "[[fmu]]\nname = \"p{i}\"\npath = {:?}\nparameters = {{ K_B2 = 5.0 }}\n",
                fmu.display().to_string()
            ));
        }
        let toml = folder.path().join(format!("system{n}.toml"));
        std::fs::write(&toml, text).map_err(|e| Error::Input(e.to_string()))?;
        let ssp = folder.path().join(format!("system{n}.ssp"));
        let loaded = LoadedSystem::load(System::load(&toml)?, limit)?;
        cosim::ssp::export(&loaded, &RunOptions::default(), &ssp)?;
        drop(loaded);
        let time = |path: &std::path::Path| -> Result<f64, Error> {
            let mut samples = Vec::new();
            for _ in 0..3 {
                let started = Instant::now();
                let loaded = LoadedSystem::load(System::load_any(path, limit)?, limit)?;
                samples.push(started.elapsed().as_secs_f64());
                drop(loaded);
            }
            Ok(median(samples))
        };
        out.push(SystemLoading {
            components: n,
            toml: time(&toml)?,
            ssp: time(&ssp)?,
        });
    }
    Ok(out)
}

/// Time `sweep` on 1 and on 2 threads, `pairs` times each, the two runs of a pair back
/// to back (in turn which goes first), each into a fresh folder. A pair's ratio compares
/// two runs a second apart, so a slow spell of a shared machine weighs on both.
pub fn sweep_scaling(
    sweep_file: &std::path::Path,
    pairs: usize,
    max_unpacked_bytes: u64,
) -> Result<SweepScaling, Error> {
    let sweep = crate::sweep::Sweep::load(sweep_file, max_unpacked_bytes)?;
    let folder = tempfile::tempdir().map_err(|e| Error::Input(e.to_string()))?;
    let (mut one, mut two, mut ratios) = (Vec::new(), Vec::new(), Vec::new());
    let mut first_csv: Option<Vec<u8>> = None;
    let mut identical = true;
    let mut configurations = 0;
    let mut run = |threads: usize, k: usize| -> Result<f64, Error> {
        let out = folder.path().join(format!("pair{k}-threads{threads}"));
        let outcome = crate::sweep::run(
            &sweep,
            &crate::sweep::SweepOptions {
                out,
                threads: Some(threads),
                shard: None,
                progress: false,
            },
        )?;
        configurations = outcome.configurations;
        let csv = std::fs::read(&outcome.csv)
            .map_err(|e| Error::Input(format!("{}: {e}", outcome.csv.display())))?;
        match &first_csv {
            Some(first) => identical &= *first == csv,
            None => first_csv = Some(csv),
        }
        Ok(outcome.seconds)
    };
    for k in 0..pairs.max(1) {
        let (t1, t2) = if k % 2 == 0 {
            let t1 = run(1, k)?;
            (t1, run(2, k)?)
        } else {
            let t2 = run(2, k)?;
            (run(1, k)?, t2)
        };
        one.push(t1);
        two.push(t2);
        ratios.push(t1 / t2);
    }
    Ok(SweepScaling {
        sweep: sweep_file.to_path_buf(),
        configurations,
        one_thread: median(one),
        two_threads: median(two),
        speedup: median(ratios.clone()),
        pair_speedups: ratios,
        identical_results: identical,
    })
}

/// A modelDescription.xml with `count` Real variables, for the parser's benchmark.
pub fn large_description(count: usize) -> String {
    let mut text = String::from(
        "<fmiModelDescription fmiVersion=\"2.0\" guid=\"g\">\n<CoSimulation modelIdentifier=\"m\"/>\n<ModelVariables>\n",
    );
    for i in 0..count {
        text.push_str(&format!(
            "<ScalarVariable name=\"x{i}\" valueReference=\"{i}\" causality=\"output\"><Real/></ScalarVariable>\n"
        ));
    }
    text.push_str("</ModelVariables>\n<ModelStructure>\n<Outputs>\n");
    for i in 0..count {
        text.push_str(&format!("<Unknown index=\"{}\"/>\n", i + 1));
    }
    text.push_str("</Outputs>\n</ModelStructure>\n</fmiModelDescription>\n");
    text
}

/// The steps a master that keeps time as integer nanoseconds passes: t_k = k 50 ms as
/// a count, converted to seconds, and h_k = t_(k+1) - t_k in floating point (libcosim
/// passes 0.04999999999998 .. 0.05000000000001 this way).
pub fn libcosim_like_steps(count: usize) -> Vec<f64> {
    let seconds = |k: usize| (k as u64 * 50_000_000) as f64 * 1e-9;
    (0..count).map(|k| seconds(k + 1) - seconds(k)).collect()
}

/// The plant model stepped over `steps` under a held sinusoidal stimulation; with
/// `recompute_on_any_change` the discretisation is rebuilt whenever the step differs
/// from the previous one in any bit. Returns the final position (kept so the work is
/// not optimised away).
pub fn plant_run(steps: &[f64], recompute_on_any_change: bool) -> f64 {
    let mut plant = FesPlant::default();
    plant
        .exit_initialization(0.0, None)
        .expect("default plant parameters are valid");
    let mut events = Events::default();
    let mut own: Option<fes_plant::plant::DiscretePlant> = None;
    let mut state = [0.0; 4];
    for (k, h) in steps.iter().enumerate() {
        let w = (k as f64 * 0.01).sin();
        if recompute_on_any_change {
            if own.as_ref().is_none_or(|d| d.step != *h) {
                own =
                    fes_plant::plant::DiscretePlant::new(&plant.arm_robot, &plant.muscle, *h).ok();
            }
            if let Some(d) = own.as_ref() {
                state = d.next(&state, w);
            }
        } else {
            plant.stimulation = w;
            let _ = plant.do_step(0.0, *h, &mut events);
        }
    }
    std::hint::black_box(if recompute_on_any_change {
        state[2]
    } else {
        plant.position()
    })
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
/// Returns the number of steps, the final trial's squared-error sum (kept so the work
/// is not optimised away) and the seconds of the stepping alone: the models'
/// initialisation (their discretisation) is left out, as the C-API run leaves out
/// instantiation and initialisation.
pub fn floor_run(trials: usize, gain: f64) -> (u64, f64, f64) {
    let (controller, plant) = fes_controller::closed_loop::initialised(|c| {
        c.parameters.mode = 1;
        c.parameters.learning_gain = gain;
    })
    .expect("default parameters are valid");
    let steps = (trials * controller.runtime.samples) as u64;
    let mut sum = 0.0;
    let started = Instant::now();
    let _ = fes_controller::closed_loop::run(
        controller,
        plant,
        fes_controller::closed_loop::Ordering::GaussSeidel,
        trials,
        |p, _| sum += (p.reference - p.position).powi(2),
    );
    let seconds = started.elapsed().as_secs_f64();
    (steps, std::hint::black_box(sum), seconds)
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
    // affects both alike: the floor (50 runs a sample, each timed over its stepping
    // only) and the orchestrator through the C API with every signal of the paper
    // system recorded (timed over its stepping only), as many runs a sample as take
    // about as long as the floor's. The ratio is the median of the samples' ratios:
    // each compares two measurements taken within a few milliseconds of each other.
    let system = System::load(&options.system)?;
    let loaded = LoadedSystem::load(system, cosim::archive::DEFAULT_MAX_UNPACKED_BYTES)?;
    // item 9 loads systems of many instances of the plant
    let plant_fmu = loaded
        .system
        .fmu_named("plant")
        .map(|i| loaded.fmus[i].path.clone())
        .ok_or_else(|| Error::Input(format!("{}: no FMU named plant", options.system.display())))?;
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
    let mut paired = Vec::new();
    // a run of each, not counted, to warm up and to size the samples: the C-API runs
    // of a sample take about as long as its floor runs
    let (steps_per_run, _, floor_seconds) = floor_run(options.trials, options.gain);
    let warm = loaded.run(&run_options, |_| {})?;
    let runs_per_sample = ((per_sample as f64 * floor_seconds / warm.stepping_seconds).round()
        as usize)
        .clamp(1, 200);
    for _ in 0..options.repeats {
        let mut seconds = 0.0;
        for _ in 0..per_sample {
            seconds += floor_run(options.trials, options.gain).2;
        }
        let floor_step = seconds / (per_sample as f64 * steps_per_run as f64);
        let (mut stepping, mut steps) = (0.0, 0);
        for _ in 0..runs_per_sample {
            let result = loaded.run(&run_options, |_| {})?;
            stepping += result.stepping_seconds;
            steps += result.steps;
        }
        let orchestrator_step = stepping / steps as f64;
        floor.push(floor_step);
        orchestrator.push(orchestrator_step);
        paired.push(orchestrator_step / floor_step);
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
    // 3b. ecos (ecospy, pinned in the same environment) on the same FMUs
    let mut ecos = Vec::new();
    let external = options.fmpy_master.with_file_name("external_masters.py");
    if options.python.exists() && external.exists() {
        for _ in 0..3 {
            let output = std::process::Command::new(&options.python)
                .arg(&external)
                .arg("ecos-bench")
                .args([plant.as_os_str(), controller.as_os_str()])
                .arg(options.trials.to_string())
                .output()
                .map_err(|e| Error::Input(format!("{}: {e}", options.python.display())))?;
            if !output.status.success() {
                log::warn!(
                    "ecos is skipped: {}",
                    String::from_utf8_lossy(&output.stderr)
                        .lines()
                        .last()
                        .unwrap_or("")
                );
                break;
            }
            let text = String::from_utf8_lossy(&output.stdout);
            if let Some(v) = text
                .split_whitespace()
                .skip_while(|w| *w != "per_step_us")
                .nth(1)
                .and_then(|v| v.parse::<f64>().ok())
            {
                ecos.push(v * 1e-6);
            }
        }
    }
    // 5. the plant alone under a constant step and under a libcosim-like sequence
    let count = steps_per_run.max(1) as usize;
    let constant = vec![0.05; count];
    let jittered = libcosim_like_steps(count);
    let mut distinct = jittered.clone();
    distinct.sort_by(f64::total_cmp);
    distinct.dedup();
    let (mut plant_constant, mut plant_jittered, mut plant_recomputed) = (vec![], vec![], vec![]);
    let per_plant_sample = 20;
    for _ in 0..options.repeats {
        for (steps, recompute, out) in [
            (&constant, false, &mut plant_constant),
            (&jittered, false, &mut plant_jittered),
            (&jittered, true, &mut plant_recomputed),
        ] {
            let started = Instant::now();
            for _ in 0..per_plant_sample {
                plant_run(steps, recompute);
            }
            out.push(started.elapsed().as_secs_f64() / (per_plant_sample * count) as f64);
        }
    }
    // 6. the modelDescription parser on 100,000 variables
    let text = large_description(100_000);
    let mut parse = Vec::new();
    for _ in 0..3 {
        let started = Instant::now();
        cosim::description::parse(&text).map_err(|e| Error::Input(e.to_string()))?;
        parse.push(started.elapsed().as_secs_f64());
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
            ordering: cosim::master::Ordering::GaussSeidel,
            tables: None,
            feedthrough: paper::Feedthrough::Direct,
            progress: false,
            logging_on: false,
            max_unpacked_bytes: cosim::archive::DEFAULT_MAX_UNPACKED_BYTES,
        })?;
        wall.push(started.elapsed().as_secs_f64());
        stepping.push(outcome.stepping_seconds);
    }
    // 7. the model-based learning laws between trials
    let controller = crate::convergence::controller_of(&loaded, &[])?;
    let cost = crate::convergence::update_cost(&controller)?;
    let samples = controller.runtime.samples as f64;
    // 8. the sweep's speed-up from 1 to 2 threads
    let sweep_scaling = match &options.sweep {
        Some(file) => Some(sweep_scaling(
            file,
            options.sweep_pairs,
            cosim::archive::DEFAULT_MAX_UNPACKED_BYTES,
        )?),
        None => None,
    };
    let floor_step = median(floor);
    let orchestrator_step = median(orchestrator);
    let fmpy_step = (!fmpy.is_empty()).then(|| median(fmpy));
    let ecos_step = (!ecos.is_empty()).then(|| median(ecos));
    Ok(BenchReport {
        machine: machine(),
        steps_per_run,
        floor_step,
        orchestrator_step,
        fmpy_step,
        ecos_step,
        ecos_over_orchestrator: ecos_step.map(|e| e / orchestrator_step),
        paper_wall: median(wall),
        paper_stepping: median(stepping),
        orchestrator_over_floor: median(paired),
        fmpy_over_orchestrator: fmpy_step.map(|f| f / orchestrator_step),
        plant_constant_step: median(plant_constant),
        plant_libcosim_steps: median(plant_jittered),
        plant_libcosim_steps_recomputed: median(plant_recomputed),
        libcosim_distinct_steps: distinct.len(),
        description_100k_parse: median(parse),
        update_norm_optimal: cost.norm_optimal,
        update_gradient: cost.gradient,
        update_constrained: cost.constrained,
        cosimulated_trial: orchestrator_step * samples,
        sweep_scaling,
        system_loading: system_loading(&plant_fmu, &[1_000, 10_000])?,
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
    match r.ecos_step {
        Some(e) => t.push_str(&format!(
            "3b. ecos (ecospy), per step:                   {}\n",
            us(e)
        )),
        None => t.push_str("3b. ecos (ecospy):                            not run\n"),
    }
    t.push_str(&format!(
        "4. fes-ilc paper: {:.1} ms wall, {:.1} ms stepping FMUs\n\n",
        r.paper_wall * 1e3,
        r.paper_stepping * 1e3
    ));
    t.push_str(&format!(
        "ratio 2/1 (target <= 3):   {:.2}\n",
        r.orchestrator_over_floor
    ));
    if let Some(x) = r.fmpy_over_orchestrator {
        t.push_str(&format!("ratio 3/2 (target >= 50):  {x:.1}\n"));
    }
    if let Some(x) = r.ecos_over_orchestrator {
        t.push_str(&format!("ratio 3b/2 (target >= 5):  {x:.2}\n"));
    }
    t.push_str(&format!(
        "\n5. the plant model alone, per step: constant h {}; libcosim-like steps ({} distinct values) {}, ratio {:.2} \
         (target about 1); the same steps with the discretisation recomputed on any change {}, ratio {:.1}\n",
        us(r.plant_constant_step),
        r.libcosim_distinct_steps,
        us(r.plant_libcosim_steps),
        r.plant_libcosim_steps / r.plant_constant_step,
        us(r.plant_libcosim_steps_recomputed),
        r.plant_libcosim_steps_recomputed / r.plant_constant_step,
    ));
    t.push_str(&format!(
        "6. parsing a modelDescription of 100,000 variables (and 100,000 outputs): {:.3} s (target < 1 s)\n",
        r.description_100k_parse
    ));
    t.push_str(&format!(
        "7. between trials: norm-optimal update {}, gradient {}, constrained (active set, from cold) {:.3} ms; one co-simulated trial (2. x 201) {}: \
         ratios {:.3}, {:.3} and {:.0}\n",
        us(r.update_norm_optimal),
        us(r.update_gradient),
        r.update_constrained * 1e3,
        us(r.cosimulated_trial),
        r.update_norm_optimal / r.cosimulated_trial,
        r.update_gradient / r.cosimulated_trial,
        r.update_constrained / r.cosimulated_trial,
    ));
    if let Some(s) = &r.sweep_scaling {
        let pairs: Vec<String> = s.pair_speedups.iter().map(|x| format!("{x:.2}")).collect();
        t.push_str(&format!(
            "8. sweep of {} configurations ({}): 1 thread {:.2} s, 2 threads {:.2} s; speed-up {:.2} (target >= 1.8; median of {} back-to-back pairs: {}); results {}\n",
            s.configurations,
            s.sweep.display(),
            s.one_thread,
            s.two_threads,
            s.speedup,
            s.pair_speedups.len(),
            pairs.join(", "),
            if s.identical_results {
                "identical on 1 and 2 threads"
            } else {
                "DIFFER between runs"
            },
        ));
    }
    if let [small, large] = r.system_loading.as_slice() {
        let per = |l: &SystemLoading, x: f64| x / l.components as f64;
        t.push_str(&format!(
            "9. loading a system of {} and {} instances of the plant: TOML {:.3} s and {:.3} s, SSP {:.3} s and {:.3} s; \
             time per component, {} over {} (target about 1, linear): TOML {:.2}, SSP {:.2}\n",
            small.components,
            large.components,
            small.toml,
            large.toml,
            small.ssp,
            large.ssp,
            large.components,
            small.components,
            per(large, large.toml) / per(small, small.toml),
            per(large, large.ssp) / per(small, small.ssp),
        ));
    }
    t
}
