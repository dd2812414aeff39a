//! The whole muscle through the FMUs: fes-ilc session (the Hill muscle with fatigue behind
//! the linearisation, with rests) and fes-ilc run of the session system, whose metrics
//! leave the rests out.

mod common;
use common::{Table, fes_ilc, fmu, workspace};

#[test]
fn a_session_with_a_tiring_muscle() {
    fmu("FesPlant");
    let out = tempfile::tempdir().unwrap();
    let o = fes_ilc(&["-q", "session", "--out", out.path().to_str().unwrap()]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.path().join("session.json")).unwrap())
            .unwrap();
    let runs = json["runs"].as_array().unwrap();
    let trials = |k: usize, field: &str| -> Vec<f64> {
        runs[k]["trials"]
            .as_array()
            .unwrap()
            .iter()
            .map(|t| t[field].as_f64().unwrap())
            .collect()
    };
    for k in 0..2 {
        assert_eq!(
            trials(k, "rmse").len(),
            30,
            "30 trials, the stop time's point dropped"
        );
        let (start, end) = (trials(k, "fitness_start"), trials(k, "fitness_end"));
        // the muscle tires within each trial and recovers during each rest
        for t in 0..30 {
            assert!(
                end[t] < start[t],
                "trial {}: {} -> {}",
                t + 1,
                start[t],
                end[t]
            );
        }
        for t in 0..29 {
            assert!(start[t + 1] > end[t], "rest after trial {}", t + 1);
        }
        assert!(end[29] < 0.7, "fatigue over the session: {}", end[29]);
        // the stimulation stays a pulse width
        assert!(
            trials(k, "peak_stimulation")
                .iter()
                .all(|s| (0.0..=1.0).contains(s))
        );
    }
    // PD alone loses the task as the muscle tires; P-ILC compensates, at a cost
    let (pd, pilc) = (trials(0, "rmse"), trials(1, "rmse"));
    assert!(
        pd.windows(2).all(|w| w[1] > w[0]),
        "PD's RMSE grows with fatigue: {pd:?}"
    );
    assert!(pilc[29] < 0.5 * pd[29], "{} vs {}", pilc[29], pd[29]);
    let demand = trials(1, "peak_torque_demand");
    assert!(demand[29] > 2.0 * demand[0]);
    for name in [
        "session_rmse.svg",
        "session_peak_stimulation.svg",
        "session_fitness.svg",
        "session.md",
        "session.csv",
    ] {
        assert!(out.path().join(name).is_file(), "{name}");
    }
}

#[test]
fn run_leaves_the_rests_out_of_the_metrics() {
    fmu("FesPlant");
    let out = tempfile::tempdir().unwrap();
    let system = workspace().join("orchestrator/systems/session-fatigue.toml");
    let o = fes_ilc(&[
        "-q",
        "run",
        system.to_str().unwrap(),
        "--out",
        out.path().to_str().unwrap(),
    ]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let trials: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.path().join("trials.json")).unwrap())
            .unwrap();
    let trials = trials.as_array().unwrap();
    assert_eq!(trials.len(), 30);
    // 201 points a trial: the 100 rest points after each are not counted
    assert!(trials.iter().all(|t| t["samples"].as_u64() == Some(201)));
    // and the RMSE is that of the trial's points, recomputed here from signals.csv
    let signals = Table::read(&out.path().join("signals.csv"));
    let (t, rest, r, y) = (
        signals.column("controller.trial"),
        signals.column("controller.resting"),
        signals.column("controller.reference"),
        signals.column("plant.position"),
    );
    let mut sum = vec![0.0f64; 31];
    let mut count = vec![0usize; 31];
    for row in &signals.rows {
        let v = |i: usize| row[i].parse::<f64>().unwrap();
        if v(rest) == 0.0 {
            let k = v(t) as usize;
            sum[k] += (v(r) - v(y)).powi(2);
            count[k] += 1;
        }
    }
    for (k, trial) in trials.iter().enumerate() {
        let expected = (sum[k] / count[k] as f64).sqrt();
        assert!((trial["rmse"].as_f64().unwrap() - expected).abs() < 1e-12);
    }
}

#[test]
fn session_refuses_a_system_without_its_signals() {
    let out = tempfile::tempdir().unwrap();
    let system = workspace().join("orchestrator/systems/paper.toml");
    let o = fes_ilc(&[
        "-q",
        "session",
        "--system",
        system.to_str().unwrap(),
        "--out",
        out.path().join("s").to_str().unwrap(),
    ]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(
        o.stderr.contains("paper.toml")
            && o.stderr.contains("controller.resting")
            && o.stderr.contains("plant.fitness"),
        "{}",
        o.stderr
    );
    assert!(!out.path().join("s").exists(), "nothing written");
}

#[test]
fn the_constrained_scheme_keeps_the_limit_whatever_the_recruitment_estimates() {
    // the 9 x 9 grid of the controller's a1 and a2 over +-20 % (docs/sweeps/hill-mismatch)
    fmu("FesPlant");
    let out = tempfile::tempdir().unwrap();
    let sweep = workspace().join("orchestrator/sweeps/hill_mismatch_constrained_grid.toml");
    let o = fes_ilc(&[
        "-q",
        "sweep",
        sweep.to_str().unwrap(),
        "--out",
        out.path().to_str().unwrap(),
    ]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let sweep = Table::read(&out.path().join("sweep.csv"));
    let (status, growth, ratio) = (
        sweep.column("status"),
        sweep.column("growth_ratio"),
        sweep.column("final_velocity_ratio"),
    );
    let mut n = 0;
    for row in &sweep.rows {
        assert_eq!(&row[status], "ok");
        let (g, r): (f64, f64) = (row[growth].parse().unwrap(), row[ratio].parse().unwrap());
        assert!(
            g <= 1.1 && r <= 1.02,
            "row {n}: growth {g}, velocity / limit {r}"
        );
        n += 1;
    }
    assert_eq!(n, 81);
}
