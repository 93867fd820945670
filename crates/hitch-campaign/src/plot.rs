//! SVG figures of a campaign: a histogram of every metric over the completed runs, and for
//! each numeric swept field every metric against it (the runs as dots, the median as a line,
//! the 5–95 % band shaded) and the failure rate against it.

use super::rows::{Columns, Exit};
use super::stats::{Stats, percentile_sorted};
use plotters::prelude::*;
use std::path::{Path, PathBuf};

type Res<T> = Result<T, String>;

fn s<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

/// A file-name-safe form of a metric or path (`controller.kp[0]` → `controller.kp_0_`).
pub fn slug(name: &str) -> String {
    name.chars()
        .map(|c| if c.is_ascii_alphanumeric() || c == '_' || c == '.' || c == '-' { c } else { '_' })
        .collect()
}

/// Pad a range so a constant series still gets an axis.
fn span(lo: f64, hi: f64) -> (f64, f64) {
    if !(lo.is_finite() && hi.is_finite()) {
        return (0.0, 1.0);
    }
    let pad = if hi > lo { 0.05 * (hi - lo) } else { 0.5 * lo.abs().max(1e-9) };
    (lo - pad, hi + pad)
}

/// Histogram of `values` (finite ones) with about √n bins (5 to 40).
pub fn histogram(path: &Path, title: &str, metric: &str, values: &[f64]) -> Res<()> {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    let root = SVGBackend::new(path, (800, 500)).into_drawing_area();
    root.fill(&WHITE).map_err(s)?;
    let (lo, hi) = (v.first().copied().unwrap_or(0.0), v.last().copied().unwrap_or(1.0));
    let bins = ((v.len() as f64).sqrt().round() as usize).clamp(5, 40);
    let (lo, hi) = if hi > lo { (lo, hi) } else { span(lo, hi) };
    let w = (hi - lo) / bins as f64;
    let mut counts = vec![0u32; bins];
    for x in &v {
        counts[(((x - lo) / w) as usize).min(bins - 1)] += 1;
    }
    let top = counts.iter().copied().max().unwrap_or(1).max(1);
    let mut chart = ChartBuilder::on(&root)
        .caption(format!("{title}: {metric} (n = {})", v.len()), ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(lo..hi, 0u32..top + top / 10 + 1)
        .map_err(s)?;
    chart.configure_mesh().x_desc(metric).y_desc("runs").draw().map_err(s)?;
    chart
        .draw_series(counts.iter().enumerate().map(|(k, c)| {
            let x0 = lo + k as f64 * w;
            Rectangle::new([(x0, 0), (x0 + w, *c)], BLUE.mix(0.6).filled())
        }))
        .map_err(s)?;
    if !v.is_empty() {
        let med = percentile_sorted(&v, 50.0);
        chart
            .draw_series(LineSeries::new([(med, 0), (med, top)], RED.stroke_width(2)))
            .map_err(s)?
            .label(format!("median {med:.4}"))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED));
        chart
            .configure_series_labels()
            .border_style(BLACK)
            .background_style(WHITE.mix(0.8))
            .draw()
            .map_err(s)?;
    }
    root.present().map_err(s)
}

/// `metric` against a swept field: runs as dots, per-value median and 5–95 % band.
pub fn versus(path: &Path, title: &str, field: &str, metric: &str, runs: &[(f64, f64)]) -> Res<()> {
    let pts: Vec<(f64, f64)> = runs.iter().copied().filter(|(x, y)| x.is_finite() && y.is_finite()).collect();
    let mut xs: Vec<f64> = pts.iter().map(|p| p.0).collect();
    xs.sort_by(f64::total_cmp);
    xs.dedup();
    let band: Vec<(f64, f64, f64, f64)> = xs
        .iter()
        .map(|x| {
            let mut ys: Vec<f64> = pts.iter().filter(|p| p.0 == *x).map(|p| p.1).collect();
            ys.sort_by(f64::total_cmp);
            (*x, percentile_sorted(&ys, 5.0), percentile_sorted(&ys, 50.0), percentile_sorted(&ys, 95.0))
        })
        .collect();
    let (x0, x1) = span(xs.first().copied().unwrap_or(0.0), xs.last().copied().unwrap_or(1.0));
    let (ylo, yhi) =
        pts.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.1), b.max(p.1)));
    let (y0, y1) = span(ylo, yhi);
    let root = SVGBackend::new(path, (800, 500)).into_drawing_area();
    root.fill(&WHITE).map_err(s)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(format!("{title}: {metric} against {field}"), ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(s)?;
    chart.configure_mesh().x_desc(field).y_desc(metric).draw().map_err(s)?;
    if band.len() > 1 {
        let poly: Vec<(f64, f64)> =
            band.iter().map(|b| (b.0, b.1)).chain(band.iter().rev().map(|b| (b.0, b.3))).collect();
        chart
            .draw_series(std::iter::once(Polygon::new(poly, BLUE.mix(0.15).filled())))
            .map_err(s)?
            .label("5-95 %")
            .legend(|(x, y)| Rectangle::new([(x, y - 4), (x + 20, y + 4)], BLUE.mix(0.15).filled()));
    }
    chart
        .draw_series(pts.iter().map(|p| Circle::new(*p, 2, BLACK.mix(0.4).filled())))
        .map_err(s)?
        .label("runs")
        .legend(|(x, y)| Circle::new((x + 10, y), 2, BLACK.filled()));
    chart
        .draw_series(LineSeries::new(band.iter().map(|b| (b.0, b.2)), BLUE.stroke_width(2)))
        .map_err(s)?
        .label("median")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE));
    chart.configure_series_labels().border_style(BLACK).background_style(WHITE.mix(0.8)).draw().map_err(s)?;
    root.present().map_err(s)
}

