//! The session's report (report.html): made of the record on disk alone, the same
//! numbers as trials.json, a pseudonymous id or nothing, and a report for a killed run.

use std::path::Path;

mod common;
use common::{fes_ilc, paper_system_text, s};

fn system(dir: &Path, extra_top: &str, trials: usize) -> std::path::PathBuf {
    let text = format!(
        "{extra_top}\n{}",
        paper_system_text().replace("trials = 16", &format!("trials = {trials}"))
    );
    let path = dir.join("paper.toml");
    std::fs::write(&path, text).unwrap();
    path
}

/// The cells of the report's trials table, row by row.
fn trial_rows(html: &str) -> Vec<Vec<String>> {
    let section = html
        .split("<section id=\"trials\">")
        .nth(1)
        .and_then(|t| t.split("</table>").next())
        .expect("a trials section");
    section
        .split("<tr>")
        .skip(2)
        .map(|row| {
            row.split("<td")
                .skip(1)
                .map(|c| {
                    let c = &c[c.find('>').unwrap() + 1..];
                    c[..c.find("</td>").unwrap()].to_string()
                })
                .collect()
        })
        .collect()
}

#[test]
fn the_report_has_the_runs_trials_as_trials_json_and_the_patients_pseudonym() {
    let dir = tempfile::tempdir().unwrap();
    let paper = system(dir.path(), "patient = \"P-017\"", 3);
    let out = dir.path().join("run");
    let o = fes_ilc(&["run", s(&paper), "--out", s(&out)]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("Session report: patient P-017"));
    assert!(!html.contains("<script"), "no script");
    assert!(html.contains("<svg"), "its figures inline");
    assert!(html.contains("completed: the run finished"));
    let trials: Vec<serde_json::Value> =
        serde_json::from_str(&std::fs::read_to_string(out.join("trials.json")).unwrap()).unwrap();
    let rows = trial_rows(&html);
    assert_eq!(rows.len(), trials.len());
    for (row, t) in rows.iter().zip(&trials) {
        assert_eq!(row[0], t["trial"].to_string());
        assert_eq!(row[1], format!("{:.3}", t["rmse"].as_f64().unwrap() * 1e3));
    }
    // every FMU's GUID, as its modelDescription has it
    let facts: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    for f in facts["fmus"].as_array().unwrap() {
        assert!(html.contains(f["guid"].as_str().unwrap()), "{f}");
    }
}

#[test]
fn a_name_where_the_pseudonym_goes_is_refused_naming_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let paper = system(dir.path(), "patient = \"Jane Doe\"", 1);
    let out = dir.path().join("run");
    let o = fes_ilc(&["run", s(&paper), "--out", s(&out)]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(
        o.stderr.contains("line 1")
            && o.stderr.contains("pseudonymous id")
            && o.stderr.contains("never the patient's name"),
        "{}",
        o.stderr
    );
    assert!(!out.exists(), "nothing written");
}

#[test]
fn a_killed_runs_record_gets_its_report_from_what_reached_the_disk() {
    let dir = tempfile::tempdir().unwrap();
    let paper = system(dir.path(), "", 3);
    let out = dir.path().join("run");
    assert_eq!(fes_ilc(&["run", s(&paper), "--out", s(&out)]).code, 0);
    // what a kill in trial 3 leaves: no end.json, no report, signals.csv cut mid-line
    let killed = dir.path().join("killed");
    std::fs::create_dir(&killed).unwrap();
    std::fs::copy(out.join("run.json"), killed.join("run.json")).unwrap();
    let signals = std::fs::read_to_string(out.join("signals.csv")).unwrap();
    let lines: Vec<&str> = signals.lines().collect();
    // the header, two whole trials of 201 points, 50 of the third and half a line
    let mut cut = lines[..1 + 2 * 201 + 50].join("\n");
    cut.push('\n');
    cut.push_str(&lines[1 + 2 * 201 + 50][..10]);
    std::fs::write(killed.join("signals.csv"), cut).unwrap();
    let o = fes_ilc(&["report", s(&killed)]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let html = std::fs::read_to_string(killed.join("report.html")).unwrap();
    assert!(html.contains("the run's end was not recorded"), "says it");
    assert!(html.contains("the 452 points that reached the disk"));
    let whole = trial_rows(&std::fs::read_to_string(out.join("report.html")).unwrap());
    let rows = trial_rows(&html);
    // the two whole trials, with the whole run's numbers
    assert_eq!(rows.len(), 2, "{rows:?}");
    assert_eq!(rows[..], whole[..2]);
    // a folder that is no run's record
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let o = fes_ilc(&["report", s(&empty)]);
    assert_eq!(o.code, 2);
    assert!(o.stderr.contains("no run.json"), "{}", o.stderr);
}

#[test]
fn a_sessions_report_has_both_runs_trials_as_session_json() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("session");
    let o = fes_ilc(&["-q", "session", "--out", s(&out)]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    let session: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("session.json")).unwrap()).unwrap();
    assert!(!html.contains("<script"));
    for run in session["runs"].as_array().unwrap() {
        let name = run["name"].as_str().unwrap();
        let table = html
            .split(&format!("<h3>{name}</h3>"))
            .nth(1)
            .and_then(|t| t.split("</table>").next())
            .unwrap_or_else(|| panic!("a table for {name}"));
        let trials = run["trials"].as_array().unwrap();
        assert_eq!(table.matches("<tr>").count(), trials.len() + 1, "{name}");
        for t in trials {
            let row = format!(
                "<tr><td>{}</td><td>{:.3}</td><td>{:.3}</td><td>{:.3}</td><td>{}</td></tr>",
                t["trial"],
                t["rmse"].as_f64().unwrap() * 1e3,
                t["peak_stimulation"].as_f64().unwrap(),
                t["fitness_end"].as_f64().unwrap(),
                t["points_at_bound"]
            );
            assert!(table.contains(&row), "{name}: {row}");
        }
    }
}
