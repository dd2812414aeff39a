//! The fes-ilc binary: refusals of bad archives and system files (message, exit
//! status, nothing written outside the temporary folder), failures, and the paper's
//! acceptance numbers against orchestrator/data/paper-tables.json.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;

mod common;
use common::{fes_ilc, fmu, fmu_with_description, paper_system_text, workspace};

enum Entry<'a> {
    File(&'a str, Vec<u8>),
    Link(&'a str, &'a str),
}

fn archive(dir: &Path, name: &str, entries: Vec<Entry>) -> PathBuf {
    let path = dir.join(name);
    let mut zip = zip::ZipWriter::new(std::fs::File::create(&path).unwrap());
    let options = zip::write::SimpleFileOptions::default();
    for e in entries {
        match e {
            Entry::File(n, bytes) => {
                zip.start_file(n, options).unwrap();
                zip.write_all(&bytes).unwrap();
            }
            Entry::Link(n, target) => zip.add_symlink(n, target, options).unwrap(),
        }
    }
    zip.finish().unwrap();
    path
}

fn plant_description() -> Vec<u8> {
    std::fs::read(workspace().join("modelDescription/FesPlant.xml")).unwrap()
}

fn refused(fmu: &Path, extra: &[&str], expected: &str) {
    let path = fmu.to_str().unwrap();
    let mut args = extra.to_vec();
    args.extend(["info", path]);
    let o = fes_ilc(&args);
    assert_eq!(o.code, 2, "exit status for {path}: {}", o.stderr);
    assert!(
        o.stderr.contains(expected),
        "expected {expected:?} in: {}",
        o.stderr
    );
    assert!(
        o.stderr.contains(path),
        "the message names the file: {}",
        o.stderr
    );
}

#[test]
fn entries_escaping_the_folder_are_refused_and_nothing_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let outside = dir.path().join("outside");
    std::fs::create_dir(&outside).unwrap();
    let a = archive(
        dir.path(),
        "parent.fmu",
        vec![Entry::File("../../outside/evil.txt", b"x".to_vec())],
    );
    refused(&a, &[], "has an absolute path or a '..' component");
    let absolute = outside.join("absolute.txt");
    let b = archive(
        dir.path(),
        "absolute.fmu",
        vec![Entry::File(absolute.to_str().unwrap(), b"x".to_vec())],
    );
    refused(&b, &[], "has an absolute path or a '..' component");
    assert_eq!(std::fs::read_dir(&outside).unwrap().count(), 0);
}

#[test]
fn links_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let a = archive(
        dir.path(),
        "link.fmu",
        vec![Entry::Link("modelDescription.xml", "/etc/passwd")],
    );
    refused(&a, &[], "is a symbolic link");
}

#[test]
fn archives_over_the_size_limit_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let a = archive(
        dir.path(),
        "big.fmu",
        vec![
            Entry::File("modelDescription.xml", plant_description()),
            Entry::File("zeros", vec![0; 20_000]),
        ],
    );
    refused(
        &a,
        &["--max-unpacked-bytes", "10000"],
        "exceeds the limit of 10000 bytes",
    );
}

#[test]
fn bad_model_descriptions_are_refused_with_their_line() {
    let dir = tempfile::tempdir().unwrap();
    let none = archive(
        dir.path(),
        "none.fmu",
        vec![Entry::File("binaries/linux64/x.so", vec![1])],
    );
    refused(&none, &[], "no modelDescription.xml");
    let broken = b"<?xml version=\"1.0\"?>\n<fmiModelDescription fmiVersion=\"2.0\" guid=\"g\">\n<ModelVariables>\n</fmiModelDescription>\n".to_vec();
    let a = archive(
        dir.path(),
        "malformed.fmu",
        vec![Entry::File("modelDescription.xml", broken)],
    );
    refused(&a, &[], "line 4: malformed XML");
    let no_vr = b"<fmiModelDescription fmiVersion=\"2.0\" guid=\"g\">\n<CoSimulation modelIdentifier=\"m\"/>\n<ModelVariables>\n<ScalarVariable name=\"x\"><Real/></ScalarVariable>\n</ModelVariables>\n</fmiModelDescription>\n".to_vec();
    let a = archive(
        dir.path(),
        "novr.fmu",
        vec![Entry::File("modelDescription.xml", no_vr)],
    );
    refused(
        &a,
        &[],
        "line 4: <ScalarVariable name=\"x\"> has no valueReference attribute",
    );
    let fmi3 = String::from_utf8(plant_description())
        .unwrap()
        .replace("fmiVersion=\"2.0\"", "fmiVersion=\"3.0\"");
    let fmi3_text = fmi3.clone();
    let a = archive(
        dir.path(),
        "fmi3.fmu",
        vec![Entry::File("modelDescription.xml", fmi3.into_bytes())],
    );
    // read as FMI 3.0, which has no <ScalarVariable>: refused by the line of the first
    let first = fmi3_text
        .lines()
        .position(|l| l.contains("<ScalarVariable"))
        .unwrap()
        + 1;
    refused(
        &a,
        &[],
        &format!(
            "line {first}: <ScalarVariable> is FMI 2.0's: an FMI 3.0 description names each variable by its type"
        ),
    );
    let old = String::from_utf8(plant_description())
        .unwrap()
        .replace("fmiVersion=\"2.0\"", "fmiVersion=\"1.0\"");
    let a = archive(
        dir.path(),
        "fmi1.fmu",
        vec![Entry::File("modelDescription.xml", old.into_bytes())],
    );
    refused(
        &a,
        &[],
        "fmiVersion=\"1.0\": only FMI 2.0 and FMI 3.0 are supported",
    );
    let me = b"<fmiModelDescription fmiVersion=\"2.0\" guid=\"g\">\n<ModelExchange modelIdentifier=\"m\"/>\n</fmiModelDescription>\n".to_vec();
    let a = archive(
        dir.path(),
        "me.fmu",
        vec![Entry::File("modelDescription.xml", me)],
    );
    refused(&a, &[], "no <CoSimulation> element");
}