/// The failure rate against a swept field.
pub fn failure_versus(path: &Path, title: &str, field: &str, rate: &[(f64, f64)]) -> Res<()> {
    let (x0, x1) = span(
        rate.iter().map(|r| r.0).fold(f64::INFINITY, f64::min),
        rate.iter().map(|r| r.0).fold(f64::NEG_INFINITY, f64::max),
    );
    let root = SVGBackend::new(path, (800, 500)).into_drawing_area();
    root.fill(&WHITE).map_err(s)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(format!("{title}: failure rate against {field}"), ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, 0.0..1.05)
        .map_err(s)?;
    chart.configure_mesh().x_desc(field).y_desc("share of runs not completed").draw().map_err(s)?;
    chart.draw_series(LineSeries::new(rate.iter().copied(), RED.stroke_width(2))).map_err(s)?;
    chart.draw_series(rate.iter().map(|p| Circle::new(*p, 3, RED.filled()))).map_err(s)?;
    root.present().map_err(s)
}

/// Write every figure of a campaign into `dir`: `hist_<metric>.svg`, and per numeric swept
/// field `<metric>_vs_<field>.svg` and `failure_vs_<field>.svg`. `metrics` chooses the
/// metrics drawn. Returns the files written.
pub fn write_all(
    dir: &Path,
    title: &str,
    c: &Columns,
    stats: &Stats,
    swept: &[String],
    metrics: &[String],
) -> Res<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let completed: Vec<bool> = c.exit.iter().map(|e| *e == Some(Exit::Completed)).collect();
    let mut out = Vec::new();
    for m in metrics {
        let Some(col) = c.column(m) else { continue };
        let vals: Vec<f64> = col.iter().zip(&completed).filter(|(_, ok)| **ok).map(|(v, _)| *v).collect();
        let p = dir.join(format!("hist_{}.svg", slug(m)));
        histogram(&p, title, m, &vals)?;
        out.push(p);
    }
    for f in swept {
        let Some(xs) = c.column(f) else { continue };
        if !xs.iter().any(|x| x.is_finite()) {
            continue; // a text field (e.g. a controller type): no axis to plot against
        }
        for m in metrics {
            let Some(col) = c.column(m) else { continue };
            let runs: Vec<(f64, f64)> = xs
                .iter()
                .zip(col)
                .zip(&completed)
                .filter(|(_, ok)| **ok)
                .map(|((x, y), _)| (*x, *y))
                .collect();
            let p = dir.join(format!("{}_vs_{}.svg", slug(m), slug(f)));
            versus(&p, title, f, m, &runs)?;
            out.push(p);
        }
        let mut rate: Vec<(f64, f64)> = stats
            .grid
            .iter()
            .filter_map(|g| {
                g.inputs.get(f).and_then(|v| v.parse::<f64>().ok()).map(|x| (x, g.stats.failure_rate))
            })
            .collect();
        // Several sweeps: average the grid points that share this field's value.
        rate.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut merged: Vec<(f64, f64, usize)> = Vec::new();
        for (x, r) in rate {
            match merged.last_mut() {
                Some(l) if l.0 == x => {
                    l.1 += r;
                    l.2 += 1;
                }
                _ => merged.push((x, r, 1)),
            }
        }
        let rate: Vec<(f64, f64)> = merged.into_iter().map(|(x, r, n)| (x, r / n as f64)).collect();
        let p = dir.join(format!("failure_vs_{}.svg", slug(f)));
        failure_versus(&p, title, f, &rate)?;
        out.push(p);
    }
    Ok(out)
}
