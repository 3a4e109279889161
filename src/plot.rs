//! Figures of a flight: the radio's motion in the layout of the paper's Figures 4–5, and
//! whole-flight panels (altitude, ascent rate, track, acceleration with the limit marked).

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

/// Time series of one flight, as read from a CSV or an MCAP recording.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Series {
    /// Simulation time, s.
    pub t_s: Vec<f64>,
    /// Radio position east, north, up from the launch point, m.
    pub radio_pos_m: Vec<[f64; 3]>,
    /// Radio velocity east, north, up, m/s.
    pub radio_vel_mps: Vec<[f64; 3]>,
    /// Magnitude of the radio acceleration that the limit applies to, m/s².
    pub radio_accel_mps2: Vec<f64>,
    /// The acceleration limit, m/s², when known.
    pub accel_limit_mps2: Option<f64>,
    /// Intervals (start, end) in s where the limit was exceeded.
    pub exceedances: Vec<(f64, f64)>,
}

/// Which figure to draw.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Layout {
    /// Paper layout for runs up to 10 minutes, whole-flight panels beyond.
    Auto,
    /// x1, ẋ1 / x2, ẋ2 / x3, ẋ3 of the radio against time (the paper's Figures 4–5).
    Paper,
    /// Altitude, ascent rate, horizontal track, acceleration with the limit.
    Flight,
}

/// Why a figure could not be made.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The input has no rows.
    #[error("nothing to plot: the input holds no samples")]
    Empty,
    /// A CSV input is malformed.
    #[error("CSV line {line}: {reason}")]
    Csv {
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        reason: String,
    },
    /// No font to draw labels with.
    #[error(
        "no TrueType font found (looked in {looked}); install fonts-dejavu-core or set SONDETWIN_FONT=/path/font.ttf"
    )]
    NoFont {
        /// Paths tried.
        looked: String,
    },
    /// Drawing or encoding failed.
    #[error("drawing {path} failed: {reason}")]
    Draw {
        /// Output path.
        path: String,
        /// Cause.
        reason: String,
    },
}

const FONT_PATHS: &[&str] = &[
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
];

pub(crate) fn ensure_font() -> Result<(), PlotError> {
    static REGISTERED: std::sync::OnceLock<Result<(), String>> = std::sync::OnceLock::new();
    let result = REGISTERED.get_or_init(|| {
        let mut candidates: Vec<String> = std::env::var("SONDETWIN_FONT").into_iter().collect();
        candidates.extend(FONT_PATHS.iter().map(|s| s.to_string()));
        for path in &candidates {
            if let Ok(bytes) = std::fs::read(path) {
                // plotters keeps fonts for the life of the process.
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_ok() {
                    return Ok(());
                }
            }
        }
        Err(candidates.join(", "))
    });
    result
        .clone()
        .map_err(|looked| PlotError::NoFont { looked })
}

/// Reads the CSV that `sondetwin simulate --out FILE.csv` writes.
pub fn series_from_csv(text: &str, accel_limit_mps2: Option<f64>) -> Result<Series, PlotError> {
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let (_, header) = lines.next().ok_or(PlotError::Empty)?;
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    let col = |name: &str| {
        names
            .iter()
            .position(|n| *n == name)
            .ok_or_else(|| PlotError::Csv {
                line: 1,
                reason: format!("missing column `{name}`"),
            })
    };
    let idx = [
        col("t_s")?,
        col("radio_x_m")?,
        col("radio_y_m")?,
        col("radio_z_m")?,
        col("radio_vx_mps")?,
        col("radio_vy_mps")?,
        col("radio_vz_mps")?,
        col("radio_ax_mps2")?,
        col("radio_ay_mps2")?,
        col("radio_az_mps2")?,
    ];
    let mut s = Series {
        accel_limit_mps2,
        ..Default::default()
    };
    for (n, line) in lines {
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        let mut v = [0.0; 10];
        for (k, &i) in idx.iter().enumerate() {
            let raw = fields.get(i).ok_or_else(|| PlotError::Csv {
                line: n + 1,
                reason: format!("only {} fields, expected {}", fields.len(), names.len()),
            })?;
            v[k] = raw.parse().map_err(|_| PlotError::Csv {
                line: n + 1,
                reason: format!("`{raw}` in column `{}` is not a number", names[i]),
            })?;
        }
        s.t_s.push(v[0]);
        s.radio_pos_m.push([v[1], v[2], v[3]]);
        s.radio_vel_mps.push([v[4], v[5], v[6]]);
        s.radio_accel_mps2
            .push((v[7] * v[7] + v[8] * v[8] + v[9] * v[9]).sqrt());
    }
    if let Some(limit) = accel_limit_mps2 {
        s.exceedances = exceedance_intervals(&s.t_s, &s.radio_accel_mps2, limit);
    }
    Ok(s)
}

