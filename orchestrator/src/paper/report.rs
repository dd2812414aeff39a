//! The report: Tables 2, 3, 4 and 4b beside the paper's, scenario 3's checks, report.md.

use super::figures::FIGURES;
use super::settings::*;
use super::summary::{Summary, find};
use crate::paper_tables::PaperTables;
use std::fmt::Write as _;

pub(crate) fn signed(v: f64) -> String {
    format!("{v:+.4}")
}

/// Table 3's rows, paper / ours / difference per trial and gain, for the scenario 2 runs
/// named `scenario2_pilc_L<gain><suffix>`.
pub(crate) fn table3_rows(t: &mut String, summary: &Summary, tables: &PaperTables, suffix: &str) {
    let gains = ["0.1", "0.2", "0.8", "0.9"];
    let _ = writeln!(
        t,
        "| trial | {} |",
        gains.map(|g| format!("L = {g}")).join(" | ")
    );
    let _ = writeln!(t, "|---|{}", "---|".repeat(gains.len()));
    for k in 0..TRIALS {
        let mut row = format!("| {} |", k + 1);
        for g in gains {
            let ours = find(summary, &format!("scenario2_pilc_L{g}{suffix}"))
                .trials
                .get(k)
                .map(|x| x.rmse);
            let paper = tables.table3_rmse(g).get(k).copied();
            let cell = match (paper, ours) {
                (Some(p), Some(o)) => format!(" {p:.4} / {o:.4} / {} |", signed(o - p)),
                (None, Some(o)) => format!(" - / {o:.4} |"),
                _ => " |".into(),
            };
            row.push_str(&cell);
        }
        let _ = writeln!(t, "{row}");
    }
}

/// Tables 2, 3 and 4 with the paper's values beside ours (markdown).
pub fn tables_text(summary: &Summary, tables: &PaperTables) -> String {
    let mut t = String::new();
    let pd = find(summary, "scenario1_pd");
    let _ = writeln!(t, "Table 2: PD only, RMSE (NRMSE) per trial\n");
    let _ = writeln!(
        t,
        "| trial | paper RMSE | ours RMSE | difference | paper NRMSE | ours NRMSE |"
    );
    let _ = writeln!(t, "|---|---|---|---|---|---|");
    let paper_rmse = &tables.table2_pd_only.rmse;
    let paper_nrmse = &tables.table2_pd_only.nrmse;
    for (k, trial) in pd.trials.iter().enumerate() {
        let (p, pn) = (paper_rmse.get(k), paper_nrmse.get(k));
        let _ = writeln!(
            t,
            "| {} | {} | {:.4} | {} | {} | {:.4} |",
            trial.trial,
            p.map_or("-".into(), |v| format!("{v:.4}")),
            trial.rmse,
            p.map_or("".into(), |v| signed(trial.rmse - v)),
            pn.map_or("-".into(), |v| format!("{v:.4}")),
            trial.nrmse
        );
    }
    let _ = writeln!(
        t,
        "\nTable 3: PD + P-ILC, RMSE per trial at learning gain L (paper / ours / difference)\n"
    );
    table3_rows(&mut t, summary, tables, "");
    if summary.configuration.feedthrough != Feedthrough::Delayed {
        let _ = writeln!(
            t,
            "\nTable 3 with the delayed feedthrough (`feedthrough = 2`: the stimulation at each point is computed from the \
             previous point's measurement, a real controller's one-sample computation delay; any master ordering), \
             RMSE per trial (paper / ours delayed / difference)\n"
        );
        table3_rows(&mut t, summary, tables, "_delayed");
    }
    let peak = find(summary, "scenario3_peak_L0.1");
    let paper_rule = find(summary, "scenario3_paper_L0.1");
    let unconstrained = find(summary, "scenario2_pilc_L0.1");
    let _ = writeln!(
        t,
        "\nTable 4: P-ILC (L = 0.1) + PD + learning velocity constraint. The paper's velocity and 'PD energy' units are not \
         defined well enough to reproduce; compare shapes. Ours: peak |PD output| before SAT, constraint V applied, peak |velocity| (m/s), \
         for the `peak` rule (and the `paper` rule).\n"
    );
    let _ = writeln!(
        t,
        "Identification (trial 1 = our trial 0, PD alone): paper PD energy 0.4615, velocity 0.4791; ours V_0 = {}, r_max = {} m/s.\n",
        peak.initial_constraint
            .map_or("-".into(), |v| format!("{v:.4}")),
        peak.velocity_limit
            .map_or("-".into(), |v| format!("{v:.5}"))
    );
    let _ = writeln!(
        t,
        "| trial | paper PD with P-ILC | ours PD (peak rule) | paper constraint | ours V (peak) | ours V (paper rule) | paper velocity | ours velocity (peak) | ours velocity (paper rule) | ours velocity (unconstrained) |"
    );
    let _ = writeln!(t, "|---|---|---|---|---|---|---|---|---|---|");
    let paper_rows = &tables.table4_d_ilc_bea.trials;
    for k in 1..TRIALS {
        let p = paper_rows.iter().find(|r| r.trial == k);
        let f = |value: fn(&crate::paper_tables::Table4Row) -> f64| {
            p.map_or("-".into(), |r| format!("{:.4}", value(r)))
        };
        let o = &peak.trials[k];
        let r = &paper_rule.trials[k];
        let u = &unconstrained.trials[k];
        let v = |c: Option<f64>| c.map_or("-".into(), |v| format!("{v:.4}"));
        let _ = writeln!(
            t,
            "| {} | {} | {:.4} | {} | {} | {} | {} | {:.5} | {:.5} | {:.5} |",
            k,
            f(|r| r.pd_energy_with_pilc),
            o.peak_pd_output,
            f(|r| r.applied_constraint),
            v(o.constraint),
            v(r.constraint),
            f(|r| r.resulting_velocity),
            o.peak_velocity,
            r.peak_velocity,
            u.peak_velocity
        );
    }
    if summary
        .scenarios
        .iter()
        .any(|s| s.name == "scenario4_constrained")
    {
        table4b(&mut t, summary);
    }
    t
}

