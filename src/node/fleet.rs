//! Fleets: several sondes flown by one process, each a node of its own (namespace, serial,
//! frequency, seed, launch site and time) on one Zenoh session and one DDS participant.
//!
//! Each sonde runs [`run_on`] as its own task (with its own flight thread and recording), after
//! a start delay that replays the fleet's launch schedule at the fleet's pace. Processes (and
//! hosts) grow a fleet further by sharing one Zenoh router.

use std::time::Duration;

use tokio_util::sync::CancellationToken;

use super::run::{NodeSummary, RunOptions, run_on};
use crate::config::Loaded;
use crate::transport::Transports;
use crate::transport::dds::{DdsOptions, DdsTransport};
use crate::transport::zenoh::{ZenohOptions, ZenohTransport, open_session};
use crate::twin::Twin;

/// One sonde of a fleet, ready to fly.
pub struct FleetMember {
    /// Its launch config as run.
    pub loaded: Loaded,
    /// Its twin.
    pub twin: Twin,
    /// Its node options (identity, pacing, recording); their transport options are unused.
    pub options: RunOptions,
    /// Wall time after the fleet's start at which it launches.
    pub start_delay: Duration,
}

/// The shared transports of a fleet.
#[derive(Debug, Clone, Default)]
pub struct FleetTransports {
    /// The one Zenoh session, if Zenoh is on.
    pub zenoh: Option<ZenohOptions>,
    /// The one DDS participant, if DDS is on.
    pub dds: Option<DdsOptions>,
    /// Its ROS domain.
    pub domain_id: u16,
    /// The one SpyServer, if on: every sonde on its air at its own frequency.
    pub spyserver: Option<crate::output::spyserver::SpyServerOptions>,
}

/// Flies every member until each ends or `shutdown` is cancelled; the summaries come back in
/// the members' order (`None` for one cancelled before its launch).
pub async fn run_fleet(
    members: Vec<FleetMember>,
    shared: &FleetTransports,
    shutdown: CancellationToken,
) -> anyhow::Result<Vec<Option<NodeSummary>>> {
    let session = match &shared.zenoh {
        Some(z) => Some(open_session(z).await?),
        None => None,
    };
    if let Some((s, r)) = &session {
        tracing::info!(
            "fleet: {} sondes on zenoh session {}{r}",
            members.len(),
            s.zid()
        );
    }
    let context = shared
        .dds
        .as_ref()
        .map(|d| DdsTransport::context(shared.domain_id, d))
        .transpose()?;
    let spyserver = match &shared.spyserver {
        Some(o) => {
            let server = crate::output::spyserver::SpyServer::start(o).await?;
            if let Some(m) = members.first() {
                super::run::warn_spyserver_pacing(m.options.speed);
            }
            Some(server)
        }
        None => None,
    };
    let mut tasks = Vec::new();
    for (k, mut m) in members.into_iter().enumerate() {
        if let Some(server) = &spyserver {
            m.options.spy_feed = Some((server.feed(), k as u32));
        }
        let identity = m.options.identity.clone();
        let mut transports = Transports::default();
        if let Some((s, r)) = &session {
            transports.zenoh = Some(ZenohTransport::on_session(
                s.clone(),
                r.clone(),
                identity.clone(),
                k as u64 + 1,
            )?);
        }
        if let Some(c) = &context {
            transports.dds = Some(DdsTransport::on_context(c.clone(), identity.clone())?);
        }
        let shutdown = shutdown.clone();
        tasks.push(tokio::spawn(async move {
            tokio::select! {
                _ = tokio::time::sleep(m.start_delay) => {}
                _ = shutdown.cancelled() => {
                    let _ = transports.close().await;
                    return Ok(None);
                }
            }
            tracing::info!("fleet: {} launches", identity.namespace);
            run_on(m.loaded, m.twin, m.options, transports, shutdown)
                .await
                .map(Some)
        }));
    }
    let mut summaries = Vec::new();
    let mut first_error = None;
    for t in tasks {
        match t.await {
            Ok(Ok(s)) => summaries.push(s),
            Ok(Err(e)) => {
                tracing::error!("fleet: a sonde failed: {e:#}");
                first_error.get_or_insert(e);
                summaries.push(None);
            }
            Err(e) => {
                first_error.get_or_insert(anyhow::anyhow!("a sonde's task panicked: {e}"));
                summaries.push(None);
            }
        }
    }
    if let Some((s, _)) = session
        && let Err(e) = s.close().await
    {
        tracing::warn!("fleet: closing the zenoh session: {e}");
    }
    drop(context);
    if let Some(server) = spyserver {
        server.close().await;
    }
    match first_error {
        Some(e) => Err(e),
        None => Ok(summaries),
    }
}
