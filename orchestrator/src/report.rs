//! The session's report: `report.html` beside a run's results, one self-contained file
//! (inline SVG, no script) that a clinician can open, print or attach to a record.
//!
//! It is written from the record on disk alone, so that a run that was stopped, failed
//! or was killed gets its report from what reached the disk (`fes-ilc report
//! OUT.unfinished`): `run.json` (the system, its FMUs with their GUIDs and parameters,
//! the software, written before the first point), `signals.csv` (streamed), `end.json`
//! (how the run ended, written when it did), and `timing.json` or else `timing.csv`.

use crate::plots::{self, PALETTE, SeriesLabelPosition};
use cosim::Error;
use cosim::master::RunEnd;
use cosim::simulation::{LoadedSystem, RunOptions};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

pub const RUN_FACTS: &str = "run.json";
pub const RUN_END: &str = "end.json";
pub const REPORT: &str = "report.html";

/// What the report says of the run's set-up (run.json).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RunFacts {
    pub software: String,
    pub system_file: String,
    pub system_text: String,
    /// the system's pseudonymous patient id (`patient = "..."`), if it gives one
    pub patient: Option<String>,
    /// UTC, when the run began
    pub started: String,
    pub step: f64,
    pub fmus: Vec<FmuFacts>,
    pub overrides: Vec<String>,
    pub metrics: Option<MetricsFacts>,
    /// the stimulator's deviceState in words, from its modelDescription
    #[serde(default)]
    pub device_states: Vec<(i64, String)>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct FmuFacts {
    pub name: String,
    pub model_identifier: String,
    pub fmi_version: String,
    pub guid: String,
    pub parameters: Vec<(String, String)>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct MetricsFacts {
    pub trial: String,
    pub reference: String,
    pub output: String,
    pub velocity: Option<String>,
    pub velocity_limit: Option<String>,
    pub at_trial_end: Vec<String>,
    /// true at the points of the rest between trials: left out of each trial's RMSE
    #[serde(default)]
    pub rest: Option<String>,
}

/// How the run ended (end.json).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RunEndFacts {
    /// completed, stopped or failed
    pub how: String,
    pub words: String,
    /// the simulated time it ended at (None: it completed)
    pub time: Option<f64>,
    pub ended: String,
}

/// The UTC time now as 2026-12-25T05:16:05Z.
pub fn utc_now() -> String {
    let seconds = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs() as i64);
    let (days, rest) = (seconds.div_euclid(86_400), seconds.rem_euclid(86_400));
    // days to a civil date (Howard Hinnant's algorithm)
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}Z",
        rest / 3600,
        rest / 60 % 60,
        rest % 60
    )
}

/// Check the system's patient id: a pseudonym, never a name.
pub fn check_patient(loaded: &LoadedSystem) -> Result<Option<String>, Error> {
    let Some(patient) = &loaded.system.spec.patient else {
        return Ok(None);
    };
    let id = patient.get_ref();
    let fine = !id.is_empty()
        && id.len() <= 32
        && id
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
    if !fine {
        return Err(loaded.system.error(
            patient.span(),
            format!(
                "patient = {id:?}: expected a pseudonymous id of 1 to 32 letters, digits, '-' or '_' (\"P-017\"), never the patient's name"
            ),
        ));
    }
    Ok(Some(id.clone()))
}

/// run.json in `folder`, before the run's first point.
pub fn write_run_facts(
    folder: &Path,
    loaded: &LoadedSystem,
    options: &RunOptions,
    system_file: &Path,
) -> Result<(), Error> {
    let facts = run_facts(loaded, options, system_file)?;
    let json = serde_json::to_string_pretty(&facts).map_err(|e| Error::Input(e.to_string()))?;
    cosim::write_atomically(&folder.join(RUN_FACTS), json.as_bytes())
}

