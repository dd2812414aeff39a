//! Virtual patients end to end: a run of a mismatched, noisy patient through the FMUs,
//! `fes-ilc identify` on its record, the patient file a system includes, the sweep's
//! per-trial figures on a named signal.

mod common;
use common::{Table, fes_ilc, fes_ilc_ok, paper_system, s, with_parameters, with_trials};

/// The mismatched patient of these tests (the paper's: K_M2 0.2025, K_B2 5.78, wn 2.67,
/// zeta 1).
const PATIENT: &str = "K_M2 = 0.45, K_B2 = 4.2, wn = 3.3, zeta = 0.7";

fn record_truth(text: String) -> String {
    text.replace(
        "\"controller.trial\",",
        "\"controller.trial\",\n    \"plant.truePosition\",\n    \"plant.trueVelocity\",",
    )
}

#[test]
fn identify_recovers_a_noise_free_patient_from_the_pd_trial() {
    let dir = tempfile::tempdir().unwrap();
    let system = paper_system(dir.path(), "patient.toml", |t| {
        with_parameters(with_trials(t, 2), "plant", PATIENT).replace("mode = 1,", "mode = 0,")
    });
    let run = dir.path().join("run");
    fes_ilc_ok(&["-q", "run", s(&system), "--out", s(&run)]);
    let out = dir.path().join("identified");
    fes_ilc_ok(&[
        "-q",
        "identify",
        s(&run.join("signals.csv")),
        "--trial",
        "1",
        "--out",
        s(&out),
    ]);
    let identified = common::json(&out.join("patient.json"));
    // the truth: the plant's parameters, the inertia b_a3 + K_M2 with eq 3's b_a3
    let b_a3 = fes_plant::arm_robot::ArmRobotParameters::default().b_a3();
    let truth = [
        ("plantModel.K_M2", 0.45),
        ("plantModel.K_B2", 4.2),
        ("plantModel.wn", 3.3),
        ("plantModel.zeta", 0.7),
    ];
    for (name, want) in truth {
        let got = identified["parameters"][name].as_f64().unwrap();
        assert!((got / want - 1.0).abs() < 1e-6, "{name}: {got} vs {want}");
    }
    let inertia = identified["identification"]["patient"]["inertia"]
        .as_f64()
        .unwrap();
    assert!((inertia / (0.45 + b_a3) - 1.0).abs() < 1e-6);

    // the patient file configures the controller's model: included by a system, the
    // controller's nominal model is the patient's (the predicted feedthrough equals the
    // direct one only with the exact model)
    let included = paper_system(dir.path(), "with-patient.toml", |t| {
        with_parameters(with_trials(t, 2), "plant", PATIENT).replace(
            "parameters = { mode = 1,",
            &format!(
                "parameters_file = \"{}\"\nparameters = {{ mode = 1, feedthrough = 1,",
                s(&out.join("patient.toml"))
            ),
        )
    });
    let direct = paper_system(dir.path(), "direct.toml", |t| {
        with_parameters(with_trials(t, 2), "plant", PATIENT)
    });
    fes_ilc_ok(&["-q", "run", s(&included), "--out", s(&dir.path().join("a"))]);
    fes_ilc_ok(&["-q", "run", s(&direct), "--out", s(&dir.path().join("b"))]);
    let a = Table::read(&dir.path().join("a/signals.csv"));
    let b = Table::read(&dir.path().join("b/signals.csv"));
    let (pa, pb) = (a.column("plant.position"), b.column("plant.position"));
    let worst = a
        .numbers()
        .iter()
        .zip(b.numbers())
        .map(|(x, y)| (x[pa] - y[pb]).abs())
        .fold(0.0, f64::max);
    // one-step predictions of an exact model: equal to rounding (the paper's model
    // would differ by millimetres on this patient)
    assert!(worst < 1e-9, "worst {worst:e}");

    // a parameter given twice, in the system and in the file, is refused naming both
    let twice = paper_system(dir.path(), "twice.toml", |t| {
        with_trials(t, 2).replace(
            "parameters = { mode = 1,",
            &format!(
                "parameters_file = \"{}\"\nparameters = {{ \"plantModel.wn\" = 2.0, mode = 1,",
                s(&out.join("patient.toml"))
            ),
        )
    });
    let refused = fes_ilc(&["-q", "run", s(&twice), "--out", s(&dir.path().join("c"))]);
    assert_eq!(refused.code, 2, "{}", refused.stderr);
    assert!(
        refused.stderr.contains("plantModel.wn") && refused.stderr.contains("patient.toml"),
        "{}",
        refused.stderr
    );

    // convergence reads the patient file too: its analysis differs from the paper's model
    let with = fes_ilc_ok(&["convergence", "--patient", s(&out.join("patient.toml"))]);
    let without = fes_ilc_ok(&["convergence"]);
    assert!(!with.stdout.is_empty());
    assert_ne!(
        with.stdout, without.stdout,
        "the analysis is the patient's model's"
    );
}

