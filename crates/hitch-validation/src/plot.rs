//! SVG figures: position against reference per axis and the tracking error over time (from a
//! run's trace), or any numbers of a case's MCAP log, panel by panel ([`log_figure`]).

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

/// One line of a [`log_figure`]: a number in the JSON messages of a topic of the case's log.
#[derive(Debug, Clone, Copy)]
pub struct Line {
    /// The topic (`"/load"`).
    pub topic: &'static str,
    /// The field, a JSON pointer without its leading `/` (`"x"`, `"p/0"` for `p[0]`).
    pub field: &'static str,
    /// The legend.
    pub label: &'static str,
}

/// One panel of a [`log_figure`]: lines on one y axis.
#[derive(Debug, Clone)]
pub struct Panel {
    /// The y axis' label, with its unit.
    pub y: &'static str,
    /// The lines.
    pub lines: Vec<Line>,
}

impl Panel {
    /// A panel of `lines` `(topic, field, label)`.
    pub fn new(y: &'static str, lines: &[(&'static str, &'static str, &'static str)]) -> Self {
        Self { y, lines: lines.iter().map(|&(topic, field, label)| Line { topic, field, label }).collect() }
    }
}

/// A line's samples, `(t, value)`.
pub type Series = Vec<(f64, f64)>;

/// The series of each line of `panels` from the MCAP log `mcap`: `(t, value)` with `t` the
/// message's `t` field (its log time since the log's epoch when it has none). A line whose topic
/// or field the log lacks is an error naming it (a figure that silently plots nothing says
/// nothing).
pub fn log_series(mcap: &Path, panels: &[Panel]) -> Result<Vec<Vec<Series>>, String> {
    let bytes = std::fs::read(mcap).map_err(|e| format!("{}: {e}", mcap.display()))?;
    let mut out: Vec<Vec<Series>> = panels.iter().map(|p| vec![Vec::new(); p.lines.len()]).collect();
    let stream = mcap::MessageStream::new(&bytes).map_err(|e| format!("{}: {e}", mcap.display()))?;
    for m in stream {
        let m = m.map_err(|e| format!("{}: {e}", mcap.display()))?;
        let wanted = panels.iter().any(|p| p.lines.iter().any(|l| l.topic == m.channel.topic));
        if !wanted || m.channel.message_encoding != "json" {
            continue;
        }
        let v: serde_json::Value = serde_json::from_slice(&m.data).map_err(|e| e.to_string())?;
        let t = v
            .get("t")
            .and_then(serde_json::Value::as_f64)
            .unwrap_or_else(|| m.log_time.saturating_sub(hitch_sim::log::LOG_EPOCH_NS) as f64 * 1e-9);
        for (p, panel) in panels.iter().enumerate() {
            for (i, l) in panel.lines.iter().enumerate() {
                if l.topic == m.channel.topic
                    && let Some(y) = v.pointer(&format!("/{}", l.field)).and_then(serde_json::Value::as_f64)
                {
                    out[p][i].push((t, y));
                }
            }
        }
    }
    for (panel, series) in panels.iter().zip(&out) {
        for (l, s) in panel.lines.iter().zip(series) {
            if s.is_empty() {
                return Err(format!("{}: no `{}` on {} for the figure", mcap.display(), l.field, l.topic));
            }
        }
    }
    Ok(out)
}

/// Write a figure of `panels`, each a few lines read from the case's MCAP log `mcap`
/// ([`log_series`]), to `path`: for cases whose scored output is not the vehicle's position
/// (a load, a contact force, link coordinates).
pub fn log_figure(path: &Path, title: &str, mcap: &Path, panels: &[Panel]) -> Result<(), String> {
    let series = log_series(mcap, panels)?;
    let height = 225 * panels.len().max(1) as u32;
    let root = SVGBackend::new(path, (900, height)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let root = root.titled(title, ("sans-serif", 22)).map_err(|e| e.to_string())?;
    let areas = root.split_evenly((panels.len().max(1), 1));
    let colors = [BLUE, GREEN, RED, MAGENTA, CYAN, BLACK];
    let t_end = series.iter().flatten().flatten().map(|p| p.0).fold(1e-3, f64::max);
    for ((panel, lines), area) in panels.iter().zip(&series).zip(areas.iter()) {
        let ys = lines.iter().flatten().map(|p| p.1).filter(|y| y.is_finite());
        let (lo, hi) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), y| (lo.min(y), hi.max(y)));
        let (lo, hi) =
            if lo.is_finite() && hi > lo { (lo, hi) } else { (lo.min(0.0) - 1.0, hi.max(0.0) + 1.0) };
        let pad = 0.05 * (hi - lo);
        let mut chart = ChartBuilder::on(area)
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..t_end, (lo - pad)..(hi + pad))
            .map_err(|e| e.to_string())?;
        chart.configure_mesh().x_desc("t [s]").y_desc(panel.y).draw().map_err(|e| e.to_string())?;
        for ((l, s), color) in panel.lines.iter().zip(lines).zip(colors.iter().cycle()) {
            let (c, width) = (*color, if l.label.contains("reference") { 2 } else { 1 });
            let pts = s.iter().copied().filter(|p| p.1.is_finite());
            chart
                .draw_series(LineSeries::new(pts, c.stroke_width(width)))
                .map_err(|e| e.to_string())?
                .label(l.label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c));
        }
        chart
            .configure_series_labels()
            .border_style(BLACK)
            .background_style(WHITE.mix(0.8))
            .draw()
            .map_err(|e| e.to_string())?;
    }
    root.present().map_err(|e| e.to_string())?;
    Ok(())
}