/// Reads the radio's motion from a recording's `state` channel (times from the launch), the
/// acceleration limit from its exceedance events (unless `accel_limit_mps2` is given) and the
/// exceedances from the events, or from the samples when the events are missing.
pub fn series_from_mcap(
    rec: &crate::record::Recording,
    accel_limit_mps2: Option<f64>,
) -> Result<Series, PlotError> {
    use crate::msg::FlightState;
    use crate::node::topics::Topic;
    let summary = crate::record::inspect::inspect(rec);
    let (states, _) = rec.decoded::<FlightState>(Topic::State);
    let launch_ns = summary
        .launch_utc_ns
        .or_else(|| states.first().map(|(t, _)| *t as i64))
        .ok_or(PlotError::Empty)?;
    let mut s = Series {
        accel_limit_mps2: accel_limit_mps2.or(summary.acceleration_limit_mps2),
        ..Default::default()
    };
    for (t, st) in &states {
        let (p, v, a) = (
            &st.radio_pose.position,
            &st.radio_velocity_mps,
            &st.radio_acceleration_mps2,
        );
        s.t_s.push((*t as i64 - launch_ns) as f64 * 1e-9);
        s.radio_pos_m.push([p.x, p.y, p.z]);
        s.radio_vel_mps.push([v.x, v.y, v.z]);
        s.radio_accel_mps2
            .push((a.x * a.x + a.y * a.y + a.z * a.z).sqrt());
    }
    if s.t_s.is_empty() {
        return Err(PlotError::Empty);
    }
    let end = *s.t_s.last().expect("not empty");
    s.exceedances = if summary.exceedances.is_empty() {
        s.accel_limit_mps2
            .map(|l| exceedance_intervals(&s.t_s, &s.radio_accel_mps2, l))
            .unwrap_or_default()
    } else {
        summary
            .exceedances
            .iter()
            .map(|x| (x.start_s, x.end_s.unwrap_or(end)))
            .collect()
    };
    Ok(s)
}

/// Intervals where `values` exceed `limit` (sample resolution).
pub fn exceedance_intervals(t: &[f64], values: &[f64], limit: f64) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    let mut start = None;
    for (&ti, &v) in t.iter().zip(values) {
        match (v > limit, start) {
            (true, None) => start = Some(ti),
            (false, Some(s)) => {
                out.push((s, ti));
                start = None;
            }
            _ => {}
        }
    }
    if let (Some(s), Some(&end)) = (start, t.last()) {
        out.push((s, end));
    }
    out
}

/// Draws `series` into a PNG of `size` pixels.
pub fn render_png(
    series: &Series,
    layout: Layout,
    path: &Path,
    size: (u32, u32),
) -> Result<(), PlotError> {
    if series.t_s.is_empty() {
        return Err(PlotError::Empty);
    }
    let span = series.t_s.last().unwrap() - series.t_s[0];
    let layout = match layout {
        Layout::Auto if span <= 600.0 => Layout::Paper,
        Layout::Auto => Layout::Flight,
        other => other,
    };
    render_into_png(path, size, |root| match layout {
        Layout::Paper => draw_paper(root, series),
        _ => draw_flight(root, series),
    })
}

