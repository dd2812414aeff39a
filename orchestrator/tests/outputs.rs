//! Outputs a user can trust: what each command writes is whole, its own, and never in
//! place of something it was not meant to touch (issue 22's output cases, each a case
//! that failed before: a device or a link replaced, an input overwritten, a folder
//! shrunk by a failed run, stale files beside new ones, two runs mixed, a refused sweep
//! leaving its fingerprint).

use std::path::{Path, PathBuf};
use std::process::Command;

mod common;
use common::{fes_ilc, fmu, mkfifo, paper_system_text, s};

/// The paper system with `trials` trials and the controller's gain `gain`, written to
/// `dir/name`, with or without its [metrics] section.
fn system(dir: &Path, name: &str, trials: usize, gain: f64, metrics: bool) -> PathBuf {
    let mut text = paper_system_text()
        .replace("trials = 16", &format!("trials = {trials}"))
        .replace("L = 0.1,", &format!("L = {gain},"));
    if !metrics {
        let at = text
            .find("[metrics]")
            .expect("the paper system has [metrics]");
        text.truncate(at);
    }
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// Every file of `dir` with its bytes, by name.
fn contents(dir: &Path) -> Vec<(String, Vec<u8>)> {
    names(dir)
        .into_iter()
        .map(|n| {
            let bytes = std::fs::read(dir.join(&n)).unwrap();
            (n, bytes)
        })
        .collect()
}

fn names(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

#[test]
fn a_device_a_fifo_or_a_link_given_as_out_is_refused_and_left_as_it_was() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("fifo");
    mkfifo(&fifo);
    let kept = dir.path().join("kept.csv");
    std::fs::write(&kept, "mine").unwrap();
    let link = dir.path().join("link.csv");
    std::os::unix::fs::symlink(&kept, &link).unwrap();
    let paper = system(dir.path(), "paper.toml", 1, 0.1, true);
    let plant = fmu("FesPlant");
    for out in [Path::new("/dev/null"), Path::new("/dev/full"), &fifo, &link] {
        let before = std::fs::symlink_metadata(out).unwrap().file_type();
        let simulate = fes_ilc(&["simulate", s(&plant), "--stop", "1", "--out", s(out)]);
        let export = fes_ilc(&["ssp", "export", s(&paper), "--out", s(out)]);
        for (command, o) in [("simulate", simulate), ("ssp export", export)] {
            assert_eq!(o.code, 2, "{command} --out {}: {}", out.display(), o.stderr);
            assert!(
                o.stderr.contains(&format!("--out {}", out.display()))
                    && (o.stderr.contains("is not a regular file")
                        || o.stderr.contains("is a symbolic link")),
                "{command}: {}",
                o.stderr
            );
        }
        assert_eq!(
            std::fs::symlink_metadata(out).unwrap().file_type(),
            before,
            "{} was replaced",
            out.display()
        );
    }
    assert_eq!(std::fs::read_to_string(&kept).unwrap(), "mine");
    // a file named after a folder of results, not a folder
    let o = fes_ilc(&["run", s(&paper), "--out", s(&kept)]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(
        o.stderr.contains("exists and is not a folder"),
        "{}",
        o.stderr
    );
    assert_eq!(std::fs::read_to_string(&kept).unwrap(), "mine");
}

#[test]
fn an_output_that_is_one_of_the_commands_inputs_is_refused_naming_both() {
    let dir = tempfile::tempdir().unwrap();
    let plant = dir.path().join("X.fmu");
    std::fs::copy(fmu("FesPlant"), &plant).unwrap();
    let fmu_bytes = std::fs::read(&plant).unwrap();
    let input = dir.path().join("s.csv");
    std::fs::write(&input, "time,stimulation\n0,0\n1,0.5\n").unwrap();
    let paper = system(dir.path(), "s.toml", 1, 0.1, true);
    let system_bytes = std::fs::read(&paper).unwrap();
    // the same file by another spelling counts as the same
    let also_input = dir.path().join(".").join("s.csv");
    let cases: Vec<(Vec<&str>, &Path)> = vec![
        (
            vec!["simulate", s(&plant), "--stop", "1", "--out", s(&plant)],
            &plant,
        ),
        (
            vec![
                "simulate",
                s(&plant),
                "--stop",
                "1",
                "--input",
                s(&input),
                "--out",
                s(&also_input),
            ],
            &input,
        ),
        (vec!["ssp", "export", s(&paper), "--out", s(&paper)], &paper),
        // a results folder that holds the system
        (vec!["run", s(&paper), "--out", s(dir.path())], &paper),
    ];
    for (args, input_named) in cases {
        let o = fes_ilc(&args);
        assert_eq!(o.code, 2, "{args:?}: {}", o.stderr);
        let out = args.last().unwrap();
        assert!(
            o.stderr.contains(&format!("--out {out}"))
                && o.stderr.contains(input_named.to_str().unwrap()),
            "{args:?}: both paths named: {}",
            o.stderr
        );
    }
    assert_eq!(std::fs::read(&plant).unwrap(), fmu_bytes);
    assert_eq!(std::fs::read(&paper).unwrap(), system_bytes);
    assert!(
        std::fs::read_to_string(&input)
            .unwrap()
            .starts_with("time,stimulation")
    );
}

#[test]
fn a_failed_command_leaves_the_earlier_results_as_they_were() {
    let dir = tempfile::tempdir().unwrap();
    let paper = system(dir.path(), "paper.toml", 2, 0.1, true);
    let out = dir.path().join("D");
    let good = fes_ilc(&["run", s(&paper), "--out", s(&out)]);
    assert_eq!(good.code, 0, "{}", good.stderr);
    let before = contents(&out);
    assert!(
        before
            .iter()
            .any(|(n, b)| n == "signals.csv" && b.len() > 10_000)
    );
    // the controller refuses a step other than its communicationStep at the first step
    let failed = fes_ilc(&["run", s(&paper), "--step", "0.1", "--out", s(&out)]);
    assert_eq!(failed.code, 1, "{}", failed.stderr);
    assert!(
        failed.stderr.contains("was left as it was"),
        "{}",
        failed.stderr
    );
    // and why: the step reached the master, not the controller's own step parameter
    assert!(
        failed.stderr.contains(
            "--step 0.1 sets the master's step only: an FMU with a step parameter of its own (FesController's communicationStep) must be given the same value"
        ),
        "{}",
        failed.stderr
    );
    // the failed run's record is beside it, in a folder of its own
    assert!(dir.path().join("D.failed").join("signals.csv").is_file());
    let after = contents(&out);
    assert!(before == after, "the failed run changed {}", out.display());
    // and simulate: a failing step leaves the earlier CSV
    let controller = fmu("FesController");
    let csv = dir.path().join("controller.csv");
    let o = fes_ilc(&[
        "simulate",
        s(&controller),
        "--stop",
        "1",
        "--step",
        "0.05",
        "--out",
        s(&csv),
    ]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let written = std::fs::read(&csv).unwrap();
    let o = fes_ilc(&[
        "simulate",
        s(&controller),
        "--stop",
        "1",
        "--step",
        "0.1",
        "--out",
        s(&csv),
    ]);
    assert_eq!(o.code, 1, "{}", o.stderr);
    assert!(o.stderr.contains("was not written"), "{}", o.stderr);
    assert_eq!(std::fs::read(&csv).unwrap(), written);
    // nothing partial beside them
    let beside = names(dir.path());
    assert!(beside.iter().all(|n| !n.contains("partial")), "{beside:?}");
}

#[test]
fn a_successful_command_leaves_exactly_its_own_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let with_metrics = system(dir.path(), "metrics.toml", 2, 0.1, true);
    let without = system(dir.path(), "plain.toml", 2, 0.1, false);
    let out = dir.path().join("D");
    assert_eq!(
        fes_ilc(&["run", s(&with_metrics), "--out", s(&out)]).code,
        0
    );
    // with [metrics], the session's report and what it is made of beside the record
    assert_eq!(
        names(&out),
        [
            ".fes-ilc-results",
            "end.json",
            "report.html",
            "run.json",
            "signals.csv",
            "trials.json"
        ]
    );
    assert_eq!(fes_ilc(&["run", s(&without), "--out", s(&out)]).code, 0);
    // no trials.json of the earlier run beside the new signals
    assert_eq!(names(&out), [".fes-ilc-results", "signals.csv"]);
    let marker = std::fs::read_to_string(out.join(".fes-ilc-results")).unwrap();
    assert!(
        marker.contains("run ") && marker.contains("plain.toml"),
        "{marker}"
    );
    // each file with its size
    let size = std::fs::metadata(out.join("signals.csv")).unwrap().len();
    assert!(
        marker.lines().any(|l| l == format!("signals.csv\t{size}")),
        "{marker}"
    );
    // beside the folder: its lock, and nothing left of the swap
    let beside: Vec<String> = names(dir.path())
        .into_iter()
        .filter(|n| n.starts_with(".D"))
        .collect();
    assert_eq!(beside, [".D.lock"]);
}

#[test]
fn a_folder_of_the_users_is_never_replaced() {
    let dir = tempfile::tempdir().unwrap();
    let documents = dir.path().join("Documents");
    std::fs::create_dir(&documents).unwrap();
    std::fs::write(documents.join("thesis.tex"), "years of work").unwrap();
    let paper = system(dir.path(), "paper.toml", 1, 0.1, true);
    let o = fes_ilc(&["run", s(&paper), "--out", s(&documents)]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(
        o.stderr.contains("holds files that fes-ilc did not write"),
        "{}",
        o.stderr
    );
    assert_eq!(names(&documents), ["thesis.tex"]);
    // an empty folder is taken
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    assert_eq!(fes_ilc(&["run", s(&paper), "--out", s(&empty)]).code, 0);
    assert!(empty.join("signals.csv").is_file());
}

#[test]
fn a_second_writer_of_a_folder_is_refused_naming_the_first() {
    let dir = tempfile::tempdir().unwrap();
    let paper = system(dir.path(), "paper.toml", 1, 0.1, true);
    let out = dir.path().join("D");
    // this test process holds the folder, as a running fes-ilc would
    let held = cosim::output::FolderLock::take(&out).unwrap();
    let o = fes_ilc(&["run", s(&paper), "--out", s(&out)]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(
        o.stderr.contains("another command is writing this folder")
            && o.stderr
                .contains(&format!("(process {}: ", std::process::id())),
        "{}",
        o.stderr
    );
    assert!(!out.exists());
    drop(held);
    assert_eq!(fes_ilc(&["run", s(&paper), "--out", s(&out)]).code, 0);
}

#[test]
fn two_runs_into_one_folder_at_once_never_mix() {
    let dir = tempfile::tempdir().unwrap();
    let a = system(dir.path(), "a.toml", 2, 0.1, true);
    let b = system(dir.path(), "b.toml", 2, 0.8, true);
    // each run alone, for what its folder holds
    let alone: Vec<(Vec<u8>, Vec<u8>)> = [(&a, "alone-a"), (&b, "alone-b")]
        .iter()
        .map(|(system, name)| {
            let out = dir.path().join(name);
            assert_eq!(fes_ilc(&["run", s(system), "--out", s(&out)]).code, 0);
            (
                std::fs::read(out.join("signals.csv")).unwrap(),
                std::fs::read(out.join("trials.json")).unwrap(),
            )
        })
        .collect();
    assert_ne!(alone[0], alone[1]);
    let out = dir.path().join("D");
    for attempt in 0..3 {
        let spawn = |system: &Path| {
            Command::new(env!("CARGO_BIN_EXE_fes-ilc"))
                .args(["run", s(system), "--out", s(&out)])
                .output()
        };
        let (first, second) = std::thread::scope(|scope| {
            let first = scope.spawn(|| spawn(&a).unwrap());
            let second = scope.spawn(|| spawn(&b).unwrap());
            (first.join().unwrap(), second.join().unwrap())
        });
        for o in [&first, &second] {
            let code = o.status.code().unwrap_or(-1);
            let stderr = String::from_utf8_lossy(&o.stderr);
            assert!(
                code == 0
                    || (code == 2 && stderr.contains("another command is writing this folder")),
                "attempt {attempt}: exit {code}: {stderr}"
            );
        }
        assert!(
            first.status.success() || second.status.success(),
            "attempt {attempt}"
        );
        let now = (
            std::fs::read(out.join("signals.csv")).unwrap(),
            std::fs::read(out.join("trials.json")).unwrap(),
        );
        assert!(
            now == alone[0] || now == alone[1],
            "attempt {attempt}: {} holds a mix of the two runs",
            out.display()
        );
    }
}

#[test]
fn an_interrupted_run_leaves_the_folder_as_it_was_and_its_record_beside_it() {
    let dir = tempfile::tempdir().unwrap();
    let short = system(dir.path(), "short.toml", 1, 0.1, true);
    // long enough to be under way when the signal comes, however fast the build
    let long = system(dir.path(), "long.toml", 20000, 0.1, true);
    let out = dir.path().join("D");
    assert_eq!(fes_ilc(&["run", s(&short), "--out", s(&out)]).code, 0);
    let signals = std::fs::read(out.join("signals.csv")).unwrap();
    let child = Command::new(env!("CARGO_BIN_EXE_fes-ilc"))
        .args(["run", s(&long), "--out", s(&out)])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // wait until the run is under way: its staging folder exists
    let started = std::time::Instant::now();
    while !names(dir.path())
        .iter()
        .any(|n| n.starts_with(".D.partial-"))
    {
        assert!(started.elapsed().as_secs() < 60, "the run did not start");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    std::thread::sleep(std::time::Duration::from_millis(300));
    assert!(
        Command::new("kill")
            .args(["-INT", &child.id().to_string()])
            .status()
            .unwrap()
            .success()
    );
    let output = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(130), "{stderr}");
    assert_eq!(std::fs::read(out.join("signals.csv")).unwrap(), signals);
    // stopped as a fault stops a run: the safe inputs set, the record up to the
    // stopping point kept beside D, every point of it
    assert!(stderr.contains("stopped by SIGINT at point "), "{stderr}");
    assert!(
        stderr.contains("set plant.stimulation = 0 (read back 0)"),
        "{stderr}"
    );
    let point: usize = stderr
        .split("stopped by SIGINT at point ")
        .nth(1)
        .and_then(|t| t.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap();
    let kept = std::fs::read_to_string(dir.path().join("D.failed/signals.csv")).unwrap();
    assert_eq!(
        kept.lines().count(),
        2 + point,
        "the header and points 0 to {point}"
    );
    let beside: Vec<String> = names(dir.path())
        .into_iter()
        .filter(|n| n.starts_with(".D"))
        .collect();
    assert_eq!(beside, [".D.lock"], "left beside the folder");
}

#[test]
fn a_closed_stderr_does_not_fail_a_finished_run() {
    // `fes-ilc run ... 2>&1 | true`: every message meets a closed pipe
    let dir = tempfile::tempdir().unwrap();
    let short = system(dir.path(), "short.toml", 1, 0.1, true);
    let out = dir.path().join("D");
    let mut child = Command::new(env!("CARGO_BIN_EXE_fes-ilc"))
        .args(["-v", "run", s(&short), "--out", s(&out)])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    drop(child.stderr.take());
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(0));
    assert!(out.join("signals.csv").is_file() && out.join(".fes-ilc-results").is_file());
}

#[cfg(unix)]
#[test]
fn the_lock_is_never_opened_through_a_link_nor_written() {
    let dir = tempfile::tempdir().unwrap();
    let paper = system(dir.path(), "paper.toml", 1, 0.1, true);
    let out = dir.path().join("D");
    // a link planted as the lock, to a user's file: refused, the file untouched
    let users = dir.path().join("notes.txt");
    std::fs::write(&users, "my notes").unwrap();
    std::os::unix::fs::symlink(&users, dir.path().join(".D.lock")).unwrap();
    let o = fes_ilc(&["run", s(&paper), "--out", s(&out)]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(
        o.stderr.contains(".D.lock: is a symbolic link"),
        "{}",
        o.stderr
    );
    assert_eq!(std::fs::read_to_string(&users).unwrap(), "my notes");
    assert!(!out.exists());
    // a FIFO planted there: refused, without hanging
    std::fs::remove_file(dir.path().join(".D.lock")).unwrap();
    assert!(
        Command::new("mkfifo")
            .arg(dir.path().join(".D.lock"))
            .status()
            .unwrap()
            .success()
    );
    let o = fes_ilc(&["run", s(&paper), "--out", s(&out)]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(o.stderr.contains("is not a regular file"), "{}", o.stderr);
    // a real lock: nothing is ever written into it
    std::fs::remove_file(dir.path().join(".D.lock")).unwrap();
    assert_eq!(fes_ilc(&["run", s(&paper), "--out", s(&out)]).code, 0);
    assert_eq!(
        std::fs::metadata(dir.path().join(".D.lock")).unwrap().len(),
        0
    );
}

#[test]
fn a_failed_run_says_where_its_record_is_and_the_step_hint_holds_in_real_time() {
    let dir = tempfile::tempdir().unwrap();
    let paper = system(dir.path(), "paper.toml", 1, 0.1, true);
    let out = dir.path().join("D");
    // D.failed holds a file of the user's: the record cannot go there, and the message
    // says so instead of naming a folder that does not hold it
    std::fs::create_dir(dir.path().join("D.failed")).unwrap();
    std::fs::write(dir.path().join("D.failed/notes.txt"), "mine").unwrap();
    let o = fes_ilc(&["run", s(&paper), "--step", "0.1", "--out", s(&out)]);
    assert_eq!(o.code, 1, "{}", o.stderr);
    assert!(
        o.stderr
            .contains("the record up to the failure was not kept")
            && o.stderr
                .contains("D.failed holds files fes-ilc did not write"),
        "{}",
        o.stderr
    );
    assert_eq!(
        std::fs::read_to_string(dir.path().join("D.failed/notes.txt")).unwrap(),
        "mine"
    );
    // in real time: the record stays in D.unfinished, said so, with the --step hint
    let o = fes_ilc(&[
        "run",
        s(&paper),
        "--real-time",
        "--step",
        "0.1",
        "--out",
        s(&out),
    ]);
    assert_eq!(o.code, 1, "{}", o.stderr);
    assert!(
        o.stderr.contains("its record up to then stays in")
            && o.stderr.contains("D.unfinished")
            && o.stderr.contains("--step 0.1 sets the master's step only"),
        "{}",
        o.stderr
    );
    assert!(dir.path().join("D.unfinished/signals.csv").is_file());
}

#[test]
fn an_out_through_a_missing_folder_makes_no_stray_folder() {
    let dir = tempfile::tempdir().unwrap();
    let paper = system(dir.path(), "paper.toml", 1, 0.1, true);
    let out = dir.path().join("newparent/../F");
    assert_eq!(fes_ilc(&["run", s(&paper), "--out", s(&out)]).code, 0);
    assert!(dir.path().join("F/signals.csv").is_file());
    assert!(!dir.path().join("newparent").exists(), "a stray folder");
}