#[test]
fn missing_binaries_and_symbols_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let a = archive(
        dir.path(),
        "win.fmu",
        vec![
            Entry::File("modelDescription.xml", plant_description()),
            Entry::File("binaries/win64/FesPlant.dll", vec![0; 10]),
        ],
    );
    refused(
        &a,
        &[],
        "no binary for this platform (linux64): expected binaries/linux64/FesPlant.so; the FMU has binaries for win64",
    );
    // a real shared library that is not an FMU
    let libm = [
        "/lib/x86_64-linux-gnu/libm.so.6",
        "/usr/lib/x86_64-linux-gnu/libm.so.6",
    ]
    .into_iter()
    .find(|p| Path::new(p).exists());
    let library = std::fs::read(libm.expect("libm on this machine")).unwrap();
    let a = archive(
        dir.path(),
        "nosymbols.fmu",
        vec![
            Entry::File("modelDescription.xml", plant_description()),
            Entry::File("binaries/linux64/FesPlant.so", library),
        ],
    );
    refused(
        &a,
        &[],
        "does not export the required functions fmi2GetVersion, fmi2Instantiate",
    );
}

/// The paper system with absolute FMU paths and `edit` applied to its text.
fn system_file(dir: &Path, edit: impl FnOnce(String) -> String) -> PathBuf {
    common::paper_system(dir, "system.toml", edit)
}

fn line_of(path: &Path, needle: &str) -> usize {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .position(|l| l.contains(needle))
        .expect("needle in file")
        + 1
}

