//! `sondetwin run FLEET.yaml`: a fleet of sondes in one process (see [`crate::node::fleet`]).

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

use anyhow::Context;
use tokio_util::sync::CancellationToken;

use super::run::{DEFAULT_CONFIG, RunArgs};
use crate::config::{self, Loaded};
use crate::node::fleet::{FleetMember, FleetTransports, run_fleet};
use crate::node::pacing::Speed;
use crate::node::run::RunOptions;
use crate::transport::dds::{DdsOptions, DiscoveryRange};
use crate::transport::zenoh::ZenohOptions;
use crate::transport::{NodeIdentity, RosArgs};

fn load_member(fleet: &config::fleet::Fleet, overrides: &[String]) -> anyhow::Result<Loaded> {
    Ok(match &fleet.base {
        Some(base) => config::load(base, overrides)?,
        None => config::load_str(
            "embedded launch-config/default.yaml",
            DEFAULT_CONFIG,
            overrides,
            None,
        )?,
    })
}

/// Runs a fleet file.
pub fn run(args: RunArgs, ros: RosArgs, path: &Path) -> anyhow::Result<ExitCode> {
    anyhow::ensure!(
        args.record.is_none(),
        "--record names one file; a fleet records each sonde under record.dir (or use --no-record)"
    );
    anyhow::ensure!(
        ros.namespace.is_none(),
        "-r __ns:= does not apply to a fleet: each sonde has its namespace in {}",
        path.display()
    );
    let fleet = config::fleet::load(path)?;
    let domain = std::env::var("ROS_DOMAIN_ID").ok();
    let base_seed = load_member(&fleet, &args.set)?.config.seed;
    let now_s = super::simulate::now_unix_s();
    let mut prepared = Vec::new();
    for (k, sonde) in fleet.sondes.iter().enumerate() {
        let mut overrides = sonde.overrides(k, base_seed);
        let mut identity = NodeIdentity::new(&ros, domain.as_deref())?;
        identity.namespace = sonde.namespace.clone();
        let provisional = load_member(&fleet, &overrides)?;
        if ros.node_name.is_none() {
            identity.name = provisional.config.node.name.clone();
        }
        for (key, value) in ros.parameters(&identity.fully_qualified_name())? {
            let text = serde_yaml_ng::to_string(&value).unwrap_or_default();
            overrides.push(format!("{key}={}", text.trim_end()));
        }
        overrides.extend(args.set.iter().cloned());
        let loaded = load_member(&fleet, &overrides)
            .with_context(|| format!("sonde {}", sonde.namespace))?;
        let twin = super::simulate::build_twin(&loaded, now_s)
            .with_context(|| format!("sonde {}", sonde.namespace))?;
        prepared.push((loaded, twin, identity));
    }
    let first = &prepared[0].0.config;
    let speed = match args.speed {
        Some(s) => s,
        None => first
            .node
            .speed
            .parse()
            .map_err(|e: String| anyhow::anyhow!("node.speed: {e}"))?,
    };
    let shared = FleetTransports {
        zenoh: (first.transports.zenoh.enabled && !args.no_zenoh).then(|| {
            ZenohOptions {
                listen_port: args.zenoh_port.or(first.transports.zenoh.listen_port),
                router: first.transports.zenoh.router.clone(),
                config_file: first
                    .transports
                    .zenoh
                    .config_file
                    .as_ref()
                    .map(PathBuf::from),
                ..ZenohOptions::default()
            }
            .with_env()
        }),
        dds: (first.transports.dds.enabled && !args.no_dds)
            .then(|| {
                DdsOptions {
                    discovery: if first.transports.dds.localhost_only {
                        DiscoveryRange::Localhost
                    } else {
                        DiscoveryRange::Subnet
                    },
                }
                .with_env(|k| std::env::var(k).ok())
            })
            .transpose()?,
        domain_id: prepared[0].2.domain_id,
        spyserver: super::run::spyserver_options(&args, first),
    };
    let first_launch_ns = prepared
        .iter()
        .map(|(_, t, _)| t.setup().launch_utc_ns)
        .min()
        .unwrap_or_default();
    let started_ns = chrono::Utc::now().timestamp_nanos_opt().unwrap_or_default();
    let members: Vec<FleetMember> = prepared
        .into_iter()
        .map(|(loaded, twin, identity)| {
            let c = &loaded.config;
            let after_first_s = (twin.setup().launch_utc_ns - first_launch_ns) as f64 * 1e-9;
            let start_delay = match speed {
                Speed::Factor(x) => Duration::from_secs_f64(after_first_s / x),
                Speed::Max => Duration::ZERO,
            };
            let record = (!args.no_record && c.record.enabled).then(|| {
                crate::record::naming::default_name(
                    Path::new(&c.record.dir),
                    &identity.namespace,
                    &c.downlink.serial,
                    started_ns,
                )
            });
            let options = RunOptions {
                speed,
                duration_s: args.duration.or(c.node.duration_s),
                record,
                flush_interval: Duration::from_secs_f64(c.record.flush_interval_s),
                chunks_per_file: c.record.chunks_per_file(),
                identity,
                dds: None,
                zenoh: None,
                keep_running_after_landing: c.node.keep_running_after_landing,
                spyserver: None,
                spy_feed: None,
            };
            FleetMember {
                loaded,
                twin,
                options,
                start_delay,
            }
        })
        .collect();
    tracing::info!(
        "fleet {}: {} sondes at speed {speed}",
        path.display(),
        members.len()
    );
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("starting the tokio runtime")?;
    let summaries = runtime.block_on(async move {
        let shutdown = CancellationToken::new();
        tokio::spawn(super::run::watch_signals(shutdown.clone()));
        run_fleet(members, &shared, shutdown).await
    })?;
    runtime.shutdown_timeout(Duration::from_secs(1));
    for (sonde, summary) in fleet.sondes.iter().zip(&summaries) {
        match summary {
            Some(s) => eprintln!(
                "{} stopped ({}): {:.1} s simulated, {} frames{}",
                sonde.namespace,
                s.reason,
                s.sim_time_s,
                s.frames,
                s.recording.as_ref().map_or(String::new(), |r| format!(
                    ", recorded {} messages to {}",
                    r.messages_written,
                    r.path.display()
                ))
            ),
            None => eprintln!("{} stopped before its launch", sonde.namespace),
        }
    }
    Ok(ExitCode::SUCCESS)
}
