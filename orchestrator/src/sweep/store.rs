//! The results on disk: the fingerprint of the sweep, rows streamed and resumed, the
//! sorted sweep.csv, and the merge of shards.

use super::spec::Sweep;
use cosim::{Error, write_atomically};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

/// The columns of the metrics each row of sweep.csv gives after its parameters, before
/// the per-trial RMSE columns `rmse_trial_1` ... and the `message` that ends it.
pub const METRICS_HEADER: [&str; 11] = [
    "status",
    "rmse_first",
    "rmse_last",
    "best_rmse",
    "best_trial",
    "growth_ratio",
    "peak_velocity_ratio",
    "final_velocity_ratio",
    "monotonic",
    "trials_to_target",
    "peak_stimulation",
];

pub fn header(sweep: &Sweep) -> String {
    let mut h = vec!["index".to_string()];
    h.extend(sweep.varied.iter().map(|v| v.label.clone()));
    h.extend(METRICS_HEADER.iter().map(|s| s.to_string()));
    h.extend((1..=sweep.evaluation.trials).map(|k| format!("rmse_trial_{k}")));
    h.push("message".into());
    h.join(",")
}

/// The position of `status` in a header: after the index and the varied parameters.
pub(crate) fn status_column(header: &str) -> Option<usize> {
    header.split(',').position(|name| name == "status")
}

/// The file in an output folder that says which sweep wrote it.
pub const FINGERPRINT_FILE: &str = "sweep.fingerprint";

/// What identifies a sweep's results: a hash of the sweep file, the system file and
/// every FMU archive, and the number of configurations. Two runs with the same
/// fingerprint compute the same rows; rows of another fingerprint are never mixed in.
pub fn fingerprint(sweep: &Sweep) -> Result<String, Error> {
    use fmi_boundary::model::{FNV_OFFSET, fnv1a};
    let mut hash = FNV_OFFSET;
    // each file followed by a separator byte, so that moving bytes between files
    // changes the hash
    let mut feed = |bytes: &[u8]| hash = fnv1a(fnv1a(hash, bytes), &[0xff]);
    let read =
        |p: &Path| std::fs::read(p).map_err(|e| Error::Input(format!("{}: {e}", p.display())));
    feed(&read(&sweep.file)?);
    feed(&read(&sweep.loaded.system.file)?);
    for i in 0..sweep.loaded.system.spec.fmu.len() {
        feed(&read(&sweep.loaded.system.fmu_path(i))?);
    }
    Ok(format!(
        "fingerprint {hash:016x}\nconfigurations {}\n",
        sweep.design.count()
    ))
}

/// The fields of one CSV line (the csv crate's reading of it), or None when it is not
/// one whole record.
pub(crate) fn fields_of(line: &str) -> Option<Vec<String>> {
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .from_reader(line.as_bytes());
    let mut records = reader.records();
    let record = records.next()?.ok()?;
    if records.next().is_some() {
        return None;
    }
    Some(record.iter().map(str::to_string).collect())
}

/// A stored row is whole: its index, one field per varied parameter and metric, a known
/// status, and (for failures) a message. A line two writes ran together into, or the
/// start of one a kill cut short, is not.
pub(crate) fn valid_row(line: &str, header_fields: usize, status_at: usize) -> bool {
    let Some(fields) = fields_of(line) else {
        return false;
    };
    if fields.len() != header_fields || status_at == 0 || status_at >= header_fields {
        return false;
    }
    let status = fields[status_at].as_str();
    let message = &fields[header_fields - 1];
    fields[0].parse::<usize>().is_ok()
        && fields[1..status_at]
            .iter()
            .all(|f| f.parse::<f64>().is_ok())
        && match status {
            "ok" => message.is_empty(),
            "failed" => !message.is_empty(),
            _ => false,
        }
}

/// Indices already written in `dir` (sweep.csv and the streamed partial file).
/// The rows already written into `dir` by this sweep of `total` configurations; a row
/// whose index is beyond them is refused (no run of this sweep writes one).
pub(crate) fn done(dir: &Path, header: &str, total: u64) -> Result<BTreeMap<usize, String>, Error> {
    let mut rows = BTreeMap::new();
    for name in ["sweep.csv", "sweep.partial.csv"] {
        let path = dir.join(name);
        let Ok(text) = std::fs::read_to_string(&path) else {
            continue;
        };
        let mut lines = text.split_inclusive('\n');
        match lines.next() {
            Some(first) if first.trim_end() == header => {}
            Some(_) => {
                return Err(Error::Input(format!(
                    "{}: written by a different sweep (its header differs); use another --out folder",
                    path.display()
                )));
            }
            None => continue,
        }
        let fields = header.split(',').count();
        let status_at = status_column(header).unwrap_or(0);
        for (number, line) in lines.enumerate() {
            // only complete, whole lines count: a run killed mid-write leaves a partial one
            if !line.ends_with('\n') || !valid_row(line.trim_end(), fields, status_at) {
                continue;
            }
            if let Some(index) = line.split(',').next().and_then(|i| i.parse::<usize>().ok()) {
                if index as u64 >= total {
                    return Err(Error::Input(format!(
                        "{}, line {}: configuration {index} is beyond the sweep's {total}; the folder was not written by this sweep alone",
                        path.display(),
                        number + 2
                    )));
                }
                // the index is the first field, never quoted
                rows.insert(index, line.trim_end().to_string());
            }
        }
    }
    Ok(rows)
}