/// What run.json says of a run about to begin.
pub fn run_facts(
    loaded: &LoadedSystem,
    options: &RunOptions,
    system_file: &Path,
) -> Result<RunFacts, Error> {
    let spec = &loaded.system.spec;
    let patient = check_patient(loaded)?;
    let fmus = loaded
        .fmus
        .iter()
        .zip(&spec.fmu)
        .map(|(fmu, entry)| {
            let name = entry.name.get_ref().clone();
            let mut parameters: Vec<(String, String)> = entry
                .parameters
                .iter()
                .map(|(k, v)| (k.get_ref().clone(), v.get_ref().to_string()))
                .collect();
            for (f, variable, value) in &options.overrides {
                if f == &name {
                    parameters.retain(|(k, _)| k != variable);
                    parameters.push((variable.clone(), format!("{value} (--set)")));
                }
            }
            FmuFacts {
                model_identifier: fmu.description.co_simulation.model_identifier.clone(),
                fmi_version: fmu.description.fmi_version.clone(),
                guid: fmu.description.guid.clone(),
                name,
                parameters,
            }
        })
        .collect();
    let trim = |s: &toml::Spanned<String>| s.get_ref().trim().to_string();
    let facts = RunFacts {
        software: format!("fes-ilc {}", env!("CARGO_PKG_VERSION")),
        system_file: system_file.display().to_string(),
        system_text: std::fs::read_to_string(&loaded.system.file).unwrap_or_default(),
        patient,
        started: utc_now(),
        step: loaded.step(options)?,
        fmus,
        overrides: options
            .overrides
            .iter()
            .map(|(f, v, value)| format!("{f}.{v}={value}"))
            .collect(),
        metrics: spec.metrics.as_ref().map(|m| MetricsFacts {
            trial: trim(&m.trial),
            reference: trim(&m.reference),
            output: trim(&m.output),
            velocity: m.velocity.as_ref().map(trim),
            velocity_limit: m.velocity_limit.as_ref().map(trim),
            at_trial_end: m.at_trial_end.iter().flatten().map(trim).collect(),
            rest: m.rest.as_ref().map(trim),
        }),
        device_states: loaded
            .descriptions()
            .iter()
            .flat_map(|d| d.variables.iter())
            .find(|v| v.name == "deviceState")
            .and_then(|v| v.description.as_deref())
            .map(cosim_monitor::MonitorSignals::device_states_from)
            .unwrap_or_default(),
    };
    Ok(facts)
}

impl RunEndFacts {
    /// How a run ended, in the report's words: completed, stopped (from outside: a signal,
    /// the operator, an overrun) or failed, with the master's message and its time.
    pub fn of(end: &RunEnd) -> RunEndFacts {
        let (how, words, time) = match end.cut_short() {
            None => ("completed", "the run finished".to_string(), None),
            Some((time, message, "was stopped")) => ("stopped", message.to_string(), Some(time)),
            Some((time, message, _)) => ("failed", message.to_string(), Some(time)),
        };
        RunEndFacts {
            how: how.into(),
            words,
            time,
            ended: utc_now(),
        }
    }

    /// A run that ended in an error of the master's (no time to name).
    pub fn failed(e: &Error) -> RunEndFacts {
        RunEndFacts {
            how: "failed".into(),
            words: e.to_string(),
            time: None,
            ended: utc_now(),
        }
    }
}

/// end.json in `folder` (a failure to write it is said, not fatal: the report then says
/// that the end was not recorded).
pub fn write_end(folder: &Path, end: &RunEndFacts) {
    let written = serde_json::to_string_pretty(end)
        .map_err(|e| Error::Input(e.to_string()))
        .and_then(|json| cosim::write_atomically(&folder.join(RUN_END), json.as_bytes()));
    if let Err(e) = written {
        log::warn!(
            "{}: the run's end could not be recorded: {e}",
            folder.display()
        );
    }
}

/// The recorded signals, as the run streamed them ([`cosim::csv::read_record`]: a last
/// line a kill cut short is left out).
struct Signals {
    names: Vec<String>,
    columns: Vec<Vec<f64>>,
}

impl Signals {
    fn read(path: &Path) -> Result<Signals, Error> {
        let (names, columns) = cosim::csv::read_record(path)?;
        Ok(Signals { names, columns })
    }

    /// Points recorded.
    fn points(&self) -> usize {
        self.columns.first().map_or(0, Vec::len)
    }

    fn column(&self, name: &str) -> Option<Vec<f64>> {
        let i = self.names.iter().position(|n| n == name)?;
        Some(self.columns[i].clone())
    }

