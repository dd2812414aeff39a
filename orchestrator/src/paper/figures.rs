//! The figures after the paper's Figs 9 to 15, as SVG.

use super::settings::*;
use super::summary::{ScenarioRun, Summary, find};
use crate::paper_tables::PaperTables;
use crate::plots::{self, PALETTE, Series};
use cosim::Error;
use std::path::Path;

pub const FIGURES: [(&str, &str); 7] = [
    (
        "fig09_pd_task_plane.svg",
        "Fig. 9: PD only, reference and plant in the task plane (trial 1; dots every second)",
    ),
    (
        "fig10_rmse_per_trial.svg",
        "Fig. 10: RMSE per trial for each learning gain (dashed: the paper's Table 3)",
    ),
    (
        "fig11_pilc_task_plane.svg",
        "Fig. 11: PD + P-ILC at L = 0.1, task plane, trials 1, 2 and 16 (dots every second)",
    ),
    (
        "fig12_pd_output_trial2.svg",
        "Fig. 12: PD output at trial 2, L = 0.8: unconstrained, and constrained by SAT",
    ),
    (
        "fig13_pd_output_trial13.svg",
        "Fig. 13: PD output at trial 13, L = 0.1: unconstrained, and constrained by SAT",
    ),
    (
        "fig14_velocity_limit.svg",
        "Fig. 14: peak velocity per trial against the identified limit (constrained runs and unconstrained P-ILC at L = 0.1)",
    ),
    (
        "fig15_constrained_task_plane.svg",
        "Fig. 15: PD + P-ILC + constraint at L = 0.1, task plane, trials 1 and 16 (dots every second)",
    ),
];

pub(crate) fn run_named<'a>(runs: &'a [ScenarioRun], name: &str) -> &'a ScenarioRun {
    runs.iter()
        .find(|r| r.scenario.name == name)
        .unwrap_or_else(|| panic!("scenario {name} is run"))
}

