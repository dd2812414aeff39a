//! `fes-ilc run --real-time` (issue 23): the paced run lasts its simulated time and
//! computes what the offline run computes, timing.csv has every point on the absolute
//! schedule, a killed run keeps its record up to the kill, and a run stopped on an
//! overrun sets the stimulation to 0, terminates the FMUs and exits 1 naming the point.
//! (The case of an FMU that sleeps past its deadline is tests/python/test_real_time.py.)

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

mod common;
use common::{Table, fes_ilc, json, paper_system, s, with_trials};

/// The paper system with one trial (201 steps + the reset step: 10.05 s simulated).
fn one_trial(dir: &Path) -> PathBuf {
    paper_system(dir, "one-trial.toml", |text| with_trials(text, 1))
}

/// The tests measure time: one at a time, so that they do not load each other's runs.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

#[test]
fn a_real_time_run_lasts_its_simulated_time_and_records_what_the_offline_run_does() {
    let _serial = serial();
    let dir = tempfile::tempdir().unwrap();
    let system = one_trial(dir.path());
    let offline = dir.path().join("offline");
    let o = fes_ilc(&["run", s(&system), "--out", s(&offline)]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    // factor 5: 10.05 s simulated in 2.01 s
    let paced = dir.path().join("paced");
    let started = Instant::now();
    let o = fes_ilc(&[
        "run",
        s(&system),
        "--real-time",
        "--real-time-factor",
        "5",
        "--real-time-priority",
        "--out",
        s(&paced),
    ]);
    let wall = started.elapsed().as_secs_f64();
    assert_eq!(o.code, 0, "{}", o.stderr);
    // the wall time of the whole command: the run's 2.01 s, plus loading and writing
    // (stated tolerance: no earlier, and at most 4 s later, what a machine twice as
    // loaded keeps; a run that ignored the factor would take 10 s)
    assert!(wall >= 2.01 && wall <= 2.01 + 4.0, "{wall} s");
    // pacing changes nothing that is computed: the same signals, byte for byte
    assert_eq!(
        std::fs::read(offline.join("signals.csv")).unwrap(),
        std::fs::read(paced.join("signals.csv")).unwrap()
    );
    assert_eq!(
        std::fs::read(offline.join("trials.json")).unwrap(),
        std::fs::read(paced.join("trials.json")).unwrap()
    );
    // every point timed, on the absolute schedule start + k h / F
    let timing = Table::read(&paced.join("timing.csv"));
    assert_eq!(timing.header, ["point", "deadline", "lateness", "compute"]);
    let rows = timing.numbers();
    assert_eq!(rows.len(), 202);
    for (k, row) in rows.iter().enumerate() {
        assert_eq!(row[0], k as f64);
        assert!(
            (row[1] - k as f64 * 0.05 / 5.0).abs() <= 1e-9,
            "deadline {row:?}"
        );
        // bounds a machine twice as loaded keeps (the bench measures the real figures)
        assert!(row[2] >= 0.0 && row[2] < 0.1, "lateness {row:?}");
        assert!(row[3] > 0.0 && row[3] < 0.1, "compute {row:?}");
    }
    let summary = json(&paced.join("timing.json"));
    assert_eq!(summary["points"], 202);
    let achieved = summary["achieved_factor"].as_f64().unwrap();
    // never faster than the schedule; slower by at most a late last point (0.1 s of 2 s)
    assert!(
        achieved <= 5.0 * (1.0 + 1e-3) && achieved >= 5.0 * 0.95,
        "{achieved}"
    );
    for key in ["p50", "p99", "p99.9", "max"] {
        assert!(summary["lateness"][key].as_f64().unwrap() >= 0.0);
        assert!(summary["compute"][key].as_f64().unwrap() > 0.0);
    }
    // the summary on stderr too; a refused priority is said once at most
    assert!(
        o.stderr.contains("real time: 202 points at factor 5"),
        "{}",
        o.stderr
    );
    assert!(
        o.stderr
            .matches("could not take the real-time scheduler")
            .count()
            <= 1
    );
    // finished: no unfinished folder, no marker
    assert!(!dir.path().join("paced.unfinished").exists());
    assert!(!paced.join("UNFINISHED").exists());
}

#[test]
fn a_killed_real_time_run_keeps_its_record_up_to_the_kill() {
    let _serial = serial();
    let dir = tempfile::tempdir().unwrap();
    let system = one_trial(dir.path());
    let offline = dir.path().join("offline");
    assert_eq!(fes_ilc(&["run", s(&system), "--out", s(&offline)]).code, 0);
    let out = dir.path().join("session");
    let mut child = Command::new(env!("CARGO_BIN_EXE_fes-ilc"))
        .args(["-q", "run", s(&system), "--real-time", "--out", s(&out)])
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(3000));
    child.kill().unwrap(); // SIGKILL: nothing of the process runs after it
    child.wait().unwrap();
    let unfinished = dir.path().join("session.unfinished");
    assert!(!out.exists(), "an unfinished run is not swapped in");
    let marker = std::fs::read_to_string(unfinished.join("UNFINISHED")).unwrap();
    assert!(marker.contains("has not finished"), "{marker}");
    assert!(!unfinished.join("timing.json").exists(), "no summary");
    // every point up to the kill less the flush interval (0.5 s) and a margin is on
    // disk: after 3 s at factor 1, at least 30 of the 60 points (loading the FMUs on a
    // machine twice as loaded takes up to a second)
    let recorded = Table::read(&unfinished.join("signals.csv")).numbers();
    let expected = Table::read(&offline.join("signals.csv")).numbers();
    assert!(recorded.len() >= 30, "{} points on disk", recorded.len());
    assert!(recorded.len() <= 62, "{} points on disk", recorded.len());
    assert_eq!(
        recorded[..],
        expected[..recorded.len()],
        "the points are the offline run's"
    );
    let timed = Table::read(&unfinished.join("timing.csv")).numbers();
    assert!(timed.len() >= 30, "{} points timed", timed.len());
    // the marker names the last point on disk (as of its last update)
    let last_time = marker
        .split("up to t = ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|t| t.parse::<f64>().ok())
        .unwrap_or_else(|| panic!("{marker}"));
    assert!(recorded.iter().any(|row| row[0] == last_time), "{marker}");
    // the unfinished record is never replaced: a second run into the folder is refused
    let o = fes_ilc(&["run", s(&system), "--real-time", "--out", s(&out)]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(
        o.stderr.contains("session.unfinished") && o.stderr.contains("did not finish"),
        "{}",
        o.stderr
    );
    assert_eq!(
        Table::read(&unfinished.join("signals.csv")).numbers().len(),
        recorded.len()
    );
}

#[test]
fn a_run_stopped_on_an_overrun_sets_the_stimulation_to_0_and_exits_1_naming_the_point() {
    let _serial = serial();
    let dir = tempfile::tempdir().unwrap();
    let system = one_trial(dir.path());
    let out = dir.path().join("stopped");
    // factor 1e4 (the largest allowed): a point is due every 5 us, which no step meets
    let o = fes_ilc(&[
        "run",
        s(&system),
        "--real-time",
        "--real-time-factor",
        "1e4",
        "--on-overrun",
        "stop",
        "--out",
        s(&out),
    ]);
    assert_eq!(o.code, 1, "{}", o.stderr);
    assert!(
        o.stderr.contains("real-time overrun at point 0"),
        "{}",
        o.stderr
    );
    assert!(
        o.stderr
            .contains("set plant.stimulation = 0 (read back 0) and terminated every FMU"),
        "{}",
        o.stderr
    );
    // the record up to the stop, with its summary, beside the untouched target
    assert!(!out.exists());
    let failed = dir.path().join("stopped.failed");
    let summary = json(&failed.join("timing.json"));
    assert_eq!(summary["overruns"], 1);
    assert_eq!(summary["first_overrun"], 0);
    assert_eq!(Table::read(&failed.join("signals.csv")).numbers().len(), 1);
    // --on-overrun continue counts them and finishes
    let o = fes_ilc(&[
        "run",
        s(&system),
        "--real-time",
        "--real-time-factor",
        "1e4",
        "--out",
        s(&dir.path().join("counted")),
    ]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let summary = json(&dir.path().join("counted/timing.json"));
    // (at 5 us a point, how many overrun depends on the machine: point 0, which sets
    // every input, always does, as the stopped run above shows)
    assert!(summary["overruns"].as_u64().unwrap() >= 1, "{summary}");
    assert_eq!(summary["points"], 202, "{summary}");
}

#[test]
fn real_time_options_are_checked() {
    let dir = tempfile::tempdir().unwrap();
    let system = one_trial(dir.path());
    // factors outside the documented range, whose deadlines once wrapped into the past
    // (1e-300, 2e-12: an unpaced run with exit 0) or printed 301 digits (1e300)
    for (factor, shown) in [
        ("0", "0"),
        ("1e-300", "1e-300"),
        ("2e-12", "2e-12"),
        ("1e300", "1e300"),
    ] {
        let out = dir.path().join("refused");
        let o = fes_ilc(&[
            "run",
            s(&system),
            "--real-time",
            "--real-time-factor",
            factor,
            "--out",
            s(&out),
        ]);
        assert_eq!(o.code, 2, "{factor}: {}", o.stderr);
        assert!(
            o.stderr.contains(&format!(
                "--real-time-factor: expected a number from 0.01 to 10000 (simulated seconds per wall-clock second), got {shown}"
            )),
            "{}",
            o.stderr
        );
        assert!(!out.exists() && !dir.path().join("refused.unfinished").exists());
    }
    // the pacing options need --real-time
    let o = fes_ilc(&["run", s(&system), "--real-time-factor", "2"]);
    assert_eq!(o.code, 2);
    assert!(o.stderr.contains("--real-time"), "{}", o.stderr);
    // a safe input that is not an input is refused before anything is written
    let bad = paper_system(dir.path(), "bad.toml", |text| {
        text.replace(
            "safe_inputs = { \"plant.stimulation\" = 0.0 }",
            "safe_inputs = { \"plant.position\" = 0.0 }",
        )
    });
    let out = dir.path().join("never");
    let o = fes_ilc(&["run", s(&bad), "--real-time", "--out", s(&out)]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(
        o.stderr
            .contains("safe_inputs: plant.position is not a Real, Integer or Boolean input (it is a Real Output)"),
        "{}",
        o.stderr
    );
    assert!(!out.exists() && !dir.path().join("never.unfinished").exists());
}

/// A tmpfs of `size` mounted at `at` for the test's life (root only: None elsewhere,
/// and the test says it did not run).
struct Tmpfs(PathBuf);

impl Tmpfs {
    fn mount(at: &Path, size: &str) -> Option<Tmpfs> {
        std::fs::create_dir_all(at).unwrap();
        let ok = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs", s(at)])
            .status()
            .is_ok_and(|st| st.success());
        if !ok {
            eprintln!("not run: mounting a tmpfs needs root");
            return None;
        }
        Some(Tmpfs(at.to_path_buf()))
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
    }
}

#[test]
fn a_full_disk_stops_the_real_time_run_and_leaves_whole_lines_and_a_true_unfinished() {
    let _serial = serial();
    let dir = tempfile::tempdir().unwrap();
    let system = paper_system(dir.path(), "twenty.toml", |text| with_trials(text, 20));
    let Some(_disk) = Tmpfs::mount(&dir.path().join("small"), "256k") else {
        return;
    };
    let out = dir.path().join("small/rig");
    // 4,020 points of about 150 bytes in 5 s: the 256 kB disk fills after several of
    // the record's syncs (every 0.5 s), less than half the way
    let o = fes_ilc(&[
        "run",
        s(&system),
        "--real-time",
        "--real-time-factor",
        "40",
        "--out",
        s(&out),
    ]);
    assert_eq!(o.code, 1, "{}", o.stderr);
    assert!(
        o.stderr.contains("the record could not be written")
            && o.stderr.contains("No space left on device")
            && o.stderr.contains("small/rig.unfinished"),
        "{}",
        o.stderr
    );
    let unfinished = dir.path().join("small/rig.unfinished");
    let signals = std::fs::read_to_string(unfinished.join("signals.csv")).unwrap();
    let timing = std::fs::read_to_string(unfinished.join("timing.csv")).unwrap();
    assert!(
        signals.ends_with('\n') && timing.ends_with('\n'),
        "torn lines: {} and {} bytes:\n{}\n{}",
        signals.len(),
        timing.len(),
        &signals[signals.len().saturating_sub(200)..],
        &timing[timing.len().saturating_sub(200)..]
    );
    let marker = std::fs::read_to_string(unfinished.join("UNFINISHED")).unwrap();
    // what UNFINISHED names is what the files end with
    let last_time = signals.lines().last().unwrap().split(',').next().unwrap();
    let last_point = timing.lines().last().unwrap().split(',').next().unwrap();
    assert!(
        marker.contains(&format!("up to t = {last_time} s"))
            && marker.contains(&format!("up to point {last_point},")),
        "{marker}\nlast signals row at {last_time}, last timing row {last_point}"
    );
    // stopped, not run on unrecorded: the run's last point is far from its end
    let stopped_at: f64 = o
        .stderr
        .split("ended at t = ")
        .nth(1)
        .and_then(|t| t.split(':').next())
        .and_then(|t| t.parse().ok())
        .unwrap();
    assert!(stopped_at < 150.0, "{stopped_at}");
    // and within one flush interval of the last point on disk (0.5 s of wall time,
    // 20 s simulated at factor 40, and the 64 kB the writer holds between syncs)
    let on_disk: f64 = last_time.parse().unwrap();
    assert!(
        stopped_at - on_disk <= 20.0 + 64.0 * 1024.0 / 150.0 * 0.05,
        "{stopped_at} {on_disk}"
    );
}

#[test]
fn a_mount_point_as_out_is_refused_before_the_run() {
    let dir = tempfile::tempdir().unwrap();
    let system = one_trial(dir.path());
    let Some(_mount) = Tmpfs::mount(&dir.path().join("mnt"), "1m") else {
        return;
    };
    let started = Instant::now();
    let o = fes_ilc(&["run", s(&system), "--out", s(&dir.path().join("mnt"))]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(o.stderr.contains("is a mount point"), "{}", o.stderr);
    assert!(started.elapsed() < Duration::from_secs(30));
}

#[test]
fn a_full_temporary_disk_is_named_as_such_not_as_a_refused_archive() {
    let dir = tempfile::tempdir().unwrap();
    let Some(_disk) = Tmpfs::mount(&dir.path().join("tmp"), "16k") else {
        return;
    };
    let plant = common::fmu("FesPlant");
    let o = Command::new(env!("CARGO_BIN_EXE_fes-ilc"))
        .args(["info", s(&plant)])
        .env("TMPDIR", dir.path().join("tmp"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("no space left while unpacking") && stderr.contains("TMPDIR"),
        "{stderr}"
    );
    assert!(!stderr.contains("refused"), "{stderr}");
}
