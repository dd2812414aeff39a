//! Inputs that are not what they claim (issue 22's "bad input" cases that are fixed):
//! each is refused with exit 2 and a message naming the file, the line or the column,
//! before anything is read that could block or exhaust memory.

use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

mod common;
use common::{fes_ilc, fmu, mkfifo, s};

/// fes-ilc with a deadline: a FIFO read would block it for ever.
fn fes_ilc_within(args: &[&str], seconds: u64) -> (i32, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_fes-ilc"))
        .args(args)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let started = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if started.elapsed() > Duration::from_secs(seconds) {
            let _ = child.kill();
            panic!("fes-ilc {args:?} gave no answer in {seconds} s");
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    let mut stderr = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut stderr).unwrap();
    (status.code().unwrap_or(-1), stderr)
}

#[test]
fn a_device_a_fifo_or_a_folder_as_an_input_is_refused_before_it_is_read() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("system.toml");
    mkfifo(&fifo);
    let fifo_fmu = dir.path().join("x.fmu");
    mkfifo(&fifo_fmu);
    let out = dir.path().join("out");
    for (args, named, expected) in [
        (
            vec!["run", s(&fifo), "--out", s(&out)],
            s(&fifo),
            "is not a regular file",
        ),
        (
            vec!["run", "/dev/zero", "--out", s(&out)],
            "/dev/zero",
            "is not a regular file",
        ),
        (
            vec!["info", s(&fifo_fmu)],
            s(&fifo_fmu),
            "is not a regular file",
        ),
        (
            vec!["info", "/dev/zero"],
            "/dev/zero",
            "is not a regular file",
        ),
        (
            vec!["run", s(dir.path()), "--out", s(&out)],
            s(dir.path()),
            "is a folder",
        ),
    ] {
        let (code, stderr) = fes_ilc_within(&args, 20);
        assert_eq!(code, 2, "{args:?}: {stderr}");
        assert!(
            stderr.contains(named) && stderr.contains(expected),
            "{args:?}: {stderr}"
        );
    }
    assert!(!out.exists());
}

#[test]
fn a_huge_file_that_is_no_archive_is_refused_without_reading_it() {
    let dir = tempfile::tempdir().unwrap();
    let sparse = dir.path().join("huge.fmu");
    // 4 GiB of nothing, sparse: before, the duplicate-entry scan read it all
    std::fs::File::create(&sparse)
        .unwrap()
        .set_len(4 << 30)
        .unwrap();
    let (code, stderr) = fes_ilc_within(&["info", s(&sparse)], 60);
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains(s(&sparse)) && stderr.contains("not a ZIP archive"),
        "{stderr}"
    );
}

#[test]
fn the_largest_unpacked_size_limit_does_not_wrap() {
    let o = fes_ilc(&[
        "--max-unpacked-bytes",
        "18446744073709551615",
        "info",
        s(&fmu("FesPlant")),
    ]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    assert!(
        o.stdout.contains("Model name      FesPlant"),
        "{}",
        o.stdout
    );
}

#[test]
fn simulate_input_values_that_are_not_finite_are_refused_naming_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let plant = fmu("FesPlant");
    for (text, expected) in [
        (
            "time,stimulation\n0,0\n0.5,NaN\n",
            "line 3: \"NaN\" in column stimulation is not a finite number",
        ),
        (
            "time,stimulation\n0,1e400\n",
            "line 2: \"1e400\" in column stimulation is not a finite number",
        ),
        (
            "time,stimulation\nNaN,0\n",
            "line 2: \"NaN\" in column time is not a finite number",
        ),
        (
            "time,stimulation,stimulation\n0,0,1\n",
            "line 1: column \"stimulation\" is given twice (columns 2 and 3)",
        ),
    ] {
        let input = dir.path().join("s.csv");
        std::fs::write(&input, text).unwrap();
        let out = dir.path().join("out.csv");
        let o = fes_ilc(&[
            "simulate",
            s(&plant),
            "--stop",
            "1",
            "--input",
            s(&input),
            "--out",
            s(&out),
        ]);
        assert_eq!(o.code, 2, "{text:?}: {}", o.stderr);
        assert!(
            o.stderr.contains(s(&input)) && o.stderr.contains(expected),
            "{text:?}: {}",
            o.stderr
        );
        assert!(!out.exists());
    }
}

