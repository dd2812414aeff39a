//! Property: random mutations of valid input files (a system description, a sweep file,
//! an FMU's modelDescription.xml) never make `fes-ilc` panic (exit 101), die of a signal,
//! hang, leave files in its temporary folder, or write outside its output folder. Every
//! outcome must be an ordinary exit: 0, 1 (a failed simulation) or 2 (bad input).

mod common;

use common::{fmu_with_description, paper_system_text, workspace};
use proptest::prelude::*;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Tokens that parsers and models find hard.
const TOKENS: &[&str] = &[
    "=",
    "[",
    "]",
    "{",
    "}",
    "\"",
    "\n",
    ",",
    ".",
    "->",
    "1e308",
    "-1e308",
    "-1",
    "nan",
    "inf",
    "0",
    "1e-300",
    "999999999999",
    "18446744073709551615",
    "<",
    ">",
    "/>",
    "</ModelVariables>",
    "<ScalarVariable name=\"x\" valueReference=\"0\">",
    "<Real/>",
    "&amp;",
    "&#0;",
    "\u{0}",
    "é",
    "trials = 0",
    "step = 0",
    "[[fmu]]",
    "[metrics]",
    "causality=\"input\"",
    "valueReference=\"4294967295\"",
];

#[derive(Debug, Clone)]
enum Mutation {
    Delete { at: f64, length: usize },
    Insert { at: f64, token: usize },
    ReplaceNumber { nth: usize, token: usize },
    DuplicateLine { at: f64 },
    Truncate { at: f64 },
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (0.0..1.0f64, 1usize..40).prop_map(|(at, length)| Mutation::Delete { at, length }),
        (0.0..1.0f64, 0..TOKENS.len()).prop_map(|(at, token)| Mutation::Insert { at, token }),
        (0usize..200, 0..TOKENS.len())
            .prop_map(|(nth, token)| Mutation::ReplaceNumber { nth, token }),
        (0.0..1.0f64).prop_map(|at| Mutation::DuplicateLine { at }),
        (0.0..1.0f64).prop_map(|at| Mutation::Truncate { at }),
    ]
}

/// A byte offset at fraction `at` of `text`, moved back to a character boundary.
fn boundary(text: &str, at: f64) -> usize {
    let mut i = ((text.len() as f64) * at) as usize;
    while i > 0 && !text.is_char_boundary(i) {
        i -= 1;
    }
    i.min(text.len())
}

fn apply(text: &str, m: &Mutation) -> String {
    match m {
        Mutation::Delete { at, length } => {
            let a = boundary(text, *at);
            let mut b = (a + length).min(text.len());
            while !text.is_char_boundary(b) {
                b -= 1;
            }
            format!("{}{}", &text[..a], &text[b.max(a)..])
        }
        Mutation::Insert { at, token } => {
            let a = boundary(text, *at);
            format!("{}{}{}", &text[..a], TOKENS[*token], &text[a..])
        }
        Mutation::ReplaceNumber { nth, token } => {
            // the nth run of digits (counting round) becomes the token
            let runs: Vec<(usize, usize)> = {
                let bytes = text.as_bytes();
                let mut out = Vec::new();
                let mut i = 0;
                while i < bytes.len() {
                    if bytes[i].is_ascii_digit() {
                        let start = i;
                        while i < bytes.len() && (bytes[i].is_ascii_digit() || bytes[i] == b'.') {
                            i += 1;
                        }
                        out.push((start, i));
                    } else {
                        i += 1;
                    }
                }
                out
            };
            if runs.is_empty() {
                return text.to_string();
            }
            let (a, b) = runs[nth % runs.len()];
            format!("{}{}{}", &text[..a], TOKENS[*token], &text[b..])
        }
        Mutation::DuplicateLine { at } => {
            let lines: Vec<&str> = text.lines().collect();
            if lines.is_empty() {
                return text.to_string();
            }
            let k = ((lines.len() as f64) * at) as usize % lines.len();
            let mut out: Vec<&str> = lines.clone();
            out.insert(k, lines[k]);
            out.join("\n")
        }
        Mutation::Truncate { at } => text[..boundary(text, *at)].to_string(),
    }
}