#[test]
fn identify_recovers_a_noise_free_whole_muscle_with_its_recruitment_curve() {
    // the whole muscle (muscleModel = 1) with its own recruitment curve, the controller
    // linearising with the default one and exciting trial 1: --muscle whole from the
    // pulse width the muscle got recovers J, K_B2, wn, zeta, a2, a3 (a1 held at 2)
    let dir = tempfile::tempdir().unwrap();
    let system = paper_system(dir.path(), "hill.toml", |t| {
        with_parameters(
            with_trials(t, 1),
            "plant",
            "K_M2 = 0.45, K_B2 = 4.2, wn = 3.3, zeta = 0.7, muscleModel = 1, a2 = 3.0, a3 = 5.1",
        )
        .replace(
            "mode = 1,",
            "mode = 0, linearisation = true, identificationExcitation = 1.0, excitationLowestFrequency = 4.0,",
        )
    });
    let run = dir.path().join("run");
    fes_ilc_ok(&["-q", "run", s(&system), "--out", s(&run)]);
    let out = dir.path().join("identified");
    fes_ilc_ok(&[
        "-q",
        "identify",
        s(&run.join("signals.csv")),
        "--trial",
        "1",
        "--muscle",
        "whole",
        "--random-torque=0",
        "--out",
        s(&out),
    ]);
    let identified = common::json(&out.join("patient.json"));
    for (name, want) in [
        ("plantModel.K_M2", 0.45),
        ("plantModel.K_B2", 4.2),
        ("plantModel.wn", 3.3),
        ("plantModel.zeta", 0.7),
        ("plantModel.a1", 2.0),
        ("plantModel.a2", 3.0),
        ("plantModel.a3", 5.1),
    ] {
        let got = identified["parameters"][name].as_f64().unwrap();
        assert!((got / want - 1.0).abs() < 1e-6, "{name}: {got} vs {want}");
    }
    let text = std::fs::read_to_string(out.join("patient.toml")).unwrap();
    assert!(text.contains("muscle = \"whole (eq 5)\""), "{text}");
}

