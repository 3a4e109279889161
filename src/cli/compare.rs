//! `sondetwin compare`: a real flight's telemetry log against the twin's decoded frames, per
//! altitude band.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;
use serde::Serialize;

use crate::config;
use crate::fidelity::drift::{distance_at_burst_m, wind_rows_from_ascent, wind_table_csv};
use crate::fidelity::log::read_log;
use crate::fidelity::plot::{Profile, render_compare_png};
use crate::fidelity::stats::{FlightStats, flight_stats};
use crate::fidelity::target::{Check, Fidelity, fidelity};
use crate::fidelity::twin::fly_decoded;
use crate::physics::wind::WindKind;

/// Arguments of `sondetwin compare`.
#[derive(Debug, Args)]
pub struct CompareArgs {
    /// One or more ground-station CSV logs (`.log` or `.log.gz`), then optionally the launch
    /// config to fly (a `.yaml`/`.yml` file; default: launch-config/default.yaml).
    #[arg(required = true, num_args = 1.., value_name = "FLIGHT.log[.gz] [CONFIG]")]
    pub inputs: Vec<PathBuf>,
    /// Print one JSON object on stdout instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Draw both profiles into this PNG.
    #[arg(long, value_name = "FILE.png")]
    pub plot: Option<PathBuf>,
    /// Fly the twin in the wind the (first) log's own ascent drift implies (60 s averages per
    /// altitude), and print how far apart the tracks end at burst.
    #[arg(long)]
    pub wind_from_log: bool,
    /// Override a launch-config key (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

#[derive(Debug, Serialize)]
struct LoggedFlight {
    path: String,
    stats: FlightStats,
}

#[derive(Debug, Serialize)]
struct Report {
    config: String,
    wind_from_log: bool,
    twin: FlightStats,
    twin_frames_sent: u64,
    twin_frames_lost: u64,
    flights: Vec<LoggedFlight>,
    fidelity: Fidelity,
    distance_at_burst_m: Option<f64>,
}

fn is_config(p: &std::path::Path) -> bool {
    matches!(p.extension().and_then(|e| e.to_str()), Some("yaml" | "yml"))
}

/// Runs `sondetwin compare`.
pub fn run(args: CompareArgs) -> anyhow::Result<ExitCode> {
    let (configs, logs): (Vec<PathBuf>, Vec<PathBuf>) =
        args.inputs.iter().cloned().partition(|p| is_config(p));
    anyhow::ensure!(
        configs.len() <= 1,
        "give at most one launch config, got {configs:?}"
    );
    anyhow::ensure!(!logs.is_empty(), "give at least one flight log");
    let config_path = configs
        .into_iter()
        .next()
        .unwrap_or_else(|| PathBuf::from("launch-config/default.yaml"));
    let mut flights = Vec::new();
    let mut samples = Vec::new();
    for path in &logs {
        let s = read_log(path)?;
        flights.push(LoggedFlight {
            path: path.display().to_string(),
            stats: flight_stats(&s),
        });
        samples.push(s);
    }
    let mut loaded = config::load(&config_path, &args.set)?;
    if args.wind_from_log {
        let rows = wind_rows_from_ascent(&samples[0], loaded.config.launch.altitude_m);
        anyhow::ensure!(
            rows.len() >= 2,
            "{}: the ascent is too short for a wind table ({} rows of 60 s)",
            logs[0].display(),
            rows.len()
        );
        loaded.config.flight.wind.kind = WindKind::Table;
        loaded.config.flight.wind_table_csv = Some(wind_table_csv(&rows));
    }
    let mut twin = super::simulate::build_twin(&loaded, super::simulate::now_unix_s())?;
    let bar = std::io::stderr().is_terminal().then(|| {
        indicatif::ProgressBar::new_spinner().with_message("flying the twin (simulated s)")
    });
    let track = fly_decoded(&mut twin, None, false, |t| {
        if let Some(b) = &bar {
            b.set_position(t as u64);
        }
    })?;
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let twin_stats = flight_stats(&track.samples);
    let all: Vec<FlightStats> = flights.iter().map(|f| f.stats.clone()).collect();
    let report = Report {
        config: config_path.display().to_string(),
        wind_from_log: args.wind_from_log,
        fidelity: fidelity(&twin_stats, &all),
        twin: twin_stats,
        twin_frames_sent: track.frames_sent,
        twin_frames_lost: track.frames_lost,
        distance_at_burst_m: if args.wind_from_log {
            distance_at_burst_m(&samples[0], &track.samples)
        } else {
            None
        },
        flights,
    };
    if let Some(path) = &args.plot {
        let colors = [
            plotters::style::RGBColor(31, 119, 180),
            plotters::style::RGBColor(44, 160, 44),
            plotters::style::RGBColor(148, 103, 189),
        ];
        let names: Vec<String> = logs
            .iter()
            .map(|p| {
                let f = p
                    .file_name()
                    .map_or_else(String::new, |f| f.to_string_lossy().into_owned());
                f.split('_').take(2).collect::<Vec<_>>().join("_")
            })
            .collect();
        let mut profiles: Vec<Profile<'_>> = report
            .flights
            .iter()
            .zip(&samples)
            .enumerate()
            .map(|(i, (f, s))| Profile {
                label: &names[i],
                samples: s,
                stats: &f.stats,
                color: colors[i % colors.len()],
            })
            .collect();
        profiles.push(Profile {
            label: "twin",
            samples: &track.samples,
            stats: &report.twin,
            color: plotters::style::RGBColor(214, 39, 40),
        });
        render_compare_png(&profiles, path, (1500, 700))
            .with_context(|| format!("--plot {}", path.display()))?;
        eprintln!("wrote {}", path.display());
    }
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        print_table(&report);
    }
    Ok(ExitCode::SUCCESS)
}

