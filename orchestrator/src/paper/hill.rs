//! Scenarios 1 and 2 with the whole muscle: the plant's Hill-type model (eq 5) behind
//! the controller's inverse-dynamics linearisation (eq 5.6) with exact estimates, beside
//! the linear muscle of eq 5.8, and how far the linearisation is from exact.

use super::settings::*;
use super::summary::{ScenarioRun, Summary, find};
use crate::paper_tables::PaperTables;
use fes_plant::FesPlant;
use std::fmt::Write as _;

/// The largest linearisation residual |T_beta - H_lad(W_PD)| of each trial (N.m): the
/// plant's torque against eq 5.7's H_lad driven by the controller's torque demand,
/// integrated exactly (the linear muscle of eq 5.8 with the plant's wn and zeta, reset
/// with the plant in each trial's reset step).
pub(crate) fn residuals(
    run: &ScenarioRun,
    step: f64,
    natural_frequency: f64,
    damping_ratio: f64,
) -> Vec<f64> {
    let torque = run.column("plant.torque");
    let demand = run.column("controller.torqueDemand");
    let mut shadow = FesPlant::default();
    shadow.muscle.natural_frequency = natural_frequency;
    shadow.muscle.damping_ratio = damping_ratio;
    let mut out = vec![0.0f64; run.rows.div_ceil(run.points_per_trial)];
    for n in 0..run.rows {
        let (k, sample) = (n / run.points_per_trial, n % run.points_per_trial);
        out[k] = out[k].max((torque[n] - shadow.torque()).abs());
        shadow.stimulation = demand[n];
        shadow.reset = sample == run.points_per_trial - 1;
        if shadow.advance(step).is_err() {
            out[k] = f64::NAN;
        }
    }
    out
}

/// The shares of a run's points at which the stimulation is the largest pulse width
/// (1), and at which W_PD is negative (a torque the one stimulated muscle cannot give).
pub(crate) fn saturated_share(run: &ScenarioRun) -> (f64, f64) {
    let s = &run.column("controller.stimulation")[..run.rows];
    let w = &run.column("controller.torqueDemand")[..run.rows];
    let n = s.len().max(1) as f64;
    (
        s.iter().filter(|u| **u >= 1.0 - 1e-9).count() as f64 / n,
        w.iter().filter(|x| **x < 0.0).count() as f64 / n,
    )
}

/// The largest value seen, and the scenario and (1-based) trial it was seen in.
#[derive(Default)]
struct Largest {
    value: f64,
    scenario: String,
    trial: usize,
}

impl Largest {
    fn see(&mut self, value: f64, scenario: &str, index: usize) {
        if value > self.value {
            *self = Largest {
                value,
                scenario: scenario.to_string(),
                trial: index + 1,
            };
        }
    }
}

