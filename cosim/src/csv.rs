//! CSV files, read and written with the `csv` crate: output goes to a temporary file
//! that is renamed, so nothing is half-written.

use cosim_base::error::Error;
use std::path::Path;

/// Write a header and columns of equal length; numbers in shortest round-trip form.
/// With `quote_header`, the names are quoted (as fmpy writes them).
pub fn write_columns(
    path: &Path,
    header: &[&str],
    columns: &[&[f64]],
    quote_header: bool,
) -> Result<(), Error> {
    let rows = columns.first().map_or(0, |c| c.len());
    write_table(path, header, rows, |r, c| columns[c][r], quote_header)
}

/// Write a header and `rows` rows of `header.len()` numbers, `value(row, column)`
/// each; numbers in shortest round-trip form. With `quote_header`, the names are
/// quoted (as fmpy writes them).
pub fn write_table(
    path: &Path,
    header: &[&str],
    rows: usize,
    value: impl Fn(usize, usize) -> f64,
    quote_header: bool,
) -> Result<(), Error> {
    // whole or not at all: a partial file of this process, renamed at the end
    cosim_base::atomic::write_file_with(path, |file| {
        let mut out = csv::WriterBuilder::new()
            .quote_style(if quote_header {
                csv::QuoteStyle::NonNumeric
            } else {
                csv::QuoteStyle::Necessary
            })
            .from_writer(file);
        out.write_record(header)?;
        let mut record = Vec::with_capacity(header.len());
        for r in 0..rows {
            record.clear();
            record
                .extend((0..header.len()).map(|c| fmi_boundary::model::short_number(value(r, c))));
            out.write_record(&record)?;
        }
        out.flush()
    })
}

/// Read a CSV of numbers (and true/false) with a header row; errors name the line and
/// the column.
/// A CSV error, its I/O part in the words of [`cosim_base::error::io_error_text`].
fn csv_error_text(e: &csv::Error) -> String {
    match e.kind() {
        csv::ErrorKind::Io(io) => cosim_base::error::io_error_text(io),
        _ => e.to_string(),
    }
}

pub fn read_columns(path: &Path) -> Result<(Vec<String>, Vec<Vec<f64>>), Error> {
    read(path, Reading::Input)
}

/// Read a run's streamed record (its signals.csv or timing.csv) as [`read_columns`]
/// does, but as the run wrote it: non-finite values are kept (a run that failed on a
/// NaN recorded it), and a last line that a kill cut short is left out (only the last:
/// a bad line with lines after it is refused, naming it).
pub fn read_record(path: &Path) -> Result<(Vec<String>, Vec<Vec<f64>>), Error> {
    read(path, Reading::Record)
}

#[derive(Clone, Copy, PartialEq)]
enum Reading {
    /// a user's input: every line whole, every value finite
    Input,
    /// a run's record as streamed to disk
    Record,
}

fn read(path: &Path, reading: Reading) -> Result<(Vec<String>, Vec<Vec<f64>>), Error> {
    cosim_base::input::check_input_file(path)?;
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .flexible(true)
        .from_path(path)
        .map_err(|e| Error::Input(format!("{}: {}", path.display(), csv_error_text(&e))))?;
    let header: Vec<String> = reader
        .headers()
        .map_err(|e| Error::Input(format!("{}: {e}", path.display())))?
        .iter()
        .map(str::to_string)
        .collect();
    if header.is_empty() || header.iter().all(|h| h.is_empty()) {
        return Err(Error::Input(format!("{}: empty file", path.display())));
    }
    for (i, name) in header.iter().enumerate() {
        if let Some(j) = header[..i].iter().position(|h| h == name) {
            return Err(Error::Input(format!(
                "{}, line 1: column {name:?} is given twice (columns {} and {})",
                path.display(),
                j + 1,
                i + 1
            )));
        }
    }
    let mut columns = vec![Vec::new(); header.len()];
    let mut records = reader.records().peekable();
    while let Some(record) = records.next() {
        let record = record.map_err(|e| Error::Input(format!("{}: {e}", path.display())))?;
        let line = record.position().map_or(0, |p| p.line());
        if record.iter().all(|f| f.is_empty()) {
            continue;
        }
        match parse_record(&record, &header, reading) {
            Ok(values) => {
                for (column, v) in columns.iter_mut().zip(values) {
                    column.push(v);
                }
            }
            // a record's last line, cut short by a kill
            Err(_) if reading == Reading::Record && records.peek().is_none() => break,
            Err(problem) => {
                return Err(Error::Input(format!(
                    "{}, line {line}: {problem}",
                    path.display()
                )));
            }
        }
    }
    Ok((header, columns))
}