#[test]
fn identify_refuses_data_that_cannot_identify_naming_why() {
    let dir = tempfile::tempdir().unwrap();
    let system = paper_system(dir.path(), "patient.toml", |t| {
        with_parameters(with_trials(t, 2), "plant", PATIENT).replace("mode = 1,", "mode = 0,")
    });
    let run = dir.path().join("run");
    fes_ilc_ok(&["-q", "run", s(&system), "--out", s(&run)]);
    let signals = run.join("signals.csv");
    let out = dir.path().join("out");
    // two trials: a reset inside
    let o = fes_ilc(&["-q", "identify", s(&signals), "--out", s(&out)]);
    assert_eq!(o.code, 2);
    assert!(o.stderr.contains("reset inside"), "{}", o.stderr);
    assert!(!out.exists(), "nothing written for a refusal");
    // a trial the file does not have
    let o = fes_ilc(&[
        "-q",
        "identify",
        s(&signals),
        "--trial",
        "5",
        "--out",
        s(&out),
    ]);
    assert_eq!(o.code, 2);
    assert!(o.stderr.contains("no trial 5"), "{}", o.stderr);
    // a random torque floor that is no torque, or a corner frequency of none
    for (flag, value, expected) in [
        (
            "--random-torque",
            "-0.1",
            "--random-torque -0.1: give the random torque assumed at least, 0 to 10 N.m",
        ),
        (
            "--random-torque-bandwidth",
            "0",
            "--random-torque-bandwidth 0: give its corner frequency, above 0 and at most 100 Hz",
        ),
    ] {
        let given = format!("{flag}={value}");
        let o = fes_ilc(&[
            "-q",
            "identify",
            s(&signals),
            "--trial",
            "1",
            &given,
            "--out",
            s(&out),
        ]);
        assert_eq!(o.code, 2, "{}", o.stderr);
        assert!(o.stderr.contains(expected), "{}", o.stderr);
        assert!(!out.exists(), "nothing written for a refusal");
    }
    // a constant stimulation, a short trial, a non-finite sample: written by hand
    let write = |name: &str, rows: &dyn Fn(usize) -> String, count: usize| {
        let path = dir.path().join(name);
        let mut text = String::from("time,controller.stimulation,plant.position\n");
        for k in 0..count {
            text.push_str(&format!("{},{}\n", k as f64 * 0.05, rows(k)));
        }
        std::fs::write(&path, text).unwrap();
        path
    };
    let constant = write(
        "constant.csv",
        &|k| format!("1.0,{}", 0.001 * k as f64),
        201,
    );
    let short = write(
        "short.csv",
        &|k| format!("{},{}", (k as f64).sin(), 0.0),
        20,
    );
    let broken = write(
        "broken.csv",
        &|k| {
            format!(
                "{},{}",
                (k as f64).sin(),
                if k == 30 {
                    "NaN".into()
                } else {
                    "0".to_string()
                }
            )
        },
        201,
    );
    for (file, why) in [
        (&constant, "constant"),
        (&short, "too short"),
        (&broken, "non-finite"),
    ] {
        let o = fes_ilc(&["-q", "identify", s(file), "--out", s(&out)]);
        assert_eq!(o.code, 2, "{}: {}", file.display(), o.stderr);
        assert!(o.stderr.contains(why), "{}: {}", file.display(), o.stderr);
        assert!(
            o.stderr.contains(s(file)),
            "the file is named: {}",
            o.stderr
        );
    }
}