/// The report's section: Tables 2 and 3 with the Hill muscle beside the linear muscle's,
/// the largest difference and the residuals.
pub(crate) fn section(
    summary: &Summary,
    tables: &PaperTables,
    residuals: Option<&[(String, Vec<f64>)]>,
    saturation: &[(String, (f64, f64))],
) -> String {
    let mut t = String::new();
    let _ = writeln!(
        t,
        "The plant runs the Hill-type muscle of eq 5 (`muscleModel = 1`: the recruitment curve of eq 5.2, H_lad of eq 5.3, \
         F_ma of eq 5.4, F_mp of eq 5.5) and the controller maps its SAT-limited output W_PD through the inverse-dynamics \
         linearisation of eq 5.6 (`linearisation = 1`) with exact estimates (`plantModel.*` at the plant's defaults): the \
         stimulation is then the pulse width H_irc^-1((W_PD - F_mp) / F_ma) at the measured position and velocity. \
         The cancellation cannot be exact: F_ma acts after the activation dynamics H_lad, the division before it. \
         The residual is the largest |T_beta - H_lad(W_PD)| of each trial, T_beta the plant's torque and H_lad(W_PD) \
         eq 5.7's muscle driven by the same W_PD.\n"
    );
    // (column label, the linear scenario, the Hill scenario, the paper's printed RMSE)
    let pairs: Vec<(String, String, String, &[f64])> = std::iter::once((
        "PD (Table 2)".to_string(),
        "scenario1_pd".to_string(),
        "hill_scenario1_pd".to_string(),
        tables.table2_pd_only.rmse.as_slice(),
    ))
    .chain(["0.1", "0.2", "0.8", "0.9"].map(|g| {
        (
            format!("L = {g} (Table 3)"),
            format!("scenario2_pilc_L{g}"),
            format!("hill_scenario2_pilc_L{g}"),
            tables.table3_rmse(g),
        )
    }))
    .collect();
    let rmse = |name: &str, k: usize| find(summary, name).trials.get(k).map(|x| x.rmse);
    let residual_of = |name: &str, k: usize| {
        residuals
            .and_then(|r| r.iter().find(|(n, _)| n == name))
            .and_then(|(_, v)| v.get(k).copied())
    };
    let _ = writeln!(
        t,
        "RMSE per trial (m), linear muscle / Hill muscle / residual (N.m):\n"
    );
    let _ = writeln!(
        t,
        "| trial | {} |",
        pairs
            .iter()
            .map(|p| p.0.clone())
            .collect::<Vec<_>>()
            .join(" | ")
    );
    let _ = writeln!(t, "|---|{}", "---|".repeat(pairs.len()));
    let mut largest = Largest::default();
    let mut largest_residual = Largest::default();
    for k in 0..TRIALS {
        let mut row = format!("| {} |", k + 1);
        for (_, linear, hill, _) in &pairs {
            let (a, b, residual) = (rmse(linear, k), rmse(hill, k), residual_of(hill, k));
            if let (Some(a), Some(b)) = (a, b) {
                largest.see((b - a).abs(), hill, k);
            }
            if let Some(r) = residual {
                largest_residual.see(r, hill, k);
            }
            let cell = match (a, b, residual) {
                (Some(a), Some(b), Some(r)) => format!(" {a:.4} / {b:.4} / {r:.4} |"),
                (Some(a), Some(b), None) => format!(" {a:.4} / {b:.4} / - |"),
                _ => " |".into(),
            };
            row.push_str(&cell);
        }
        let _ = writeln!(t, "{row}");
    }
    let _ = writeln!(
        t,
        "\nLargest RMSE difference between the Hill and the linear muscle: {:.5} m ({}, trial {}); \
         largest linearisation residual: {:.4} N.m ({}, trial {}).\n",
        largest.value,
        largest.scenario,
        largest.trial,
        largest_residual.value,
        largest_residual.scenario,
        largest_residual.trial
    );
    // over the trials the paper's tables list
    let mut listed = Largest::default();
    let mut from_paper = Largest::default();
    for (_, linear, hill, printed) in &pairs {
        for (k, paper) in printed.iter().enumerate().take(TRIALS) {
            if let (Some(a), Some(b)) = (rmse(linear, k), rmse(hill, k)) {
                listed.see((b - a).abs(), hill, k);
                from_paper.see((b - paper).abs(), hill, k);
            }
        }
    }
    let _ = writeln!(
        t,
        "Over the trials the paper's Tables 2 and 3 list, the largest difference from the linear muscle is {:.5} m ({}, trial {}), \
         and from the paper's printed values {:.5} m ({}, trial {}).\n",
        listed.value,
        listed.scenario,
        listed.trial,
        from_paper.value,
        from_paper.scenario,
        from_paper.trial
    );
    let _ = writeln!(
        t,
        "| scenario | largest RMSE difference (m) | largest residual (N.m) | points at the largest pulse width | points with W_PD < 0 |\n|---|---|---|---|---|"
    );
    for (_, linear, hill, _) in &pairs {
        let difference = (0..TRIALS)
            .filter_map(|k| Some((rmse(hill, k)? - rmse(linear, k)?).abs()))
            .fold(0.0f64, f64::max);
        let residual = (0..TRIALS)
            .filter_map(|k| residual_of(hill, k))
            .fold(f64::NAN, f64::max);
        let (top, negative) = saturation
            .iter()
            .find(|(n, _)| n == hill)
            .map_or((f64::NAN, f64::NAN), |(_, s)| *s);
        let _ = writeln!(
            t,
            "| {hill} | {difference:.5} | {residual:.4} | {:.1} % | {:.1} % |",
            100.0 * top,
            100.0 * negative
        );
    }
    let _ = writeln!(
        t,
        "\nWithin the muscle's reach the residual is F_ma's: it grows with the learned stimulation, because F_ma falls as \
         the arm moves faster and the division by the current F_ma reaches the torque only through H_lad. Where W_PD asks \
         for more than the muscle can give (H_irc(1) F_ma, at most {:.3} N.m at rest), the pulse width stays at 1, and where it \
         asks for a negative torque (the one stimulated muscle has no antagonist) the pulse width is 0: the residual is \
         then the unmet demand. The linear loop's transient growth at high gains (the paper's L = 0.8 and 0.9) is \
         bounded there by the muscle, not by the controller.\n",
        fes_plant::hill::HillParameters::default().max_recruitment()
            * fes_plant::hill::HillParameters::default().force_velocity(0.0)
    );
    match residuals {
        Some(_) => {}
        None => {
            let _ = writeln!(
                t,
                "The residual is not computed under Jacobi ordering with the direct feedthrough: the torque demand recorded \
                 at a point is not the one the plant received over the step.\n"
            );
        }
    }
    t
}
