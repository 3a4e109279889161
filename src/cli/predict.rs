//! `sondetwin predict`: where the sonde will burst and land, as a distribution: a seeded Monte
//! Carlo ensemble of whole flights on all cores ([`crate::predict`]).

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, bail};
use clap::Args;
use serde::Serialize;

use crate::config;
use crate::downlink::gps::Geodetic;
use crate::flight::Flight;
use crate::flight::scatter::ScatterParams;
use crate::predict::{self, EnsembleOptions, Prediction};

/// Arguments of `sondetwin predict`.
#[derive(Debug, Args)]
pub struct PredictArgs {
    /// Launch config (ROS 2 parameter-file YAML), e.g. launch-config/default.yaml; not needed
    /// with --from, which predicts from a recording's own config.
    #[arg(required_unless_present = "from")]
    pub config: Option<PathBuf>,
    /// Members of the ensemble.
    #[arg(long, default_value_t = 100)]
    pub runs: usize,
    /// Predict from a recorded run: it is re-flown (its config, seed and wind inputs) to its
    /// end, or to --at, and the ensemble starts from that state (the members keep the
    /// recording's fluctuation models, with which it was flown, each member drawing its own
    /// gusts ahead).
    #[arg(long, value_name = "FILE.mcap")]
    pub from: Option<PathBuf>,
    /// Start the ensemble at this simulated time, s: the config's own flight (or the
    /// recording's) is flown there first and each member continues from its state.
    #[arg(long, value_name = "T")]
    pub at: Option<f64>,
    /// Worker threads (default: every core).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Keep the config's fluctuation models (gusts, vertical air motion, wake) in the members;
    /// about six times slower, and the landing moves little next to the forecast's error.
    #[arg(long)]
    pub fluctuations: bool,
    /// Nominal slab length of members flying without the fluctuation models, s (never
    /// shorter than the config's `flight.solver.dt_s`): their smooth flight lands at the same
    /// point to 0.1 m with 0.1 s or 1 s slabs, in half the time at 1 s.
    #[arg(long, value_name = "S", default_value_t = 1.0)]
    pub slab: f64,
    /// Elements of each line, at most, in members flying without the fluctuation models:
    /// their landing is the same to 0.1 m with 20 or 4, in a fifth of the time.
    #[arg(long, value_name = "N", default_value_t = 4)]
    pub line_elements: usize,
    /// Scatter the burst diameter too (the planners' Weibull, `flight.descent.burst_scatter`).
    /// Off by default: with the shipped latex film (1 MPa) the balloon floats if its burst
    /// diameter exceeds the nominal by about 5 %, and the Weibull's median is 9 % above it.
    #[arg(long)]
    pub burst_scatter: bool,
    /// Print the prediction as one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
    /// Draw the landing cloud, its ellipses and the tracks into this PNG.
    #[arg(long, value_name = "FILE.png")]
    pub plot: Option<PathBuf>,
    /// Override a launch-config key, e.g. --set flight.scatter.wind_offset_sigma_mps=3
    /// (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

/// What `predict --json` prints.
#[derive(Debug, Serialize)]
struct Report<'a> {
    /// Simulated time the ensemble started from, s (0: launch).
    start_time_s: f64,
    /// The config's seed; member i flies seed + 1 + i.
    seed: u64,
    threads: usize,
    fluctuations: bool,
    burst_scatter: bool,
    scatter: ScatterReport,
    wall_time_s: f64,
    prediction: &'a Prediction,
    /// Each member's burst (time, altitude) and landing (time, east and north).
    members: &'a [predict::Member],
}

#[derive(Debug, Serialize)]
struct ScatterReport {
    drag_ratio_sigma: f64,
    fill_ratio_sigma: f64,
    wind_speed_ratio_sigma: f64,
    wind_offset_sigma_mps: f64,
    wind_correlation_m: f64,
}