#[test]
fn messages_say_what_is_wrong_where() {
    let dir = tempfile::tempdir().unwrap();
    let system = |name: &str, parameters: &str| {
        let text = common::paper_system_text().replace(
            "parameters = { mode = 1, L = 0.1, communicationStep = 0.05, trialDuration = 10.0 }",
            parameters,
        );
        assert!(text.contains(parameters));
        let path = dir.path().join(name);
        std::fs::write(&path, text).unwrap();
        path
    };
    let paper = system(
        "paper.toml",
        "parameters = { mode = 1, L = 0.1, communicationStep = 0.05, trialDuration = 10.0 }",
    );
    let huge = system("huge.toml", "parameters = { mode = 9223372036854775807 }");
    let dotted = system("dotted.toml", "parameters = { lead.kp = 1 }");
    let line = |path: &Path| {
        let text = std::fs::read_to_string(path).unwrap();
        1 + text
            .lines()
            .position(|l| l.starts_with("parameters"))
            .unwrap()
    };
    let out = dir.path().join("out");
    for (args, expected) in [
        (
            vec!["run", s(&paper), "--step", "nan", "--out", s(&out)],
            format!(
                "{}: the step must be a positive finite number of seconds, got NaN",
                s(&paper)
            ),
        ),
        (
            vec!["run", s(&huge), "--out", s(&out)],
            format!(
                "{}, line {}: controller.mode = 9223372036854775807 does not fit an FMI 2.0 Integer (32 bits: -2147483648 to 2147483647)",
                s(&huge),
                line(&huge)
            ),
        ),
        (
            vec!["run", s(&dotted), "--out", s(&out)],
            format!(
                "{}, line {}: a value must be a number or true/false; a name with a dot in it must be quoted",
                s(&dotted),
                line(&dotted)
            ),
        ),
        (
            vec!["paper", "--step", "10", "--out", s(&out)],
            "--step 10: the step must divide the paper's sampling interval of 0.05 s".to_string(),
        ),
    ] {
        let o = fes_ilc(&args);
        assert_eq!(o.code, 2, "{args:?}: {}", o.stderr);
        assert!(o.stderr.contains(&expected), "{args:?}: {}", o.stderr);
    }
    assert!(!out.exists());
}

#[test]
fn metrics_signals_of_the_wrong_kind_are_refused_naming_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    for (from, to, expected) in [
        (
            "trial = \"controller.trial\"",
            "trial = \"controller.stimulation\"",
            "[metrics] trial = \"controller.stimulation\": expected an Integer output, but controller.stimulation is a Real output",
        ),
        (
            "velocity = \"plant.velocity\"",
            "velocity = \"plant.velocity\"\nrest = \"controller.reference\"",
            "[metrics] rest = \"controller.reference\": expected a Boolean output, but controller.reference is a Real output",
        ),
        (
            "output = \"plant.position\"",
            "output = \"plant.stimulation\"",
            "[metrics] output = \"plant.stimulation\": expected a Real output, but plant.stimulation is a Real input",
        ),
    ] {
        let text = common::paper_system_text().replace(from, to);
        let line = 1 + text
            .lines()
            .position(|l| to.ends_with(l) && !l.is_empty())
            .unwrap();
        let system = dir.path().join("system.toml");
        std::fs::write(&system, &text).unwrap();
        let o = fes_ilc(&["run", s(&system), "--out", s(&out)]);
        assert_eq!(o.code, 2, "{to}: {}", o.stderr);
        assert!(
            o.stderr
                .contains(&format!("{}, line {line}: {expected}", s(&system))),
            "{to}: {}",
            o.stderr
        );
    }
    assert!(!out.exists());
}