fn system_text() -> String {
    paper_system_text().replace("trials = 16", "trials = 2")
}

const SWEEP: &str = "system = \"system.toml\"\ntrials = 2\nset = { \"controller.mode\" = 2 }\n\
[[grid]]\nparameter = \"controller.L\"\nvalues = [0.1, 0.5]\n\
[[grid]]\nparameter = \"controller.psi\"\nrange = { from = 0.0, to = 10.0, count = 2 }\n";

/// Run fes-ilc in `work` (its working folder) with a private TMPDIR; check the outcome.
fn check(work: &Path, args: &[&str], inputs: &[&str]) -> Result<(), TestCaseError> {
    let tmp = tempfile::tempdir().unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_fes-ilc"))
        .args(args)
        .current_dir(work)
        .env("TMPDIR", tmp.path())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let started = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if started.elapsed() > Duration::from_secs(30) {
            let _ = child.kill();
            let _ = child.wait();
            return Err(TestCaseError::fail(format!("{args:?}: no answer in 30 s")));
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let mut stderr = String::new();
    if let Some(mut s) = child.stderr.take() {
        let _ = std::io::Read::read_to_string(&mut s, &mut stderr);
    }
    let code = status.code();
    prop_assert!(
        matches!(code, Some(0 | 1 | 2)),
        "{args:?}: exit {code:?} (a panic is 101, a signal has none): {stderr}"
    );
    prop_assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
    let left: Vec<_> = std::fs::read_dir(tmp.path()).unwrap().collect();
    prop_assert!(
        left.is_empty(),
        "{args:?}: {} entries left in TMPDIR",
        left.len()
    );
    for entry in std::fs::read_dir(work).unwrap() {
        let name = entry.unwrap().file_name().to_string_lossy().into_owned();
        // beside the output folder only its lock (cosim::output::FolderLock) and a
        // failed run's record (out.failed)
        prop_assert!(
            ["out", ".out.lock", "out.failed"].contains(&name.as_str())
                || inputs.contains(&name.as_str()),
            "{args:?}: wrote {name} outside its output folder"
        );
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 100, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mutated_system_files_give_an_ordinary_exit(mutations in proptest::collection::vec(mutation(), 1..4)) {
        let work = tempfile::tempdir().unwrap();
        let text = mutations.iter().fold(system_text(), |t, m| apply(&t, m));
        std::fs::write(work.path().join("system.toml"), text).unwrap();
        check(work.path(), &["-q", "run", "system.toml", "--out", "out"], &["system.toml"])?;
    }

    #[test]
    fn mutated_sweep_files_give_an_ordinary_exit(mutations in proptest::collection::vec(mutation(), 1..4)) {
        let work = tempfile::tempdir().unwrap();
        std::fs::write(work.path().join("system.toml"), system_text()).unwrap();
        let text = mutations.iter().fold(SWEEP.to_string(), |t, m| apply(&t, m));
        std::fs::write(work.path().join("sweep.toml"), text).unwrap();
        check(work.path(), &["-q", "sweep", "sweep.toml", "--threads", "1", "--out", "out"], &["system.toml", "sweep.toml"])?;
    }

    #[test]
    fn mutated_model_descriptions_give_an_ordinary_exit(mutations in proptest::collection::vec(mutation(), 1..4)) {
        let work = tempfile::tempdir().unwrap();
        let original = std::fs::read_to_string(workspace().join("modelDescription/FesPlant.xml")).unwrap();
        let text = mutations.iter().fold(original, |t, m| apply(&t, m));
        fmu_with_description("FesPlant", &text, &work.path().join("mutated.fmu"));
        std::fs::create_dir(work.path().join("out")).unwrap();
        check(work.path(), &["-q", "info", "mutated.fmu"], &["mutated.fmu"])?;
        check(work.path(), &["-q", "simulate", "mutated.fmu", "--stop", "1", "--out", "out/plant.csv"], &["mutated.fmu"])?;
    }
}