    /// The first recorded signal whose variable is `variable` (`controller.stimulation`).
    fn by_variable(&self, variable: &str) -> Option<(String, Vec<f64>)> {
        let name = self
            .names
            .iter()
            .find(|n| n.split_once('.').is_some_and(|(_, v)| v == variable))?;
        Some((name.clone(), self.column(name)?))
    }
}

use fmi_boundary::description::text::escape;

/// The report's title: the patient's pseudonym where the system gives one.
fn title(facts: &RunFacts) -> String {
    format!(
        "Session report{}",
        facts
            .patient
            .as_ref()
            .map_or(String::new(), |p| format!(": patient {p}"))
    )
}

/// The page's head and opening, up to the body.
fn open_page(out: &mut String, title: &str) {
    let _ = write!(
        out,
        "<!doctype html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><meta name=\"viewport\" content=\"width=device-width, initial-scale=1\"><title>{}</title><style>{STYLE}</style></head><body>\n",
        escape(title)
    );
}

/// The first section: the system, the patient, when it began and how it ended, a row of
/// the caller's (`extra`: its heading and its cell), the software, and the FMUs.
fn run_section(
    out: &mut String,
    facts: &RunFacts,
    (how, words, ended): (&str, &str, &str),
    extra: (&str, String),
) {
    let _ = write!(
        out,
        "<section id=\"run\"><h1>{}</h1><table class=\"facts\"><tr><th>System</th><td>{}</td></tr><tr><th>Patient (pseudonymous id)</th><td>{}</td></tr><tr><th>Began (UTC)</th><td>{}</td></tr><tr><th>Ended</th><td class=\"{}\">{}: {}{}</td></tr><tr><th>{}</th><td>{}</td></tr><tr><th>Software</th><td>{}</td></tr></table>",
        escape(&title(facts)),
        escape(&facts.system_file),
        escape(
            facts
                .patient
                .as_deref()
                .unwrap_or("not given by the system")
        ),
        escape(&facts.started),
        escape(how),
        escape(how),
        escape(words),
        if ended.is_empty() {
            String::new()
        } else {
            format!(" (at {})", escape(ended))
        },
        escape(extra.0),
        escape(&extra.1),
        escape(&facts.software),
    );
    fmus_table(out, facts);
}

/// The FMUs with their GUIDs, closing the first section.
fn fmus_table(out: &mut String, facts: &RunFacts) {
    out.push_str("<h2>FMUs</h2><table><tr><th>Name</th><th>Model</th><th>FMI</th><th>GUID / instantiation token</th></tr>");
    for f in &facts.fmus {
        let _ = write!(
            out,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td class=\"mono\">{}</td></tr>",
            escape(&f.name),
            escape(&f.model_identifier),
            escape(&f.fmi_version),
            escape(&f.guid)
        );
    }
    out.push_str("</table></section>\n");
}

fn number(x: f64, digits: usize) -> String {
    if x.is_finite() {
        format!("{x:.digits$}")
    } else {
        "-".into()
    }
}

/// An SVG line chart as text, for inlining.
fn svg(title: &str, x: &str, y: &str, series: &[plots::Series]) -> Result<String, Error> {
    let file = tempfile::Builder::new()
        .suffix(".svg")
        .tempfile()
        .map_err(|e| Error::Simulation(format!("a temporary file for the report's figure: {e}")))?;
    plots::line_chart(
        file.path(),
        title,
        x,
        y,
        series,
        SeriesLabelPosition::UpperRight,
    )?;
    let text =
        std::fs::read_to_string(file.path()).map_err(|e| cosim::io_error(file.path(), &e))?;
    // scale with the page (the figure's own width and height stay its aspect)
    Ok(text.replacen(
        "<svg ",
        "<svg class=\"figure\" preserveAspectRatio=\"xMidYMid meet\" ",
        1,
    ))
}

/// One trial's rows: (first row, end row exclusive) of each run of equal trial values.
fn trial_spans(trial: &[f64]) -> Vec<(f64, usize, usize)> {
    let mut spans: Vec<(f64, usize, usize)> = Vec::new();
    for (i, k) in trial.iter().enumerate() {
        match spans.last_mut() {
            Some(s) if s.0 == *k => s.2 = i + 1,
            _ => spans.push((*k, i, i + 1)),
        }
    }
    spans
}

