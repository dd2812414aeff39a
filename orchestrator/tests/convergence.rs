//! fes-ilc convergence against 16-trial co-simulations of the same loops: over 20 P-ILC
//! gains in [0.05, 1] the predicted class (monotonic, turns up, grows; the rule in
//! orchestrator/src/convergence.rs) must agree with the class of the simulated RMSE
//! sequence, by the same rule, for at least 95 % of the gains.

mod common;
use common::{fes_ilc, workspace};

#[test]
fn predicted_classes_agree_with_simulated_trials() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("convergence");
    let o = fes_ilc(&[
        "-q",
        "convergence",
        "--range",
        "0.05:1:20",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let analysis: serde_json::Value = common::json(&out.join("convergence.json"));
    assert!(out.join("convergence.svg").is_file());
    let predicted: Vec<(f64, String)> = analysis["gains"]
        .as_array()
        .unwrap()
        .iter()
        .map(|g| {
            (
                g["gain"].as_f64().unwrap(),
                g["class"].as_str().unwrap().to_string(),
            )
        })
        .collect();
    assert_eq!(predicted.len(), 20);
    // the same 20 loops, co-simulated through the FMUs
    let sweep = dir.path().join("gains.toml");
    std::fs::write(
        &sweep,
        format!(
            "system = {:?}\ntrials = 16\nset = {{ \"controller.mode\" = 1 }}\n\n[[grid]]\nparameter = \"controller.L\"\nrange = {{ from = 0.05, to = 1.0, count = 20 }}\n",
            workspace().join("orchestrator/systems/paper.toml").to_str().unwrap()
        ),
    )
    .unwrap();
    let results = dir.path().join("sweep");
    let o = fes_ilc(&[
        "-q",
        "sweep",
        sweep.to_str().unwrap(),
        "--out",
        results.to_str().unwrap(),
    ]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let text = std::fs::read_to_string(results.join("sweep.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let column = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (gain, first, last, monotonic) = (
        column("controller.L"),
        column("rmse_first"),
        column("rmse_last"),
        column("monotonic"),
    );
    let mut agree = 0;
    let mut rows = 0;
    for line in lines {
        let f: Vec<&str> = line.split(',').collect();
        let l: f64 = f[gain].parse().unwrap();
        let simulated = if f[monotonic] == "true" {
            "monotonic"
        } else if f[last].parse::<f64>().unwrap() < f[first].parse::<f64>().unwrap() {
            "turns-up"
        } else {
            "grows"
        };
        let (_, class) = predicted
            .iter()
            .find(|(g, _)| (g - l).abs() < 1e-9)
            .unwrap_or_else(|| panic!("gain {l} not analysed"));
        println!("L = {l:.4}: predicted {class}, simulated {simulated}");
        rows += 1;
        if class == simulated {
            agree += 1;
        }
    }
    assert_eq!(rows, 20);
    assert!(agree * 100 >= 95 * rows, "{agree} of {rows} agree");
    // the paper's gains: L = 0.2 turns up (after trial 8), 0.8 and 0.9 grow
    let o = fes_ilc(&[
        "-q",
        "convergence",
        "--gains",
        "0.2,0.8,0.9",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let paper: serde_json::Value = common::json(&out.join("convergence.json"));
    let g = paper["gains"].as_array().unwrap();
    assert_eq!(g[0]["class"], "turns-up");
    assert_eq!(g[0]["best_trial"], 8);
    assert_eq!(g[1]["class"], "grows");
    assert_eq!(g[2]["class"], "grows");
    // and the gradient law's bound: monotonic below 2 / sigma_max^2
    let o = fes_ilc(&[
        "-q",
        "convergence",
        "--law",
        "gradient",
        "--gains",
        "0.5,1.5",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let gradient: serde_json::Value = common::json(&out.join("convergence.json"));
    let bound = gradient["gradient_bound"].as_f64().unwrap();
    assert!(0.5 < bound && bound < 1.5, "{bound}");
    // below: no direction grows (the norm is 1: G is singular, its first row is 0, so
    // one direction neither grows nor shrinks); above: some direction grows
    assert!(gradient["gains"][0]["norm"].as_f64().unwrap() <= 1.0 + 1e-9);
    assert!(gradient["gains"][1]["norm"].as_f64().unwrap() > 1.0);
}

#[test]
fn bad_arguments_are_refused() {
    for args in [
        vec!["convergence", "--range", "1:2"],
        vec!["convergence", "--gains", "0.1", "--range", "0:1:3"],
        vec!["convergence", "--gains", "-1"],
        vec!["convergence", "--trials", "0"],
    ] {
        let o = fes_ilc(&args);
        assert_eq!(o.code, 2, "{args:?}: {}", o.stderr);
    }
}
