//! `sondetwin simulate`: fly a launch config offline as fast as possible.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, bail};
use clap::Args;
use serde::Serialize;

use crate::config::{self, Loaded};
use crate::node::topics::{MessageSink, Topic};
use crate::record::{RecordHandle, Recorder, RecorderOptions};
use crate::twin::summary::{FlightSummary, SummaryCollector};
use crate::twin::{Output, StateSample, Twin};

/// Arguments of `sondetwin simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// Launch config (ROS 2 parameter-file YAML), e.g. launch-config/default.yaml; not needed
    /// with --wind-from, which re-flies the recording's own config.
    #[arg(required_unless_present = "wind_from")]
    pub config: Option<PathBuf>,
    /// Re-fly a recorded run: its config as run, seed, launch time and accepted wind inputs,
    /// applied at the simulation times they were applied then (reproduces its state bit for bit).
    #[arg(long, value_name = "FILE.mcap")]
    pub wind_from: Option<PathBuf>,
    /// Re-fly a --wind-from recording even if damaged parts of it were skipped (the wind
    /// inputs in those parts are missing, so the flight will differ).
    #[arg(long, requires = "wind_from")]
    pub accept_damaged: bool,
    /// Stop after this many seconds of simulated time (default: fly to the landing and the
    /// transmission after it).
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// Write a time series: `.csv` (one row per output interval) or `.mcap` (a recording).
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// CSV output interval in seconds of simulated time (a multiple of the state period).
    #[arg(long, value_name = "S", default_value_t = 1.0)]
    pub interval: f64,
    /// Print the summary as one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
    /// Override a launch-config key, e.g. --set flight.solver.dt_s=0.05 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

/// The summary `simulate` prints.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// `landed` (landing and the transmission after it) or `duration`.
    pub outcome: &'static str,
    /// Simulated time, s.
    pub sim_time_s: f64,
    /// Wall time, s.
    pub wall_time_s: f64,
    /// Simulated seconds per wall second.
    pub real_time_factor: f64,
    /// Accepted slabs.
    pub steps: u64,
    /// Newton iterations.
    pub newton_iterations: u64,
    /// Slab Jacobians built.
    pub jacobian_evaluations: u64,
    /// Rejected slab attempts.
    pub rejected_slabs: u64,
    /// Radio altitude gained over simulated time up to the burst (or the end), m/s.
    pub mean_ascent_rate_mps: f64,
    /// Burst time, s (none without burst).
    pub burst_time_s: Option<f64>,
    /// Ball altitude at burst above the launch point, m.
    pub burst_altitude_m: Option<f64>,
    /// Peak of the flagged radio acceleration (see `peak_radio_accel_quantity`), m/s².
    pub peak_radio_accel_mps2: f64,
    /// Which acceleration: `specific_force` or `kinematic`.
    pub peak_radio_accel_quantity: String,
    /// When the peak was sampled, s.
    pub peak_radio_accel_time_s: f64,
    /// Launch, burst, parachute, landing, the fall and the descent bands.
    pub flight: FlightSummary,
    /// Frames the sonde sent.
    pub frames: u64,
    /// Seconds above the acceleration limit (sum of exceedances).
    pub accel_limit_exceeded_s: f64,
}

/// What a twin run produced, for callers that want the numbers.
pub struct RunResult {
    /// The summary.
    pub summary: Summary,
    /// The twin at the end.
    pub twin: Twin,
}

/// Builds the twin of a loaded launch config, with launch time `now` resolved by `now_unix_s`.
pub fn build_twin(loaded: &Loaded, now_unix_s: f64) -> anyhow::Result<Twin> {
    let c = &loaded.config;
    let launch_s = c.launch.launch_time_unix_s(now_unix_s)?;
    let setup = crate::twin::TwinSetup {
        flight: c.flight.clone(),
        downlink: c.downlink.clone(),
        accel_flag: c.accel_flag,
        rates: c.outputs,
        site: crate::downlink::gps::Geodetic {
            lat_deg: c.launch.latitude_deg,
            lon_deg: c.launch.longitude_deg,
            alt_m: c.launch.altitude_m,
        },
        launch_utc_ns: (launch_s * 1e9).round() as i64,
        seed: c.seed,
        link: c.link.clone(),
    };
    Ok(Twin::new(setup)?)
}

/// Wall clock now, s since the Unix epoch (the application edge; the core never reads it).
pub fn now_unix_s() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

struct CsvSink {
    out: std::io::BufWriter<std::fs::File>,
    path: PathBuf,
    every: u64,
    count: u64,
}

