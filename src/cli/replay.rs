//! `sondetwin replay`: republishes a recording on DDS and Zenoh and through the
//! ground-station UDP feeds, at its original timing scaled by a speed factor.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use anyhow::Context;
use clap::{Args, ValueEnum};

use crate::downlink::params::UdpOutputs;
use crate::output::udp::GroundStationFeeds;
use crate::record::replay::{self, ReplayOptions, Speed};
use crate::transport::dds::{DdsOptions, DdsTransport};
use crate::transport::zenoh::{ZenohOptions, ZenohTransport};
use crate::transport::{NodeIdentity, RosArgs, Transports};

/// What `--shift-time` moves the recording to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ShiftTime {
    /// The first message at the moment replay starts.
    Now,
}

/// Arguments of `sondetwin replay`.
#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// The recording.
    pub file: PathBuf,
    /// Recording seconds per wall second (`1`: original timing), or `max`.
    #[arg(long, default_value = "1", value_name = "X|max")]
    pub speed: Speed,
    /// Only these topics (full names or the node's names, e.g. `telemetry fix`); default:
    /// everything the node published.
    #[arg(long, num_args = 1.., value_name = "TOPIC")]
    pub topics: Vec<String>,
    /// Move all times (stamps, /clock, the frames' GPS time) so the recording starts now;
    /// ground stations drop frames more than 3 h from now.
    #[arg(long, value_enum, value_name = "now")]
    pub shift_time: Option<ShiftTime>,
    /// Start over at the end, times moving on.
    #[arg(long = "loop")]
    pub looped: bool,
    /// Seconds given to discovery before the first message.
    #[arg(long, default_value_t = 1.0, value_name = "S")]
    pub warmup: f64,
    /// Do not publish over DDS.
    #[arg(long)]
    pub no_dds: bool,
    /// Do not publish over Zenoh.
    #[arg(long)]
    pub no_zenoh: bool,
    /// Zenoh: TCP port to listen on, on 127.0.0.1 (default: as `run`, a router on 7447 if
    /// one answers, else listen on 7447).
    #[arg(long, value_name = "PORT")]
    pub zenoh_port: Option<u16>,
    /// Zenoh: a router or peer endpoint to connect to (e.g. `tcp/127.0.0.1:7447`).
    #[arg(long, value_name = "ENDPOINT")]
    pub zenoh_connect: Option<String>,
    /// Zenoh: a JSON5 config file (replaces the built-in peer config).
    #[arg(long, value_name = "FILE")]
    pub zenoh_config: Option<PathBuf>,
    /// Decoder JSON feed destination (loopback unless `--allow-remote`).
    #[arg(long, default_value = "127.0.0.1:50000", value_name = "ADDR")]
    pub udp_json: String,
    /// PAYLOAD_SUMMARY feed destination (loopback unless `--allow-remote`).
    #[arg(long, default_value = "127.0.0.1:55673", value_name = "ADDR")]
    pub udp_summary: String,
    /// Let the UDP feeds go to addresses that are not loopback (a station on another
    /// computer); warned at start, objects still carry `"dev": true`.
    #[arg(long)]
    pub allow_remote: bool,
    /// Do not send decoder JSON.
    #[arg(long)]
    pub no_udp_json: bool,
    /// Do not send PAYLOAD_SUMMARY.
    #[arg(long)]
    pub no_udp_summary: bool,
    /// Print the replay statistics as one JSON object at the end.
    #[arg(long)]
    pub json: bool,
}

/// Runs `sondetwin replay`.
/// `ros` holds the `--ros-args` sections (`-r __node:=name`, `-r __ns:=/ns`, `-r from:=to`).
pub fn run(args: ReplayArgs, ros_args: RosArgs) -> anyhow::Result<ExitCode> {
    let rec = crate::record::Recording::open(&args.file)?;
    if !rec.recovery.finished || rec.recovery.damaged() {
        tracing::warn!("{}: {}", args.file.display(), rec.recovery);
    }
    let options = ReplayOptions {
        speed: args.speed,
        topics: args.topics.clone(),
        shift_to_now: args.shift_time.is_some(),
        looped: args.looped,
        warmup: Duration::from_secs_f64(args.warmup.max(0.0)),
    };
    let (plan, errors) = replay::schedule(&rec, &options.topics);
    for e in &errors {
        tracing::warn!("{e}");
    }
    anyhow::ensure!(
        !plan.is_empty(),
        "{}: nothing to replay (no message on the selected topics)",
        args.file.display()
    );
    let first_log_ns = rec
        .iter()
        .find(|(c, _)| replay::selected(c, &options.topics))
        .map_or(0, |(_, m)| m.log_time_ns);

    let identity = NodeIdentity::from_env(&ros_args)?;
    let mut udp = UdpOutputs::default();
    udp.decoder_json.enabled = !args.no_udp_json;
    udp.decoder_json.address = args.udp_json.clone();
    udp.payload_summary.enabled = !args.no_udp_summary;
    udp.payload_summary.address = args.udp_summary.clone();
    udp.allow_remote = args.allow_remote;
    let feeds = if args.no_udp_json && args.no_udp_summary {
        None
    } else {
        Some(GroundStationFeeds::new(&udp).context("opening the UDP feeds")?)
    };

    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .context("starting the async runtime")?;
    runtime.block_on(async move {
        let mut transports = Transports::default();
        if !args.no_dds {
            let options = DdsOptions::default().with_env(|k| std::env::var(k).ok())?;
            transports.dds = Some(DdsTransport::open(identity.clone(), &options)?);
        }
        if !args.no_zenoh {
            let options = ZenohOptions {
                listen_port: args.zenoh_port,
                router: args.zenoh_connect.clone(),
                config_file: args.zenoh_config.clone(),
                ..ZenohOptions::default()
            }
            .with_env();
            transports.zenoh = Some(ZenohTransport::open(identity.clone(), &options).await?);
        }
        tracing::info!(
            "replaying {} messages of {} ({:.1} s) at {:?}{}",
            plan.len(),
            args.file.display(),
            plan.last().map_or(0.0, |s| s.offset_ns as f64 * 1e-9),
            options.speed,
            if options.shift_to_now { ", times shifted to now" } else { "" }
        );
        let shutdown = async {
            let _ = tokio::signal::ctrl_c().await;
        };
        let bar = crate::cli::progress::bar(
            plan.last().map_or(0, |s| s.offset_ns.div_ceil(1_000_000_000)),
            "s replayed",
        );
        let stats = replay::play_observed(
            &plan,
            first_log_ns,
            &options,
            &mut transports,
            feeds.as_ref(),
            shutdown,
            |t_s| {
                if let Some(bar) = &bar {
                    bar.set_position(t_s as u64);
                }
            },
        )
        .await;
        if let Some(bar) = bar {
            bar.finish_and_clear();
        }
        if let Err(e) = transports.close().await {
            tracing::warn!("closing the transports: {e}");
        }
        let total: u64 = stats.published.values().sum();
        if args.json {
            println!("{}", serde_json::to_string(&stats)?);
        }
        eprintln!(
            "replayed {total} messages on {} topics in {} round(s); {} frames to the UDP feeds; {} publish errors; max lateness {:.1} ms",
            stats.published.len(),
            stats.rounds,
            stats.frames_decoded,
            stats.publish_errors,
            stats.max_lateness_ms
        );
        if let Some(e) = &stats.first_publish_error {
            eprintln!("first publish error: {e}");
        }
        anyhow::Ok(ExitCode::SUCCESS)
    })
}
