//! The figure of a score: per frame, the true peak of each scored quantity against its limit,
//! the frames the truth marks as exceeded and the frames the flagger flagged.

use std::collections::BTreeMap;
use std::path::Path;

use plotters::prelude::*;

use crate::flagging::score::TruthFrame;
use crate::plot::{PlotError, render_into_png};

/// One panel: a quantity's name, its limit (m/s²) and its truth frames.
pub struct Panel<'a> {
    /// Title (`specific force`).
    pub name: &'a str,
    /// Limit, m/s².
    pub limit_mps2: f64,
    /// Truth frames.
    pub truth: &'a [TruthFrame],
}

/// Draws one panel per quantity into a PNG of `size` pixels; `flags` holds the verdict per
/// frame as the scorer counted it ([`crate::flagging::score::resolve`]).
pub fn render(
    path: &Path,
    panels: &[Panel<'_>],
    flags: &BTreeMap<u32, bool>,
    size: (u32, u32),
) -> Result<(), PlotError> {
    if panels.iter().all(|p| p.truth.is_empty()) {
        return Err(PlotError::Empty);
    }
    render_into_png(path, size, |root| {
        let areas = root.split_evenly((panels.len().max(1), 1));
        for (panel, area) in panels.iter().zip(&areas) {
            draw_panel(area, panel, flags)?;
        }
        Ok(())
    })
}

fn draw_panel(
    area: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
    panel: &Panel<'_>,
    flags: &BTreeMap<u32, bool>,
) -> Result<(), Box<dyn std::error::Error>> {
    let t = panel.truth;
    let (Some(first), Some(last)) = (t.first(), t.last()) else {
        return Ok(());
    };
    let (x0, x1) = (
        f64::from(first.frame),
        f64::from(last.frame).max(f64::from(first.frame) + 1.0),
    );
    let y1 = t
        .iter()
        .map(|f| f.peak_mps2)
        .filter(|v| v.is_finite())
        .fold(panel.limit_mps2, f64::max)
        * 1.1;
    let mut chart = ChartBuilder::on(area)
        .caption(
            format!(
                "{}: true peak per frame, limit, truth (red) and flags (blue)",
                panel.name
            ),
            ("sans-serif", 16),
        )
        .margin(8)
        .x_label_area_size(30)
        .y_label_area_size(56)
        .build_cartesian_2d(x0..x1, 0.0..y1)?;
    chart
        .configure_mesh()
        .x_desc("frame")
        .y_desc("m/s²")
        .label_style(("sans-serif", 12))
        .draw()?;
    chart.draw_series(LineSeries::new(
        t.iter().map(|f| (f64::from(f.frame), f.peak_mps2)),
        &BLACK,
    ))?;
    chart.draw_series(LineSeries::new(
        [(x0, panel.limit_mps2), (x1, panel.limit_mps2)],
        RED.stroke_width(1),
    ))?;
    // Truth just under the top, flags just under it: one tick per frame.
    let (yt, yf) = (y1 * 0.97, y1 * 0.92);
    chart.draw_series(t.iter().filter(|f| f.exceeded).map(|f| {
        Rectangle::new(
            [
                (f64::from(f.frame) - 0.5, yt - y1 * 0.02),
                (f64::from(f.frame) + 0.5, yt),
            ],
            RED.filled(),
        )
    }))?;
    chart.draw_series(flags.iter().filter(|(_, f)| **f).map(|(&k, _)| {
        Rectangle::new(
            [
                (f64::from(k) - 0.5, yf - y1 * 0.02),
                (f64::from(k) + 0.5, yf),
            ],
            BLUE.filled(),
        )
    }))?;
    Ok(())
}