/// One line's values, or what is wrong with it.
fn parse_record(
    record: &csv::StringRecord,
    header: &[String],
    reading: Reading,
) -> Result<Vec<f64>, String> {
    if record.len() != header.len() {
        return Err(format!(
            "expected {} values but found {}",
            header.len(),
            record.len()
        ));
    }
    record
        .iter()
        .zip(header)
        .map(|(f, name)| {
            let v = match f {
                "true" | "True" => 1.0,
                "false" | "False" => 0.0,
                other => other
                    .parse::<f64>()
                    .map_err(|_| format!("{other:?} in column {name} is not a number"))?,
            };
            // NaN, inf and what overflows to it (1e400)
            if !v.is_finite() && reading == Reading::Input {
                return Err(format!("{f:?} in column {name} is not a finite number"));
            }
            Ok(v)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_record_keeps_non_finite_values_and_leaves_out_a_last_line_cut_short() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("signals.csv");
        std::fs::write(&path, "time,y\n0,1\n0.5,NaN\n1,2.5").unwrap();
        let (header, columns) = read_record(&path).unwrap();
        assert_eq!(header, ["time", "y"]);
        assert_eq!(columns[0], [0.0, 0.5, 1.0]);
        assert!(columns[1][1].is_nan());
        // killed in the middle of its last line
        std::fs::write(&path, "time,y\n0,1\n0.5,2\n1,2.").unwrap();
        assert_eq!(read_record(&path).unwrap().1[1], [1.0, 2.0, 2.0]);
        std::fs::write(&path, "time,y\n0,1\n0.5,2\n1").unwrap();
        assert_eq!(read_record(&path).unwrap().1[0], [0.0, 0.5]);
        // only the last line may be cut: a bad one before others is refused by line
        std::fs::write(&path, "time,y\n0,1\n0.5\n1,2\n").unwrap();
        let e = read_record(&path).unwrap_err().to_string();
        assert!(e.contains("line 3: expected 2 values but found 1"), "{e}");
        // and an input refuses what a record keeps
        std::fs::write(&path, "time,y\n0,NaN\n").unwrap();
        assert!(
            read_columns(&path)
                .unwrap_err()
                .to_string()
                .contains("not a finite number")
        );
    }

    #[test]
    fn columns_round_trip_and_errors_name_the_line() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.csv");
        let (t, x) = (vec![0.0, 0.05, 0.1], vec![1.0, -2.5e-7, f64::MAX]);
        write_columns(&path, &["time", "a, \"quoted\" name"], &[&t, &x], false).unwrap();
        let (header, columns) = read_columns(&path).unwrap();
        assert_eq!(header, ["time", "a, \"quoted\" name"]);
        assert_eq!(columns, vec![t, x]);
        std::fs::write(&path, "time,u\n0,1\n0.5,x\n").unwrap();
        let e = read_columns(&path).unwrap_err().to_string();
        assert!(e.contains("line 3") && e.contains("column u"), "{e}");
        for (text, expected) in [
            (
                "time,u\n0,1\n0.5,NaN\n",
                "line 3: \"NaN\" in column u is not a finite number",
            ),
            (
                "time,u\n0,1e400\n",
                "line 2: \"1e400\" in column u is not a finite number",
            ),
            (
                "time,u\nnan,1\n",
                "line 2: \"nan\" in column time is not a finite number",
            ),
            (
                "time,u\n0,-inf\n",
                "line 2: \"-inf\" in column u is not a finite number",
            ),
            (
                "time,u,u\n0,1,2\n",
                "line 1: column \"u\" is given twice (columns 2 and 3)",
            ),
        ] {
            std::fs::write(&path, text).unwrap();
            let e = read_columns(&path).unwrap_err().to_string();
            assert!(e.contains(expected), "{text:?}: {e}");
        }
        std::fs::write(&path, "time,u\n0,1,2\n").unwrap();
        let e = read_columns(&path).unwrap_err().to_string();
        assert!(
            e.contains("line 2") && e.contains("expected 2 values"),
            "{e}"
        );
    }
}