/// The one way every figure becomes a PNG: a font, a white `size`-pixel canvas at `path`,
/// `draw` on it, and every drawing or encoding error named with the file.
pub(crate) fn render_into_png(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&Area<'_>) -> DrawResult,
) -> Result<(), PlotError> {
    ensure_font()?;
    let draw_err = |e: &dyn std::fmt::Display| PlotError::Draw {
        path: path.display().to_string(),
        reason: e.to_string(),
    };
    let root = BitMapBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(|e| draw_err(&e))?;
    draw(&root).map_err(|e| draw_err(&e))?;
    root.present().map_err(|e| draw_err(&e))?;
    Ok(())
}

pub(crate) type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;
pub(crate) type DrawResult = Result<(), Box<dyn std::error::Error>>;

fn range_of(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    if !lo.is_finite() || !hi.is_finite() {
        return (0.0, 1.0);
    }
    // A flat series still gets a readable axis around its value.
    let pad = if hi - lo < 1e-9 {
        (hi.abs() * 0.1).max(1.0)
    } else {
        (hi - lo) * 0.05
    };
    (lo - pad, hi + pad)
}

fn time_panel(
    area: &Area<'_>,
    title: &str,
    t: &[f64],
    y: &[f64],
    y_label: &str,
    color: RGBColor,
) -> DrawResult {
    let (x0, x1) = (t[0], *t.last().unwrap());
    let (y0, y1) = range_of(y.iter().copied());
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 18))
        .margin(8)
        .x_label_area_size(32)
        .y_label_area_size(56)
        .build_cartesian_2d(x0..x1.max(x0 + 1e-9), y0..y1)?;
    chart
        .configure_mesh()
        .x_desc("t [s]")
        .y_desc(y_label)
        .label_style(("sans-serif", 13))
        .draw()?;
    chart.draw_series(LineSeries::new(
        t.iter().copied().zip(y.iter().copied()),
        &color,
    ))?;
    Ok(())
}

fn draw_paper(root: &Area<'_>, s: &Series) -> DrawResult {
    let panels = root.split_evenly((3, 2));
    let axis = ["x₁ (east)", "x₂ (north)", "x₃ (up)"];
    for k in 0..3 {
        let pos: Vec<f64> = s.radio_pos_m.iter().map(|p| p[k]).collect();
        let vel: Vec<f64> = s.radio_vel_mps.iter().map(|v| v[k]).collect();
        time_panel(
            &panels[2 * k],
            &format!("radio {}", axis[k]),
            &s.t_s,
            &pos,
            "m",
            BLUE,
        )?;
        time_panel(
            &panels[2 * k + 1],
            &format!("radio d/dt {}", axis[k]),
            &s.t_s,
            &vel,
            "m/s",
            RED,
        )?;
    }
    Ok(())
}

