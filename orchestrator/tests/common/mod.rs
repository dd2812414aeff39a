//! Helpers shared by the fes-ilc integration tests.
#![allow(dead_code)]

use std::path::PathBuf;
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
