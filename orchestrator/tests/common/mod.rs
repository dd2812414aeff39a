//! Helpers shared by the fes-ilc integration tests.
#![allow(dead_code)]

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;

pub fn workspace() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// An FMU built by scripts/build-fmus.
pub fn fmu(name: &str) -> PathBuf {
    let p = workspace().join("target/fmu").join(format!("{name}.fmu"));
    assert!(
        p.is_file(),
        "{} missing: run scripts/build-fmus",
        p.display()
    );
    p
}

/// The paper system's text (orchestrator/systems/paper.toml) with the packaged FMUs'
/// absolute paths, so that it can be written anywhere.
pub fn paper_system_text() -> String {
    std::fs::read_to_string(workspace().join("orchestrator/systems/paper.toml"))
        .unwrap()
        .replace(
            "../../target/fmu/FesPlant.fmu",
            fmu("FesPlant").to_str().unwrap(),
        )
        .replace(
            "../../target/fmu/FesController.fmu",
            fmu("FesController").to_str().unwrap(),
        )
}

/// A system: the paper system's text as `edit` makes it, written to `dir/name`.
pub fn paper_system(dir: &Path, name: &str, edit: impl FnOnce(String) -> String) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, edit(paper_system_text())).unwrap();
    path
}

/// The paper system's text with `trials` trials instead of 16.
pub fn with_trials(text: String, trials: usize) -> String {
    assert!(
        text.contains("trials = 16"),
        "the paper system runs 16 trials"
    );
    text.replace("trials = 16", &format!("trials = {trials}"))
}

/// A system text with `parameters` (an inline TOML table's body, `K_B2 = 5.0`) given to
/// the FMU named `fmu`, which must have none in the text yet.
pub fn with_parameters(text: String, fmu: &str, parameters: &str) -> String {
    let entry = format!("name = \"{fmu}\"\n");
    assert!(text.contains(&entry), "no FMU named {fmu}");
    text.replace(&entry, &format!("{entry}parameters = {{ {parameters} }}\n"))
}

/// A JSON file fes-ilc wrote.
pub fn json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// A copy of the packaged FMU `name` with `description` as its modelDescription.xml,
/// written to `path`: the same binaries under another description.
pub fn fmu_with_description(name: &str, description: &str, path: &Path) -> PathBuf {
    let source = std::fs::File::open(fmu(name)).unwrap();
    let mut archive = zip::ZipArchive::new(source).unwrap();
    let mut out = zip::ZipWriter::new(std::fs::File::create(path).unwrap());
    let options = zip::write::SimpleFileOptions::default();
    for i in 0..archive.len() {
        let mut entry = archive.by_index(i).unwrap();
        let entry_name = entry.name().unwrap().to_string();
        if entry.is_dir() {
            continue;
        }
        let mut bytes = Vec::new();
        std::io::Read::read_to_end(&mut entry, &mut bytes).unwrap();
        if entry_name == "modelDescription.xml" {
            bytes = description.as_bytes().to_vec();
        }
        out.start_file(entry_name, options).unwrap();
        out.write_all(&bytes).unwrap();
    }
    out.finish().unwrap();
    path.to_path_buf()
}

/// A CSV file written by fes-ilc: its header and rows, read with the csv crate.
pub struct Table {
    pub header: Vec<String>,
    pub rows: Vec<csv::StringRecord>,
}

impl Table {
    pub fn read(path: &Path) -> Table {
        let mut reader = csv::Reader::from_path(path).unwrap();
        let header = reader
            .headers()
            .unwrap()
            .iter()
            .map(str::to_string)
            .collect();
        let rows = reader.records().map(Result::unwrap).collect();
        Table { header, rows }
    }

    /// The index of the column `name` (which must be there).
    pub fn column(&self, name: &str) -> usize {
        self.header
            .iter()
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("no column {name} in {:?}", self.header))
    }

    /// Every field as a number.
    pub fn numbers(&self) -> Vec<Vec<f64>> {
        self.rows
            .iter()
            .map(|r| r.iter().map(|x| x.parse::<f64>().unwrap()).collect())
            .collect()
    }
}

pub struct Outcome {
    pub code: i32,
    pub stderr: String,
    pub stdout: String,
}

/// Run fes-ilc with TMPDIR set to a private folder, which must be empty afterwards.
pub fn fes_ilc(args: &[&str]) -> Outcome {
    let tmp = tempfile::tempdir().unwrap();
    let output = Command::new(env!("CARGO_BIN_EXE_fes-ilc"))
        .args(args)
        .env("TMPDIR", tmp.path())
        .output()
        .unwrap();
    let left: Vec<_> = std::fs::read_dir(tmp.path()).unwrap().collect();
    assert!(
        left.is_empty(),
        "fes-ilc left {} entries in its temporary folder",
        left.len()
    );
    Outcome {
        code: output.status.code().unwrap_or(-1),
        stderr: String::from_utf8_lossy(&output.stderr).into_owned(),
        stdout: String::from_utf8_lossy(&output.stdout).into_owned(),
    }
}

/// Run fes-ilc ([`fes_ilc`]), which must succeed; its outcome.
pub fn fes_ilc_ok(args: &[&str]) -> Outcome {
    let o = fes_ilc(args);
    assert_eq!(o.code, 0, "fes-ilc {}: {}", args.join(" "), o.stderr);
    o
}

/// A path as the &str that fes-ilc's arguments take.
pub fn s(path: &Path) -> &str {
    path.to_str().unwrap()
}

/// A FIFO at `path` (Debian's mkfifo).
pub fn mkfifo(path: &Path) {
    assert!(
        Command::new("mkfifo").arg(path).status().unwrap().success(),
        "mkfifo {}",
        path.display()
    );
}