pub(crate) fn write_sorted(
    dir: &Path,
    header: &str,
    rows: &BTreeMap<usize, String>,
) -> Result<PathBuf, Error> {
    let path = dir.join("sweep.csv");
    let partial = dir.join("sweep.csv.tmp");
    let io = |e: std::io::Error| Error::Input(format!("{}: {e}", path.display()));
    {
        let mut out = std::io::BufWriter::new(std::fs::File::create(&partial).map_err(io)?);
        writeln!(out, "{header}").map_err(io)?;
        for line in rows.values() {
            writeln!(out, "{line}").map_err(io)?;
        }
        out.flush().map_err(io)?;
    }
    std::fs::rename(&partial, &path).map_err(io)?;
    Ok(path)
}

/// `fes-ilc sweep merge DIR...`: join shard folders into `out`/sweep.csv.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<(PathBuf, usize), Error> {
    let mut header: Option<String> = None;
    let mut rows = BTreeMap::new();
    let mut print: Option<(String, &PathBuf)> = None;
    let mut from: BTreeMap<usize, &PathBuf> = BTreeMap::new();
    for dir in dirs {
        let print_path = dir.join(FINGERPRINT_FILE);
        let this = std::fs::read_to_string(&print_path).map_err(|e| {
            Error::Input(format!(
                "{}: {e}: not a sweep output folder (each shard folder holds one)",
                print_path.display()
            ))
        })?;
        match &print {
            None => print = Some((this, dir)),
            Some((first, first_dir)) if *first != this => {
                return Err(Error::Input(format!(
                    "{} and {}: shards of different sweeps (their {FINGERPRINT_FILE} differ)",
                    first_dir.display(),
                    dir.display()
                )));
            }
            _ => {}
        }
        let path = dir.join("sweep.csv");
        let text = std::fs::read_to_string(&path)
            .map_err(|e| Error::Input(format!("{}: {e}", path.display())))?;
        let first = text.lines().next().unwrap_or("").to_string();
        match &header {
            None => header = Some(first.clone()),
            Some(h) if *h != first => {
                return Err(Error::Input(format!(
                    "{}: its header differs from the first shard's: not the same sweep",
                    path.display()
                )));
            }
            _ => {}
        }
        let h = header.clone().unwrap_or_default();
        for (index, line) in done(dir, &h, u64::MAX)? {
            // indices are checked against the count below
            if let Some(other) = from.insert(index, dir) {
                return Err(Error::Input(format!(
                    "configuration {index} is in both {} and {}: shards must not overlap",
                    other.display(),
                    dir.display()
                )));
            }
            rows.insert(index, line);
        }
    }
    let header = header.ok_or_else(|| Error::Input("sweep merge: no folder given".into()))?;
    let (print, _) = print.ok_or_else(|| Error::Input("sweep merge: no folder given".into()))?;
    let total: usize = print
        .lines()
        .find_map(|l| l.strip_prefix("configurations "))
        .and_then(|n| n.trim().parse().ok())
        .ok_or_else(|| Error::Input(format!("{FINGERPRINT_FILE}: no configuration count")))?;
    let missing: Vec<usize> = (0..total).filter(|i| !rows.contains_key(i)).collect();
    if !missing.is_empty() {
        return Err(Error::Input(format!(
            "sweep merge: {} of the {total} configurations are in none of the folders (the first: {}): a shard is missing or incomplete",
            missing.len(),
            missing
                .iter()
                .take(5)
                .map(|i| i.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        )));
    }
    if let Some(extra) = rows.keys().find(|i| **i >= total) {
        return Err(Error::Input(format!(
            "sweep merge: configuration {extra} is beyond the sweep's {total}"
        )));
    }
    std::fs::create_dir_all(out).map_err(|e| Error::Input(format!("{}: {e}", out.display())))?;
    write_atomically(&out.join(FINGERPRINT_FILE), print.as_bytes())?;
    let n = rows.len();
    Ok((write_sorted(out, &header, &rows)?, n))
}

/// Read sweep.csv back: (header, rows of fields).
pub(crate) fn read_rows(path: &Path) -> Result<(Vec<String>, Vec<Vec<String>>), Error> {
    let failed = |e: &dyn std::fmt::Display| Error::Input(format!("{}: {e}", path.display()));
    let mut reader = csv::ReaderBuilder::new()
        .flexible(true)
        .from_path(path)
        .map_err(|e| failed(&e))?;
    let header: Vec<String> = reader
        .headers()
        .map_err(|e| failed(&e))?
        .iter()
        .map(str::to_string)
        .collect();
    let mut rows = Vec::new();
    for record in reader.records() {
        rows.push(
            record
                .map_err(|e| failed(&e))?
                .iter()
                .map(str::to_string)
                .collect(),
        );
    }
    Ok((header, rows))
}
