//! SVG figures with plotters.

use crate::Error;
pub use plotters::chart::SeriesLabelPosition;
use plotters::prelude::*;
pub use plotters::style::RGBColor;
use std::path::Path;

/// One line of a chart.
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    pub color: RGBColor,
    pub dashed: bool,
    /// draw a dot at every n-th point (to show progress along a path)
    pub markers_every: Option<usize>,
}

impl Series {
    pub fn line(label: impl Into<String>, points: Vec<(f64, f64)>, color: RGBColor) -> Series {
        Series {
            label: label.into(),
            points,
            color,
            dashed: false,
            markers_every: None,
        }
    }

    pub fn dashed(label: impl Into<String>, points: Vec<(f64, f64)>, color: RGBColor) -> Series {
        Series {
            dashed: true,
            ..Series::line(label, points, color)
        }
    }
}

pub const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];

fn bounds(series: &[Series]) -> ((f64, f64), (f64, f64)) {
    let mut x = (f64::INFINITY, f64::NEG_INFINITY);
    let mut y = (f64::INFINITY, f64::NEG_INFINITY);
    for s in series {
        for (a, b) in &s.points {
            x = (x.0.min(*a), x.1.max(*a));
            y = (y.0.min(*b), y.1.max(*b));
        }
    }
    let pad = |(lo, hi): (f64, f64)| {
        if !lo.is_finite() {
            return (0.0, 1.0);
        }
        let span = if hi > lo { hi - lo } else { lo.abs().max(1.0) };
        (lo - 0.05 * span, hi + 0.05 * span)
    };
    (pad(x), pad(y))
}

/// Draw a line chart to an SVG file.
pub fn line_chart(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    legend: SeriesLabelPosition,
) -> Result<(), Error> {
    let fail = |e: String| Error::Input(format!("{}: cannot draw the figure: {e}", path.display()));
    let ((x0, x1), (y0, y1)) = bounds(series);
    let root = SVGBackend::new(path, (900, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(e.to_string()))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| fail(e.to_string()))?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(|e| fail(e.to_string()))?;
    for s in series {
        let color = s.color;
        let style = ShapeStyle {
            color: color.to_rgba(),
            filled: false,
            stroke_width: 2,
        };
        let drawn = if s.dashed {
            chart.draw_series(DashedLineSeries::new(s.points.iter().copied(), 6, 4, style))
        } else {
            chart.draw_series(LineSeries::new(s.points.iter().copied(), style))
        };
        drawn
            .map_err(|e| fail(e.to_string()))?
            .label(s.label.clone())
            .legend(move |(x, y)| {
                PathElement::new(
                    vec![(x, y), (x + 20, y)],
                    ShapeStyle {
                        color: color.to_rgba(),
                        filled: false,
                        stroke_width: 2,
                    },
                )
            });
        if let Some(every) = s.markers_every {
            chart
                .draw_series(
                    s.points
                        .iter()
                        .step_by(every.max(1))
                        .map(|p| Circle::new(*p, 3, color.filled())),
                )
                .map_err(|e| fail(e.to_string()))?;
        }
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(legend)
        .draw()
        .map_err(|e| fail(e.to_string()))?;
    root.present().map_err(|e| fail(e.to_string()))?;
    Ok(())
}

/// A colour from a viridis-like ramp for t in [0, 1].
fn ramp(t: f64) -> RGBColor {
    const STOPS: [(f64, (u8, u8, u8)); 5] = [
        (0.0, (68, 1, 84)),
        (0.25, (59, 82, 139)),
        (0.5, (33, 145, 140)),
        (0.75, (94, 201, 98)),
        (1.0, (253, 231, 37)),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        1.0
    };
    for w in STOPS.windows(2) {
        let ((a, ca), (b, cb)) = (w[0], w[1]);
        if t <= b {
            let f = (t - a) / (b - a);
            let mix = |x: u8, y: u8| (x as f64 + f * (y as f64 - x as f64)).round() as u8;
            return RGBColor(mix(ca.0, cb.0), mix(ca.1, cb.1), mix(ca.2, cb.2));
        }
    }
    RGBColor(253, 231, 37)
}

/// A heatmap of `value[i][j]` over the grid `xs` x `ys` (NaN cells grey), with a
/// colour scale from the finite minimum to the finite maximum.
pub fn heatmap(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    xs: &[f64],
    ys: &[f64],
    value: &dyn Fn(usize, usize) -> f64,
) -> Result<(), Error> {
    let fail = |e: String| Error::Input(format!("{}: cannot draw the figure: {e}", path.display()));
    // an axis whose cells' edges are not finite numbers (a sweep up to 1e308: its last
    // edge overflows) cannot be drawn to scale, and plotters never finishes its ticks:
    // such an axis is drawn by index, and says so
    let by_index = |v: &[f64], label: &str| -> (Vec<f64>, String) {
        let step = if v.len() > 1 {
            (v[v.len() - 1] - v[0]).abs() / (v.len() - 1) as f64
        } else {
            1.0
        };
        let drawable = v.iter().all(|x| x.is_finite())
            && step.is_finite()
            && (v[0] - step).is_finite()
            && (v[v.len() - 1] + step).is_finite()
            && v.iter().all(|x| x.abs() < 1e100);
        if drawable {
            (v.to_vec(), label.to_string())
        } else {
            (
                (1..=v.len()).map(|i| i as f64).collect(),
                format!("{label} (by index: its values do not fit a linear axis)"),
            )
        }
    };
    let (xs, x_label) = &by_index(xs, x_label);
    let (ys, y_label) = &by_index(ys, y_label);
    let (xs, ys) = (xs.as_slice(), ys.as_slice());
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for i in 0..xs.len() {
        for j in 0..ys.len() {
            let v = value(i, j);
            // values beyond any scale (a diverged run) are drawn grey, as non-finite ones
            if v.is_finite() && v.abs() < 1e100 {
                lo = lo.min(v);
                hi = hi.max(v);
            }
        }
    }
    if !(lo.is_finite() && hi.is_finite()) {
        (lo, hi) = (0.0, 1.0);
    }
    let half = |v: &[f64], k: usize| {
        if v.len() > 1 {
            (v[v.len() - 1] - v[0]).abs() / (v.len() - 1) as f64 / 2.0
                * if k == 0 { -1.0 } else { 1.0 }
        } else if k == 0 {
            -0.5
        } else {
            0.5
        }
    };
    let (x0, x1) = (xs[0] + half(xs, 0), xs[xs.len() - 1] + half(xs, 1));
    let (y0, y1) = (ys[0] + half(ys, 0), ys[ys.len() - 1] + half(ys, 1));
    let root = SVGBackend::new(path, (900, 640)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(e.to_string()))?;
    let (main, scale) = root.split_horizontally(780);
    let mut chart = ChartBuilder::on(&main)
        .caption(
            format!("{title} (from {lo:.4} to {hi:.4})"),
            ("sans-serif", 20),
        )
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| fail(e.to_string()))?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .disable_mesh()
        .draw()
        .map_err(|e| fail(e.to_string()))?;
    let (dx, dy) = (half(xs, 1), half(ys, 1));
    let span = if hi > lo { hi - lo } else { 1.0 };
    let mut cells = Vec::new();
    for (i, x) in xs.iter().enumerate() {
        for (j, y) in ys.iter().enumerate() {
            let v = value(i, j);
            let color = if v.is_finite() && v.abs() < 1e100 {
                ramp((v - lo) / span)
            } else {
                RGBColor(190, 190, 190)
            };
            cells.push(Rectangle::new(
                [(x - dx, y - dy), (x + dx, y + dy)],
                color.filled(),
            ));
        }
    }
    chart.draw_series(cells).map_err(|e| fail(e.to_string()))?;
    // colour scale
    let mut bar = ChartBuilder::on(&scale)
        .margin_top(40)
        .margin_bottom(50)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..1.0, lo..(if hi > lo { hi } else { lo + 1.0 }))
        .map_err(|e| fail(e.to_string()))?;
    bar.configure_mesh()
        .disable_x_axis()
        .disable_mesh()
        .draw()
        .map_err(|e| fail(e.to_string()))?;
    let steps = 64;
    bar.draw_series((0..steps).map(|k| {
        let a = lo + span * k as f64 / steps as f64;
        let b = lo + span * (k + 1) as f64 / steps as f64;
        Rectangle::new(
            [(0.0, a), (1.0, b)],
            ramp((k as f64 + 0.5) / steps as f64).filled(),
        )
    }))
    .map_err(|e| fail(e.to_string()))?;
    root.present().map_err(|e| fail(e.to_string()))?;
    Ok(())
}

