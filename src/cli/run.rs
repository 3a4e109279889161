//! `sondetwin run`: the long-running node on ROS 2 (DDS and Zenoh), in real or accelerated time.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

use anyhow::Context;
use clap::Args;
use tokio_util::sync::CancellationToken;

use crate::config::{self, Loaded};
use crate::node::pacing::Speed;
use crate::node::run::{RunOptions, run as run_node};
use crate::transport::dds::{DdsOptions, DiscoveryRange};
use crate::transport::zenoh::ZenohOptions;
use crate::transport::{NodeIdentity, RosArgs};

/// The default launch config, embedded so the node runs from anywhere.
pub const DEFAULT_CONFIG: &str = include_str!("../../launch-config/default.yaml");

/// Arguments of `sondetwin run`. ROS 2 arguments follow `--ros-args` (`-r __node:=name`,
/// `-r __ns:=/ns`, `-r from:=to`, `-p key:=value`, `--params-file FILE`).
#[derive(Debug, Args)]
pub struct RunArgs {
    /// Launch config (default: launch-config/default.yaml, or the embedded copy of it), or a
    /// fleet file (a top-level `fleet:` key): several sondes in one process.
    pub config: Option<PathBuf>,
    /// Pacing: a factor of real time (1 = real time, 10, 100) or `max` (default: the config's
    /// node.speed, 1).
    #[arg(long, value_name = "X|max")]
    pub speed: Option<Speed>,
    /// Stop after this many seconds of simulated time (default: fly to the landing and the
    /// transmission after it).
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// Record to this MCAP file (default: runs/NAMESPACE-SERIAL-STARTTIME.mcap, the time to
    /// the millisecond); a taken name gets a suffix (-2, -3, …), never overwritten.
    #[arg(long, value_name = "FILE", conflicts_with = "no_record")]
    pub record: Option<PathBuf>,
    /// Do not record.
    #[arg(long)]
    pub no_record: bool,
    /// Switch DDS off.
    #[arg(long)]
    pub no_dds: bool,
    /// Switch Zenoh off.
    #[arg(long)]
    pub no_zenoh: bool,
    /// Port of the in-process Zenoh peer on 127.0.0.1, connecting nowhere (0 = any free port;
    /// default: a router on 7447 if one answers, else listen on 7447).
    #[arg(long, value_name = "PORT")]
    pub zenoh_port: Option<u16>,
    /// Serve the Airspy SpyServer protocol on 127.0.0.1: live IQ and spectrum of the band
    /// around the sonde for a ground station's radio chain (port: PORT, else the config's
    /// downlink.spyserver.port, 5555).
    #[arg(long, value_name = "PORT", num_args = 0..=1, require_equals = true)]
    pub spyserver: Option<Option<u16>>,
    /// Override a launch-config key, e.g. --set flight.solver.dt_s=0.05 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

/// Loads the config of `run`: the file, then `--params-file` and `-p` parameters of
/// `--ros-args`, then `--set`.
pub fn load_config(args: &RunArgs, ros: &RosArgs, node_fqn: &str) -> anyhow::Result<Loaded> {
    let mut overrides = Vec::new();
    for (key, value) in ros.parameters(node_fqn)? {
        let text = serde_yaml_ng::to_string(&value).unwrap_or_default();
        overrides.push(format!("{key}={}", text.trim_end()));
    }
    overrides.extend(args.set.iter().cloned());
    match &args.config {
        Some(path) => Ok(config::load(path, &overrides)?),
        None => {
            let path = PathBuf::from("launch-config/default.yaml");
            if path.exists() {
                Ok(config::load(&path, &overrides)?)
            } else {
                Ok(config::load_str(
                    "embedded launch-config/default.yaml",
                    DEFAULT_CONFIG,
                    &overrides,
                    None,
                )?)
            }
        }
    }
}

/// The SpyServer `run` starts: on with `--spyserver` or `downlink.spyserver.enabled`, tuned by
/// default to the sonde's frequency.
pub fn spyserver_options(
    args: &RunArgs,
    c: &crate::config::LaunchConfig,
) -> Option<crate::output::spyserver::SpyServerOptions> {
    let key = &c.downlink.spyserver;
    (key.enabled || args.spyserver.is_some()).then(|| crate::output::spyserver::SpyServerOptions {
        port: args.spyserver.flatten().unwrap_or(key.port),
        default_centre_hz: c.downlink.tx_frequency_mhz * 1e6,
    })
}

/// Runs `sondetwin run`.
pub fn run(args: RunArgs, ros: RosArgs) -> anyhow::Result<ExitCode> {
    if let Some(d) = args.duration {
        anyhow::ensure!(
            d.is_finite() && d > 0.0,
            "--duration {d}: must be a number of seconds > 0"
        );
    }
    if let Some(path) = args
        .config
        .clone()
        .filter(|p| crate::config::fleet::is_fleet_file(p))
    {
        return super::fleet::run(args, ros, &path);
    }
    let domain = std::env::var("ROS_DOMAIN_ID").ok();
    let mut identity = NodeIdentity::new(&ros, domain.as_deref())?;
    // The config names the node and namespace unless --ros-args does.
    let provisional = load_config(&args, &ros, &identity.fully_qualified_name())?;
    if ros.node_name.is_none() {
        identity.name = provisional.config.node.name.clone();
    }
    if ros.namespace.is_none() {
        identity.namespace = provisional.config.node.namespace.clone();
    }
    let loaded = load_config(&args, &ros, &identity.fully_qualified_name())?;
    let c = &loaded.config;
    let speed = match args.speed {
        Some(s) => s,
        None => c
            .node
            .speed
            .parse()
            .map_err(|e: String| anyhow::anyhow!("node.speed: {e}"))?,
    };
    let twin = crate::cli::simulate::build_twin(&loaded, crate::cli::simulate::now_unix_s())?;
    let record = if args.no_record || !c.record.enabled {
        None
    } else {
        Some(args.record.clone().unwrap_or_else(|| {
            let started_ns = chrono::Utc::now()
                .timestamp_nanos_opt()
                .unwrap_or(twin.setup().launch_utc_ns);
            crate::record::naming::default_name(
                Path::new(&c.record.dir),
                &identity.namespace,
                &twin.setup().downlink.serial,
                started_ns,
            )
        }))
    };
    let dds = (c.transports.dds.enabled && !args.no_dds)
        .then(|| {
            let base = DdsOptions {
                discovery: if c.transports.dds.localhost_only {
                    DiscoveryRange::Localhost
                } else {
                    DiscoveryRange::Subnet
                },
            };
            base.with_env(|k| std::env::var(k).ok())
        })
        .transpose()?;
    let zenoh = (c.transports.zenoh.enabled && !args.no_zenoh).then(|| {
        ZenohOptions {
            listen_port: args.zenoh_port.or(c.transports.zenoh.listen_port),
            router: c.transports.zenoh.router.clone(),
            config_file: c.transports.zenoh.config_file.as_ref().map(PathBuf::from),
            ..ZenohOptions::default()
        }
        .with_env()
    });
    let options = RunOptions {
        speed,
        duration_s: args.duration.or(c.node.duration_s),
        record,
        flush_interval: Duration::from_secs_f64(c.record.flush_interval_s),
        chunks_per_file: c.record.chunks_per_file(),
        identity,
        dds,
        zenoh,
        keep_running_after_landing: c.node.keep_running_after_landing,
        spyserver: spyserver_options(&args, c),
        spy_feed: None,
    };
    tracing::info!(
        "flying {} at speed {speed} ({}), topics under {}",
        loaded
            .path
            .as_ref()
            .map_or("the embedded default config".to_owned(), |p| p
                .display()
                .to_string()),
        match speed {
            Speed::Max => "as fast as possible".to_owned(),
            Speed::Factor(1.0) => "real time".to_owned(),
            Speed::Factor(x) => format!("{x}× real time"),
        },
        options.identity.namespace
    );
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("starting the tokio runtime")?;
    let summary = runtime.block_on(async move {
        let shutdown = CancellationToken::new();
        tokio::spawn(watch_signals(shutdown.clone()));
        run_node(loaded, twin, options, shutdown).await
    })?;
    runtime.shutdown_timeout(Duration::from_secs(1));
    if let (Some(p50), Some(p99)) = (summary.lateness_p50_s, summary.lateness_p99_s) {
        eprintln!(
            "publish lateness of telemetry behind its deadline: p50 {:.3} ms, p99 {:.3} ms",
            p50 * 1e3,
            p99 * 1e3
        );
    }
    eprintln!(
        "stopped ({}): {:.1} s simulated in {:.1} s wall (the flight {:.1} s, {:.1}× real time), {} frames, {} wind fields applied, {} rejected, {} dropped{}",
        summary.reason,
        summary.sim_time_s,
        summary.wall_time_s,
        summary.flight_wall_time_s,
        summary.sim_time_s / summary.flight_wall_time_s,
        summary.frames,
        summary.winds_applied,
        summary.winds_rejected,
        summary.winds_dropped,
        summary
            .recording
            .as_ref()
            .map_or(String::new(), crate::record::RecordSummary::describe)
    );
    if let Some(p) = &summary.predictions {
        eprintln!(
            "predictions: {} published, {} superseded by a newer one before they started, {} preempted by the burst's, {} stopped unfinished by the flight's end or a signal, {} failed",
            p.published, p.superseded, p.preempted, p.unfinished, p.failed
        );
    }
    if let Some(failure) = &summary.failure {
        eprintln!("error: {failure}");
        return Ok(ExitCode::FAILURE);
    }
    Ok(ExitCode::SUCCESS)
}

/// First SIGINT or SIGTERM: graceful shutdown. Later ones are acknowledged and change
/// nothing: the shutdown is already bounded (the transports get at most 2 s), and exiting at
/// once would leave the recording unfinished (`timeout` signals the node and its process
/// group, so two signals at once are common). SIGKILL still stops it at once.
pub(crate) async fn watch_signals(shutdown: CancellationToken) {
    use tokio::signal::unix::{SignalKind, signal};
    let (Ok(mut int), Ok(mut term)) = (
        signal(SignalKind::interrupt()),
        signal(SignalKind::terminate()),
    ) else {
        tracing::warn!("cannot install signal handlers; stop the node with SIGKILL");
        return;
    };
    let name = tokio::select! {
        _ = int.recv() => "SIGINT",
        _ = term.recv() => "SIGTERM",
    };
    tracing::info!("{name}: shutting down");
    shutdown.cancel();
    loop {
        let name = tokio::select! {
            _ = int.recv() => "SIGINT",
            _ = term.recv() => "SIGTERM",
        };
        tracing::info!("{name}: already shutting down; finishing the recording first");
    }
}
