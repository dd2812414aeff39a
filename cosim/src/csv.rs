//! CSV output, written to a temporary file and renamed, so nothing is half-written.

use crate::Error;
use std::io::Write;
use std::path::Path;

/// Write a header and columns of equal length; numbers in shortest round-trip form.
pub fn write_columns(
    path: &Path,
    header: &[&str],
    columns: &[&[f64]],
    quote_header: bool,
) -> Result<(), Error> {
    let io = |e: std::io::Error| Error::Input(format!("{}: {e}", path.display()));
    let rows = columns.first().map_or(0, |c| c.len());
    let partial = path.with_extension("csv.partial");
    {
        let file = std::fs::File::create(&partial).map_err(io)?;
        let mut out = std::io::BufWriter::new(file);
        let names: Vec<String> = header
            .iter()
            .map(|h| {
                if quote_header {
                    format!("\"{h}\"")
                } else {
                    h.to_string()
                }
            })
            .collect();
        writeln!(out, "{}", names.join(",")).map_err(io)?;
        let mut line = String::new();
        for r in 0..rows {
            line.clear();
            for (i, c) in columns.iter().enumerate() {
                if i > 0 {
                    line.push(',');
                }
                line.push_str(&fmi_boundary::model::short_number(c[r]));
            }
            writeln!(out, "{line}").map_err(io)?;
        }
        out.flush().map_err(io)?;
    }
    std::fs::rename(&partial, path).map_err(io)
}

/// Read a CSV of numbers with a header row (quotes around names allowed).
pub fn read_columns(path: &Path) -> Result<(Vec<String>, Vec<Vec<f64>>), Error> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| Error::Input(format!("{}: {e}", path.display())))?;
    let mut lines = text.lines().filter(|l| !l.trim().is_empty());
    let header: Vec<String> = lines
        .next()
        .ok_or_else(|| Error::Input(format!("{}: empty file", path.display())))?
        .split(',')
        .map(|h| h.trim().trim_matches('"').to_string())
        .collect();
    let mut columns = vec![Vec::new(); header.len()];
    for (n, line) in lines.enumerate() {
        let fields: Vec<&str> = line.split(',').collect();
        if fields.len() != header.len() {
            return Err(Error::Input(format!(
                "{}, line {}: expected {} values but found {}",
                path.display(),
                n + 2,
                header.len(),
                fields.len()
            )));
        }
        for (i, f) in fields.iter().enumerate() {
            let v = match f.trim() {
                "true" | "True" => 1.0,
                "false" | "False" => 0.0,
                other => other.parse::<f64>().map_err(|_| {
                    Error::Input(format!(
                        "{}, line {}: {:?} in column {} is not a number",
                        path.display(),
                        n + 2,
                        other,
                        header[i]
                    ))
                })?,
            };
            columns[i].push(v);
        }
    }
    Ok((header, columns))
}