fn draw_flight(root: &Area<'_>, s: &Series) -> DrawResult {
    let panels = root.split_evenly((2, 2));
    let alt: Vec<f64> = s.radio_pos_m.iter().map(|p| p[2] / 1000.0).collect();
    time_panel(&panels[0], "altitude", &s.t_s, &alt, "km", BLUE)?;
    let climb: Vec<f64> = s.radio_vel_mps.iter().map(|v| v[2]).collect();
    time_panel(&panels[1], "ascent rate", &s.t_s, &climb, "m/s", RED)?;

    let (x0, x1) = range_of(s.radio_pos_m.iter().map(|p| p[0] / 1000.0));
    let (y0, y1) = range_of(s.radio_pos_m.iter().map(|p| p[1] / 1000.0));
    let mut track = ChartBuilder::on(&panels[2])
        .caption("horizontal track", ("sans-serif", 18))
        .margin(8)
        .x_label_area_size(32)
        .y_label_area_size(56)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    track
        .configure_mesh()
        .x_desc("east [km]")
        .y_desc("north [km]")
        .label_style(("sans-serif", 13))
        .draw()?;
    track.draw_series(LineSeries::new(
        s.radio_pos_m.iter().map(|p| (p[0] / 1000.0, p[1] / 1000.0)),
        &GREEN,
    ))?;

    let t = &s.t_s;
    let (tx0, tx1) = (t[0], *t.last().unwrap());
    let top = s
        .radio_accel_mps2
        .iter()
        .copied()
        .fold(s.accel_limit_mps2.unwrap_or(0.0), f64::max)
        * 1.1;
    let mut acc = ChartBuilder::on(&panels[3])
        .caption("radio acceleration", ("sans-serif", 18))
        .margin(8)
        .x_label_area_size(32)
        .y_label_area_size(56)
        .build_cartesian_2d(tx0..tx1.max(tx0 + 1e-9), 0.0..top.max(1e-6))?;
    acc.configure_mesh()
        .x_desc("t [s]")
        .y_desc("m/s²")
        .label_style(("sans-serif", 13))
        .draw()?;
    for &(a, b) in &s.exceedances {
        acc.draw_series(std::iter::once(Rectangle::new(
            [(a, 0.0), (b.max(a + 0.5), top)],
            RGBColor(255, 200, 200).filled(),
        )))?;
    }
    acc.draw_series(LineSeries::new(
        t.iter().copied().zip(s.radio_accel_mps2.iter().copied()),
        &BLACK,
    ))?;
    if let Some(limit) = s.accel_limit_mps2 {
        acc.draw_series(LineSeries::new(
            [(tx0, limit), (tx1, limit)],
            RED.stroke_width(2),
        ))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn csv() -> String {
        let mut text = String::from(
            "t_s,radio_x_m,radio_y_m,radio_z_m,radio_vx_mps,radio_vy_mps,radio_vz_mps,radio_ax_mps2,radio_ay_mps2,radio_az_mps2\n",
        );
        for i in 0..121 {
            let t = i as f64;
            let a = if (40..50).contains(&i) { 30.0 } else { 1.0 };
            text.push_str(&format!(
                "{t},{},{},{},1,0.5,5,{a},0,0\n",
                t,
                t * 0.5,
                t * 5.0
            ));
        }
        text
    }

    #[test]
    fn csv_reads_and_finds_exceedances() {
        let s = series_from_csv(&csv(), Some(20.0)).unwrap();
        assert_eq!(s.t_s.len(), 121);
        assert_eq!(s.exceedances, vec![(40.0, 50.0)]);
    }

    #[test]
    fn csv_errors_name_the_line_and_column() {
        let bad = csv().replacen("\n3,", "\n3x,", 1);
        let err = series_from_csv(&bad, None).unwrap_err().to_string();
        assert!(err.contains("line 5") && err.contains("t_s"), "{err}");
        let err = series_from_csv("t_s,radio_x_m\n1,2\n", None)
            .unwrap_err()
            .to_string();
        assert!(err.contains("missing column `radio_y_m`"), "{err}");
    }

    #[test]
    fn renders_a_png_of_the_requested_size() {
        if ensure_font().is_err() {
            eprintln!("SKIP: no TrueType font on this machine (install fonts-dejavu-core)");
            return;
        }
        let dir = tempfile::tempdir().unwrap();
        let s = series_from_csv(&csv(), Some(20.0)).unwrap();
        for layout in [Layout::Paper, Layout::Flight] {
            let path = dir.path().join(format!("{layout:?}.png"));
            render_png(&s, layout, &path, (800, 600)).unwrap();
            let bytes = std::fs::read(&path).unwrap();
            assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
            // IHDR width and height, big-endian, right after the chunk header.
            assert_eq!(u32::from_be_bytes(bytes[16..20].try_into().unwrap()), 800);
            assert_eq!(u32::from_be_bytes(bytes[20..24].try_into().unwrap()), 600);
        }
    }
}