const CSV_HEADER: &str = "t_s,ball_x_m,ball_y_m,ball_z_m,ball_vx_mps,ball_vy_mps,ball_vz_mps,radio_x_m,radio_y_m,radio_z_m,radio_vx_mps,radio_vy_mps,radio_vz_mps,radio_ax_mps2,radio_ay_mps2,radio_az_mps2,radio_fx_mps2,radio_fy_mps2,radio_fz_mps2,string_length_m,tension_top_n,tension_bottom_n,air_density_kgpm3,balloon_diameter_m";

impl CsvSink {
    /// A write error that names the file (a full disk says which file it filled).
    fn named(&self, e: std::io::Error) -> std::io::Error {
        std::io::Error::new(e.kind(), format!("writing {}: {e}", self.path.display()))
    }

    fn row(&mut self, s: &StateSample) -> std::io::Result<()> {
        self.write_row(s).map_err(|e| self.named(e))
    }

    fn write_row(&mut self, s: &StateSample) -> std::io::Result<()> {
        self.count += 1;
        if (self.count - 1) % self.every != 0 {
            return Ok(());
        }
        let (b, r) = (&s.ball, &s.radio);
        let f = s.radio_specific_force_mps2;
        let top = s.string_tensions_n.first().copied().unwrap_or(0.0);
        let bottom = s.string_tensions_n.last().copied().unwrap_or(0.0);
        let v = [
            s.t_s,
            b.position_m[0],
            b.position_m[1],
            b.position_m[2],
            b.velocity_mps[0],
            b.velocity_mps[1],
            b.velocity_mps[2],
            r.position_m[0],
            r.position_m[1],
            r.position_m[2],
            r.velocity_mps[0],
            r.velocity_mps[1],
            r.velocity_mps[2],
            r.acceleration_mps2[0],
            r.acceleration_mps2[1],
            r.acceleration_mps2[2],
            f[0],
            f[1],
            f[2],
            s.string_length_m,
            top,
            bottom,
            s.air_density_kgpm3,
            s.balloon_diameter_m,
        ];
        let line: Vec<String> = v.iter().map(|x| format!("{x}")).collect();
        writeln!(self.out, "{}", line.join(","))
    }
}

struct McapSink {
    handle: RecordHandle,
}

impl MessageSink for McapSink {
    fn put<M: crate::msg::RosMessage>(&mut self, topic: Topic, stamp_ns: i64, message: &M) {
        let ns = stamp_ns.max(0) as u64;
        self.handle.message(topic.index(), ns, ns, message.to_cdr());
    }
}

/// The recording channels of a run under `namespace`.
pub fn channel_specs(namespace: &str) -> Vec<crate::record::ChannelSpec> {
    Topic::ALL
        .iter()
        .map(|t| {
            let name = if t.name().starts_with('/') {
                t.name().to_owned()
            } else {
                format!("{}/{}", namespace.trim_end_matches('/'), t.name())
            };
            t.channel_spec(&name)
        })
        .collect()
}

/// The `sondetwin` metadata record of a recording.
pub fn run_metadata(loaded: &Loaded, twin: &Twin) -> std::collections::BTreeMap<String, String> {
    let launch_ns = twin.setup().launch_utc_ns;
    let launch = chrono::DateTime::from_timestamp_nanos(launch_ns)
        .to_rfc3339_opts(chrono::SecondsFormat::Millis, true);
    std::collections::BTreeMap::from([
        ("config_yaml".to_owned(), loaded.as_run_yaml()),
        ("seed".to_owned(), twin.setup().seed.to_string()),
        ("version".to_owned(), env!("CARGO_PKG_VERSION").to_owned()),
        ("launch_time_utc".to_owned(), launch),
        ("launch_utc_ns".to_owned(), launch_ns.to_string()),
    ])
}