/// A histogram of `values` (finite ones) in `bins` bins.
pub fn histogram(
    path: &Path,
    title: &str,
    x_label: &str,
    values: &[f64],
    bins: usize,
) -> Result<(), Error> {
    let fail = |e: String| Error::Input(format!("{}: cannot draw the figure: {e}", path.display()));
    let finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    let (lo, hi) = finite
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(*v), b.max(*v))
        });
    let (lo, hi) = if finite.is_empty() {
        (0.0, 1.0)
    } else if hi > lo {
        (lo, hi)
    } else {
        (lo - 0.5, hi + 0.5)
    };
    let width = (hi - lo) / bins as f64;
    let mut counts = vec![0usize; bins];
    for v in &finite {
        counts[(((v - lo) / width) as usize).min(bins - 1)] += 1;
    }
    let top = counts.iter().copied().max().unwrap_or(1).max(1) as f64;
    let root = SVGBackend::new(path, (900, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(e.to_string()))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!("{title} ({} values)", finite.len()),
            ("sans-serif", 20),
        )
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d(lo..hi, 0.0..top * 1.05)
        .map_err(|e| fail(e.to_string()))?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc("configurations")
        .draw()
        .map_err(|e| fail(e.to_string()))?;
    chart
        .draw_series(counts.iter().enumerate().map(|(k, c)| {
            let a = lo + k as f64 * width;
            Rectangle::new(
                [(a, 0.0), (a + width, *c as f64)],
                PALETTE[0].mix(0.8).filled(),
            )
        }))
        .map_err(|e| fail(e.to_string()))?;
    root.present().map_err(|e| fail(e.to_string()))?;
    Ok(())
}