/// Write `folder`/report.html from the record in `folder`; returns its path.
pub fn write(folder: &Path) -> Result<PathBuf, Error> {
    let html = render(folder)?;
    let path = folder.join(REPORT);
    cosim::write_atomically(&path, html.as_bytes())?;
    Ok(path)
}

fn read_json<T: for<'a> Deserialize<'a>>(path: &Path) -> Result<Option<T>, Error> {
    match std::fs::read_to_string(path) {
        Ok(text) => serde_json::from_str(&text).map(Some).map_err(|e| {
            Error::Input(format!(
                "{}: not what fes-ilc writes there: {e}",
                path.display()
            ))
        }),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(cosim::io_error(path, &e)),
    }
}

/// One run of a session, for its report: per trial (trial, RMSE, peak stimulation,
/// fitness at the trial's end, points at the stimulation's bound).
pub struct SessionRunRows {
    pub name: String,
    pub trials: Vec<(usize, f64, f64, f64, usize)>,
}

/// A session's report.html (`fes-ilc session`): its runs side by side, from
/// session.json's numbers, with the set-up of run.json and how the session ended.
pub fn write_session(
    folder: &Path,
    facts: &RunFacts,
    runs: &[SessionRunRows],
    how: &str,
    words: &str,
) -> Result<PathBuf, Error> {
    let mut out = String::new();
    open_page(&mut out, &title(facts));
    let names: Vec<&str> = runs.iter().map(|r| r.name.as_str()).collect();
    run_section(
        &mut out,
        facts,
        (how, words, &utc_now()),
        ("Runs", names.join(", ")),
    );
    out.push_str("<section id=\"trials\"><h2>Trials</h2>");
    let mut series = Vec::new();
    for (i, r) in runs.iter().enumerate() {
        let _ = write!(
            out,
            "<h3>{}</h3><table><tr><th>Trial</th><th>RMSE (mm)</th><th>Peak stimulation</th><th>Fitness at the end</th><th>Points at the bound</th></tr>",
            escape(&r.name)
        );
        for (trial, rmse, peak, fitness, at_bound) in &r.trials {
            let _ = write!(
                out,
                "<tr><td>{trial}</td><td>{}</td><td>{}</td><td>{}</td><td>{at_bound}</td></tr>",
                number(rmse * 1e3, 3),
                number(*peak, 3),
                number(*fitness, 3)
            );
        }
        out.push_str("</table>");
        let mut line = plots::Series::line(
            r.name.clone(),
            r.trials.iter().map(|t| (t.0 as f64, t.1 * 1e3)).collect(),
            PALETTE[i % PALETTE.len()],
        );
        line.markers_every = Some(1);
        series.push(line);
    }
    if series.iter().any(|s| !s.points.is_empty()) {
        out.push_str(&svg("RMSE per trial", "trial", "RMSE (mm)", &series)?);
    }
    out.push_str(
        "</section>\n<section id=\"events\"><h2>Stops and faults</h2><table><tr><th>What</th></tr>",
    );
    if how == "completed" {
        out.push_str("<tr><td>none: every run completed without a stop or a fault</td></tr>");
    } else {
        let _ = write!(
            out,
            "<tr><td class=\"over\">{}: {}</td></tr>",
            escape(how),
            escape(words)
        );
    }
    out.push_str("</table></section>\n<section id=\"timing\"><h2>Timing</h2>");
    match read_json::<serde_json::Value>(&folder.join("timing.json"))? {
        Some(t) => {
            out.push_str("<table><tr><th>Run</th><th>Lateness p99</th><th>Lateness max</th><th>Overruns</th></tr>");
            if let Some(map) = t.as_object() {
                for (name, s) in map {
                    let q = |p: &str| {
                        s["lateness"][p]
                            .as_f64()
                            .map_or("-".into(), |v| format!("{:.1} us", v * 1e6))
                    };
                    let _ = write!(
                        out,
                        "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
                        escape(name),
                        q("p99"),
                        q("max"),
                        s["overruns"]
                    );
                }
            }
            out.push_str("</table>");
        }
        None => out.push_str("<p>Not paced to the wall clock: no timing.</p>"),
    }
    out.push_str("</section>\n");
    parameters_section(&mut out, facts);
    out.push_str("</body></html>\n");
    let path = folder.join(REPORT);
    cosim::write_atomically(&path, out.as_bytes())?;
    Ok(path)
}