fn fmt(v: Option<f64>, decimals: usize) -> String {
    v.map_or_else(|| "-".to_owned(), |v| format!("{v:.decimals$}"))
}

fn verdict(c: &Check) -> &'static str {
    match c.pass {
        Some(true) => "ok",
        Some(false) => "OUT",
        None => "",
    }
}

fn print_table(r: &Report) {
    println!(
        "twin: {} ({} frames decoded of {})",
        r.config, r.twin.frames, r.twin_frames_sent
    );
    for (i, f) in r.flights.iter().enumerate() {
        println!("flight {}: {} ({} rows)", i + 1, f.path, f.stats.frames);
    }
    let n = r.flights.len();
    let head: String = (1..=n)
        .map(|i| format!(" {:>6}", format!("#{i}")))
        .collect();
    for (title, pick, decimals) in [
        ("mean ascent rate, m/s", 0usize, 2usize),
        (
            "vertical fluctuation std about the 61 s running mean, m/s",
            1,
            2,
        ),
        (
            "east fluctuation std about the 61 s running mean, m/s",
            2,
            2,
        ),
        ("descent rate scaled to sea level, m/s", 3, 1),
    ] {
        println!("\n{title}");
        println!(
            "{:<10}{head} {:>7} {:>7} {:>6}",
            "band km", "median", "twin", "ratio"
        );
        for (b, check) in r.twin.bands.iter().zip(&r.fidelity.bands) {
            let get = |s: &crate::fidelity::stats::BandStats| match pick {
                0 => s.mean_ascent_mps,
                1 => s.vertical_std_mps,
                2 => s.east_std_mps,
                _ => s.descent_sea_level_mps,
            };
            let cols: String = r
                .flights
                .iter()
                .map(|f| {
                    format!(
                        " {:>6}",
                        fmt(get(&f.stats.bands[bands_index(r, b)]), decimals)
                    )
                })
                .collect();
            let c = match pick {
                0 => Some(&check.mean_ascent),
                1 => Some(&check.vertical_std),
                2 => Some(&check.east_std),
                _ => None,
            };
            let (median, ratio, v) = match c {
                Some(c) => (c.median, c.ratio, verdict(c)),
                None => {
                    let real: Vec<f64> = r
                        .flights
                        .iter()
                        .filter_map(|f| get(&f.stats.bands[bands_index(r, b)]))
                        .collect();
                    (crate::fidelity::stats::median(&real), None, "")
                }
            };
            println!(
                "{:<10}{cols} {:>7} {:>7} {:>6} {v}",
                format!("{:.0}-{:.0}", b.lo_m / 1e3, b.hi_m / 1e3),
                fmt(median, decimals),
                fmt(get(b), decimals),
                fmt(ratio, 2),
            );
        }
    }
    let share = &r.fidelity.vertical_share;
    let per: String = r
        .flights
        .iter()
        .map(|f| format!(" {:>6}", fmt(f.stats.vertical_share_2_5_to_10_s, 2)))
        .collect();
    println!(
        "\nshare of vertical power at 2.5-10 s (8-16 km):{per}  median {}  twin {} {}",
        fmt(share.median, 2),
        fmt(share.twin, 2),
        verdict(share)
    );
    let bursts: String = r
        .flights
        .iter()
        .map(|f| format!(" {:.0}", f.stats.burst_altitude_m))
        .collect();
    println!(
        "highest altitude, m:{bursts}  twin {:.0}",
        r.twin.burst_altitude_m
    );
    if r.wind_from_log {
        println!(
            "horizontal distance between the tracks at burst (from the log's first altitude): {} m",
            fmt(r.distance_at_burst_m, 0)
        );
    }
}

fn bands_index(r: &Report, b: &crate::fidelity::stats::BandStats) -> usize {
    r.twin
        .bands
        .iter()
        .position(|x| x.lo_m == b.lo_m)
        .expect("a band of the twin")
}
