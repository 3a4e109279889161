//! `sondetwin plot`: figures of a recording or a CSV.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;

/// Arguments of `sondetwin plot`.
#[derive(Debug, Args)]
pub struct PlotArgs {
    /// A recording (`.mcap`) or a `simulate --out` CSV (`.csv`).
    pub input: PathBuf,
    /// The PNG to write.
    #[arg(long, value_name = "FILE.png")]
    pub out: PathBuf,
    /// Which figure: the paper's radio panels, whole-flight panels, or chosen by duration.
    #[arg(long, value_enum, default_value_t = crate::plot::Layout::Auto)]
    pub layout: crate::plot::Layout,
    /// Image width and height in pixels.
    #[arg(long, value_name = "WxH", default_value = "1200x900", value_parser = parse_size)]
    pub size: (u32, u32),
    /// Acceleration limit to mark, m/s² (a recording carries its own).
    #[arg(long, value_name = "MPS2")]
    pub accel_limit: Option<f64>,
}

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let err = || format!("size `{s}`: expected WIDTHxHEIGHT in pixels, e.g. 1200x900");
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(err)?;
    let (w, h): (u32, u32) = (w.parse().map_err(|_| err())?, h.parse().map_err(|_| err())?);
    if !(100..=10_000).contains(&w) || !(100..=10_000).contains(&h) {
        return Err(format!("size `{s}`: each side must be 100..=10000 pixels"));
    }
    Ok((w, h))
}

/// Runs `sondetwin plot`.
pub fn run(args: PlotArgs) -> anyhow::Result<ExitCode> {
    use anyhow::Context;
    let ext = args
        .input
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("");
    let series = match ext {
        "csv" => {
            let text = std::fs::read_to_string(&args.input)
                .with_context(|| format!("cannot read {}", args.input.display()))?;
            crate::plot::series_from_csv(&text, args.accel_limit)
                .with_context(|| format!("reading {}", args.input.display()))?
        }
        "mcap" => {
            let rec = crate::record::Recording::open(&args.input)?;
            if !rec.recovery.finished || rec.recovery.damaged() {
                tracing::warn!("{}: {}", args.input.display(), rec.recovery);
            }
            crate::plot::series_from_mcap(&rec, args.accel_limit)
                .with_context(|| format!("reading {}", args.input.display()))?
        }
        other => anyhow::bail!(
            "{}: unknown input type `.{other}`; plot reads a recording (.mcap) or a simulate CSV (.csv)",
            args.input.display()
        ),
    };
    crate::plot::render_png(&series, args.layout, &args.out, args.size)?;
    eprintln!(
        "wrote {} ({}x{} px)",
        args.out.display(),
        args.size.0,
        args.size.1
    );
    Ok(ExitCode::SUCCESS)
}