fn parameters_section(out: &mut String, facts: &RunFacts) {
    out.push_str("<section id=\"parameters\"><h2>Parameters</h2>");
    for f in &facts.fmus {
        let _ = write!(
            out,
            "<h3>{} ({})</h3><table>",
            escape(&f.name),
            escape(&f.model_identifier)
        );
        if f.parameters.is_empty() {
            out.push_str("<tr><td>the FMU's own start values</td></tr>");
        }
        for (k, v) in &f.parameters {
            let _ = write!(out, "<tr><th>{}</th><td>{}</td></tr>", escape(k), escape(v));
        }
        out.push_str("</table>");
    }
    let _ = write!(
        out,
        "<h3>The system file ({})</h3><pre>{}</pre></section>\n",
        escape(&facts.system_file),
        escape(&facts.system_text)
    );
}

/// The report's HTML.
pub fn render(folder: &Path) -> Result<String, Error> {
    let facts: RunFacts = read_json(&folder.join(RUN_FACTS))?.ok_or_else(|| {
        Error::Input(format!(
            "{}: no {RUN_FACTS}, so not the record of a fes-ilc run with [metrics] (or of a session) that a report can be made of",
            folder.display()
        ))
    })?;
    let end: Option<RunEndFacts> = read_json(&folder.join(RUN_END))?;
    let signals = Signals::read(&folder.join("signals.csv"))?;
    let timing: Option<serde_json::Value> = read_json(&folder.join("timing.json"))?;
    let h = facts.step;
    let time = signals.column("time").unwrap_or_default();

    let mut out = String::new();
    open_page(&mut out, &title(&facts));
    // 1. the run
    let (how, words) = match &end {
        Some(e) => (e.how.clone(), e.words.clone()),
        None => (
            "unfinished".to_string(),
            format!(
                "the run's end was not recorded (it was killed, or the machine stopped): this report is made of the {} points that reached the disk",
                signals.points()
            ),
        ),
    };
    run_section(
        &mut out,
        &facts,
        (&how, &words, end.as_ref().map_or("", |e| e.ended.as_str())),
        (
            "Points recorded",
            format!(
                "{} (communication step {} s, {} s)",
                signals.points(),
                h,
                number(time.last().copied().unwrap_or(f64::NAN), 2)
            ),
        ),
    );

    // 2. trials
    let metrics = facts.metrics.clone();
    let mut identified_rows = String::new();
    if let Some(m) = &metrics {
        let (Some(trial), Some(reference), Some(output)) = (
            signals.column(&m.trial),
            signals.column(&m.reference),
            signals.column(&m.output),
        ) else {
            return Err(Error::Input(format!(
                "{}: signals.csv lacks [metrics]' {} / {} / {}",
                folder.display(),
                m.trial,
                m.reference,
                m.output
            )));
        };
        // the RMSE over the points that are not rest, as trials.json has it
        let resting = m.rest.as_ref().and_then(|r| signals.column(r));
        let kept: Vec<usize> = (0..trial.len())
            .filter(|n| resting.as_ref().is_none_or(|r| r[*n] == 0.0))
            .collect();
        let pick = |c: &[f64]| kept.iter().map(|n| c[*n]).collect::<Vec<f64>>();
        let trials = cosim::metrics::complete_trials(cosim::metrics::per_trial(
            &pick(&trial),
            &pick(&reference),
            &pick(&output),
        ));
        let spans = trial_spans(&trial);
        let velocity = m.velocity.as_ref().and_then(|v| signals.column(v));
        let limit = m
            .velocity_limit
            .as_ref()
            .and_then(|v| signals.column(v))
            .or_else(|| signals.by_variable("identifiedVelocityLimit").map(|c| c.1));
        let stimulation = signals.by_variable("stimulation");
        let pulse = signals.by_variable("pulseWidth");
        let fitness = signals.by_variable("fitness");
        let peak = |c: &Option<Vec<f64>>, a: usize, b: usize| {
            c.as_ref().map_or(f64::NAN, |c| {
                c[a..b].iter().fold(0.0f64, |m, v| m.max(v.abs()))
            })
        };
        out.push_str("<section id=\"trials\"><h2>Trials</h2><table><tr><th>Trial</th><th>RMSE (mm)</th><th>NRMSE (%)</th><th>Peak velocity (mm/s)</th><th>Limit (mm/s)</th><th>Peak / limit</th><th>Peak stimulation</th><th>Peak pulse width (us)</th><th>Fitness at the end</th></tr>");
        for t in &trials {
            let Some(&(_, a, b)) = spans.get(t.trial - 1) else {
                continue;
            };
            let v = peak(&velocity, a, b);
            let l = limit.as_ref().map_or(f64::NAN, |c| c[b - 1]);
            let ratio = if l > 0.0 { v / l } else { f64::NAN };
            let over = ratio > 1.02;
            let _ = write!(
                out,
                "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td class=\"{}\">{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
                t.trial,
                number(t.rmse * 1e3, 3),
                number(t.nrmse * 100.0, 2),
                number(v * 1e3, 1),
                number(l * 1e3, 1),
                if over { "over" } else { "" },
                number(ratio * 100.0, 0) + if ratio.is_finite() { " %" } else { "" },
                number(peak(&stimulation.as_ref().map(|s| s.1.clone()), a, b), 3),
                number(peak(&pulse.as_ref().map(|s| s.1.clone()), a, b), 0),
                fitness
                    .as_ref()
                    .map_or("-".into(), |f| number(f.1[b - 1], 3)),
            );
            // what the trial's boundary decided: the first point after it
            if !m.at_trial_end.is_empty() && b < signals.points() {
                let _ = write!(identified_rows, "<tr><td>{}</td>", t.trial);
                let at = |name: &str| signals.column(name).map_or(f64::NAN, |c| c[b]);
                for (name, interval) in identified_columns(&m.at_trial_end) {
                    let value = shown(at(&name));
                    let _ = match interval {
                        Some((low, high)) => write!(
                            identified_rows,
                            "<td>{value} <span class=\"interval\">[{}, {}]</span></td>",
                            shown(at(&low)),
                            shown(at(&high))
                        ),
                        None => write!(identified_rows, "<td>{value}</td>"),
                    };
                }
                identified_rows.push_str("</tr>");
            }
        }
        out.push_str("</table>");
        if !trials.is_empty() {
            let rmse: Vec<(f64, f64)> = trials
                .iter()
                .map(|t| (t.trial as f64, t.rmse * 1e3))
                .collect();
            let mut line = plots::Series::line("RMSE", rmse, PALETTE[0]);
            line.markers_every = Some(1);
            out.push_str(&svg("RMSE per trial", "trial", "RMSE (mm)", &[line])?);
        }
        out.push_str("</section>\n");
        // 3. the movement: the first and the last complete trial against the reference
        if let (Some(first), Some(last)) = (trials.first(), trials.last()) {
            let mut series = Vec::new();
            let along = |k: usize, c: &[f64]| -> Vec<(f64, f64)> {
                let (_, a, b) = spans[k - 1];
                (a..b).map(|i| ((i - a) as f64 * h, c[i] * 1e3)).collect()
            };
            series.push(plots::Series::dashed(
                "reference",
                along(last.trial, &reference),
                RGB_BLACK,
            ));
            series.push(plots::Series::line(
                format!("trial {}", first.trial),
                along(first.trial, &output),
                PALETTE[1],
            ));
            if last.trial != first.trial {
                series.push(plots::Series::line(
                    format!("trial {}", last.trial),
                    along(last.trial, &output),
                    PALETTE[0],
                ));
            }
            out.push_str("<section id=\"movement\"><h2>The movement</h2>");
            out.push_str(&svg(
                "Position along the task line",
                "time in trial (s)",
                "position (mm)",
                &series,
            )?);
            if let Some((name, s)) = &stimulation {
                let mut st = vec![plots::Series::line(
                    format!("trial {}", first.trial),
                    along(first.trial, s)
                        .into_iter()
                        .map(|(t, v)| (t, v / 1e3))
                        .collect(),
                    PALETTE[1],
                )];
                if last.trial != first.trial {
                    st.push(plots::Series::line(
                        format!("trial {}", last.trial),
                        along(last.trial, s)
                            .into_iter()
                            .map(|(t, v)| (t, v / 1e3))
                            .collect(),
                        PALETTE[0],
                    ));
                }
                out.push_str(&svg(
                    &format!("Stimulation ({name})"),
                    "time in trial (s)",
                    "stimulation",
                    &st,
                )?);
            }
            out.push_str("</section>\n");
        }
    }

    // 4. stops and faults
    out.push_str("<section id=\"events\"><h2>Stops and faults</h2><table><tr><th>Time (s)</th><th>What</th></tr>");
    let mut events = 0;
    if let Some((name, stopped)) = signals.by_variable("velocityStopped") {
        if let Some(i) = stopped.iter().position(|v| *v != 0.0) {
            let _ = write!(
                out,
                "<tr><td>{}</td><td>{}: the controller's velocity stop (the stimulation 0 from then on)</td></tr>",
                number(time[i], 2),
                escape(&name)
            );
            events += 1;
        }
    }
    if let Some((name, state)) = signals.by_variable("deviceState") {
        for i in 1..state.len() {
            if state[i] != state[i - 1] && state[i] >= 2.0 {
                let _ = write!(
                    out,
                    "<tr><td>{}</td><td>{}: {}</td></tr>",
                    number(time[i], 2),
                    escape(&name),
                    escape(
                        facts
                            .device_states
                            .iter()
                            .find(|(n, _)| *n as f64 == state[i])
                            .map_or("a device state without words", |(_, w)| w.as_str())
                    )
                );
                events += 1;
            }
        }
    }
    if how != "completed" {
        let at = end
            .as_ref()
            .and_then(|e| e.time)
            .map_or("-".into(), |t| number(t, 2));
        let _ = write!(
            out,
            "<tr><td>{at}</td><td class=\"over\">{}: {}</td></tr>",
            escape(&how),
            escape(&words)
        );
        events += 1;
    }
    if events == 0 {
        out.push_str(
            "<tr><td>-</td><td>none: the run completed without a stop or a fault</td></tr>",
        );
    }
    out.push_str("</table></section>\n");

    // 5. identified parameters
    if let Some(m) = &metrics {
        if !identified_rows.is_empty() {
            out.push_str("<section id=\"identified\"><h2>The patient's model, trial by trial</h2><p>At each trial's end (the first point after it: what its boundary decided).</p><table><tr><th>Trial</th>");
            for (name, interval) in identified_columns(&m.at_trial_end) {
                let variable = name.split_once('.').map_or(name.as_str(), |p| p.1);
                // identifiedK_B2 -> K_B2 (the section says what is identified)
                let short = match variable.strip_prefix("identified") {
                    Some(rest) if !rest.is_empty() => rest,
                    _ => variable,
                };
                let _ = write!(
                    out,
                    "<th>{}{}</th>",
                    escape(short),
                    if interval.is_some() {
                        "<br><span class=\"interval\">[95 % interval]</span>"
                    } else {
                        ""
                    }
                );
            }
            out.push_str("</tr>");
            out.push_str(&identified_rows);
            out.push_str("</table></section>\n");
        }
    }

    // 6. timing
    out.push_str("<section id=\"timing\"><h2>Timing</h2>");
    match timing {
        Some(t) => {
            let q = |k: &str, p: &str| {
                t[k][p]
                    .as_f64()
                    .map_or("-".into(), |v| format!("{:.1} us", v * 1e6))
            };
            let _ = write!(
                out,
                "<table><tr><th></th><th>p50</th><th>p99</th><th>max</th></tr><tr><th>Lateness</th><td>{}</td><td>{}</td><td>{}</td></tr><tr><th>Compute</th><td>{}</td><td>{}</td><td>{}</td></tr><tr><th>Overruns</th><td colspan=\"3\">{}</td></tr><tr><th>Real-time factor</th><td colspan=\"3\">{} requested, {} achieved</td></tr></table>",
                q("lateness", "p50"),
                q("lateness", "p99"),
                q("lateness", "max"),
                q("compute", "p50"),
                q("compute", "p99"),
                q("compute", "max"),
                t["overruns"],
                t["requested_factor"],
                t["achieved_factor"]
                    .as_f64()
                    .map_or("-".into(), |v| format!("{v:.4}")),
            );
        }
        None => match timing_from_csv(&folder.join("timing.csv")) {
            Some((n, p50, p99, max)) => {
                let _ = write!(
                    out,
                    "<p>From timing.csv ({n} points; the run did not write its summary): lateness p50 {:.1} us, p99 {:.1} us, max {:.1} us.</p>",
                    p50 * 1e6,
                    p99 * 1e6,
                    max * 1e6
                );
            }
            None => out.push_str("<p>Not paced to the wall clock: no timing.</p>"),
        },
    }
    out.push_str("</section>\n");

    // 7. parameters
    parameters_section(&mut out, &facts);
    out.push_str("</body></html>\n");
    Ok(out)
}