/// Table 4b (ours): the constrained norm-optimal law beside the paper's BEA + SAT and
/// the unconstrained runs, against the velocity limit identified in trial 1 (PD alone).
pub(crate) fn table4b(t: &mut String, summary: &Summary) {
    let limit = find(summary, "scenario1_pd").trials[0].peak_velocity;
    let _ = writeln!(
        t,
        "\nTable 4b (ours, beside the paper): model-based learning on the lifted nominal model against the paper's BEA + SAT (`peak` rule) and the unconstrained runs. \
         Velocity limit r_max = {limit:.5} m/s (trial 1's peak, PD alone, as the constraint learner identifies it).\n"
    );
    let _ = writeln!(
        t,
        "| run | trial 2 RMSE | trial 8 RMSE | trial 16 RMSE | worst peak velocity / r_max | trials above r_max by > 1 % |"
    );
    let _ = writeln!(t, "|---|---|---|---|---|---|");
    for (name, label) in [
        ("scenario2_pilc_L0.1", "P-ILC L = 0.1, unconstrained"),
        ("scenario2_pilc_L0.8", "P-ILC L = 0.8, unconstrained"),
        (
            "scenario3_peak_L0.1",
            "P-ILC L = 0.1 + BEA + SAT (peak rule)",
        ),
        (
            "scenario3_peak_L0.8",
            "P-ILC L = 0.8 + BEA + SAT (peak rule)",
        ),
        (
            "scenario4_norm_optimal",
            "norm-optimal ILC (learningLaw 1), unconstrained",
        ),
        (
            "scenario4_constrained",
            "constrained norm-optimal ILC (learningLaw 3)",
        ),
    ] {
        let Some(s) = summary.scenarios.iter().find(|s| s.name == name) else {
            continue;
        };
        let rmse = |k: usize| s.trials.get(k).map_or(f64::NAN, |x| x.rmse);
        let ratios: Vec<f64> = s.trials.iter().map(|x| x.peak_velocity / limit).collect();
        let worst = ratios.iter().copied().fold(0.0, f64::max);
        let above = ratios.iter().filter(|r| **r > 1.01).count();
        let _ = writeln!(
            t,
            "| {label} | {:.4} | {:.4} | {:.4} | {worst:.4} | {above} |",
            rmse(1),
            rmse(7),
            rmse(s.trials.len() - 1)
        );
    }
}

/// Scenario 3's acceptance figures, measured.
pub fn scenario3_checks(summary: &Summary) -> String {
    let mut t = String::new();
    let pd_rmse = find(summary, "scenario1_pd").trials[0].rmse;
    let free = find(summary, "scenario2_pilc_L0.8");
    let best = free
        .trials
        .iter()
        .map(|x| x.rmse)
        .fold(f64::INFINITY, f64::min);
    let last = free.trials.last().map_or(f64::NAN, |x| x.rmse);
    let _ = writeln!(
        t,
        "- Unconstrained P-ILC at L = 0.8: best RMSE {best:.4} m, trial 16 RMSE {last:.4} m, ratio {:.1} (transient growth).",
        last / best
    );
    for name in [
        "scenario3_peak_L0.1",
        "scenario3_peak_L0.8",
        "scenario3_paper_L0.1",
    ] {
        let s = find(summary, name);
        let limit = s.velocity_limit.unwrap_or(f64::NAN);
        let worst = s
            .trials
            .iter()
            .skip(7)
            .map(|x| x.peak_velocity / limit)
            .fold(0.0, f64::max);
        let _ = writeln!(
            t,
            "- {name}: r_max = {limit:.5} m/s; worst peak velocity over trials 8-16 = {:.2} % of r_max; trial 16 RMSE {:.4} m (PD only {pd_rmse:.4} m).",
            100.0 * worst,
            s.trials.last().map_or(f64::NAN, |x| x.rmse)
        );
    }
    t
}

