//! fes-ilc sweep: the same file whatever the threads or shards, resumption, refusals
//! before any run, failed configurations recorded.

mod common;
use common::{Outcome, fes_ilc, paper_system, with_parameters};
use std::path::{Path, PathBuf};

/// A sweep file next to a copy of the paper system (with absolute FMU paths).
fn sweep_file(dir: &Path, body: &str) -> PathBuf {
    sweep_file_on(dir, body, |text| text)
}

/// As [`sweep_file`], the system as `edit` makes it.
fn sweep_file_on(dir: &Path, body: &str, edit: impl FnOnce(String) -> String) -> PathBuf {
    paper_system(dir, "system.toml", edit);
    let path = dir.join("sweep.toml");
    std::fs::write(
        &path,
        format!("system = \"system.toml\"\ntrials = 3\n{body}"),
    )
    .unwrap();
    path
}

const GRID: &str = "set = { \"controller.mode\" = 2 }\n\
[[grid]]\nparameter = \"controller.L\"\nvalues = [0.1, 0.5, 0.9]\n\
[[grid]]\nparameter = \"controller.psi\"\nrange = { from = 0.0, to = 10.0, count = 2 }\n";

fn run(sweep: &Path, out: &Path, extra: &[&str]) -> Outcome {
    let mut args = vec![
        "sweep",
        sweep.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend(extra);
    let o = fes_ilc(&args);
    assert_eq!(o.code, 0, "{}", o.stderr);
    o
}

#[test]
fn the_file_is_the_same_whatever_the_threads_shards_or_resumption() {
    let dir = tempfile::tempdir().unwrap();
    let sweep = sweep_file(dir.path(), GRID);
    let one = dir.path().join("one");
    let two = dir.path().join("two");
    run(&sweep, &one, &["--threads", "1"]);
    run(&sweep, &two, &["--threads", "2"]);
    let a = std::fs::read_to_string(one.join("sweep.csv")).unwrap();
    assert_eq!(a, std::fs::read_to_string(two.join("sweep.csv")).unwrap());
    assert_eq!(a.lines().count(), 1 + 6);
    assert!(
        a.lines()
            .next()
            .unwrap()
            .starts_with("index,controller.L,controller.psi,status,rmse_first,rmse_last")
    );
    assert!(a.lines().skip(1).all(|l| l.contains(",ok,")), "{a}");
    assert!(one.join("heatmap_final_rmse.svg").is_file());
    // shards, merged
    let s0 = dir.path().join("s0");
    let s1 = dir.path().join("s1");
    run(&sweep, &s0, &["--shard", "0/2"]);
    run(&sweep, &s1, &["--shard", "1/2"]);
    assert_eq!(
        std::fs::read_to_string(s0.join("sweep.csv"))
            .unwrap()
            .lines()
            .count(),
        1 + 3
    );
    let merged = dir.path().join("merged");
    let o = fes_ilc(&[
        "sweep",
        "merge",
        s0.to_str().unwrap(),
        s1.to_str().unwrap(),
        "--out",
        merged.to_str().unwrap(),
    ]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    assert_eq!(
        a,
        std::fs::read_to_string(merged.join("sweep.csv")).unwrap()
    );
    // resumption: keep the header and two rows, run again
    let lines: Vec<&str> = a.lines().collect();
    std::fs::write(
        one.join("sweep.csv"),
        format!("{}\n{}\n{}\n", lines[0], lines[1], lines[4]),
    )
    .unwrap();
    let o = run(&sweep, &one, &[]);
    assert!(
        o.stdout
            .contains("6 configurations: 4 run (0 failed), 2 already done"),
        "{}",
        o.stdout
    );
    assert_eq!(a, std::fs::read_to_string(one.join("sweep.csv")).unwrap());
}

#[test]
fn monte_carlo_is_seeded_and_relative() {
    let dir = tempfile::tempdir().unwrap();
    let body = "[monte_carlo]\nsamples = 4\nseed = 7\n[[monte_carlo.parameter]]\nparameter = \"plant.K_B2\"\ndistribution = \"uniform\"\nrelative = 0.3\n";
    let sweep = sweep_file(dir.path(), body);
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    run(&sweep, &a, &["--threads", "2"]);
    run(&sweep, &b, &["--threads", "1"]);
    let text = std::fs::read_to_string(a.join("sweep.csv")).unwrap();
    assert_eq!(text, std::fs::read_to_string(b.join("sweep.csv")).unwrap());
    for line in text.lines().skip(1) {
        let k: f64 = line.split(',').nth(1).unwrap().parse().unwrap();
        assert!((5.78 * 0.7..=5.78 * 1.3).contains(&k), "K_B2 = {k}");
    }
    assert!(a.join("histogram_final_rmse.svg").is_file());
}

/// `fes-ilc ARGS` exits 2 and its message contains `expected`.
fn exits_2(args: &[&str], expected: &str) {
    let o = fes_ilc(args);
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(
        o.stderr.contains(expected),
        "expected {expected:?} in {}",
        o.stderr
    );
}

fn refused(body: &str, expected: &str, line: Option<usize>) {
    let dir = tempfile::tempdir().unwrap();
    let sweep = sweep_file(dir.path(), body);
    let out = dir.path().join("out");
    let o = fes_ilc(&[
        "sweep",
        sweep.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(
        o.stderr.contains(expected),
        "expected {expected:?} in {}",
        o.stderr
    );
    if let Some(line) = line {
        assert!(
            o.stderr.contains(&format!("sweep.toml, line {line}:")),
            "{}",
            o.stderr
        );
    }
    assert!(
        !out.join("sweep.csv").exists() && !out.join("sweep.partial.csv").exists(),
        "no run started"
    );
}

#[test]
fn bad_sweeps_are_refused_before_any_run() {
    refused(
        "[[grid]]\nparameter = \"controller.Lx\"\nvalues = [0.1]\n",
        "controller (FesController) has no parameter Lx",
        Some(4),
    );
    refused(
        "[[grid]]\nparameter = \"controller.L\"\nrange = { from = 0.1, to = 0.2, count = 0 }\n",
        "controller.L: the range is empty",
        Some(5),
    );
    refused(
        "[[grid]]\nparameter = \"controller.L\"\nvalues = []\n",
        "controller.L: the list of values is empty",
        Some(4),
    );
    refused(
        "[[grid]]\nparameter = \"controller.L\"\nvalues = [0.5, 3.0]\n",
        "configuration 1 (controller.L = 3) is refused: controller: setting L = 3 was refused: fmi2SetReal returned Error: fmi2SetReal: L = 3 is above its maximum 2",
        None,
    );
    refused(
        "[[grid]]\nparameter = \"plant.position\"\nvalues = [0.1]\n",
        "plant.position is a continuous Real output, not a Real or Integer parameter",
        Some(4),
    );
}

#[test]
fn a_failing_configuration_is_recorded_and_the_sweep_goes_on() {
    let dir = tempfile::tempdir().unwrap();
    // the controller refuses a communication step other than its own at the first fmi2DoStep
    let sweep = sweep_file(
        dir.path(),
        "[[grid]]\nparameter = \"controller.communicationStep\"\nvalues = [0.05, 0.1, 0.05]\n",
    );
    let out = dir.path().join("out");
    let o = run(&sweep, &out, &[]);
    assert!(
        o.stdout.contains("3 configurations: 3 run (1 failed)"),
        "{}",
        o.stdout
    );
    let text = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let rows: Vec<&str> = text.lines().skip(1).collect();
    assert!(rows[0].contains(",ok,") && rows[2].contains(",ok,"));
    assert!(rows[1].contains(",failed,"), "{}", rows[1]);
    assert!(
        rows[1].contains(
            "expected communicationStepSize = 0.1 (parameter communicationStep) but got 0.05"
        ),
        "{}",
        rows[1]
    );
}

#[test]
fn sweeps_beyond_the_limits_or_with_wrong_kinds_of_values_are_refused_before_any_run() {
    refused(
        "[[grid]]\nparameter = \"controller.L\"\nrange = { from = 0.1, to = 0.2, count = 1000000000000 }\n",
        "controller.L: count = 1000000000000 is more than the 10000000 configurations",
        Some(5),
    );
    refused(
        "[[grid]]\nparameter = \"controller.L\"\nrange = { from = nan, to = 0.2, count = 3 }\n",
        "controller.L: the range's from = NaN and to = 0.2 must be finite numbers",
        Some(5),
    );
    // 4194304 x 2097152 x 2097152 overflows 64 bits: refused, not "0 configurations"
    refused(
        "[[grid]]\nparameter = \"controller.L\"\nrange = { from = 0.1, to = 0.2, count = 4194304 }\n\
         [[grid]]\nparameter = \"controller.psi\"\nrange = { from = 0.0, to = 1.0, count = 2097152 }\n\
         [[grid]]\nparameter = \"controller.Kp\"\nrange = { from = 5.0, to = 10.0, count = 2097152 }\n",
        "the grid has 4194304 x 2097152 x 2097152 configurations; at most 10000000 are allowed",
        None,
    );
    refused(
        "[monte_carlo]\nsamples = 1000000000000\nseed = 1\n[[monte_carlo.parameter]]\nparameter = \"controller.L\"\ndistribution = \"uniform\"\nrelative = 0.1\n",
        "monte_carlo.samples must be between 1 and 10000000, got 1000000000000",
        None,
    );
    refused(
        "[[grid]]\nparameter = \"controller.mode\"\nvalues = [0.4, 1.0]\n",
        "controller.mode is an Integer parameter: the value 0.4 is not a whole number",
        Some(4),
    );
    // a grid value the controller cannot allocate for is named, not an abort
    refused(
        "[[grid]]\nparameter = \"controller.communicationStep\"\nvalues = [0.05, 1e-9]\n",
        "configuration 1 (controller.communicationStep = 1e-9) is refused",
        None,
    );
    // trials beyond the step limit: refused by the run's length, before the header
    // would give each of 999999999999 trials a column (a 24 TB allocation once)
    let dir = tempfile::tempdir().unwrap();
    let sweep = sweep_file(dir.path(), GRID);
    let text = std::fs::read_to_string(&sweep)
        .unwrap()
        .replace("trials = 3", "trials = 999999999999");
    std::fs::write(&sweep, text).unwrap();
    exits_2(
        &[
            "sweep",
            sweep.to_str().unwrap(),
            "--out",
            dir.path().join("o").to_str().unwrap(),
        ],
        "steps; at most 10000000 are allowed",
    );
    assert!(!dir.path().join("o").exists(), "no run started");
    // within the step limit, beyond the columns a row can carry
    let dir = tempfile::tempdir().unwrap();
    // 20000 trials of 10.05 s at 0.05 s: 4.02e6 steps
    let sweep = sweep_file(dir.path(), GRID);
    let text = std::fs::read_to_string(&sweep)
        .unwrap()
        .replace("trials = 3", "trials = 20000");
    std::fs::write(&sweep, text).unwrap();
    exits_2(
        &[
            "sweep",
            sweep.to_str().unwrap(),
            "--out",
            dir.path().join("o").to_str().unwrap(),
        ],
        "trials = 20000: a sweep's row has a column per trial; at most 10000 trials are allowed",
    );
    let dir = tempfile::tempdir().unwrap();
    let sweep = sweep_file(dir.path(), GRID);
    exits_2(
        &[
            "sweep",
            sweep.to_str().unwrap(),
            "--threads",
            "100000",
            "--out",
            dir.path().join("o").to_str().unwrap(),
        ],
        "--threads 100000: give 1 to 1024 worker threads",
    );
}

#[test]
fn a_relative_sweep_refuses_a_base_value_outside_the_declared_range() {
    let dir = tempfile::tempdir().unwrap();
    // the system sets K_B2 beyond its declared maximum of 1000
    let sweep = sweep_file_on(
        dir.path(),
        "[monte_carlo]\nsamples = 4\nseed = 1\n[[monte_carlo.parameter]]\nparameter = \"plant.K_B2\"\ndistribution = \"uniform\"\nrelative = 0.1\n",
        |text| with_parameters(text, "plant", "K_B2 = 5000.0"),
    );
    exits_2(
        &[
            "sweep",
            sweep.to_str().unwrap(),
            "--out",
            dir.path().join("o").to_str().unwrap(),
        ],
        "plant.K_B2: its value in force 5000 lies outside its declared range [0, 1000]",
    );
}

#[test]
fn an_edited_sweep_does_not_resume_into_old_results() {
    let dir = tempfile::tempdir().unwrap();
    let sweep = sweep_file(dir.path(), GRID);
    let out = dir.path().join("out");
    run(&sweep, &out, &[]);
    // same parameter names, new values: the old rows must not be taken for the new ones
    std::fs::write(
        &sweep,
        std::fs::read_to_string(&sweep)
            .unwrap()
            .replace("[0.1, 0.5, 0.9]", "[0.2, 0.3, 0.4]"),
    )
    .unwrap();
    exits_2(
        &[
            "sweep",
            sweep.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        "were written by a different sweep",
    );
}

#[test]
fn merge_refuses_shards_of_different_sweeps_and_incomplete_sets() {
    let dir = tempfile::tempdir().unwrap();
    let sweep = sweep_file(dir.path(), GRID);
    let shard = |i: usize| dir.path().join(format!("shard{i}"));
    run(&sweep, &shard(0), &["--shard", "0/3"]);
    run(&sweep, &shard(1), &["--shard", "1/3"]);
    let merged = dir.path().join("merged");
    exits_2(
        &[
            "sweep",
            "merge",
            shard(0).to_str().unwrap(),
            shard(1).to_str().unwrap(),
            "--out",
            merged.to_str().unwrap(),
        ],
        "2 of the 6 configurations are in none of the folders (the first: 2, 5)",
    );
    assert!(!merged.join("sweep.csv").exists());
    let other_dir = tempfile::tempdir().unwrap();
    let other = sweep_file(other_dir.path(), &GRID.replace("0.9]", "0.8]"));
    run(&other, &shard(2), &["--shard", "2/3"]);
    exits_2(
        &[
            "sweep",
            "merge",
            shard(0).to_str().unwrap(),
            shard(1).to_str().unwrap(),
            shard(2).to_str().unwrap(),
            "--out",
            merged.to_str().unwrap(),
        ],
        "shards of different sweeps",
    );
    exits_2(
        &[
            "sweep",
            "merge",
            shard(0).to_str().unwrap(),
            shard(0).to_str().unwrap(),
            "--out",
            merged.to_str().unwrap(),
        ],
        "configuration 0 is in both",
    );
}

#[test]
fn a_torn_row_left_by_a_kill_is_dropped_and_run_again() {
    let dir = tempfile::tempdir().unwrap();
    let sweep = sweep_file(dir.path(), GRID);
    let full = dir.path().join("full");
    run(&sweep, &full, &[]);
    let expected = std::fs::read_to_string(full.join("sweep.csv")).unwrap();
    // a killed run: header, rows 0 and 1 whole, row 2 cut in the middle of its line
    let out = dir.path().join("out");
    std::fs::create_dir(&out).unwrap();
    std::fs::copy(
        full.join("sweep.fingerprint"),
        out.join("sweep.fingerprint"),
    )
    .unwrap();
    let lines: Vec<&str> = expected.lines().collect();
    let torn = format!(
        "{}\n{}\n{}\n{}",
        lines[0],
        lines[1],
        lines[2],
        &lines[3][..lines[3].len() / 2]
    );
    std::fs::write(out.join("sweep.partial.csv"), torn).unwrap();
    let o = run(&sweep, &out, &[]);
    assert!(o.stdout.contains("6 configurations: 4 run"), "{}", o.stdout);
    assert_eq!(
        std::fs::read_to_string(out.join("sweep.csv")).unwrap(),
        expected
    );
}

#[test]
fn a_refusal_while_resuming_keeps_the_earlier_rows_and_nothing_of_this_run() {
    // configuration 2 is refused at initialisation; configuration 0 ran in an earlier,
    // killed run whose whole row is in sweep.partial.csv; configuration 1 runs (one
    // thread, in order) before the refusal, and its row is cut off again
    let dir = tempfile::tempdir().unwrap();
    let sweep = sweep_file(
        dir.path(),
        "[[grid]]\nparameter = \"controller.communicationStep\"\nvalues = [0.05, 0.025, 1e-9]\n",
    );
    let out = dir.path().join("out");
    let refused_run = || {
        fes_ilc(&[
            "sweep",
            sweep.to_str().unwrap(),
            "--threads",
            "1",
            "--out",
            out.to_str().unwrap(),
        ])
    };
    let first = refused_run();
    assert_eq!(first.code, 2, "{}", first.stderr);
    // the folder is as it was: the run made it, and took it back with its fingerprint
    assert!(!out.exists(), "a refused sweep left {}", out.display());
    // what a killed run of this sweep leaves: its fingerprint, and in the partial file
    // the header and row 0, taken from a run of configuration 0 alone
    let loaded = orchestrator::sweep::Sweep::load(&sweep, 1 << 30).unwrap();
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(
        out.join(orchestrator::sweep::FINGERPRINT_FILE),
        orchestrator::sweep::fingerprint(&loaded).unwrap(),
    )
    .unwrap();
    std::fs::create_dir_all(dir.path().join("alone")).unwrap();
    let alone = sweep_file(
        &dir.path().join("alone"),
        "[[grid]]\nparameter = \"controller.communicationStep\"\nvalues = [0.05]\n",
    );
    let alone_out = dir.path().join("alone-out");
    run(&alone, &alone_out, &[]);
    let csv = std::fs::read_to_string(alone_out.join("sweep.csv")).unwrap();
    std::fs::write(out.join("sweep.partial.csv"), &csv).unwrap();
    let second = refused_run();
    assert_eq!(second.code, 2, "{}", second.stderr);
    assert!(
        second
            .stderr
            .contains("configuration 2 (controller.communicationStep = 1e-9) is refused"),
        "{}",
        second.stderr
    );
    assert_eq!(
        std::fs::read_to_string(out.join("sweep.partial.csv")).unwrap(),
        csv
    );
    assert!(!out.join("sweep.csv").exists());
}

#[test]
fn monte_carlo_parameters_given_twice_non_finite_or_both_ways_are_refused_by_line() {
    let parameter = |name: &str, rest: &str| {
        format!(
            "[[monte_carlo.parameter]]\nparameter = \"{name}\"\ndistribution = \"uniform\"\n{rest}"
        )
    };
    let head = "[monte_carlo]\nsamples = 2\nseed = 1\n";
    refused(
        &format!(
            "{head}{}{}",
            parameter("plant.K_B2", "relative = 0.1\n"),
            parameter("plant.K_B2", "relative = 0.2\n")
        ),
        "plant.K_B2 is varied twice",
        Some(11),
    );
    refused(
        &format!(
            "{head}{}",
            parameter("plant.K_B2", "relative = 0.1\nlow = 1.0\nhigh = 2.0\n")
        ),
        "plant.K_B2: give relative, or low and high (uniform) or mean and sd (normal), not both",
        Some(8),
    );
    refused(
        &format!("{head}{}", parameter("plant.K_B2", "relative = nan\n")),
        "plant.K_B2: relative must be a finite number",
        Some(8),
    );
    // an Integer parameter drawn from NaN bounds used to run with 0
    refused(
        &format!(
            "{head}{}",
            parameter("controller.mode", "low = nan\nhigh = 1.0\n")
        ),
        "controller.mode: low must be a finite number",
        Some(8),
    );
}

#[test]
fn a_resumed_folder_with_a_row_beyond_the_sweep_is_refused_naming_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let sweep = sweep_file(
        dir.path(),
        "[[grid]]\nparameter = \"controller.L\"\nvalues = [0.1, 0.2]\n",
    );
    let out = dir.path().join("out");
    let first = run(&sweep, &out, &[]);
    assert!(
        first.stdout.contains("2 configurations: 2 run"),
        "{}",
        first.stdout
    );
    let csv = out.join("sweep.csv");
    let text = std::fs::read_to_string(&csv).unwrap();
    let last = text.lines().last().unwrap();
    let beyond = format!("5000{}", &last[last.find(',').unwrap()..]);
    std::fs::write(&csv, format!("{text}{beyond}\n")).unwrap();
    let o = fes_ilc(&[
        "sweep",
        sweep.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(
        o.stderr.contains(&format!(
            "{}, line 4: configuration 5000 is beyond the sweep's 2",
            csv.display()
        )),
        "{}",
        o.stderr
    );
}

#[test]
fn a_relative_spread_around_0_is_refused() {
    // 0 x (1 +- r) is 0: every configuration would be the same, silently
    let dir = tempfile::tempdir().unwrap();
    let sweep = sweep_file_on(
        dir.path(),
        "[monte_carlo]\nsamples = 4\nseed = 1\n[[monte_carlo.parameter]]\nparameter = \"plant.K_B2\"\ndistribution = \"normal\"\nrelative = 0.1\n",
        |text| with_parameters(text, "plant", "K_B2 = 0.0"),
    );
    exits_2(
        &[
            "sweep",
            sweep.to_str().unwrap(),
            "--out",
            dir.path().join("o").to_str().unwrap(),
        ],
        "plant.K_B2: its value in force is 0, and a spread relative to 0 is 0",
    );
}

#[test]
fn a_sweep_up_to_1e308_draws_its_figures_by_index_instead_of_hanging() {
    // the last cell's edge overflowed to infinity and plotters never finished its ticks
    let dir = tempfile::tempdir().unwrap();
    let sweep = sweep_file(
        dir.path(),
        "set = { \"controller.mode\" = 2 }\n[[grid]]\nparameter = \"controller.L\"\nvalues = [0.1, 0.5]\n[[grid]]\nparameter = \"controller.psi\"\nrange = { from = 0.0, to = 1e308, count = 3 }\n",
    );
    let out = dir.path().join("out");
    run(&sweep, &out, &["--threads", "1"]);
    let svg = std::fs::read_to_string(out.join("heatmap_final_rmse.svg")).unwrap();
    assert!(svg.contains("by index: its values do not fit a linear axis"));
    // and the range's points: 0, 5e307 and 1e308 (its last point once overflowed to inf)
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    for psi in [",0.0,", ",5e307,", ",1e308,"] {
        assert!(csv.contains(psi), "{psi}: {csv}");
    }
    assert!(!csv.contains("inf"), "{csv}");
}

/// A Boolean parameter may be given in `set` (it is applied: the controller's
/// linearisation makes the stimulation a pulse width, and every RMSE changes), not varied;
/// `[evaluate] velocity_from_trial` counts the peak velocity from that trial, and must be
/// a trial of the system.
#[test]
fn a_boolean_is_set_not_varied_and_the_velocity_ratio_counts_from_its_trial() {
    let dir = tempfile::tempdir().unwrap();
    let rows = |name: &str, body: &str| -> Vec<Vec<String>> {
        let folder = dir.path().join(name);
        std::fs::create_dir_all(&folder).unwrap();
        let sweep = sweep_file(&folder, body);
        let out = folder.join("out");
        run(&sweep, &out, &[]);
        std::fs::read_to_string(out.join("sweep.csv"))
            .unwrap()
            .lines()
            .map(|l| l.split(',').map(str::to_string).collect())
            .collect()
    };
    let column = |rows: &[Vec<String>], name: &str| -> f64 {
        let i = rows[0].iter().position(|c| c == name).unwrap();
        rows[1][i].parse().unwrap()
    };
    let grid = "[[grid]]\nparameter = \"controller.L\"\nvalues = [0.1]\n";
    let plain = rows(
        "plain",
        &format!("set = {{ \"controller.mode\" = 1 }}\n{grid}"),
    );
    let linearised = rows(
        "linearised",
        &format!(
            "set = {{ \"controller.mode\" = 1, \"controller.linearisation\" = true }}\n{grid}"
        ),
    );
    assert_ne!(
        column(&plain, "rmse_trial_2"),
        column(&linearised, "rmse_trial_2")
    );
    // against the peaks of the same run's recorded velocity (fes-ilc run): trials 2 and 3's
    // larger over trial 1's
    let from_2 = rows(
        "from_2",
        &format!(
            "set = {{ \"controller.mode\" = 1 }}\n{grid}[evaluate]\nvelocity_from_trial = 2\n"
        ),
    );
    let recorded = dir.path().join("recorded");
    let o = fes_ilc(&[
        "run",
        dir.path()
            .join("plain")
            .join("system.toml")
            .to_str()
            .unwrap(),
        "--out",
        recorded.to_str().unwrap(),
        "--set",
        "controller.mode=1",
        "--set",
        "controller.L=0.1",
    ]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let signals = std::fs::read_to_string(recorded.join("signals.csv")).unwrap();
    let header: Vec<&str> = signals.lines().next().unwrap().split(',').collect();
    let at = |name: &str| header.iter().position(|c| *c == name).unwrap();
    let (trial, velocity) = (at("controller.trial"), at("plant.velocity"));
    let mut peaks = [0.0f64; 3];
    for line in signals.lines().skip(1) {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        if let Some(p) = peaks.get_mut(v[trial] as usize) {
            *p = p.max(v[velocity].abs());
        }
    }
    let expected = peaks[1].max(peaks[2]) / peaks[0];
    let later = column(&from_2, "peak_velocity_ratio");
    assert!(
        (later - expected).abs() <= 1e-12 * expected,
        "from trial 2: {later}, the run's peaks {peaks:?}"
    );
    let all = column(&plain, "peak_velocity_ratio");
    assert!(
        (all - expected.max(1.0)).abs() <= 1e-12 * all,
        "every trial: {all}, the run's peaks {peaks:?}"
    );
    assert_eq!(
        column(&from_2, "rmse_trial_3"),
        column(&plain, "rmse_trial_3")
    );
    refused(
        "[[grid]]\nparameter = \"controller.linearisation\"\nvalues = [1]\n",
        "controller.linearisation is a fixed Boolean parameter, not a Real or Integer parameter (a Boolean parameter may be given in set, not varied)",
        Some(4),
    );
    refused(
        &format!("{grid}[evaluate]\nvelocity_from_trial = 4\n"),
        "evaluate.velocity_from_trial = 4: must be a trial of the system, 1 to 3",
        Some(7),
    );
}