/// Flies `loaded` flat out for `duration_s` (or to its end after landing), feeding every
/// output to `each`.
pub fn fly(
    twin: &mut Twin,
    duration_s: Option<f64>,
    progress: bool,
    winds: &mut std::iter::Peekable<std::vec::IntoIter<(f64, crate::msg::WindField)>>,
    mut each: impl FnMut(&Output) -> anyhow::Result<()>,
) -> anyhow::Result<&'static str> {
    let horizon = duration_s.unwrap_or(f64::INFINITY);
    let bar = if progress {
        super::progress::bar(duration_s.map_or(6000, |d| d.ceil() as u64), "s simulated")
    } else {
        None
    };
    let mut out = Vec::new();
    let chunk = 10.0_f64;
    let mut t = 0.0_f64;
    let outcome = loop {
        t = (t + chunk).min(horizon);
        out.clear();
        // Recorded wind inputs: fly to the slab end where each was applied, apply it there.
        // (Its time went through UTC nanoseconds; slabs are far longer than the 1 µs slack.)
        while let Some((tw, _)) = winds.peek() {
            if *tw > t {
                break;
            }
            let (tw, field) = winds.next().expect("peeked");
            twin.advance_to(tw - 1e-6, &mut out)?;
            twin.apply_wind(&field)
                .map_err(|e| anyhow::anyhow!("recorded wind field at t = {tw} s: {e}"))?;
        }
        twin.advance_to(t, &mut out)?;
        for o in &out {
            each(o)?;
        }
        if let Some(bar) = &bar {
            let snap = twin.flight().snapshot();
            bar.set_position(twin.time_s() as u64);
            bar.set_message(format!("altitude {:.0} m", snap.radio.position_m[2]));
        }
        if twin.ended().is_some() {
            break "landed";
        }
        if t >= horizon {
            out.clear();
            twin.finish_flags(&mut out);
            for o in &out {
                each(o)?;
            }
            break "duration";
        }
    };
    if let Some(bar) = bar {
        bar.finish_and_clear();
    }
    Ok(outcome)
}

/// Runs a whole offline simulation and returns its summary.
pub fn simulate(
    loaded: &Loaded,
    replayed: Option<&Replayed>,
    duration_s: Option<f64>,
    out: Option<&Path>,
    interval_s: f64,
    progress: bool,
) -> anyhow::Result<RunResult> {
    let now = replayed.map_or_else(now_unix_s, |r| r.launch_utc_ns as f64 * 1e-9);
    let mut twin = build_twin(loaded, now)?;
    if let Some(r) = replayed {
        // The recorded launch time exactly (the float round trip above may differ by 1 ns).
        twin.set_launch_utc_ns(r.launch_utc_ns);
    }
    let mut winds = replayed
        .map(|r| r.winds.clone())
        .unwrap_or_default()
        .into_iter()
        .peekable();
    let state_period = 1.0 / loaded.config.outputs.state_rate_hz;
    let every = (interval_s / state_period).round();
    if !(every >= 1.0 && (every * state_period - interval_s).abs() < 1e-9) {
        bail!(
            "--interval {interval_s}: must be a positive multiple of the state period {state_period} s (1 / outputs.state_rate_hz)"
        );
    }
    let kind = out.map(|p| {
        p.extension()
            .and_then(|e| e.to_str())
            .unwrap_or("")
            .to_ascii_lowercase()
    });
    let mut csv = None;
    let mut recorder = None;
    match (out, kind.as_deref()) {
        (None, _) => {}
        (Some(p), Some("csv")) => {
            let f = std::fs::File::create(p)
                .with_context(|| format!("cannot create {}", p.display()))?;
            let mut sink = CsvSink {
                out: std::io::BufWriter::new(f),
                path: p.to_owned(),
                every: every as u64,
                count: 0,
            };
            writeln!(sink.out, "{CSV_HEADER}").map_err(|e| sink.named(e))?;
            csv = Some(sink);
        }
        (Some(p), Some("mcap")) => {
            let rec = Recorder::start(
                p,
                &channel_specs(&loaded.config.node.namespace),
                RecorderOptions::default(),
            )?;
            rec.handle()
                .metadata("sondetwin", run_metadata(loaded, &twin));
            recorder = Some(rec);
        }
        (Some(p), _) => bail!("--out {}: write a .csv or a .mcap file", p.display()),
    }
    let mut mcap = recorder.as_ref().map(|r| McapSink { handle: r.handle() });
    let launch_ns = twin.setup().launch_utc_ns;
    let (mut frames, mut exceeded_s) = (0u64, 0.0);
    let started = Instant::now();
    let mut collector = SummaryCollector::new(loaded.config.flight.atmosphere);
    let outcome = fly(&mut twin, duration_s, progress, &mut winds, |o| {
        collector.push(o);
        match o {
            Output::State(s) => {
                if let Some(c) = csv.as_mut() {
                    c.row(s)?;
                }
            }
            Output::Frame(_) => frames += 1,
            Output::Event {
                t_s,
                event: crate::twin::Event::AccelLimitCleared { start_s, .. },
            } => exceeded_s += t_s - start_s,
            Output::Event { .. } => {}
        }
        if let Some(m) = mcap.as_mut() {
            crate::node::topics::emit(o, launch_ns, m);
        }
        Ok(())
    })?;
    let wall = started.elapsed().as_secs_f64();
    if let Some(mut c) = csv {
        c.out.flush().map_err(|e| c.named(e))?;
    }
    drop(mcap);
    if let Some(r) = recorder {
        let s = r.finish();
        if let Some(e) = s.error {
            bail!("{e}");
        }
    }
    let stats = twin.flight().stats();
    // The last slab may end past the horizon; outputs stop at it, and so does the count.
    let sim = match (outcome, duration_s) {
        ("duration", Some(d)) => d.min(twin.time_s()),
        _ => twin.time_s(),
    };
    let flight = collector.summary();
    let (burst_time_s, burst_altitude_m) = match flight.burst {
        Some(b) => (Some(b.t_s), Some(b.altitude_m)),
        None => (None, None),
    };
    let (climb_m, climb_s) = match flight.burst {
        Some(b) => (b.altitude_m, b.t_s),
        None => (twin.flight().snapshot().radio.position_m[2], sim),
    };
    let climb_m = climb_m - loaded.config.flight.initial.radio_height_m;
    let quantity = format!("{:?}", loaded.config.accel_flag.quantity);
    let summary = Summary {
        outcome,
        sim_time_s: sim,
        wall_time_s: wall,
        real_time_factor: if wall > 0.0 {
            sim / wall
        } else {
            f64::INFINITY
        },
        steps: stats.steps,
        newton_iterations: stats.newton_iterations,
        jacobian_evaluations: stats.jacobian_evaluations,
        rejected_slabs: stats.rejected_slabs,
        mean_ascent_rate_mps: if climb_s > 0.0 {
            climb_m / climb_s
        } else {
            0.0
        },
        burst_time_s,
        burst_altitude_m,
        peak_radio_accel_mps2: twin.peak_accel_mps2(),
        peak_radio_accel_quantity: snake(&quantity),
        peak_radio_accel_time_s: twin.peak_accel_time_s(),
        flight,
        frames,
        accel_limit_exceeded_s: exceeded_s,
    };
    Ok(RunResult { summary, twin })
}