pub(crate) fn report(
    summary: &Summary,
    tables: &PaperTables,
    tables_text: &str,
    convergence: &str,
    hill: &str,
) -> String {
    let c = &summary.configuration;
    let mut r = String::new();
    let _ = writeln!(
        r,
        "# FES + ILC rehabilitation scheme: the paper's scenarios, reproduced\n"
    );
    let _ = writeln!(
        r,
        "Produced by `fes-ilc paper` with the FMUs FesPlant and FesController.\n"
    );
    let _ = writeln!(r, "## Configuration\n");
    let _ = writeln!(
        r,
        "- communication step h = {} s, {} trials per scenario (a trial is {} s + one reset step)",
        c.step, c.trials, c.trial_duration
    );
    let _ = writeln!(r, "- master ordering: {}", c.ordering);
    let _ = writeln!(
        r,
        "- controller feedthrough: {} (`feedthrough = {}`){}",
        c.feedthrough.name(),
        c.feedthrough.index(),
        match c.feedthrough {
            Feedthrough::Direct =>
                ": stimulation from the position at the same communication point, the paper's loop when the master orders the exchange by the declared dependency",
            Feedthrough::Predicted =>
                ": stimulation fixed at the end of each step from a one-step position prediction by the controller's nominal plant model; the same in any master ordering",
            Feedthrough::Delayed =>
                ": stimulation fixed at the end of each step from the previous point's measurement (a one-sample delay); the same in any master ordering",
        }
    );
    let _ = writeln!(
        r,
        "- lead compensator Kp = {}, Kd = {}, varpi = {} (eq 9 gives 10, 2, 0.05), {}",
        c.kp, c.kd, c.varpi, c.lead_discretisation
    );
    let _ = writeln!(
        r,
        "- Q filter: {}; constraint learning gain psi = {} (the paper gives none)",
        c.q_filter, c.psi
    );
    let _ = writeln!(
        r,
        "- constraint update rule: `peak` (scalar, tightens when the limit is exceeded) unless the scenario says `paper` (eqs 15, 17, 18 as printed)"
    );
    let _ = writeln!(
        r,
        "- RMSE and NRMSE (eqs 23, 24) at {}; NRMSE is RMSE over the reference range (0.2828 m)\n",
        c.rmse_instants
    );
    let _ = writeln!(r, "The paper: {}.\n", tables.reference);
    let _ = writeln!(r, "## Tables\n\n{tables_text}");
    let _ = writeln!(
        r,
        "## The whole muscle: the Hill model of eq 5 behind the linearisation of eq 5.6\n\n{hill}"
    );
    let _ = writeln!(
        r,
        "## Convergence predicted from the controller's model (`fes-ilc convergence`)\n\n{convergence}"
    );
    let _ = writeln!(
        r,
        "The paper's NRMSE for L = 0.1 at trial 5 reads 0.4066, a typo for 0.0406 (0.0115 / 0.2828).\n"
    );
    let _ = writeln!(
        r,
        "## Scenario 3, measured\n\n{}",
        scenario3_checks(summary)
    );
    let _ = writeln!(r, "## Figures\n");
    for (file, caption) in FIGURES {
        let _ = writeln!(r, "### {caption}\n\n![{caption}]({file})\n");
    }
    let _ = writeln!(
        r,
        "## Files\n\n- `summary.json`: every scenario's per-trial metrics\n- one CSV of signals per scenario: {}",
        summary
            .scenarios
            .iter()
            .map(|s| format!("`{}`", s.csv))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let _ = writeln!(
        r,
        "- `{PAPER_SSP}`: scenario 2 at L = 0.1 (feedthrough {}) as an SSP 1.0 system, FMUs and parameter set included, to open in other tools. \
         `fes-ilc run {PAPER_SSP}` gives `scenario2_pilc_L0.1.csv`'s signals; libcosim (`CosimExecution.from_ssp_file`) reads the step from its \
         `osp:FixedStepAlgorithm` annotation; fmpy's `simulate_ssp` must be given `step_size={}`, `stop_time` and the parameter set (see the README). \
         Both are Jacobi masters: with feedthrough 0 they run the loop `fes-ilc run --jacobi` runs, with feedthrough 1 the paper's.",
        c.feedthrough.index(),
        c.step
    );
    r
}
