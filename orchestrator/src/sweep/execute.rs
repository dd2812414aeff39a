//! Running the configurations in parallel: each a full multi-trial run observed by
//! the per-trial metrics only, reduced to one row.

use super::spec::Sweep;
use super::store::{
    FINGERPRINT_FILE, done, fingerprint, header, status_column, valid_row, write_sorted,
};
use cosim::master::RunEnd;
use cosim::metrics;
use cosim::simulation::RunOptions;
use cosim::{Error, write_atomically};
use rayon::prelude::*;
use std::io::Write;
use std::path::PathBuf;
use std::sync::Mutex;

/// Metrics of one configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    pub index: usize,
    pub values: Vec<f64>,
    pub outcome: Result<ConfigurationMetrics, String>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct ConfigurationMetrics {
    pub rmse_first: f64,
    pub rmse_last: f64,
    pub best_rmse: f64,
    pub best_trial: usize,
    pub growth_ratio: f64,
    pub peak_velocity_ratio: f64,
    pub final_velocity_ratio: f64,
    pub monotonic: bool,
    /// the first trial (1-based) whose RMSE is at or below the sweep's target; None when
    /// none is (or no target is given)
    pub trials_to_target: Option<usize>,
    /// the largest |stimulation| over the run, when the sweep names the signal
    pub peak_stimulation: Option<f64>,
    /// the RMSE of every complete trial
    pub rmse_per_trial: Vec<f64>,
}

pub(crate) fn number(v: f64) -> String {
    format!("{v:?}")
}

impl Row {
    /// The row as sweep.csv holds it: `trials` per-trial RMSE columns (empty beyond the
    /// trials the run completed), `target` whether the sweep gives a target RMSE.
    pub fn to_csv(&self, trials: usize, target: bool) -> String {
        let mut fields = vec![self.index.to_string()];
        fields.extend(self.values.iter().map(|v| number(*v)));
        match &self.outcome {
            Ok(m) => {
                fields.push("ok".into());
                fields.extend([m.rmse_first, m.rmse_last, m.best_rmse].map(number));
                fields.push(m.best_trial.to_string());
                fields.extend(
                    [
                        m.growth_ratio,
                        m.peak_velocity_ratio,
                        m.final_velocity_ratio,
                    ]
                    .map(number),
                );
                fields.push(m.monotonic.to_string());
                fields.push(match (target, m.trials_to_target) {
                    (false, _) => String::new(),
                    (true, Some(k)) => k.to_string(),
                    (true, None) => "never".into(),
                });
                fields.push(m.peak_stimulation.map(number).unwrap_or_default());
                fields.extend((0..trials).map(|k| {
                    m.rmse_per_trial
                        .get(k)
                        .map(|v| number(*v))
                        .unwrap_or_default()
                }));
                fields.push(String::new());
            }
            Err(message) => {
                fields.push("failed".into());
                fields.extend(std::iter::repeat_n(String::new(), 10 + trials));
                // one row per line (resumption reads whole lines): line breaks become
                // spaces; quotes and commas are kept, quoted as CSV says
                fields.push(message.replace(['\n', '\r'], " "));
            }
        }
        let mut out = csv::WriterBuilder::new()
            .quote_style(csv::QuoteStyle::Necessary)
            .from_writer(Vec::new());
        // writing into a Vec cannot fail
        let _ = out.write_record(&fields);
        let bytes = out.into_inner().unwrap_or_default();
        String::from_utf8_lossy(&bytes).trim_end().to_string()
    }
}

/// Initialise configuration `index` and run it. A configuration the FMUs refuse at
/// initialisation is an error for the whole sweep, naming it and its values; a run that
/// fails is a row with its message.
pub fn evaluate(sweep: &Sweep, index: usize) -> Result<Row, Error> {
    let values = sweep.design.values(index);
    let options = RunOptions {
        overrides: sweep.overrides(&values),
        ..Default::default()
    };
    let slaves = sweep.loaded.initialise(&options).map_err(|e| {
        let assignment: Vec<String> = sweep
            .varied
            .iter()
            .zip(&values)
            .map(|(v, x)| format!("{} = {}", v.label, fmi_boundary::model::short_number(*x)))
            .collect();
        Error::Input(format!(
            "{}: configuration {index} ({}) is refused: {e}",
            sweep.file.display(),
            assignment.join(", ")
        ))
    })?;
    let outcome = run_metrics(sweep, slaves, &options);
    Ok(Row {
        index,
        values,
        outcome,
    })
}