fn system_refused(edit: impl Fn(String) -> String, needle: &str, expected: &str) {
    let dir = tempfile::tempdir().unwrap();
    let system = system_file(dir.path(), edit);
    let out = dir.path().join("out");
    let o = fes_ilc(&[
        "run",
        system.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    let line = line_of(&system, needle);
    let location = format!("{}, line {line}:", system.display());
    assert!(
        o.stderr.contains(&location),
        "expected {location:?} in: {}",
        o.stderr
    );
    assert!(
        o.stderr.contains(expected),
        "expected {expected:?} in: {}",
        o.stderr
    );
    assert!(!out.exists(), "nothing is written for a refused system");
}

#[test]
fn system_errors_name_file_line_and_variable() {
    system_refused(
        |t| {
            t.replace(
                "\"plant.position -> controller.position\"",
                "\"plant.positon -> controller.position\"",
            )
        },
        "plant.positon",
        "plant (FesPlant) has no variable positon",
    );
    system_refused(
        |t| {
            t.replace(
                "\"controller.stimulation -> plant.stimulation\"",
                "\"controller.trial -> plant.stimulation\"",
            )
        },
        "controller.trial -> plant.stimulation",
        "type mismatch, trial is Integer but stimulation is Real",
    );
    system_refused(
        |t| {
            t.replace(
                "\"plant.velocity -> controller.velocity\"",
                "\"plant.velocity -> controller.position\"",
            )
        },
        "plant.velocity -> controller.position",
        "input position is fed twice (already by plant.position -> controller.position)",
    );
    system_refused(
        |t| t.replace("mode = 1, L = 0.1", "mode = 1, Lx = 0.1"),
        "Lx = 0.1",
        "controller (FesController) has no parameter Lx",
    );
    system_refused(
        |t| t.replace("mode = 1, L = 0.1", "mode = 1.5, L = 0.1"),
        "mode = 1.5",
        "controller.mode is Integer but the value 1.5 is not",
    );
    system_refused(
        |t| {
            t.replace(
                "\"plant.position -> controller.position\"",
                "\"controller.position -> plant.stimulation\"",
            )
        },
        "controller.position -> plant.stimulation",
        "position is not an output (causality input)",
    );
}

#[test]
fn an_algebraic_loop_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let c = fmu("FesController");
    let text = format!(
        "step = 0.05\nstop_time = 1.0\nconnections = [\"a.stimulation -> b.position\", \"b.stimulation -> a.position\"]\n\
         [[fmu]]\nname = \"a\"\npath = {c:?}\n[[fmu]]\nname = \"b\"\npath = {c:?}\n"
    );
    let system = dir.path().join("loop.toml");
    std::fs::write(&system, text).unwrap();
    let o = fes_ilc(&[
        "run",
        system.to_str().unwrap(),
        "--out",
        dir.path().join("out").to_str().unwrap(),
    ]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(
        o.stderr
            .contains("algebraic loop through direct feedthrough"),
        "{}",
        o.stderr
    );
    assert!(
        o.stderr.contains("a.stimulation -> b.position")
            && o.stderr.contains("b.stimulation -> a.position"),
        "{}",
        o.stderr
    );
}

#[test]
fn a_failing_fmu_step_ends_the_run_with_its_message_and_keeps_the_record() {
    let dir = tempfile::tempdir().unwrap();
    // the controller requires h = 0.05 s; the system asks for 0.1 s
    let system = system_file(dir.path(), |t| {
        t.replace("step = 0.05", "step = 0.1")
            .replace("communicationStep = 0.05, ", "")
    });
    let out = dir.path().join("out");
    let o = fes_ilc(&[
        "run",
        system.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.code, 1, "{}", o.stderr);
    assert!(o.stderr.contains("the run failed at t = 0"), "{}", o.stderr);
    assert!(
        o.stderr.contains(
            "expected communicationStepSize = 0.05 (parameter communicationStep) but got 0.1"
        ),
        "{}",
        o.stderr
    );
    // the output folder is not made of a failed run; its record goes beside, named so
    assert!(!out.exists());
    let failed = dir.path().join("out.failed");
    assert!(
        o.stderr.contains(&format!(
            "the signals recorded up to the failure are in {}",
            failed.display()
        )),
        "{}",
        o.stderr
    );
    let csv = std::fs::read_to_string(failed.join("signals.csv")).unwrap();
    assert_eq!(
        csv.lines().count(),
        2,
        "the header and the one point recorded before the failure"
    );
}

#[test]
fn usage_errors_exit_with_2_and_help_has_an_example() {
    let o = fes_ilc(&["paper", "--step", "nope"]);
    assert_eq!(o.code, 2);
    let o = fes_ilc(&["simulate", "--help"]);
    assert_eq!(o.code, 0);
    assert!(o.stdout.contains("Example:"), "{}", o.stdout);
    let o = fes_ilc(&["info", "/no/such.fmu"]);
    assert_eq!(o.code, 2);
    assert!(o.stderr.contains("/no/such.fmu"), "{}", o.stderr);
}

fn paper_tables() -> serde_json::Value {
    let path = workspace().join("orchestrator/data/paper-tables.json");
    serde_json::from_str(
        &std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display())),
    )
    .unwrap()
}

fn numbers(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn run_paper(step: &str) -> serde_json::Value {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("paper");
    let system = workspace().join("orchestrator/systems/paper.toml");
    let o = fes_ilc(&[
        "-q",
        "paper",
        "--step",
        step,
        "--system",
        system.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    for file in [
        "summary.json",
        "report.md",
        "scenario1_pd.csv",
        "fig10_rmse_per_trial.svg",
        "fig14_velocity_limit.svg",
    ] {
        assert!(out.join(file).is_file(), "{file} written");
    }
    common::json(&out.join("summary.json"))
}

fn scenario<'a>(summary: &'a serde_json::Value, name: &str) -> &'a serde_json::Value {
    summary["scenarios"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["name"] == name)
        .unwrap_or_else(|| panic!("{name}"))
}

fn check_tables(summary: &serde_json::Value, rmse_tolerance: f64) {
    let tables = paper_tables();
    let pd = &scenario(summary, "scenario1_pd")["trials"];
    for (k, (p, pn)) in numbers(&tables["table2_pd_only"]["rmse"])
        .iter()
        .zip(numbers(&tables["table2_pd_only"]["nrmse"]))
        .enumerate()
    {
        let (o, on) = (
            pd[k]["rmse"].as_f64().unwrap(),
            pd[k]["nrmse"].as_f64().unwrap(),
        );
        assert!(
            (o - p).abs() <= rmse_tolerance,
            "Table 2 trial {}: ours {o} paper {p}",
            k + 1
        );
        assert!(
            (on - pn).abs() <= 0.002,
            "Table 2 trial {} NRMSE: ours {on} paper {pn}",
            k + 1
        );
    }
    for (gain, column) in tables["table3_p_ilc"]["rmse"].as_object().unwrap() {
        let ours = &scenario(summary, &format!("scenario2_pilc_L{gain}"))["trials"];
        let nrmse = numbers(&tables["table3_p_ilc"]["nrmse"][gain]);
        for (k, p) in numbers(column).iter().enumerate() {
            let o = ours[k]["rmse"].as_f64().unwrap();
            assert!(
                (o - p).abs() <= rmse_tolerance,
                "Table 3 L = {gain} trial {}: ours {o} paper {p}",
                k + 1
            );
            // the paper's 0.4066 at L = 0.1, trial 5 is a typo for 0.0406 (noted in the JSON)
            let pn = if gain == "0.1" && k == 4 {
                p / 0.2828
            } else {
                nrmse[k]
            };
            let on = ours[k]["nrmse"].as_f64().unwrap();
            assert!(
                (on - pn).abs() <= 0.002,
                "Table 3 L = {gain} trial {} NRMSE: ours {on} paper {pn}",
                k + 1
            );
        }
    }
}

#[test]
fn paper_acceptance_at_the_default_step() {
    let summary = run_paper("0.05");
    check_tables(&summary, 0.0005);
    let rmse = |s: &serde_json::Value| {
        s["trials"]
            .as_array()
            .unwrap()
            .iter()
            .map(|t| t["rmse"].as_f64().unwrap())
            .collect::<Vec<_>>()
    };
    let pd_only = rmse(scenario(&summary, "scenario1_pd"))[0];
    // unconstrained P-ILC at L = 0.8: transient growth
    let free = rmse(scenario(&summary, "scenario2_pilc_L0.8"));
    let best = free.iter().cloned().fold(f64::INFINITY, f64::min);
    assert!(
        free[15] >= 2.0 * best,
        "L = 0.8 unconstrained: trial 16 {} vs best {best}",
        free[15]
    );
    for name in ["scenario3_peak_L0.1", "scenario3_peak_L0.8"] {
        let s = scenario(&summary, name);
        assert_eq!(s["constrained"], true);
        assert_eq!(s["update"], "peak");
        let limit = s["velocity_limit"].as_f64().unwrap();
        for t in &s["trials"].as_array().unwrap()[7..] {
            let v = t["peak_velocity"].as_f64().unwrap();
            assert!(
                (v / limit - 1.0).abs() <= 0.02,
                "{name} trial {}: peak {v} vs limit {limit}",
                t["trial"]
            );
            assert!(
                t["constraint"].as_f64().is_some(),
                "{name}: the constraint is applied"
            );
        }
        let last = rmse(s)[15];
        assert!(
            last < pd_only,
            "{name}: trial 16 RMSE {last} vs PD only {pd_only}"
        );
    }
    assert_eq!(
        scenario(&summary, "scenario3_paper_L0.1")["update"],
        "paper"
    );
    assert!(scenario(&summary, "scenario1_pd")["L"].is_null());
    // the whole muscle behind the linearisation, with exact estimates, against the
    // paper's printed Tables 2 and 3 (measured: 0.00059 m at most, L = 0.9 trial 2)
    let tables = paper_tables();
    let mut columns = vec![(
        "hill_scenario1_pd".to_string(),
        numbers(&tables["table2_pd_only"]["rmse"]),
    )];
    for (gain, column) in tables["table3_p_ilc"]["rmse"].as_object().unwrap() {
        columns.push((format!("hill_scenario2_pilc_L{gain}"), numbers(column)));
    }
    for (name, paper) in columns {
        let ours = rmse(scenario(&summary, &name));
        for (k, p) in paper.iter().enumerate() {
            assert!(
                (ours[k] - p).abs() <= 0.0007,
                "{name} trial {}: {} vs paper {p}",
                k + 1,
                ours[k]
            );
        }
    }
}

#[test]
fn paper_acceptance_at_a_finer_step() {
    check_tables(&run_paper("0.01"), 0.0002);
}

#[test]
fn paper_tables_given_explicitly_must_be_readable() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("paper");
    let missing = dir.path().join("no-tables.json");
    let o = fes_ilc(&[
        "-q",
        "paper",
        "--tables",
        missing.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(o.stderr.contains("no-tables.json"), "{}", o.stderr);
    assert!(
        !out.exists(),
        "nothing is written before the tables are read"
    );
    let malformed = dir.path().join("tables.json");
    std::fs::write(&malformed, "{\"table2_pd_only\": []}").unwrap();
    let o = fes_ilc(&[
        "-q",
        "paper",
        "--tables",
        malformed.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(
        o.stderr.contains("tables.json") && o.stderr.contains("not the paper's tables"),
        "{}",
        o.stderr
    );
    assert!(!out.exists());
}

#[test]
fn paper_runs_from_any_folder_with_the_embedded_tables_and_reports_the_feedthrough() {
    // no system given, working folder outside the checkout: the paper system is found
    // from the binary, the tables are compiled in
    let dir = tempfile::tempdir().unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let output = Command::new(env!("CARGO_BIN_EXE_fes-ilc"))
        .args([
            "-q",
            "paper",
            "--feedthrough",
            "predicted",
            "--jacobi",
            "--out",
            "here",
        ])
        .current_dir(dir.path())
        .env("TMPDIR", tmp.path())
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let report = std::fs::read_to_string(dir.path().join("here/report.md")).unwrap();
    assert!(
        report.contains("controller feedthrough: predicted (`feedthrough = 1`)"),
        "{report}"
    );
    assert!(
        report.contains("Table 3 with the delayed feedthrough"),
        "{report}"
    );
    // the paper's values are in the report (the table rows carry paper / ours / difference)
    assert!(
        report.contains("| 16 | 0.0066 / 0.0071 / +0.0005 |"),
        "{report}"
    );
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("here/summary.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(summary["configuration"]["feedthrough"], "predicted");
    // predicted in Jacobi order gives Tables 2 and 3
    check_tables(&summary, 0.0005);
    let delayed = scenario(&summary, "scenario2_pilc_L0.1_delayed");
    assert_eq!(delayed["feedthrough"], "delayed");
}

#[test]
fn a_model_identifier_that_is_not_a_c_identifier_is_refused_before_loading() {
    // the library outside the archive must never be opened (its constructor would run)
    let dir = tempfile::tempdir().unwrap();
    let evil = String::from_utf8(plant_description()).unwrap().replace(
        "modelIdentifier=\"FesPlant\"",
        "modelIdentifier=\"../../../../tmp/x/evil\"",
    );
    let a = archive(
        dir.path(),
        "evil.fmu",
        vec![
            Entry::File("modelDescription.xml", evil.into_bytes()),
            Entry::File("binaries/linux64/anything.so", vec![0; 10]),
        ],
    );
    refused(
        &a,
        &[],
        "modelIdentifier \"../../../../tmp/x/evil\" is not a C identifier",
    );
}

/// A ZIP archive written by hand (stored entries), so that it may hold what a
/// well-behaved writer refuses: two entries of the same name.
fn raw_zip(dir: &Path, name: &str, entries: &[(&str, &[u8])]) -> PathBuf {
    fn crc32(data: &[u8]) -> u32 {
        let mut crc = 0xFFFF_FFFFu32;
        for byte in data {
            crc ^= *byte as u32;
            for _ in 0..8 {
                crc = if crc & 1 != 0 {
                    (crc >> 1) ^ 0xEDB8_8320
                } else {
                    crc >> 1
                };
            }
        }
        !crc
    }
    let (mut out, mut central) = (Vec::new(), Vec::new());
    for (entry, data) in entries {
        let offset = out.len() as u32;
        let (crc, size, n) = (crc32(data), data.len() as u32, entry.len() as u16);
        out.extend(0x0403_4b50u32.to_le_bytes());
        out.extend([20, 0, 0, 0, 0, 0, 0, 0, 0, 0]);
        out.extend(crc.to_le_bytes());
        out.extend(size.to_le_bytes());
        out.extend(size.to_le_bytes());
        out.extend(n.to_le_bytes());
        out.extend(0u16.to_le_bytes());
        out.extend(entry.as_bytes());
        out.extend(*data);
        central.extend(0x0201_4b50u32.to_le_bytes());
        central.extend([20, 0, 20, 0, 0, 0, 0, 0, 0, 0, 0, 0]);
        central.extend(crc.to_le_bytes());
        central.extend(size.to_le_bytes());
        central.extend(size.to_le_bytes());
        central.extend(n.to_le_bytes());
        central.extend([0u8; 12]);
        central.extend(offset.to_le_bytes());
        central.extend(entry.as_bytes());
    }
    let (start, length) = (out.len() as u32, central.len() as u32);
    out.extend(&central);
    out.extend(0x0605_4b50u32.to_le_bytes());
    out.extend([0, 0, 0, 0]);
    out.extend((entries.len() as u16).to_le_bytes());
    out.extend((entries.len() as u16).to_le_bytes());
    out.extend(length.to_le_bytes());
    out.extend(start.to_le_bytes());
    out.extend([0, 0]);
    let path = dir.join(name);
    std::fs::write(&path, out).unwrap();
    path
}

#[test]
fn duplicate_entries_non_utf8_descriptions_and_folders_are_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let description = plant_description();
    let twice = raw_zip(
        dir.path(),
        "twice.fmu",
        &[
            ("modelDescription.xml", &description),
            ("modelDescription.xml", b"<x/>"),
        ],
    );
    refused(
        &twice,
        &[],
        "the archive has two entries for \"modelDescription.xml\"",
    );
    let mixed = raw_zip(
        dir.path(),
        "mixed.fmu",
        &[
            ("modelDescription.xml", &description),
            ("resources", b"a file"),
            ("resources/", b""),
        ],
    );
    refused(&mixed, &[], "the archive has two entries for \"resources\"");
    // UTF-16 (with its byte-order mark) is valid XML but not what FMI 2.0 allows
    let text = String::from_utf8(plant_description()).unwrap();
    let mut utf16 = vec![0xFF, 0xFE];
    for unit in text.encode_utf16() {
        utf16.extend(unit.to_le_bytes());
    }
    let a = archive(
        dir.path(),
        "utf16.fmu",
        vec![Entry::File("modelDescription.xml", utf16)],
    );
    refused(&a, &[], "modelDescription.xml is not UTF-8");
    let folder = dir.path().join("folder.fmu");
    std::fs::create_dir(&folder).unwrap();
    let o = fes_ilc(&["info", folder.to_str().unwrap()]);
    assert_eq!(o.code, 2);
    assert!(
        o.stderr.contains("is a folder, not an FMU archive"),
        "{}",
        o.stderr
    );
}

#[test]
fn temporary_folders_are_removed_on_sigterm_and_after_a_sigkill() {
    let sweep = workspace().join("orchestrator/sweeps/virtual_patients.toml");
    let tmp = tempfile::tempdir().unwrap();
    let out = tempfile::tempdir().unwrap();
    let ours = |dir: &Path| {
        std::fs::read_dir(dir)
            .unwrap()
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().starts_with("fes-ilc-fmu-"))
            .count()
    };
    let start = |out: &Path| {
        let child = Command::new(env!("CARGO_BIN_EXE_fes-ilc"))
            .args([
                "-q",
                "sweep",
                sweep.to_str().unwrap(),
                "--threads",
                "1",
                "--out",
            ])
            .arg(out)
            .env("TMPDIR", tmp.path())
            .spawn()
            .unwrap();
        // wait until it has unpacked its FMUs
        let started = std::time::Instant::now();
        while ours(tmp.path()) < 2 && started.elapsed().as_secs() < 20 {
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        child
    };
    let signal = |pid: u32, name: &str| {
        let status = Command::new("kill")
            .args(["-s", name, &pid.to_string()])
            .status()
            .unwrap();
        assert!(status.success());
    };
    let mut child = start(&out.path().join("a"));
    assert_eq!(ours(tmp.path()), 2, "two FMUs unpacked");
    signal(child.id(), "TERM");
    let status = child.wait().unwrap();
    // 128 + SIGTERM's 15
    assert_eq!(status.code(), Some(143));
    assert_eq!(ours(tmp.path()), 0, "SIGTERM removes the unpacked FMUs");
    let mut child = start(&out.path().join("b"));
    signal(child.id(), "KILL");
    child.wait().unwrap();
    assert_eq!(ours(tmp.path()), 2, "a SIGKILL leaves them");
    // the next run removes what a dead process left
    let o = Command::new(env!("CARGO_BIN_EXE_fes-ilc"))
        .args(["-q", "info", fmu("FesPlant").to_str().unwrap()])
        .env("TMPDIR", tmp.path())
        .output()
        .unwrap();
    assert!(o.status.success());
    assert_eq!(ours(tmp.path()), 0);
}

/// `fes-ilc ARGS` on a copy of the paper system edited by `edit`: exit 2, the message,
/// and nothing written to the output folder.
fn run_refused(command: &str, edit: impl Fn(String) -> String, expected: &str) {
    let dir = tempfile::tempdir().unwrap();
    let system = system_file(dir.path(), edit);
    let out = dir.path().join("out");
    let args: Vec<&str> = if command == "paper" {
        vec![
            "-q",
            "paper",
            "--system",
            system.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]
    } else {
        vec![
            "run",
            system.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]
    };
    let o = fes_ilc(&args);
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(
        o.stderr.contains(expected),
        "expected {expected:?} in: {}",
        o.stderr
    );
    assert!(!o.stderr.contains("panicked"), "{}", o.stderr);
    assert!(
        !out.exists() || std::fs::read_dir(&out).unwrap().next().is_none(),
        "nothing written"
    );
}

#[test]
fn runs_beyond_the_limits_are_refused_before_any_allocation() {
    run_refused(
        "run",
        |t| t.replace("trials = 16", "trials = 1000000000000"),
        "at most 10000000 are allowed",
    );
    run_refused(
        "run",
        |t| t.replace("trials = 16", "trials = 0"),
        "trials must be at least 1",
    );
    run_refused(
        "run",
        |t| t.replace("trials = 16", "stop_time = 1e300"),
        "0 to 1e300 s at a step of 0.05 s",
    );
    run_refused(
        "run",
        |t| t.replace("trial_duration = 10.0", "trial_duration = 1e300"),
        "at most 10000000 are allowed",
    );
    run_refused(
        "run",
        |t| t.replace("step = 0.05", "step = -1.0"),
        "step must be a positive number of seconds, got -1",
    );
}

#[test]
fn paper_refuses_a_controller_that_is_another_model() {
    // the controller's own library and variables under another model name: the
    // paper's convergence analysis finds FesController by model, so it must be it
    let dir = tempfile::tempdir().unwrap();
    let description =
        std::fs::read_to_string(workspace().join("modelDescription/FesController.xml"))
            .unwrap()
            .replacen(
                "modelName=\"FesController\"",
                "modelName=\"OtherController\"",
                1,
            );
    let other = fmu_with_description("FesController", &description, &dir.path().join("Other.fmu"));
    let other = other.to_str().unwrap().to_string();
    run_refused(
        "paper",
        |t| t.replace(fmu("FesController").to_str().unwrap(), &other),
        "the FMU named controller has modelName \"OtherController\"; the paper's scenarios need a FesController",
    );
}

#[test]
fn paper_refuses_a_system_that_is_not_the_papers() {
    run_refused(
        "paper",
        |t| t.replace("trials = 16", "trials = 4"),
        "the paper's scenarios need trials >= 16, the system gives 4",
    );
    run_refused(
        "paper",
        |t| t.replace("    \"controller.trial\",\n", ""),
        "the paper's report needs these signals recorded: controller.trial",
    );
}

#[test]
fn simulate_with_an_out_of_range_parameter_exits_2_not_hangs() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("plant.csv");
    let o = fes_ilc(&[
        "simulate",
        fmu("FesPlant").to_str().unwrap(),
        "--set",
        "K_B2=1e40",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(
        o.stderr.contains("K_B2 = 1e40 is above its maximum 1000"),
        "{}",
        o.stderr
    );
    assert!(!out.exists());
    for (args, expected) in [
        (vec!["--stop", "1e300"], "0 to 1e300 s"),
        (vec!["--step", "1e-300"], "at most 10000000 are allowed"),
        (
            vec!["--start", "nan"],
            "the start time NaN is not a finite number",
        ),
        (
            vec!["--start", "10", "--stop", "5"],
            "the stop time 5 must be after the start time 10",
        ),
    ] {
        let plant = fmu("FesPlant");
        let mut all = vec!["simulate", plant.to_str().unwrap()];
        all.extend(args);
        all.extend(["--out", out.to_str().unwrap()]);
        let o = fes_ilc(&all);
        assert_eq!(o.code, 2, "{}", o.stderr);
        assert!(
            o.stderr.contains(expected),
            "expected {expected:?} in {}",
            o.stderr
        );
    }
}

#[test]
fn run_set_overrides_a_parameter_as_the_system_file_would() {
    let dir = tempfile::tempdir().unwrap();
    let base = paper_system_text().replace("trials = 16", "trials = 2");
    let system = dir.path().join("paper.toml");
    std::fs::write(&system, &base).unwrap();
    let edited = dir.path().join("edited.toml");
    std::fs::write(&edited, base.replace("L = 0.1,", "L = 0.2,")).unwrap();
    let p = |x: &Path| x.to_str().unwrap().to_string();
    let by_set = dir.path().join("by-set");
    let o = fes_ilc(&[
        "run",
        &p(&system),
        "--set",
        "controller.L=0.2",
        "--out",
        &p(&by_set),
    ]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let by_file = dir.path().join("by-file");
    let o = fes_ilc(&["run", &p(&edited), "--out", &p(&by_file)]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let read = |d: &Path| std::fs::read(d.join("signals.csv")).unwrap();
    assert_eq!(read(&by_set), read(&by_file), "the same series to the bit");
    let plain = dir.path().join("plain");
    assert_eq!(fes_ilc(&["run", &p(&system), "--out", &p(&plain)]).code, 0);
    assert_ne!(read(&plain), read(&by_set), "the override took effect");
    // bad overrides are refused by name before anything runs
    for (set, words) in [
        ("controller.noSuch=1", "noSuch"),
        ("nobody.L=1", "nobody"),
        ("controller.L", "expected fmu.variable=value"),
    ] {
        let o = fes_ilc(&[
            "run",
            &p(&system),
            "--set",
            set,
            "--out",
            &p(&dir.path().join("x")),
        ]);
        assert_eq!(o.code, 2, "{set}: {}", o.stderr);
        assert!(o.stderr.contains(words), "{set}: {}", o.stderr);
    }
}

#[test]
fn convergence_reads_an_fmi3_controller_as_run_does() {
    // the FMI 3.0 controller with its structural parameter and an array element: the
    // analysis is the FMI 2.0 one's (an element set to its default changes nothing)
    let dir = tempfile::tempdir().unwrap();
    let fmi2 = common::paper_system(dir.path(), "fmi2.toml", |text| text);
    let fmi3 = dir.path().join("fmi3.toml");
    let controller3 = fmu("FesController")
        .parent()
        .unwrap()
        .join("fmi3/FesController.fmu");
    std::fs::write(
        &fmi3,
        paper_system_text()
            .replace(
                fmu("FesController").to_str().unwrap(),
                controller3.to_str().unwrap(),
            )
            .replace(
                "L = 0.1,",
                "L = 0.1, samplesPerTrial = 201, \"initialLearnedOffset[3]\" = 0.0,",
            ),
    )
    .unwrap();
    let analysis = |system: &Path| {
        let o = fes_ilc(&["convergence", "--system", system.to_str().unwrap()]);
        assert_eq!(o.code, 0, "{}", o.stderr);
        // the measured update times differ from run to run
        o.stdout
            .lines()
            .map(|l| {
                l.split(" One between-trial update costs")
                    .next()
                    .unwrap()
                    .to_string()
            })
            .collect::<Vec<_>>()
    };
    assert_eq!(analysis(&fmi3), analysis(&fmi2));
}

#[test]
fn fmi3_parameters_written_wrongly_in_toml_say_what_to_write() {
    let dir = tempfile::tempdir().unwrap();
    let controller3 = fmu("FesController")
        .parent()
        .unwrap()
        .join("fmi3/FesController.fmu");
    let base = paper_system_text()
        .replace("trials = 16", "trials = 1")
        .replace(
            fmu("FesController").to_str().unwrap(),
            controller3.to_str().unwrap(),
        );
    for (edit, words) in [
        (
            "samplesPerTrial = 201.5,",
            "controller.samplesPerTrial is a structural parameter of type UInt64 (a whole number >= 0) but the value 201.5 is not",
        ),
        (
            "initialLearnedOffset = [0.0, 0.1],",
            "not a list: an FMI 3.0 array's elements are set one by one under their quoted names",
        ),
        (
            "initialLearnedOffset = 0.1,",
            "controller.initialLearnedOffset is an array of 201 elements: set its elements under their quoted names (\"initialLearnedOffset[1]\" to \"initialLearnedOffset[201]\")",
        ),
    ] {
        let system = dir.path().join("s.toml");
        std::fs::write(
            &system,
            base.replace("L = 0.1,", &format!("L = 0.1, {edit}")),
        )
        .unwrap();
        let o = fes_ilc(&[
            "run",
            system.to_str().unwrap(),
            "--out",
            dir.path().join("o").to_str().unwrap(),
        ]);
        assert_eq!(o.code, 2, "{edit}: {}", o.stderr);
        assert!(o.stderr.contains(words), "{edit}: {}", o.stderr);
    }
}

#[test]
fn run_set_takes_a_whole_fmi3_array() {
    let dir = tempfile::tempdir().unwrap();
    let controller3 = fmu("FesController")
        .parent()
        .unwrap()
        .join("fmi3/FesController.fmu");
    let base = paper_system_text()
        .replace("trials = 16", "trials = 2")
        .replace(
            fmu("FesController").to_str().unwrap(),
            controller3.to_str().unwrap(),
        );
    let system = dir.path().join("s.toml");
    std::fs::write(&system, &base).unwrap();
    // the same array written element by element in the system file
    let elements: String = (1..=201)
        .map(|k| format!("\"initialLearnedOffset[{k}]\" = {}, ", 1e-4 * k as f64))
        .collect();
    let by_element = dir.path().join("elements.toml");
    std::fs::write(
        &by_element,
        base.replace("L = 0.1,", &format!("L = 0.1, {elements}")),
    )
    .unwrap();
    let values: Vec<String> = (1..=201).map(|k| format!("{}", 1e-4 * k as f64)).collect();
    let p = |x: &Path| x.to_str().unwrap().to_string();
    let a = dir.path().join("a");
    let set = format!("controller.initialLearnedOffset={}", values.join(" "));
    let o = fes_ilc(&["run", &p(&system), "--set", &set, "--out", &p(&a)]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let b = dir.path().join("b");
    let o = fes_ilc(&["run", &p(&by_element), "--out", &p(&b)]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let read = |d: &Path| std::fs::read(d.join("signals.csv")).unwrap();
    assert_eq!(read(&a), read(&b));
    // a wrong count is refused, naming the size
    let o = fes_ilc(&[
        "run",
        &p(&system),
        "--set",
        "controller.initialLearnedOffset=0.1 0.2",
        "--out",
        &p(&dir.path().join("c")),
    ]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(
        o.stderr
            .contains("is an array of 201 elements: give one value for all, or 201 values"),
        "{}",
        o.stderr
    );
}

#[test]
fn simulate_after_a_refused_fmi3_getter_fails_without_a_panic() {
    // trialDuration = 5 makes 101 samples while samplesPerTrial stays 201: the FMU
    // refuses the first read of its arrays, at point 0 (this once panicked, exit 101)
    let dir = tempfile::tempdir().unwrap();
    let controller3 = fmu("FesController")
        .parent()
        .unwrap()
        .join("fmi3/FesController.fmu");
    let out = dir.path().join("x.csv");
    let o = fes_ilc(&[
        "simulate",
        controller3.to_str().unwrap(),
        "--set",
        "trialDuration=5",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.code, 1, "{}", o.stderr);
    assert!(
        o.stderr.contains("fmi3GetFloat64") && o.stderr.contains("was not written"),
        "{}",
        o.stderr
    );
    assert!(!out.exists());
}
