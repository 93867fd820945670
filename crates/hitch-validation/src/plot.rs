//! SVG figures: position against reference per axis, and the tracking error over time.

use hitch_sim::RunResult;
use plotters::prelude::*;
use std::path::Path;

/// Write a 4-panel figure (x, y, z against reference; error norm) to `path`.
pub fn tracking_figure(path: &Path, title: &str, run: &RunResult) -> Result<(), String> {
    let root = SVGBackend::new(path, (900, 900)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let root = root.titled(title, ("sans-serif", 22)).map_err(|e| e.to_string())?;
    let panels = root.split_evenly((4, 1));
    let tr = &run.trace;
    let t_end = tr.last().map(|r| r.t).unwrap_or(1.0).max(1e-3);
    for (axis, area) in panels.iter().take(3).enumerate() {
        let name = ["x", "y", "z"][axis];
        let vals: Vec<(f64, f64, f64)> = tr.iter().map(|r| (r.t, r.x.p_w[axis], r.p_ref[axis])).collect();
        let (lo, hi) = vals.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v.1).min(v.2), hi.max(v.1).max(v.2))
        });
        let (lo, hi) =
            if lo.is_finite() && hi > lo { (lo, hi) } else { (lo.min(0.0) - 1.0, hi.max(0.0) + 1.0) };
        let pad = 0.05 * (hi - lo).max(1e-3);
        let mut chart = ChartBuilder::on(area)
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..t_end, (lo - pad)..(hi + pad))
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc("t [s]")
            .y_desc(format!("{name} [m]"))
            .draw()
            .map_err(|e| e.to_string())?;
        chart
            .draw_series(LineSeries::new(vals.iter().map(|v| (v.0, v.2)), GREEN.stroke_width(2)))
            .map_err(|e| e.to_string())?
            .label(format!("{name} reference"))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], GREEN));
        chart
            .draw_series(LineSeries::new(vals.iter().map(|v| (v.0, v.1)), BLUE))
            .map_err(|e| e.to_string())?
            .label(format!("{name} flown"))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE));
        chart
            .configure_series_labels()
            .border_style(BLACK)
            .background_style(WHITE.mix(0.8))
            .draw()
            .map_err(|e| e.to_string())?;
    }
    let err: Vec<(f64, f64)> = tr.iter().map(|r| (r.t, (r.x.p_w - r.p_ref).norm() * 100.0)).collect();
    let emax = err.iter().map(|e| e.1).fold(0.0, f64::max).max(1e-3);
    let mut chart = ChartBuilder::on(&panels[3])
        .margin(8)
        .x_label_area_size(30)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..t_end, 0.0..emax * 1.05)
        .map_err(|e| e.to_string())?;
    chart.configure_mesh().x_desc("t [s]").y_desc("|p - p_ref| [cm]").draw().map_err(|e| e.to_string())?;
    chart.draw_series(LineSeries::new(err, RED)).map_err(|e| e.to_string())?;
    root.present().map_err(|e| e.to_string())?;
    Ok(())
}