#[test]
fn a_sweep_reports_every_trials_rmse_on_the_signal_it_names() {
    let dir = tempfile::tempdir().unwrap();
    let system = paper_system(dir.path(), "system.toml", |t| {
        record_truth(with_trials(t, 4)).replace(
            "name = \"plant\"\n",
            "name = \"plant\"\nparameters = { positionNoise = 0.0005, velocityNoise = 0.005, noiseSeed = 9, effortTorque = 0.03 }\n",
        )
    });
    let sweep = dir.path().join("sweep.toml");
    std::fs::write(
        &sweep,
        "system = \"system.toml\"\n\
         [evaluate]\n\
         output = \"plant.truePosition\"\n\
         velocity = \"plant.trueVelocity\"\n\
         stimulation = \"controller.stimulation\"\n\
         target_rmse = 0.01\n\
         [[grid]]\n\
         parameter = \"controller.L\"\n\
         values = [0.0, 0.1]\n",
    )
    .unwrap();
    let out = dir.path().join("out");
    fes_ilc_ok(&["-q", "sweep", s(&sweep), "--out", s(&out)]);
    let text = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let column = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .unwrap_or_else(|| panic!("sweep.csv has no column {name}: {header:?}"))
    };
    // the ok rows hold no quoted field: split at commas
    let rows: Vec<Vec<String>> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    let number = |row: &Vec<String>, name: &str| row[column(name)].parse::<f64>().unwrap();
    // the same runs recorded whole: every trial's RMSE of truePosition against the
    // reference, computed here from the record
    for (row, gain) in rows.iter().zip(["0.0", "0.1"]) {
        let single = paper_system(dir.path(), &format!("L{gain}.toml"), |_| {
            std::fs::read_to_string(&system)
                .unwrap()
                .replace("L = 0.1,", &format!("L = {gain},"))
        });
        let run = dir.path().join(format!("run{gain}"));
        fes_ilc_ok(&["-q", "run", s(&single), "--out", s(&run)]);
        let record = Table::read(&run.join("signals.csv"));
        let (trial, reference, truth, measured) = (
            record.column("controller.trial"),
            record.column("controller.reference"),
            record.column("plant.truePosition"),
            record.column("plant.position"),
        );
        let rows = record.numbers();
        let mut first_below = None;
        for k in 0..4 {
            let points: Vec<&Vec<f64>> = rows.iter().filter(|r| r[trial] == k as f64).collect();
            let rmse = |column: usize| {
                (points
                    .iter()
                    .map(|r| (r[reference] - r[column]).powi(2))
                    .sum::<f64>()
                    / points.len() as f64)
                    .sqrt()
            };
            let reported = number(row, &format!("rmse_trial_{}", k + 1));
            assert!(
                (reported - rmse(truth)).abs() <= 1e-12 * rmse(truth),
                "L = {gain}, trial {}: {reported} vs {}",
                k + 1,
                rmse(truth)
            );
            // and not the noisy measurement's
            assert!((reported - rmse(measured)).abs() > 1e-9);
            if first_below.is_none() && rmse(truth) <= 0.01 {
                first_below = Some(k + 1);
            }
        }
        let field = &row[column("trials_to_target")];
        match first_below {
            Some(k) => assert_eq!(*field, k.to_string()),
            None => assert_eq!(*field, "never"),
        }
        assert!(number(row, "peak_stimulation") > 0.0);
    }
    // a signal the system does not have is refused, naming the line
    std::fs::write(
        &sweep,
        "system = \"system.toml\"\n[evaluate]\noutput = \"plant.nothing\"\n[[grid]]\nparameter = \"controller.L\"\nvalues = [0.1]\n",
    )
    .unwrap();
    let o = fes_ilc(&[
        "-q",
        "sweep",
        s(&sweep),
        "--out",
        s(&dir.path().join("bad")),
    ]);
    assert_eq!(o.code, 2);
    assert!(
        o.stderr.contains("line 3") && o.stderr.contains("nothing"),
        "{}",
        o.stderr
    );
}

#[test]
fn the_controllers_own_identification_equals_identify_on_its_record() {
    let dir = tempfile::tempdir().unwrap();
    let system = paper_system(dir.path(), "identify.toml", |t| {
        with_parameters(
            with_trials(t, 3),
            "plant",
            &format!("{PATIENT}, positionNoise = 0.0005, velocityNoise = 0.005, noiseSeed = 5, disturbanceTorque = 0.005"),
        )
        .replace(
            "mode = 1,",
            "mode = 0, identifyPatient = true, identificationExcitation = 1.0, excitationLowestFrequency = 4.0,",
        )
        .replace(
            "\"controller.trial\",",
            "\"controller.trial\",\n    \"controller.identificationStatus\",\n    \"controller.identifiedInertia\",\n    \"controller.identifiedK_B2\",\n    \"controller.identifiedWn\",\n    \"controller.identifiedZeta\",\n    \"controller.identifiedInertiaLow\",\n    \"controller.identifiedZetaHigh\",",
        )
    });
    let run = dir.path().join("run");
    let o = fes_ilc_ok(&["-vv", "run", s(&system), "--out", s(&run)]);
    assert!(
        o.stderr.contains("the patient identified from trial 0"),
        "{}",
        o.stderr
    );
    let record = Table::read(&run.join("signals.csv"));
    let rows = record.numbers();
    let status = record.column("controller.identificationStatus");
    // published at the end of trial 1 (0-based): 0 before, 1 after
    assert_eq!(rows[401][status], 0.0);
    let last = rows.last().unwrap();
    assert_eq!(last[status], 1.0);
    let out = dir.path().join("identified");
    fes_ilc_ok(&[
        "-q",
        "identify",
        s(&run.join("signals.csv")),
        "--trial",
        "1",
        "--out",
        s(&out),
    ]);
    let identified = common::json(&out.join("patient.json"));
    let estimates = identified["identification"]["estimates"]
        .as_array()
        .unwrap();
    for (i, column) in [
        "controller.identifiedInertia",
        "controller.identifiedK_B2",
        "controller.identifiedWn",
        "controller.identifiedZeta",
    ]
    .iter()
    .enumerate()
    {
        let cli = estimates[i]["value"].as_f64().unwrap();
        let own = last[record.column(column)];
        assert!(
            (own - cli).abs() <= 1e-9 * cli.abs(),
            "{column}: {own} against {cli}"
        );
    }
    let low = estimates[0]["low"].as_f64().unwrap();
    assert!((last[record.column("controller.identifiedInertiaLow")] - low).abs() <= 1e-9 * low);
    let high = estimates[3]["high"].as_f64().unwrap();
    assert!((last[record.column("controller.identifiedZetaHigh")] - high).abs() <= 1e-9 * high);
}