fn snake(camel: &str) -> String {
    let mut s = String::new();
    for (i, c) in camel.chars().enumerate() {
        if c.is_uppercase() && i > 0 {
            s.push('_');
        }
        s.push(c.to_ascii_lowercase());
    }
    s
}

/// Runs `sondetwin simulate`.
pub fn run(args: SimulateArgs) -> anyhow::Result<ExitCode> {
    if let Some(d) = args.duration {
        if !(d.is_finite() && d > 0.0) {
            bail!("--duration {d}: must be a number of seconds > 0");
        }
    }
    let (loaded, replayed) = match (&args.wind_from, &args.config) {
        (Some(rec), _) => {
            let (loaded, replayed) = load_recorded(rec, &args.set, args.accept_damaged)?;
            (loaded, Some(replayed))
        }
        (None, Some(path)) => (config::load(path, &args.set)?, None),
        (None, None) => bail!("name a launch config, or a recording with --wind-from"),
    };
    let duration = args.duration.or(loaded.config.node.duration_s);
    let result = simulate(
        &loaded,
        replayed.as_ref(),
        duration,
        args.out.as_deref(),
        args.interval,
        !args.json,
    )?;
    let s = &result.summary;
    if args.json {
        println!("{}", serde_json::to_string(s)?);
    } else {
        println!("outcome            {}", s.outcome);
        println!("simulated          {:.1} s", s.sim_time_s);
        println!(
            "wall time          {:.3} s (real-time factor {:.0})",
            s.wall_time_s, s.real_time_factor
        );
        println!(
            "solver             {} steps, {} Newton iterations, {} Jacobians, {} rejected slabs",
            s.steps, s.newton_iterations, s.jacobian_evaluations, s.rejected_slabs
        );
        println!("mean ascent rate   {:.2} m/s", s.mean_ascent_rate_mps);
        match (s.burst_time_s, s.burst_altitude_m) {
            (Some(t), Some(z)) => {
                println!("burst              at {t:.1} s, {z:.0} m above the launch point")
            }
            _ => println!("burst              none"),
        }
        let f = &s.flight;
        if let Some(p) = f.parachute_open {
            println!(
                "parachute open     at {:.1} s, {:.0} m",
                p.t_s, p.altitude_m
            );
        }
        if let Some(v) = f.peak_fall_speed_mps {
            println!("peak fall speed    {v:.1} m/s after burst");
        }
        for b in &f.descent_bands {
            println!(
                "descent {:>2}-{:<2} km  {:.2} m/s at sea level ({} samples)",
                b.from_m / 1e3,
                b.to_m / 1e3,
                b.sea_level_rate_mps,
                b.samples
            );
        }
        if let Some(l) = f.landing {
            let [x, y, z] = l.position_m;
            println!(
                "landed             at {:.1} s, ({x:.0}, {y:.0}, {z:.0}) m, touchdown {:.2} m/s",
                l.t_s, l.touchdown_speed_mps
            );
        }
        println!(
            "peak radio accel   {:.2} m/s² ({}) at {:.2} s",
            s.peak_radio_accel_mps2, s.peak_radio_accel_quantity, s.peak_radio_accel_time_s
        );
        println!(
            "frames             {} ({:.1} s above the acceleration limit)",
            s.frames, s.accel_limit_exceeded_s
        );
        if let Some(p) = &args.out {
            println!("wrote              {}", p.display());
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// What a recording holds to re-fly it.
#[derive(Debug, Clone)]
pub struct Replayed {
    /// Launch time of the recorded run, UTC ns.
    pub launch_utc_ns: i64,
    /// Accepted wind fields with the simulation time they were applied at, s.
    pub winds: Vec<(f64, crate::msg::WindField)>,
    /// Simulation time of the recording's last message over all its parts, s.
    pub end_s: f64,
}

/// The config as run, seed, launch time and accepted winds of a recording. A damaged
/// recording (parts skipped) is refused unless `accept_damaged`; then it is re-flown with a
/// warning.
pub fn load_recorded(
    path: &Path,
    overrides: &[String],
    accept_damaged: bool,
) -> anyhow::Result<(Loaded, Replayed)> {
    let open = |p: &Path| -> anyhow::Result<crate::record::Recording> {
        let rec = crate::record::Recording::open(p)?;
        if rec.recovery.damaged() {
            if !accept_damaged {
                bail!(
                    "{} is damaged: {}; wind inputs in the skipped parts are missing, so the re-flown flight would differ (pass --accept-damaged to re-fly it anyway)",
                    p.display(),
                    rec.recovery
                );
            }
            tracing::warn!(
                "{} is damaged: {}; re-flying what was read",
                p.display(),
                rec.recovery
            );
        }
        Ok(rec)
    };
    let rec = open(path)?;
    // A later part of a split recording holds the run's metadata too, but only its own
    // stretch of wind inputs: the re-flight starts from the first part.
    if let Some(first) = rec
        .metadata
        .iter()
        .find(|(n, _)| n == "sondetwin_part")
        .and_then(|(_, m)| m.get("first"))
    {
        bail!(
            "{} is a later part of a split recording; re-fly from its first part, {}, which brings the others",
            path.display(),
            path.with_file_name(first).display()
        );
    }
    let meta = rec.sondetwin_metadata().with_context(|| {
        format!(
            "{}: no `sondetwin` metadata (not a sondetwin recording?)",
            path.display()
        )
    })?;
    let get = |k: &str| {
        meta.get(k)
            .with_context(|| format!("{}: metadata lacks `{k}`", path.display()))
    };
    let yaml = get("config_yaml")?;
    let launch_utc_ns: i64 = get("launch_utc_ns")?
        .parse()
        .with_context(|| format!("{}: bad launch_utc_ns", path.display()))?;
    let mut loaded = config::load_str(
        &format!("{} (config as run)", path.display()),
        yaml,
        overrides,
        None,
    )?;
    loaded.path = Some(path.to_owned());
    // The wind inputs of every part, in order: `NAME.part2.mcap`, `NAME.part3.mcap`, … beside
    // the first, as long as they exist.
    let end_ns = |r: &crate::record::Recording| r.time_range_ns().map_or(0, |(_, b)| b);
    let mut recorded = crate::record::reader::winds_of(&rec)?;
    let mut last_ns = end_ns(&rec);
    drop(rec);
    for number in 2.. {
        let part = crate::record::writer::part_path(path, number);
        if !part.exists() {
            break;
        }
        let r = open(&part)?;
        recorded.extend(crate::record::reader::winds_of(&r)?);
        last_ns = last_ns.max(end_ns(&r));
        tracing::info!("read the wind inputs of {}", part.display());
    }
    let winds = recorded
        .into_iter()
        .map(|(t_ns, w)| ((t_ns as i64 - launch_utc_ns) as f64 * 1e-9, w))
        .collect();
    Ok((
        loaded,
        Replayed {
            launch_utc_ns,
            winds,
            end_s: ((last_ns as i64 - launch_utc_ns) as f64 * 1e-9).max(0.0),
        },
    ))
}