const RGB_BLACK: plots::RGBColor = plots::RGBColor(30, 30, 30);

/// A value to 4 significant digits (the identified parameters' table).
fn shown(x: f64) -> String {
    if !x.is_finite() {
        return "-".into();
    }
    format!(
        "{}",
        fmi_boundary::model::short_number(format!("{x:.4e}").parse().unwrap_or(x))
    )
}

/// The identified parameters' columns: a name with its `Low` and `High` beside it
/// (`identifiedK_B2`, `identifiedK_B2Low`, `identifiedK_B2High`) as one column with its
/// interval, every other name as it is.
fn identified_columns(names: &[String]) -> Vec<(String, Option<(String, String)>)> {
    let mut columns = Vec::new();
    for name in names {
        let base = name.strip_suffix("Low").or(name.strip_suffix("High"));
        if base.is_some_and(|b| names.iter().any(|n| n == b)) {
            continue;
        }
        let (low, high) = (format!("{name}Low"), format!("{name}High"));
        let interval = (names.contains(&low) && names.contains(&high)).then_some((low, high));
        columns.push((name.clone(), interval));
    }
    columns
}

/// The lateness quantiles of a timing.csv (a run that ended before its summary).
fn timing_from_csv(path: &Path) -> Option<(usize, f64, f64, f64)> {
    let text = std::fs::read_to_string(path).ok()?;
    let mut lateness: Vec<f64> = text
        .lines()
        .skip(1)
        .filter_map(|l| l.split(',').nth(2)?.parse().ok())
        .collect();
    if lateness.is_empty() {
        return None;
    }
    lateness.sort_by(f64::total_cmp);
    let q = |p: f64| {
        lateness[((p * lateness.len() as f64).ceil() as usize).clamp(1, lateness.len()) - 1]
    };
    Some((lateness.len(), q(0.5), q(0.99), *lateness.last()?))
}

const STYLE: &str = "body{font-family:system-ui,-apple-system,'Segoe UI',Roboto,sans-serif;color:#222;max-width:60rem;margin:1rem auto;padding:0 1rem}h1{font-size:1.5rem}h2{font-size:1.2rem;border-bottom:1px solid #ccc;padding-bottom:.2rem}table{border-collapse:collapse;margin:.5rem 0;font-size:.85rem;max-width:100%}th,td{border:1px solid #ddd;padding:.2rem .4rem;text-align:left;vertical-align:top;overflow-wrap:break-word}.interval{color:#666;font-size:.75rem}th{background:#f4f4f4}td.over,td.stopped,td.failed,td.unfinished{color:#b71c1c;font-weight:600}.mono{font-family:ui-monospace,monospace;font-size:.8rem;word-break:break-all}svg.figure{width:100%;height:auto;max-height:24rem;display:block;margin:.5rem 0}pre{white-space:pre-wrap;font-size:.75rem;background:#f8f8f8;padding:.5rem;border:1px solid #eee}@media print{body{max-width:none;margin:0}section{break-before:page}section:first-of-type{break-before:auto}tr,svg{break-inside:avoid}svg.figure{max-height:11cm}}";