#[test]
fn ssp_export_refuses_what_running_the_system_would_refuse() {
    let dir = tempfile::tempdir().unwrap();
    let system = dir.path().join("paper.toml");
    std::fs::write(&system, common::paper_system_text()).unwrap();
    let out = dir.path().join("paper.ssp");
    for (set, expected) in [
        (
            "controller.L=nan",
            "--set controller.L=nan: controller.L must be a finite number",
        ),
        (
            "controller.L=50",
            "--set controller.L=50: controller.L = 50 is above its maximum 2",
        ),
        (
            "controller.stimulation=1",
            "--set controller.stimulation=1: controller.stimulation cannot be set: it is a continuous output",
        ),
    ] {
        let o = fes_ilc(&["ssp", "export", s(&system), "--set", set, "--out", s(&out)]);
        assert_eq!(o.code, 2, "{set}: {}", o.stderr);
        assert!(o.stderr.contains(expected), "{set}: {}", o.stderr);
        assert!(!out.exists());
    }
    // a component name XML cannot hold is refused, not written as an ill-formed SSD
    let control = dir.path().join("control.toml");
    std::fs::write(
        &control,
        common::paper_system_text()
            .replace("\"plant\"", "\"pl\\u0001ant\"")
            .replace("plant.", "pl\\u0001ant."),
    )
    .unwrap();
    let o = fes_ilc(&["ssp", "export", s(&control), "--out", s(&out)]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(
        o.stderr
            .contains("holds a character that XML 1.0 does not allow"),
        "{}",
        o.stderr
    );
    assert!(!out.exists());
    // and an accepted override still exports a system that runs
    let o = fes_ilc(&[
        "ssp",
        "export",
        s(&system),
        "--set",
        "controller.L=0.5",
        "--out",
        s(&out),
    ]);
    assert_eq!(o.code, 0, "{}", o.stderr);
}

#[test]
fn convergence_of_a_meaningless_lifted_model_ends_in_an_error_naming_the_gains() {
    // Kp = 1e20 used to spin for ever inside the SVD
    let dir = tempfile::tempdir().unwrap();
    let system = dir.path().join("kp.toml");
    std::fs::write(
        &system,
        common::paper_system_text().replace(
            "parameters = { mode = 1, L = 0.1,",
            "parameters = { mode = 1, L = 0.1, Kp = 1e20,",
        ),
    )
    .unwrap();
    let (code, stderr) = fes_ilc_within(
        &["convergence", "--system", s(&system), "--gains", "0.1"],
        120,
    );
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("the controller's nominal model (Kp = 1e20, Kd = 2")
            && stderr.contains("not finite numbers"),
        "{stderr}"
    );
    // a gain so large that the prediction leaves the doubles is named, not ranked
    let (code, stderr) = fes_ilc_within(&["convergence", "--gains", "1e308"], 120);
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("gain 1e308: the predicted RMSE is not a finite number from trial 2 on"),
        "{stderr}"
    );
}

#[test]
fn gains_that_overflow_the_controller_are_refused_at_initialisation() {
    // Kp = Kd = 1e308 gave a stimulation of 0 for the whole run, with exit 0
    let dir = tempfile::tempdir().unwrap();
    let system = dir.path().join("huge.toml");
    std::fs::write(
        &system,
        common::paper_system_text().replace(
            "parameters = { mode = 1, L = 0.1,",
            "parameters = { mode = 1, L = 0.1, Kp = 1e308, Kd = 1e308,",
        ),
    )
    .unwrap();
    let out = dir.path().join("out");
    let o = fes_ilc(&["run", s(&system), "--out", s(&out)]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(
        o.stderr.contains("fmi2ExitInitializationMode")
            && o.stderr.contains("Kp = 1e308, Kd = 1e308, varpi = 0.05")
            && o.stderr.contains("not finite numbers"),
        "{}",
        o.stderr
    );
    assert!(!out.exists());
}

#[test]
fn many_instances_of_one_fmu_share_one_unpacked_copy() {
    // 2,000 instances used to unpack 2,000 copies (1.4 GB in the temporary folder)
    let dir = tempfile::tempdir().unwrap();
    let plant = fmu("FesPlant");
    let mut text = String::from("step = 0.05\nstop_time = 0.1\nconnections = []\nrecord = []\n");
    for i in 0..200 {
        text.push_str(&format!(
            "[[fmu]]\nname = \"p{i}\"\npath = {:?}\n",
            plant.display().to_string()
        ));
    }
    let system = dir.path().join("many.toml");
    std::fs::write(&system, text).unwrap();
    let limit = cosim::archive::DEFAULT_MAX_UNPACKED_BYTES;
    let loaded =
        cosim::simulation::LoadedSystem::load(cosim::system::System::load(&system).unwrap(), limit)
            .unwrap();
    assert_eq!(loaded.fmus.len(), 200);
    assert!(
        loaded
            .fmus
            .iter()
            .all(|f| std::sync::Arc::ptr_eq(f, &loaded.fmus[0])),
        "every instance shares the one unpacked archive"
    );
    // and the system runs, each instance its own
    let o = fes_ilc(&["run", s(&system), "--out", s(&dir.path().join("out"))]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    // the bench's item 9 on small sizes: both formats load
    let loading = orchestrator::bench::system_loading(&plant, &[10, 100]).unwrap();
    assert_eq!(loading.len(), 2);
    assert!(loading.iter().all(|l| l.toml > 0.0 && l.ssp > 0.0));
}