/// Rows of a sweep.csv as name -> value maps.
fn sweep_rows(path: &std::path::Path) -> Vec<std::collections::HashMap<String, String>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    lines
        .map(|l| {
            header
                .iter()
                .cloned()
                .zip(l.split(',').map(str::to_string))
                .collect()
        })
        .collect()
}

/// Learning for the patient at hand on a smaller population: the first 40 patients of
/// scripts/patient-study's 300 (the same sweep files, their seed), 6 trials, through the
/// FMUs; RMSE against the true position.
#[test]
fn the_patients_model_tracks_the_population_by_the_third_trial() {
    let dir = tempfile::tempdir().unwrap();
    let sweeps = common::workspace().join("orchestrator").join("sweeps");
    let paper = common::workspace()
        .join("orchestrator")
        .join("systems")
        .join("paper.toml");
    let mut shares = Vec::new();
    for name in [
        "patients_identified",
        "patients_identified_light",
        "patients_identified_recommended",
    ] {
        let text = std::fs::read_to_string(sweeps.join(format!("{name}.toml")))
            .unwrap()
            .replace(
                "\"../systems/paper.toml\"",
                &format!("{:?}", paper.display().to_string()),
            )
            .replace("samples = 300", "samples = 40")
            .replace("trials = 30", "trials = 6");
        assert!(
            text.contains("samples = 40") && text.contains("trials = 6"),
            "{name}: the sweep file changed"
        );
        let file = dir.path().join(format!("{name}.toml"));
        std::fs::write(&file, text).unwrap();
        let out = dir.path().join(name);
        fes_ilc_ok(&["-q", "sweep", s(&file), "--out", s(&out)]);
        let rows = sweep_rows(&out.join("sweep.csv"));
        assert_eq!(rows.len(), 40);
        assert!(
            rows.iter().all(|r| r["status"] == "ok"),
            "{name}: a run failed"
        );
        let rmse = |r: &std::collections::HashMap<String, String>, k: usize| -> f64 {
            r[&format!("rmse_trial_{k}")].parse().unwrap()
        };
        let at_3 = rows.iter().filter(|r| rmse(r, 3) <= 0.002).count();
        let mut at_5: Vec<f64> = rows.iter().map(|r| rmse(r, 5)).collect();
        at_5.sort_by(f64::total_cmp);
        let median_5 = 0.5 * (at_5[19] + at_5[20]);
        let over = rows
            .iter()
            .filter(|r| r["peak_velocity_ratio"].parse::<f64>().unwrap() > 1.02)
            .count();
        shares.push((name, at_3, median_5, over));
    }
    println!("{shares:?}");
    // what the schemes reach today (the 300 patients: 70 %, 88 % and 97 % by trial 3,
    // medians 1.23, 1.02 and 1.02 mm at trial 5), short of the goal (99 %, 1 mm): a guard
    // against losing it, and the nominal model's norm-optimal law is far below (39 %,
    // 2.04 mm). The recommended scheme (patient.toml's controller; on these 40: 39 at
    // 2 mm by trial 3, median 1.01 mm at trial 5) keeps every learned trial within 2 % of
    // its velocity bound
    for (name, at_3, median_5, over) in shares {
        let (least, most) = if name.ends_with("light") {
            (33, 0.0012)
        } else if name.ends_with("recommended") {
            assert_eq!(over, 0, "{name}: {over} of 40 over the velocity bound");
            (38, 0.0011)
        } else {
            (26, 0.0014)
        };
        assert!(at_3 >= least, "{name}: {at_3} of 40 at 2 mm by trial 3");
        assert!(median_5 <= most, "{name}: median {median_5} m at trial 5");
    }
}