impl From<ScatterParams> for ScatterReport {
    fn from(s: ScatterParams) -> Self {
        Self {
            drag_ratio_sigma: s.drag_ratio_sigma,
            fill_ratio_sigma: s.fill_ratio_sigma,
            wind_speed_ratio_sigma: s.wind_speed_ratio_sigma,
            wind_offset_sigma_mps: s.wind_offset_sigma_mps,
            wind_correlation_m: s.wind_correlation_m,
        }
    }
}

/// Runs `sondetwin predict`.
pub fn run(args: PredictArgs) -> anyhow::Result<ExitCode> {
    if let Some(t) = args.at {
        if !(t.is_finite() && t >= 0.0) {
            bail!("--at {t}: must be a simulated time in seconds >= 0");
        }
    }
    if args.threads == Some(0) {
        bail!("--threads 0: give at least 1 (default: every core)");
    }
    if !(args.slab.is_finite() && args.slab > 0.0) {
        bail!(
            "--slab {}: must be a slab length in seconds > 0 (default 1)",
            args.slab
        );
    }
    if args.line_elements == 0 {
        bail!("--line-elements 0: a line needs at least 1 element (default 4)");
    }
    let (loaded, replayed) = match (&args.from, &args.config) {
        (Some(rec), _) => {
            let (l, r) = super::simulate::load_recorded(rec, &args.set, false)?;
            (l, Some(r))
        }
        (None, Some(path)) => (config::load(path, &args.set)?, None),
        (None, None) => bail!("name a launch config, or a recording with --from"),
    };
    let c = &loaded.config;
    let scatter = if c.flight.scatter.is_none() {
        ScatterParams::ENSEMBLE
    } else {
        c.flight.scatter
    };
    let opts = EnsembleOptions {
        runs: args.runs,
        threads: args
            .threads
            .unwrap_or_else(|| EnsembleOptions::default().threads),
        scatter,
        burst_scatter: args.burst_scatter || c.flight.descent.burst_scatter,
        fluctuations: args.fluctuations,
        smooth_slab_s: args.slab,
        smooth_line_elements: args.line_elements,
        ..EnsembleOptions::default()
    };
    let started = Instant::now();
    // Where the members start: launch, or the state of the unscattered flight at --at (or at
    // the end of the recording).
    let start_at = match (&args.from, args.at) {
        (_, Some(t)) => Some(t),
        (Some(_), None) => replayed.as_ref().map(|r| r.end_s),
        (None, None) => None,
    };
    let start: Option<Flight> = match start_at {
        None => None,
        Some(t) => {
            let mut nominal = loaded.clone();
            nominal.config.flight = predict::member_params(
                &c.flight,
                &EnsembleOptions {
                    scatter: ScatterParams::default(),
                    burst_scatter: c.flight.descent.burst_scatter,
                    // A recording is re-flown as it was run, to reproduce its state.
                    fluctuations: opts.fluctuations || replayed.is_some(),
                    ..opts.clone()
                },
            );
            let result = super::simulate::simulate(
                &nominal,
                replayed.as_ref(),
                Some(t.max(1e-3)),
                None,
                1.0,
                !args.json,
            )
            .with_context(|| format!("flying the config to --at {t} s"))?;
            let f = result.twin.flight().clone();
            if f.landing().is_some() {
                bail!(
                    "the flight has landed by {:.1} s: nothing left to predict (give an earlier --at)",
                    f.time_s()
                );
            }
            Some(f)
        }
    };
    let bar = super::progress::bar(opts.runs as u64, "members");
    let members = predict::run_ensemble(&c.flight, c.seed, start.as_ref(), &opts, &|done| {
        if let Some(b) = &bar {
            b.set_position(done as u64);
        }
    })?;
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let site = Geodetic {
        lat_deg: c.launch.latitude_deg,
        lon_deg: c.launch.longitude_deg,
        alt_m: c.launch.altitude_m,
    };
    let p = predict::summarize(&members, site);
    let wall = started.elapsed().as_secs_f64();
    if let Some(path) = &args.plot {
        predict::plot::render_png(&members, &p, path)?;
    }
    let start_time_s = start.as_ref().map_or(0.0, Flight::time_s);
    if args.json {
        let report = Report {
            start_time_s,
            seed: c.seed,
            threads: opts.threads,
            fluctuations: opts.fluctuations,
            burst_scatter: opts.burst_scatter,
            scatter: scatter.into(),
            wall_time_s: wall,
            prediction: &p,
            members: &members,
        };
        println!("{}", serde_json::to_string(&report)?);
    } else {
        print_text(&p, &opts, c.seed, start_time_s, wall);
        if let Some(path) = &args.plot {
            println!("plot            {}", path.display());
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn print_text(p: &Prediction, opts: &EnsembleOptions, seed: u64, start_s: f64, wall: f64) {
    let from = if start_s > 0.0 {
        format!("from t = {start_s:.1} s")
    } else {
        "from launch".to_string()
    };
    println!(
        "ensemble        {} members {from} (seeds {}..={}), {} threads, fluctuation models {}",
        p.runs,
        predict::member_seed(seed, 0),
        predict::member_seed(seed, p.runs.saturating_sub(1)),
        opts.threads,
        if opts.fluctuations { "on" } else { "off" }
    );
    let s = &opts.scatter;
    println!(
        "scatter         drag ±{:.0} %, fill ±{:.0} %, wind speed ±{:.0} %, wind error {:.1} m/s per component over {:.0} m{}",
        s.drag_ratio_sigma * 100.0,
        s.fill_ratio_sigma * 100.0,
        s.wind_speed_ratio_sigma * 100.0,
        s.wind_offset_sigma_mps,
        s.wind_correlation_m,
        if opts.burst_scatter {
            ", burst diameter (Weibull)"
        } else {
            ""
        }
    );
    match &p.burst_altitude_m {
        Some(b) => println!(
            "burst altitude  mean {:.0} m, sd {:.0} m ({:.0} to {:.0} m above the launch point)",
            b.mean, b.sd, b.min, b.max
        ),
        None => println!("burst altitude  no member burst while flown"),
    }
    if let Some(t) = &p.landing_time_s {
        println!(
            "landing time    mean {:.0} s, sd {:.0} s ({:.0} to {:.0} s)",
            t.mean, t.sd, t.min, t.max
        );
    }
    println!("landed          {} of {}", p.landed, p.runs);
    if p.landed < p.runs {
        println!(
            "                the others had not landed {:.0} h after launch: floating (a balloon that cannot reach its burst diameter)",
            opts.max_time_s / 3600.0
        );
    }
    if let Some(l) = &p.landing {
        println!(
            "landing         mean {:.5}° {}, {:.5}° {} ({:.1} km east, {:.1} km north of launch)",
            l.mean_lat_deg.abs(),
            if l.mean_lat_deg >= 0.0 { "N" } else { "S" },
            l.mean_lon_deg.abs(),
            if l.mean_lon_deg >= 0.0 { "E" } else { "W" },
            l.mean_east_m / 1000.0,
            l.mean_north_m / 1000.0
        );
        println!(
            "spread          sd {:.2} km east, {:.2} km north, correlation {:+.2}",
            l.sd_east_m / 1000.0,
            l.sd_north_m / 1000.0,
            l.correlation
        );
        for e in [&l.ellipse_50, &l.ellipse_95] {
            println!(
                "ellipse {:>2.0} %    semi-axes {:.2} × {:.2} km, major axis {:.0}° from north; ±{:.4}° latitude, ±{:.4}° longitude",
                e.probability * 100.0,
                e.semi_major_m / 1000.0,
                e.semi_minor_m / 1000.0,
                e.major_axis_bearing_deg,
                e.half_extent_lat_deg,
                e.half_extent_lon_deg
            );
        }
    }
    println!("wall time       {wall:.2} s");
}