pub(crate) fn run_metrics(
    sweep: &Sweep,
    slaves: Vec<cosim::simulation::FmuSlave>,
    options: &RunOptions,
) -> Result<ConfigurationMetrics, String> {
    let spec = sweep
        .loaded
        .system
        .spec
        .metrics
        .as_ref()
        .expect("checked at load");
    // only the metrics' signals are read, and no series is kept
    let evaluation = &sweep.evaluation;
    let signals = metrics::TrialSignals {
        trial: spec.trial.get_ref().trim().to_string(),
        reference: spec.reference.get_ref().trim().to_string(),
        output: evaluation
            .output
            .clone()
            .unwrap_or_else(|| spec.output.get_ref().trim().to_string()),
        velocity: evaluation.velocity.clone().or_else(|| {
            spec.velocity
                .as_ref()
                .map(|v| v.get_ref().trim().to_string())
        }),
        last_value: evaluation.velocity_limit.clone().or_else(|| {
            spec.velocity_limit
                .as_ref()
                .map(|v| v.get_ref().trim().to_string())
        }),
        rest: spec.rest.as_ref().map(|v| v.get_ref().trim().to_string()),
        // a sweep's runs say nothing per trial
        at_trial_end: Vec::new(),
    };
    let mut options = options.clone();
    options.record_only = Some(
        [&signals.trial, &signals.reference, &signals.output]
            .into_iter()
            .chain(signals.velocity.iter())
            .chain(signals.last_value.iter())
            .chain(signals.rest.iter())
            .chain(evaluation.stimulation.iter())
            .cloned()
            .collect(),
    );
    // the stimulation's peak per trial, by a second observer whose "velocity" it is
    let mut stimulation_observer = evaluation.stimulation.as_ref().map(|s| {
        metrics::TrialObserver::new(metrics::TrialSignals {
            velocity: Some(s.clone()),
            last_value: None,
            ..signals.clone()
        })
    });
    let mut observer = metrics::TrialObserver::new(signals);
    let result = match &mut stimulation_observer {
        Some(second) => {
            sweep
                .loaded
                .run_initialised(slaves, &options, &mut [&mut observer, second])
        }
        None => sweep
            .loaded
            .run_initialised(slaves, &options, &mut [&mut observer]),
    }
    .map_err(|e| e.to_string())?;
    if let RunEnd::Failed { time, message } = &result.end {
        return Err(format!("t = {time}: {message}"));
    }
    let has_velocity = observer.signals.velocity.is_some();
    let (trials, peaks, last_value) = observer.finish()?;
    if trials.is_empty() {
        return Err("no complete trial".into());
    }
    let rmse: Vec<f64> = trials.iter().map(|t| t.rmse).collect();
    let (best_trial, best_rmse) =
        rmse.iter().enumerate().fold(
            (0, f64::INFINITY),
            |b, (i, v)| if *v < b.1 { (i, *v) } else { b },
        );
    let last = *rmse.last().expect("non-empty");
    // peak velocity over the limit: the identified limit when the controller reports
    // one, else the peak velocity of the first trial (PD alone, as the controller
    // would identify it)
    let (peak_velocity_ratio, final_velocity_ratio) = if has_velocity {
        let identified = last_value.filter(|x| *x > 0.0);
        let reference = identified.unwrap_or(peaks[0]);
        // the trials from [evaluate] velocity_from_trial on (every trial by default)
        let from = (evaluation.velocity_from_trial.max(1) as usize - 1).min(peaks.len() - 1);
        (
            peaks[from..].iter().fold(0.0f64, |m, p| m.max(*p)) / reference,
            peaks[peaks.len() - 1] / reference,
        )
    } else {
        (f64::NAN, f64::NAN)
    };
    Ok(ConfigurationMetrics {
        rmse_first: rmse[0],
        rmse_last: last,
        best_rmse,
        best_trial: best_trial + 1,
        growth_ratio: last / best_rmse,
        peak_velocity_ratio,
        final_velocity_ratio,
        monotonic: rmse.windows(2).all(|w| w[1] <= w[0] * (1.0 + 1e-9)),
        trials_to_target: evaluation
            .target_rmse
            .and_then(|target| rmse.iter().position(|r| *r <= target))
            .map(|k| k + 1),
        peak_stimulation: match stimulation_observer {
            Some(second) => {
                let (_, stimulation_peaks, _) = second.finish()?;
                Some(stimulation_peaks.iter().fold(0.0f64, |m, p| m.max(*p)))
            }
            None => None,
        },
        rmse_per_trial: rmse.clone(),
    })
}