/// The controller's parameters of a system file.
fn controller_parameters(path: &std::path::Path) -> toml::Table {
    let value: toml::Value = toml::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    value["fmu"]
        .as_array()
        .unwrap()
        .iter()
        .find(|f| f["name"].as_str() == Some("controller"))
        .unwrap()["parameters"]
        .as_table()
        .unwrap()
        .clone()
}

/// The rig runs the recommended system's controller settings (the rig's own updateDeadline
/// aside), and `fes-ilc run` of the recommended system says, at each trial's end, the
/// RMSE, the patient's model with its intervals and the update's step.
#[test]
fn the_rig_and_the_recommended_system_share_the_controller_and_say_each_trial() {
    let systems = common::workspace().join("orchestrator").join("systems");
    let mut rig = controller_parameters(&systems.join("rig.toml"));
    let patient = controller_parameters(&systems.join("patient.toml"));
    assert!(rig.remove("updateDeadline").is_some());
    assert_eq!(rig, patient);
    assert_eq!(patient["learningModel"].as_integer(), Some(1));

    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(systems.join("patient.toml"))
        .unwrap()
        .replace("trials = 16", "trials = 4")
        .replace(
            "../../target/fmu/",
            &format!(
                "{}/",
                common::workspace().join("target").join("fmu").display()
            ),
        );
    let file = dir.path().join("patient.toml");
    std::fs::write(&file, text).unwrap();
    let out = dir.path().join("run");
    let run = fes_ilc_ok(&["run", s(&file), "--out", s(&out)]);
    let said: Vec<&str> = run
        .stderr
        .lines()
        .filter(|l| l.starts_with("trial "))
        .collect();
    assert_eq!(said.len(), 4, "{}", run.stderr);
    // the lines' RMSE is trials.json's
    let trials = common::json(&out.join("trials.json"));
    for (k, line) in said.iter().enumerate() {
        let rmse = trials[k]["rmse"].as_f64().unwrap();
        assert!(
            line.starts_with(&format!(
                "trial {}: RMSE {:.3} mm, controller.identificationStatus",
                k + 1,
                rmse * 1e3
            )),
            "{line}"
        );
        assert!(
            line.contains("controller.identifiedK_B2Low")
                && line.contains("controller.learningStep"),
            "{line}"
        );
    }
    // fitBeforeUpdate: trial 1's update is made in the rest after it, on the patient
    // identified from trial 1, with the cautious half step; trial 2's on the fit of trials
    // 1 and 2, with the step the model's prediction allows
    assert!(patient["fitBeforeUpdate"].as_bool() == Some(true));
    assert!(
        said[0].contains("controller.identificationStatus 1.000000")
            && said[0].ends_with("controller.learningStep 0.500000"),
        "{}",
        said[0]
    );
    assert!(
        !said[1].ends_with("controller.learningStep 0.000000")
            && !said[1].ends_with("controller.learningStep 0.500000"),
        "{}",
        said[1]
    );
}

