//! The figure of an ensemble: the members' tracks over the ground and their landing cloud
//! with its 50 % and 95 % ellipses, beside the burst altitudes.

use std::path::Path;

use plotters::prelude::*;

use super::{Ellipse, Member, Prediction};
use crate::plot::{Area, DrawResult, PlotError, render_into_png};

/// Points of an ellipse centred at `c` (km), for drawing.
fn outline(c: (f64, f64), e: &Ellipse) -> Vec<(f64, f64)> {
    // Bearing from north clockwise → direction (east, north) of the major axis.
    let b = e.major_axis_bearing_deg.to_radians();
    let (ax, ay) = (b.sin(), b.cos());
    (0..=96)
        .map(|i| {
            let t = i as f64 / 96.0 * std::f64::consts::TAU;
            let (u, v) = (e.semi_major_m * t.cos(), e.semi_minor_m * t.sin());
            (
                c.0 + (u * ax + v * ay) / 1000.0,
                c.1 + (u * ay - v * ax) / 1000.0,
            )
        })
        .collect()
}

fn padded(lo: f64, hi: f64) -> (f64, f64) {
    let pad = ((hi - lo) * 0.05).max(0.5);
    (lo - pad, hi + pad)
}

fn draw(root: &Area<'_>, members: &[Member], p: &Prediction) -> DrawResult {
    let (left, right) = root.split_horizontally((root.dim_in_pixel().0 as f64 * 0.68) as u32);
    // The extent of the tracks and of the 95 % ellipse, km.
    let ellipse95 = p.landing.as_ref().map_or_else(Vec::new, |l| {
        outline(
            (l.mean_east_m / 1000.0, l.mean_north_m / 1000.0),
            &l.ellipse_95,
        )
    });
    let points = members
        .iter()
        .flat_map(|m| m.track.iter().map(|q| (q[0] / 1000.0, q[1] / 1000.0)))
        .chain(ellipse95.iter().copied());
    let (mut x0, mut x1, mut y0, mut y1) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for (x, y) in points {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    let ((x0, x1), (y0, y1)) = (padded(x0, x1), padded(y0, y1));
    // One km the same length east and north, as on a map: widen the narrower range.
    let (w, h) = left.dim_in_pixel();
    let (w, h) = ((w as f64 - 80.0).max(1.0), (h as f64 - 70.0).max(1.0));
    let scale = ((x1 - x0) / w).max((y1 - y0) / h);
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    let (x0, x1) = (cx - 0.5 * scale * w, cx + 0.5 * scale * w);
    let (y0, y1) = (cy - 0.5 * scale * h, cy + 0.5 * scale * h);
    let mut chart = ChartBuilder::on(&left)
        .caption(
            format!("{} members: tracks and landings", p.runs),
            ("sans-serif", 18),
        )
        .margin(8)
        .x_label_area_size(32)
        .y_label_area_size(56)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    chart
        .configure_mesh()
        .x_desc("east of launch [km]")
        .y_desc("north of launch [km]")
        .label_style(("sans-serif", 13))
        .draw()?;
    for m in members {
        chart.draw_series(LineSeries::new(
            m.track.iter().map(|q| (q[0] / 1000.0, q[1] / 1000.0)),
            RGBColor(150, 170, 210).stroke_width(1),
        ))?;
    }
    chart.draw_series(
        members
            .iter()
            .filter_map(|m| m.landing)
            .map(|(_, l)| Circle::new((l[0] / 1000.0, l[1] / 1000.0), 3, RED.filled())),
    )?;
    chart.draw_series(std::iter::once(Cross::new(
        (0.0, 0.0),
        6,
        BLACK.stroke_width(2),
    )))?;
    if let Some(l) = &p.landing {
        let c = (l.mean_east_m / 1000.0, l.mean_north_m / 1000.0);
        for (e, color) in [(&l.ellipse_50, BLACK), (&l.ellipse_95, MAGENTA)] {
            chart
                .draw_series(LineSeries::new(outline(c, e), color.stroke_width(2)))?
                .label(format!("{:.0} %", e.probability * 100.0))
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 16, y)], color));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 13))
            .draw()?;
    }

    let bursts: Vec<f64> = members
        .iter()
        .filter_map(|m| m.burst.map(|b| b.1 / 1000.0))
        .collect();
    let (b0, b1) = bursts
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &b| {
            (l.min(b), h.max(b))
        });
    let (b0, b1) = if b0.is_finite() {
        padded(b0, b1)
    } else {
        (0.0, 1.0)
    };
    let mut hist = ChartBuilder::on(&right)
        .caption("burst altitude", ("sans-serif", 18))
        .margin(8)
        .x_label_area_size(32)
        .y_label_area_size(40)
        .build_cartesian_2d(b0..b1, 0.0..bursts.len().max(1) as f64)?;
    hist.configure_mesh()
        .x_desc("km above launch")
        .y_desc("members (cumulative)")
        .label_style(("sans-serif", 13))
        .draw()?;
    let mut sorted = bursts.clone();
    sorted.sort_by(f64::total_cmp);
    hist.draw_series(LineSeries::new(
        sorted.iter().enumerate().map(|(i, &b)| (b, (i + 1) as f64)),
        BLUE.stroke_width(2),
    ))?;
    Ok(())
}

/// Draws the ensemble into a PNG at `path`.
pub fn render_png(members: &[Member], p: &Prediction, path: &Path) -> Result<(), PlotError> {
    if members.is_empty() {
        return Err(PlotError::Empty);
    }
    render_into_png(path, (1200, 700), |root| draw(root, members, p))
}