pub(crate) fn draw_figures(
    runs: &[ScenarioRun],
    summary: &Summary,
    tables: &PaperTables,
    out: &Path,
) -> Result<(), Error> {
    let step = summary.configuration.step;
    let per_second = (1.0 / step).round() as usize;
    let plane = |run: &ScenarioRun, k: usize, color_index: usize, label: &str| {
        let rows = run.trial_rows(k);
        let (x, y) = (
            run.column("controller.plantX"),
            run.column("controller.plantY"),
        );
        let mut s = Series::line(
            label,
            rows.map(|n| (x[n], y[n])).collect(),
            PALETTE[color_index],
        );
        s.markers_every = Some(per_second);
        s
    };
    let reference_plane = |run: &ScenarioRun| {
        let rows = run.trial_rows(0);
        let (x, y) = (
            run.column("controller.referenceX"),
            run.column("controller.referenceY"),
        );
        let mut s = Series::dashed(
            "reference",
            rows.map(|n| (x[n], y[n])).collect(),
            plots::RGBColor(0, 0, 0),
        );
        s.markers_every = Some(per_second);
        s
    };
    let pd = run_named(runs, "scenario1_pd");
    plots::line_chart(
        &out.join(FIGURES[0].0),
        "PD only: task plane",
        "x (m)",
        "y (m)",
        &[reference_plane(pd), plane(pd, 0, 0, "plant, trial 1")],
        plots::SeriesLabelPosition::UpperLeft,
    )?;

    let mut rmse = Vec::new();
    for (i, s) in summary
        .scenarios
        .iter()
        // the paper's Fig 10: scenario 1 and scenario 2's gains, nothing run beside them
        .filter(|s| {
            s.name == "scenario1_pd"
                || (s.name.starts_with("scenario2_pilc_L") && !s.name.ends_with("_delayed"))
        })
        .enumerate()
    {
        let label = match s.gain {
            Some(l) => format!("P-ILC L = {l}"),
            None => "PD only".into(),
        };
        rmse.push(Series::line(
            label,
            s.trials.iter().map(|t| (t.trial as f64, t.rmse)).collect(),
            PALETTE[i],
        ));
    }
    for (i, g) in ["0.1", "0.2", "0.8", "0.9"].iter().enumerate() {
        rmse.push(Series::dashed(
            format!("paper L = {g}"),
            tables
                .table3_rmse(g)
                .iter()
                .enumerate()
                .map(|(k, v)| ((k + 1) as f64, *v))
                .collect(),
            PALETTE[i + 1],
        ));
    }
    plots::line_chart(
        &out.join(FIGURES[1].0),
        "RMSE per trial",
        "trial",
        "RMSE (m)",
        &rmse,
        plots::SeriesLabelPosition::UpperLeft,
    )?;

    let pilc = run_named(runs, "scenario2_pilc_L0.1");
    plots::line_chart(
        &out.join(FIGURES[2].0),
        "PD + P-ILC (L = 0.1): task plane",
        "x (m)",
        "y (m)",
        &[
            reference_plane(pilc),
            plane(pilc, 0, 0, "trial 1"),
            plane(pilc, 1, 1, "trial 2"),
            plane(pilc, 15, 2, "trial 16"),
        ],
        plots::SeriesLabelPosition::UpperLeft,
    )?;

    let over_time =
        |run: &ScenarioRun, k: usize, column: &str, label: &str, color: usize, dashed: bool| {
            let rows = run.trial_rows(k);
            let t0 = run.recording.time[rows.start];
            let c = run.column(column);
            let points = rows.map(|n| (run.recording.time[n] - t0, c[n])).collect();
            if dashed {
                Series::dashed(label, points, PALETTE[color])
            } else {
                Series::line(label, points, PALETTE[color])
            }
        };
    for (figure, k, free, constrained, gain) in [
        (3, 1, "scenario2_pilc_L0.8", "scenario3_peak_L0.8", "0.8"),
        (4, 12, "scenario2_pilc_L0.1", "scenario3_peak_L0.1", "0.1"),
    ] {
        let (a, b) = (run_named(runs, free), run_named(runs, constrained));
        let limit = b.column("controller.constraint")[b.trial_rows(k).start];
        let rows = b.trial_rows(k);
        let duration = b.recording.time[rows.end - 1] - b.recording.time[rows.start];
        plots::line_chart(
            &out.join(FIGURES[figure].0),
            &format!("PD output, trial {}, L = {gain}", k + 1),
            "time in trial (s)",
            "PD output",
            &[
                over_time(
                    a,
                    k,
                    "controller.pdOutput",
                    "unconstrained P-ILC: PD output",
                    1,
                    false,
                ),
                over_time(
                    b,
                    k,
                    "controller.pdOutput",
                    "constrained: PD output before SAT",
                    0,
                    false,
                ),
                over_time(
                    b,
                    k,
                    "controller.stimulation",
                    "constrained: stimulation after SAT",
                    2,
                    false,
                ),
                Series::dashed(
                    format!("constraint V = {limit:.4}"),
                    vec![(0.0, limit), (duration, limit)],
                    plots::RGBColor(0, 0, 0),
                ),
            ],
            plots::SeriesLabelPosition::LowerRight,
        )?;
    }

    let mut velocity = Vec::new();
    // the unconstrained L = 0.8 run grows twentyfold and would flatten the rest: it is
    // in summary.json; the unconstrained L = 0.1 run shows the growth the constraint stops
    let names = [
        "scenario3_peak_L0.1",
        "scenario3_peak_L0.8",
        "scenario3_paper_L0.1",
        "scenario2_pilc_L0.1",
    ];
    for (i, name) in names.iter().enumerate() {
        let s = find(summary, name);
        velocity.push(Series::line(
            *name,
            s.trials
                .iter()
                .map(|t| (t.trial as f64, t.peak_velocity))
                .collect(),
            PALETTE[i],
        ));
    }
    if let Some(limit) = find(summary, "scenario3_peak_L0.1").velocity_limit {
        velocity.push(Series::dashed(
            "identified limit r_max",
            vec![(1.0, limit), (TRIALS as f64, limit)],
            plots::RGBColor(0, 0, 0),
        ));
        velocity.push(Series::dashed(
            "r_max + 2 %",
            vec![(1.0, 1.02 * limit), (TRIALS as f64, 1.02 * limit)],
            plots::RGBColor(128, 128, 128),
        ));
    }
    plots::line_chart(
        &out.join(FIGURES[5].0),
        "Peak velocity per trial",
        "trial",
        "peak |velocity| (m/s)",
        &velocity,
        plots::SeriesLabelPosition::UpperLeft,
    )?;

    let constrained = run_named(runs, "scenario3_peak_L0.1");
    plots::line_chart(
        &out.join(FIGURES[6].0),
        "PD + P-ILC + constraint (L = 0.1): task plane",
        "x (m)",
        "y (m)",
        &[
            reference_plane(constrained),
            plane(constrained, 0, 0, "trial 1"),
            plane(constrained, 15, 2, "trial 16"),
        ],
        plots::SeriesLabelPosition::UpperLeft,
    )?;
    Ok(())
}