/// `fes-ilc convergence --patient` with an identified patient's intervals reports the
/// worst case over the interval box: checked against the map computed here for one
/// corner of the box, and the recommended step is monotonic at every corner.
#[test]
fn convergence_reports_the_worst_case_over_an_identified_patients_intervals() {
    let dir = tempfile::tempdir().unwrap();
    let patient = dir.path().join("patient.toml");
    // a patient file as fes-ilc identify writes it (the paper's K_M2 0.2025 with eq 3's
    // b_a3: inertia 0.5571), intervals of +-10 %
    let b_a3 = fes_plant::arm_robot::ArmRobotParameters::default().b_a3();
    let values = [
        ("inertia", 0.45 + b_a3),
        ("K_B2", 4.2),
        ("wn", 3.3),
        ("zeta", 0.7),
    ];
    let mut text = format!(
        "[parameters]\n\"plantModel.K_M2\" = 0.45\n\"plantModel.K_B2\" = 4.2\n\"plantModel.wn\" = 3.3\n\"plantModel.zeta\" = 0.7\n\n[identification]\nmuscle = \"linear\"\n"
    );
    for (name, v) in values {
        text.push_str(&format!(
            "\n[identification.{name}]\nvalue = {v:?}\nstandard_error = {:?}\nlow = {:?}\nhigh = {:?}\n",
            0.05 * v,
            0.9 * v,
            1.1 * v
        ));
    }
    std::fs::write(&patient, text).unwrap();
    let out = dir.path().join("convergence");
    let run = fes_ilc_ok(&[
        "convergence",
        "--law",
        "norm-optimal",
        "--gains",
        "1",
        "--patient",
        s(&patient),
        "--out",
        s(&out),
    ]);
    assert!(run.stdout.contains("95 % interval box"), "{}", run.stdout);
    let analysis = common::json(&out.join("convergence.json"));
    let robust = &analysis["robust"];
    assert_eq!(robust["plants"].as_u64(), Some(17));
    for (i, (_, v)) in values.iter().enumerate() {
        assert!((robust["low"][i].as_f64().unwrap() / (0.9 * v) - 1.0).abs() < 1e-12);
        assert!((robust["model"][i].as_f64().unwrap() / v - 1.0).abs() < 1e-9);
    }
    // independently: the map at every corner, from the controller's own lifted model and
    // law, for the recommended step and for the full step
    let mut controller = fes_controller::FesController::default();
    let p = &mut controller.parameters;
    p.plant_model.arm_robot.virtual_mass = 0.45;
    p.plant_model.arm_robot.virtual_damping = 4.2;
    p.plant_model.muscle.natural_frequency = 3.3;
    p.plant_model.muscle.damping_ratio = 0.7;
    let n = 201;
    let law = fes_controller::lifted::ModelBasedLaw::new(
        fes_controller::lifted::Law::NormOptimal,
        p,
        n,
        p.weights,
    )
    .unwrap();
    let worst_norm = |step: f64| -> f64 {
        let mut worst = 0.0f64;
        for corner in 0..16 {
            let f = |i: usize| if corner >> i & 1 == 1 { 1.1 } else { 0.9 };
            let mut q = p.clone();
            q.plant_model.arm_robot.virtual_mass = f(0) * (0.45 + b_a3) - b_a3;
            q.plant_model.arm_robot.virtual_damping = f(1) * 4.2;
            q.plant_model.muscle.natural_frequency = f(2) * 3.3;
            q.plant_model.muscle.damping_ratio = f(3) * 0.7;
            let g = fes_controller::lifted::LiftedModel::new(&q, n)
                .unwrap()
                .position;
            let m = nalgebra::DMatrix::<f64>::identity(n, n) - step * &g * law.gain_matrix();
            worst = worst.max(m.singular_values().max());
        }
        worst
    };
    for row in robust["steps"].as_array().unwrap() {
        let step = row["step"].as_f64().unwrap();
        if step == 1.0 || Some(step) == robust["recommended_step"].as_f64() {
            let reported = row["worst_norm"].as_f64().unwrap();
            let computed = worst_norm(step);
            // the centre is a plant of the box too, and no worse than the corners here
            assert!(
                (reported - computed).abs() <= 1e-6 * computed,
                "step {step}: {reported} vs {computed}"
            );
        }
    }
    if let Some(step) = robust["recommended_step"].as_f64() {
        assert!(worst_norm(step) <= 1.0 + 1e-9);
    }
}
