//! Heatmaps or histograms of a finished sweep, and its text summary.

use super::spec::{Design, Sweep};
use super::store::read_rows;
use cosim::Error;
use std::path::Path;

/// Configurations whose last trial is within 10 % of their best (no transient growth
/// at the end) and within 2 % of the velocity limit.
pub fn converged(growth_ratio: f64, final_velocity_ratio: f64) -> bool {
    growth_ratio <= 1.1 && final_velocity_ratio <= 1.02
}

/// Heatmaps (two-parameter grids) or histograms (Monte-Carlo), and a text summary.
/// `shown` is the name of the CSV as the summary gives it (where it ends up).
pub fn figures(sweep: &Sweep, csv: &Path, out: &Path, shown: &Path) -> Result<String, Error> {
    let (header, rows) = read_rows(csv)?;
    let col = |name: &str| header.iter().position(|h| h == name);
    let field = |row: &Vec<String>, name: &str| {
        col(name)
            .and_then(|i| row.get(i))
            .and_then(|v| v.parse::<f64>().ok())
            .unwrap_or(f64::NAN)
    };
    let ok: Vec<&Vec<String>> = rows
        .iter()
        .filter(|r| col("status").and_then(|i| r.get(i)).map(String::as_str) == Some("ok"))
        .collect();
    let converging = ok
        .iter()
        .filter(|r| converged(field(r, "growth_ratio"), field(r, "final_velocity_ratio")))
        .count();
    let mut summary = format!(
        "{} configurations in {}: {} ran, {} failed; {} ({:.1} % of those that ran) converge within the velocity limit \
         (last trial's RMSE within 10 % of the best trial's, its peak velocity within 2 % of the limit)\n",
        rows.len(),
        shown.display(),
        ok.len(),
        rows.len() - ok.len(),
        converging,
        if ok.is_empty() {
            0.0
        } else {
            100.0 * converging as f64 / ok.len() as f64
        }
    );
    match &sweep.design {
        Design::Grid { axes } if axes.len() == 2 => {
            let (xs, ys) = (&axes[0], &axes[1]);
            let mut last = vec![vec![f64::NAN; ys.len()]; xs.len()];
            let mut velocity = vec![vec![f64::NAN; ys.len()]; xs.len()];
            for r in &rows {
                let Some(index) = r.first().and_then(|i| i.parse::<usize>().ok()) else {
                    continue;
                };
                let (i, j) = (index / ys.len(), index % ys.len());
                if i < xs.len() {
                    last[i][j] = field(r, "rmse_last");
                    velocity[i][j] = field(r, "peak_velocity_ratio");
                }
            }
            let (xl, yl) = (&sweep.varied[0].label, &sweep.varied[1].label);
            crate::plots::heatmap(
                &out.join("heatmap_final_rmse.svg"),
                "final RMSE (m)",
                xl,
                yl,
                xs,
                ys,
                &|i, j| last[i][j],
            )?;
            crate::plots::heatmap(
                &out.join("heatmap_peak_velocity_ratio.svg"),
                "peak velocity / limit",
                xl,
                yl,
                xs,
                ys,
                &|i, j| velocity[i][j],
            )?;
            summary.push_str("figures: heatmap_final_rmse.svg, heatmap_peak_velocity_ratio.svg\n");
        }
        Design::MonteCarlo { .. } => {
            let last: Vec<f64> = ok.iter().map(|r| field(r, "rmse_last")).collect();
            let velocity: Vec<f64> = ok.iter().map(|r| field(r, "peak_velocity_ratio")).collect();
            crate::plots::histogram(
                &out.join("histogram_final_rmse.svg"),
                "final RMSE",
                "trial-16 RMSE (m)",
                &last,
                30,
            )?;
            crate::plots::histogram(
                &out.join("histogram_peak_velocity_ratio.svg"),
                "peak velocity / limit",
                "peak velocity / limit",
                &velocity,
                30,
            )?;
            summary
                .push_str("figures: histogram_final_rmse.svg, histogram_peak_velocity_ratio.svg\n");
        }
        _ => {}
    }
    std::fs::write(out.join("summary.txt"), &summary).map_err(|e| Error::Input(e.to_string()))?;
    Ok(summary)
}