/// `--shard I/N`
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl std::str::FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Shard, String> {
        let (i, n) = s
            .split_once('/')
            .ok_or_else(|| format!("--shard {s}: expected I/N, for example 0/4"))?;
        let (index, count): (usize, usize) = (
            i.trim()
                .parse()
                .map_err(|_| format!("--shard {s}: I is not a number"))?,
            n.trim()
                .parse()
                .map_err(|_| format!("--shard {s}: N is not a number"))?,
        );
        if count == 0 || index >= count {
            return Err(format!("--shard {s}: expected 0 <= I < N"));
        }
        Ok(Shard { index, count })
    }
}

pub struct SweepOptions {
    pub out: PathBuf,
    pub threads: Option<usize>,
    pub shard: Option<Shard>,
    pub progress: bool,
}

pub struct SweepOutcome {
    /// peak resident memory of this process (VmHWM), in bytes, where known
    pub peak_memory: Option<u64>,
    pub configurations: usize,
    pub ran: usize,
    pub skipped: usize,
    pub failed: usize,
    pub seconds: f64,
    pub csv: PathBuf,
}

/// What a sweep that ends before its first row must take back: the fingerprint it wrote
/// and the folder it made (if empty then), on every way out but success.
struct Undo {
    folder: Option<PathBuf>,
    fingerprint: Option<PathBuf>,
}

impl Undo {
    fn disarm(&mut self) {
        self.folder = None;
        self.fingerprint = None;
    }
}

impl Drop for Undo {
    fn drop(&mut self) {
        if let Some(print) = &self.fingerprint {
            let _ = std::fs::remove_file(print);
        }
        if let Some(folder) = &self.folder {
            // remove_dir removes only an empty folder
            let _ = std::fs::remove_dir(folder);
        }
    }
}

