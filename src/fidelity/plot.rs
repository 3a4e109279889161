//! The comparison figure: vertical and east velocity against altitude for a real flight and
//! the twin, and the fluctuation std per band.

use std::path::Path;

use plotters::prelude::*;

use super::Sample;
use super::stats::FlightStats;
use crate::plot::{DrawResult, PlotError, render_into_png};

/// One flight to draw.
pub struct Profile<'a> {
    /// Legend label.
    pub label: &'a str,
    /// Rows.
    pub samples: &'a [Sample],
    /// Its statistics.
    pub stats: &'a FlightStats,
    /// Line colour.
    pub color: RGBColor,
}

/// Draws the profiles into a PNG of `size` pixels.
pub fn render_compare_png(
    profiles: &[Profile<'_>],
    path: &Path,
    size: (u32, u32),
) -> Result<(), PlotError> {
    if profiles.iter().all(|p| p.samples.is_empty()) {
        return Err(PlotError::Empty);
    }
    render_into_png(path, size, |root| draw(root, profiles))
}

fn draw(
    root: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
    profiles: &[Profile<'_>],
) -> DrawResult {
    let panels = root.split_evenly((1, 3));
    let z_max = profiles
        .iter()
        .flat_map(|p| p.samples.iter().map(|s| s.alt_m))
        .fold(1000.0, f64::max)
        / 1000.0;
    let velocity_panel = |area: &DrawingArea<_, _>,
                          title: &str,
                          x_desc: &str,
                          range: std::ops::Range<f64>,
                          pick: fn(&Sample) -> f64|
     -> DrawResult {
        let mut chart = ChartBuilder::on(area)
            .caption(title, ("sans-serif", 18))
            .margin(8)
            .x_label_area_size(32)
            .y_label_area_size(48)
            .build_cartesian_2d(range, 0.0..z_max)?;
        chart
            .configure_mesh()
            .x_desc(x_desc)
            .y_desc("altitude [km]")
            .label_style(("sans-serif", 13))
            .draw()?;
        for p in profiles {
            let color = p.color;
            chart
                .draw_series(LineSeries::new(
                    p.samples.iter().map(|s| (pick(s), s.alt_m / 1000.0)),
                    &color,
                ))?
                .label(p.label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], color));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 13))
            .draw()?;
        Ok(())
    };
    velocity_panel(
        &panels[0],
        "vertical velocity",
        "vel_v [m/s]",
        -30.0..15.0,
        |s| s.vel_v_mps,
    )?;
    velocity_panel(
        &panels[1],
        "east velocity",
        "vel_e [m/s]",
        -40.0..60.0,
        |s| s.vel_e_mps,
    )?;
    let mut chart = ChartBuilder::on(&panels[2])
        .caption("fluctuation std per band", ("sans-serif", 18))
        .margin(8)
        .x_label_area_size(32)
        .y_label_area_size(48)
        .build_cartesian_2d(0.0..3.0, 0.0..z_max)?;
    chart
        .configure_mesh()
        .x_desc("std about 61 s mean [m/s] (solid vertical, dashed east)")
        .y_desc("altitude [km]")
        .label_style(("sans-serif", 13))
        .draw()?;
    for p in profiles {
        let color = p.color;
        let steps = |pick: fn(&super::stats::BandStats) -> Option<f64>| {
            p.stats
                .bands
                .iter()
                .filter_map(move |b| pick(b).map(|v| [(v, b.lo_m / 1e3), (v, b.hi_m / 1e3)]))
                .flatten()
                .collect::<Vec<_>>()
        };
        chart.draw_series(LineSeries::new(steps(|b| b.vertical_std_mps), &color))?;
        let east = steps(|b| b.east_std_mps);
        chart.draw_series(DashedLineSeries::new(east, 6, 4, color.into()))?;
    }
    Ok(())
}
