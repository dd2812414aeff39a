//! The call-sequence fuzzer (src/bin/fuzz-calls.rs) over the packaged FMUs, through
//! their FMI 2.0 and FMI 3.0 APIs: every
//! sequence in its own child process, failing on a signal, a hang (5 s of CPU time, or 120 s
//! alive), a non-finite
//! Real returned with fmi2OK, a stimulation outside its bounds, or any text on stderr.
//! Run millions locally with `target/debug/fuzz-calls run --fmu FesController
//! --sequences 1000000 --seed N`.

use std::process::Command;

fn fuzz(fmu: &str, seed: u64, sequences: u64) {
    fuzz_api(fmu, seed, sequences, "2");
}

fn fuzz_api(fmu: &str, seed: u64, sequences: u64, api: &str) {
    let output = Command::new(env!("CARGO_BIN_EXE_fuzz-calls"))
        .args([
            "run",
            "--fmu",
            fmu,
            "--seed",
            &seed.to_string(),
            "--sequences",
            &sequences.to_string(),
            "--api",
            api,
        ])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&output.stdout);
    eprintln!("{stdout}{}", String::from_utf8_lossy(&output.stderr));
    assert!(output.status.success(), "{stdout}");
    assert!(
        stdout.contains(&format!("{sequences} sequences")) && stdout.contains(": 0 failed"),
        "{stdout}"
    );
}

#[test]
fn regression_sequences_that_failed_before_the_hardening() {
    // seed 1, sequences 0..3000 found, on the FMUs before the hardening: 213 panics
    // printing to stderr (maxStimulation < 0), non-finite outputs with fmi2OK (pdOutput,
    // reference, position, b_a3, inertia) and a hang (K_B2 = 1e40)
    fuzz("FesController", 1, 3000);
    fuzz("FesPlant", 1, 3000);
}

#[test]
fn twenty_thousand_random_call_sequences_per_fmu() {
    fuzz("FesController", 2026, 20_000);
    fuzz("FesPlant", 2026, 20_000);
}

#[test]
fn random_call_sequences_of_the_stimulator_without_its_device() {
    fuzz("FesStimulator", 2026, 5_000);
}

#[test]
fn random_call_sequences_through_the_fmi3_api() {
    // the same binaries behind fmi3*: arrays with random value counts, Configuration
    // Mode and the structural parameter, fmi3DoStep's out-arguments, foreign instances
    fuzz_api("FesController", 2026, 4_000, "3");
    fuzz_api("FesPlant", 2026, 3_000, "3");
    fuzz_api("FesStimulator", 2026, 2_000, "3");
}