pub fn run(sweep: &Sweep, options: &SweepOptions) -> Result<SweepOutcome, Error> {
    let started = std::time::Instant::now();
    // one sweep at a time in a folder (its shards go to folders of their own)
    let _lock = cosim::output::FolderLock::take(&options.out)?;
    let created_folder = !options.out.exists();
    std::fs::create_dir_all(&options.out)
        .map_err(|e| Error::Input(format!("{}: {e}", options.out.display())))?;
    // a sweep refused before it wrote a row leaves the folder as it was
    let mut undo = Undo {
        folder: created_folder.then(|| options.out.clone()),
        fingerprint: None,
    };
    let header = header(sweep);
    // rows already in the folder count only if this very sweep wrote them
    let print = fingerprint(sweep)?;
    let print_path = options.out.join(FINGERPRINT_FILE);
    let has_rows = ["sweep.csv", "sweep.partial.csv"]
        .iter()
        .any(|f| options.out.join(f).exists());
    match std::fs::read_to_string(&print_path) {
        Ok(existing) if existing != print => {
            return Err(Error::Input(format!(
                "{}: the results there were written by a different sweep (another sweep file, system or FMU: {} against {}); use another --out folder",
                options.out.display(),
                existing.lines().next().unwrap_or(""),
                print.lines().next().unwrap_or("")
            )));
        }
        Ok(_) => {}
        Err(_) if has_rows => {
            return Err(Error::Input(format!(
                "{}: holds sweep results without a {FINGERPRINT_FILE}: cannot tell which sweep wrote them; use another --out folder",
                options.out.display()
            )));
        }
        Err(_) => {
            write_atomically(&print_path, print.as_bytes())?;
            undo.fingerprint = Some(print_path.clone());
        }
    }
    let partial_path = options.out.join("sweep.partial.csv");
    if partial_path.exists() {
        // keep the whole rows of a killed run, drop a torn last line, before appending
        let text = std::fs::read_to_string(&partial_path)
            .map_err(|e| Error::Input(format!("{}: {e}", partial_path.display())))?;
        let fields = header.split(',').count();
        let status_at = status_column(&header).unwrap_or(0);
        let mut kept = String::new();
        for (i, line) in text.split_inclusive('\n').enumerate() {
            let whole = line.ends_with('\n');
            if (i == 0 && whole && line.trim_end() == header)
                || (i > 0 && whole && valid_row(line.trim_end(), fields, status_at))
            {
                kept.push_str(line);
            }
        }
        if !kept.starts_with(&header) {
            kept = format!("{header}\n{kept}");
        }
        write_atomically(&partial_path, kept.as_bytes())?;
    }
    let total = sweep.design.count();
    let mut rows = done(&options.out, &header, total as u64)?;
    let mine: Vec<usize> = (0..total)
        .filter(|i| options.shard.is_none_or(|s| i % s.count == s.index))
        .collect();
    let todo: Vec<usize> = mine
        .iter()
        .copied()
        .filter(|i| !rows.contains_key(i))
        .collect();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(options.threads.unwrap_or(0))
        .build()
        .map_err(|e| Error::Input(format!("--threads: {e}")))?;
    let fresh = !partial_path.exists();
    let mut partial = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&partial_path)
        .map_err(|e| Error::Input(format!("{}: {e}", partial_path.display())))?;
    if fresh {
        partial
            .write_all(format!("{header}\n").as_bytes())
            .map_err(|e| Error::Input(e.to_string()))?;
    }
    // a configuration refused at initialisation refuses the whole sweep: what this run
    // appended is cut off again (a fresh partial file removed), so nothing of it is kept
    let kept_length = partial
        .metadata()
        .map_err(|e| Error::Input(format!("{}: {e}", partial_path.display())))?
        .len();
    let partial = Mutex::new(partial);
    let bar = if options.progress {
        let bar = indicatif::ProgressBar::new(todo.len() as u64);
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "[{bar:40}] {pos}/{len} configurations, {per_sec}, eta {eta}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        bar
    } else {
        indicatif::ProgressBar::hidden()
    };
    let results: Result<Vec<(usize, String, bool)>, Error> = pool.install(|| {
        todo.par_iter()
            .map(|index| {
                let row = evaluate(sweep, *index)?;
                let line = row.to_csv(
                    sweep.evaluation.trials,
                    sweep.evaluation.target_rmse.is_some(),
                );
                // one write per row, newline included: a kill leaves whole rows or a
                // torn last one, which the next run drops
                if let Ok(mut f) = partial.lock() {
                    let _ = f.write_all(format!("{line}\n").as_bytes());
                }
                bar.inc(1);
                Ok((*index, line, row.outcome.is_err()))
            })
            .collect()
    });
    bar.finish_and_clear();
    let results = match results {
        Ok(results) => results,
        Err(refusal) => {
            let file = partial
                .into_inner()
                .map_err(|_| Error::Input("the partial file's lock".into()))?;
            if fresh {
                drop(file);
                let _ = std::fs::remove_file(&partial_path);
            } else {
                file.set_len(kept_length)
                    .map_err(|e| Error::Input(format!("{}: {e}", partial_path.display())))?;
            }
            return Err(refusal);
        }
    };
    undo.disarm();
    let failed = results.iter().filter(|(_, _, f)| *f).count();
    for (index, line, _) in results {
        rows.insert(index, line);
    }
    let csv = write_sorted(&options.out, &header, &rows)?;
    let _ = std::fs::remove_file(&partial_path);
    Ok(SweepOutcome {
        peak_memory: peak_memory(),
        configurations: mine.len(),
        ran: todo.len(),
        skipped: mine.len() - todo.len(),
        failed,
        seconds: started.elapsed().as_secs_f64(),
        csv,
    })
}

/// The process's peak resident set (VmHWM in /proc/self/status).
pub fn peak_memory() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}
