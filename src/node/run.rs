//! `sondetwin run`: the node's tasks and their order of shutdown.
//!
//! - **flight thread** (blocking, CPU-bound): owns the [`Twin`]; takes the newest wind inputs
//!   at each tick, advances one tick of simulation time, waits for the tick's wall-clock
//!   deadline, and hands the tick's outputs to the publisher.
//! - **publisher task** (tokio): turns outputs into messages on DDS and Zenoh, decoder JSON
//!   and PAYLOAD_SUMMARY over UDP, and into the recording.
//! - **recorder thread**: the MCAP writer ([`crate::record`]).
//! - the transports' own tasks (DDS spinner, Zenoh) deliver wind fields into a channel.
//!
//! Channels and their back-pressure:
//! - wind inputs → flight: bounded ([`WIND_QUEUE_DEPTH`]); when full, the transports drop the
//!   newest input and count it; the publisher turns new drops into a warning (rate-limited)
//!   and an event, and the summary reports them. Every input is accounted for: applied +
//!   rejected + dropped = received.
//! - flight → publisher: bounded ([`OUTPUT_QUEUE_DEPTH`] ticks); when full, the flight
//!   *waits*: nothing is skipped, the flight slows down and the pacer reports the lag.
//! - publisher → recorder: bounded; when full, the publisher waits (the recording loses
//!   nothing).
//!
//! Shutdown (signal, duration, the end of the flight after landing, a flight error, a panic
//! of the flight thread): the flight
//! thread stops stepping, emits the final state and a shutdown event saying why, and closes
//! its channel; the publisher drains it, then Zenoh is closed (its liveliness tokens vanish at
//! once), then DDS, then the recording is finished. A failure is returned in the summary
//! ([`NodeSummary::failure`]) only after the recording is finished.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use tokio::sync::mpsc;
use tokio_util::sync::CancellationToken;

use super::log_limit::{LogLimiter, suppressed_note};
use super::pacing::{LagMonitor, Pacer, Speed};
use super::prediction::{PredictionOffers, PredictionResult, Predictor, PredictorCounts};
use super::topics::{MessageSink, Topic, emit};
use crate::config::Loaded;
use crate::downlink::decoder::Rs41Decoder;
use crate::msg::{RosMessage, WindField};
use crate::output::spyserver::{AirFrame, SpyFeed, SpyServer, SpyServerOptions};
use crate::output::udp::GroundStationFeeds;
use crate::record::{RecordHandle, Recorder, RecorderOptions};
use crate::transport::dds::{DdsOptions, DdsTransport};
use crate::transport::zenoh::{ZenohOptions, ZenohTransport};
use crate::transport::{NodeIdentity, Transport, Transports, WindInput};
use crate::twin::{Event, Output, Twin};

/// Wind inputs that may wait for the flight thread.
pub const WIND_QUEUE_DEPTH: usize = 64;
/// Ticks of outputs that may wait for the publisher.
pub const OUTPUT_QUEUE_DEPTH: usize = 64;

/// How a node run is set up (the config, resolved against the command line).
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Pacing.
    pub speed: Speed,
    /// Stop after this much simulated time.
    pub duration_s: Option<f64>,
    /// Recording file, or none.
    pub record: Option<PathBuf>,
    /// Wall-clock flush interval of the recording.
    pub flush_interval: Duration,
    /// Chunks in one recording file before it goes on in the next part.
    pub chunks_per_file: u64,
    /// Name, namespace, domain, remappings.
    pub identity: NodeIdentity,
    /// DDS, if on.
    pub dds: Option<DdsOptions>,
    /// Zenoh, if on.
    pub zenoh: Option<ZenohOptions>,
    /// Keep the node up after the flight has ended (after landing) until a signal.
    pub keep_running_after_landing: bool,
    /// A SpyServer to start with this node ([`run`]), if any.
    pub spyserver: Option<SpyServerOptions>,
    /// A running SpyServer to put this node's frames on the air of, and the sonde's index in
    /// it ([`run`] sets it from `spyserver`; a fleet shares one server among its sondes).
    pub spy_feed: Option<(SpyFeed, u32)>,
}

/// What a run did.
#[derive(Debug, Clone, Default)]
pub struct NodeSummary {
    /// Why it stopped.
    pub reason: String,
    /// Simulated time reached, s.
    pub sim_time_s: f64,
    /// Wall time, s.
    pub wall_time_s: f64,
    /// Wall time of the flight thread alone, from its first tick to its last, s: the
    /// flight's own real-time factor is `sim_time_s / flight_wall_time_s` (the node's wall
    /// time also holds the start of the transports and, at the end, a prediction being
    /// finished).
    pub flight_wall_time_s: f64,
    /// Telemetry frames published.
    pub frames: u64,
    /// Wind fields applied.
    pub winds_applied: u64,
    /// Wind inputs rejected (invalid or undecodable).
    pub winds_rejected: u64,
    /// Wind inputs dropped: the queue to the flight was full, they arrived after the flight
    /// had stopped, or a newer valid field arrived in the same tick.
    pub winds_dropped: u64,
    /// Why the run failed (a flight error with its time and cause, a panic), if it did; the
    /// recording was finished all the same.
    pub failure: Option<String>,
    /// Publish failures (logged, never fatal).
    pub publish_failures: u64,
    /// Recording result.
    pub recording: Option<crate::record::RecordSummary>,
    /// Largest lag behind the pacer, s.
    pub max_lag_s: f64,
    /// Median publish lateness of telemetry frames behind their wall-clock deadline, s (paced
    /// runs only).
    pub lateness_p50_s: Option<f64>,
    /// 99th percentile of the same, s.
    pub lateness_p99_s: Option<f64>,
    /// What became of the landing predictions, if `prediction.enabled`.
    pub predictions: Option<PredictorCounts>,
}

/// What the flight thread hands to the publisher.
#[derive(Debug)]
enum Item {
    Output(Output),
    WindAccepted {
        t_s: f64,
        field: Box<WindField>,
    },
    WindRejected {
        t_s: f64,
        field: Option<Box<WindField>>,
    },
}

#[derive(Default)]
struct Counters {
    winds_applied: AtomicU64,
    winds_rejected: AtomicU64,
    /// Inputs still queued when the flight stopped.
    winds_left_over: AtomicU64,
    /// Valid inputs replaced by a newer one in the same tick.
    winds_superseded: AtomicU64,
    max_lag_us: AtomicU64,
    /// Simulation time reached, as `f64` bits (for events the publisher writes itself).
    sim_time_bits: AtomicU64,
}

/// How the flight thread ended.
struct FlightEnd {
    /// Simulation time the flight reached: its last tick (the solver's slab may end past
    /// it; outputs stop at the tick), or burst.
    sim_time_s: f64,
    /// Wall time from the first tick to the end, s.
    wall_s: f64,
    reason: String,
    failure: Option<String>,
}

/// Runs the node until `shutdown` is cancelled, the duration is reached, or the flight ends
/// (landing plus `downlink.after_landing_s`).
pub async fn run(
    loaded: Loaded,
    twin: Twin,
    options: RunOptions,
    shutdown: CancellationToken,
) -> anyhow::Result<NodeSummary> {
    let mut options = options;
    let transports = open_transports(&options).await?;
    let server = match &options.spyserver {
        Some(o) => {
            let server = SpyServer::start(o).await?;
            warn_spyserver_pacing(options.speed);
            options.spy_feed = Some((server.feed(), 0));
            Some(server)
        }
        None => None,
    };
    let summary = run_on(loaded, twin, options, transports, shutdown).await;
    if let Some(s) = server {
        s.close().await;
    }
    summary
}

/// Says what a SpyServer client gets when the flight is not paced at real time.
pub fn warn_spyserver_pacing(speed: Speed) {
    match speed {
        Speed::Factor(1.0) => {}
        Speed::Factor(x) => tracing::warn!(
            "spyserver: at speed {x} each simulated second is still one second of samples, so \
             IQ arrives {x}x faster than its sample rate (a client reading a pipe keeps up; \
             one pacing itself by the wall clock loses blocks)"
        ),
        Speed::Max => tracing::warn!(
            "spyserver: at --speed max IQ arrives as fast as the flight runs; slow clients lose \
             their oldest blocks"
        ),
    }
}

/// Opens the node's own Zenoh session and DDS participant as `options` say.
pub async fn open_transports(options: &RunOptions) -> anyhow::Result<Transports> {
    let identity = options.identity.clone();
    let mut transports = Transports::default();
    if let Some(z) = &options.zenoh {
        let t = ZenohTransport::open(identity.clone(), z).await?;
        tracing::info!(
            "zenoh: session {} (rmw_zenoh format, domain {}){}",
            t.zid(),
            identity.domain_id,
            t.rendezvous()
        );
        transports.zenoh = Some(t);
    }
    if let Some(d) = &options.dds {
        transports.dds = Some(DdsTransport::open(identity.clone(), d)?);
        tracing::info!(
            "dds: node {} on domain {} ({:?} discovery)",
            identity.fully_qualified_name(),
            identity.domain_id,
            d.discovery
        );
    }
    Ok(transports)
}

/// As [`run`], on transports opened already (a fleet's nodes share one session and one
/// participant).
pub async fn run_on(
    loaded: Loaded,
    mut twin: Twin,
    options: RunOptions,
    mut transports: Transports,
    shutdown: CancellationToken,
) -> anyhow::Result<NodeSummary> {
    let started = Instant::now();
    let identity = options.identity.clone();
    advertise_all(&mut transports)?;
    let (wind_tx, wind_rx) = mpsc::channel::<WindInput>(WIND_QUEUE_DEPTH);
    transports.subscribe_wind(Topic::WindField.name(), wind_tx)?;

    let recorder = match &options.record {
        Some(path) => {
            if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
                std::fs::create_dir_all(dir).map_err(|e| {
                    anyhow::anyhow!("cannot create the recording folder {}: {e}", dir.display())
                })?;
            }
            let names: Vec<String> = Topic::ALL
                .iter()
                .map(|t| identity.resolve_topic(t.name()))
                .collect::<Result<_, _>>()?;
            let specs: Vec<_> = Topic::ALL
                .iter()
                .zip(&names)
                .map(|(t, n)| t.channel_spec(n))
                .collect();
            let rec = Recorder::start_exclusive(
                path,
                &specs,
                RecorderOptions {
                    flush_interval: options.flush_interval,
                    compress: true,
                    chunks_per_file: options.chunks_per_file,
                },
            )?;
            rec.handle().metadata(
                "sondetwin",
                crate::cli::simulate::run_metadata(&loaded, &twin),
            );
            tracing::info!("recording to {}", rec.path().display());
            Some(rec)
        }
        None => None,
    };
    let tuned_khz = (loaded.config.downlink.tx_frequency_mhz * 1000.0).round() as u32;
    let mut feeds = GroundStationFeeds::new(&loaded.config.downlink.udp)?.with_summary_context(
        crate::output::udp::SummaryContext {
            station: loaded.config.downlink.udp.station.clone(),
            freq_khz: Some(tuned_khz),
            snr_db: None,
        },
    );

    match (loaded.config.downlink.frame_time, options.speed) {
        (crate::downlink::params::FrameTime::WallClock, Speed::Factor(x)) => {
            // Anchored where pacing starts (the flight thread starts right after), so a
            // frame carries the wall clock at which it is sent, whatever launch.time says.
            let now_ns = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_nanos() as i64);
            twin.set_frame_clock(now_ns - (twin.time_s() / x * 1e9).round() as i64, 1.0 / x);
            tracing::info!("frame time follows the wall clock: {x}x faster than the flight");
        }
        (crate::downlink::params::FrameTime::WallClock, Speed::Max) => tracing::warn!(
            "downlink.frame_time = wall_clock has no wall clock to follow at --speed max; \
             frames carry simulation time"
        ),
        (crate::downlink::params::FrameTime::Simulation, _) => {}
    }
    let launch_ns = twin.setup().launch_utc_ns;
    let counters = Arc::new(Counters::default());
    let (predictor, offers, mut predictions) = start_predictor(&loaded)?;
    let (out_tx, mut out_rx) = mpsc::channel::<(Option<Instant>, Vec<Item>)>(OUTPUT_QUEUE_DEPTH);
    let flight_thread = {
        let shutdown = shutdown.clone();
        let counters = counters.clone();
        let options = options.clone();
        let rate = loaded.config.outputs.state_rate_hz;
        std::thread::Builder::new()
            .name("flight".into())
            .spawn(move || {
                let flown = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    fly(
                        &mut twin,
                        &options,
                        rate,
                        wind_rx,
                        &out_tx,
                        &shutdown,
                        &counters,
                        offers.as_ref(),
                    )
                }));
                let end = flown.unwrap_or_else(|panic| {
                    let cause = panic_text(&*panic);
                    let t = f64::from_bits(counters.sim_time_bits.load(Ordering::Relaxed));
                    let reason = format!("the flight thread panicked at t = {t:.3} s: {cause}");
                    tracing::error!("{reason}");
                    // The twin's state is not trusted after a panic: only the event goes out.
                    let _ = out_tx.blocking_send((
                        None,
                        vec![Item::Output(Output::Event {
                            t_s: t,
                            event: Event::Shutdown {
                                reason: reason.clone(),
                            },
                        })],
                    ));
                    FlightEnd {
                        sim_time_s: t,
                        wall_s: f64::NAN,
                        failure: Some(reason.clone()),
                        reason,
                    }
                });
                (twin, end)
            })?
    };

    // The publisher runs here, on the runtime, until the flight closes its channel.
    let mut sink = Publisher {
        transports: &mut transports,
        recorder: recorder.as_ref().map(|r| r.handle()),
        failures: 0,
        frames: 0,
    };
    let mut decoder = Rs41Decoder::new().with_frequency_khz(tuned_khz);
    // The twin computes the link; the node tallies each station's frames for the report.
    let station_names: Vec<String> = loaded
        .config
        .link
        .stations
        .iter()
        .map(|s| s.name.clone())
        .collect();
    let mut tallies = vec![crate::link::StationTally::default(); station_names.len()];
    // The SpyServer's SNR is the first station's, in that station's receiver bandwidth.
    let spy_bandwidth_hz = loaded
        .config
        .link
        .stations
        .first()
        .map_or(10_000.0, |s| s.bandwidth_hz);
    let air = (
        loaded.config.downlink.tx_frequency_mhz * 1e6,
        spy_bandwidth_hz,
    );
    let mut lateness = super::lateness::LatenessHistogram::default();
    let mut drops = DropReport::default();
    let mut status = super::status::Status::default();
    let mut reporter = super::status::StatusReporter::new(&identity.namespace, started);
    loop {
        let (deadline, batch) = tokio::select! {
            next = out_rx.recv() => match next {
                Some(next) => next,
                None => break,
            },
            Some(r) = next_prediction(&mut predictions) => {
                publish_prediction(&mut sink, &r, launch_ns, &counters);
                continue;
            }
        };
        let had_frame = batch
            .iter()
            .any(|i| matches!(i, Item::Output(Output::Frame(_))));
        for item in batch {
            match item {
                Item::Output(o) => {
                    status.observe(&o);
                    if let Output::Frame(f) = &o {
                        sink.frames += 1;
                        // With ground stations the feeds carry what the first one heard.
                        let heard = match f.link.first() {
                            None => {
                                if let Some(feed) = &options.spy_feed {
                                    put_on_air(feed, &f.frame.bytes, true, None, air);
                                }
                                Some(f.frame.bytes.clone())
                            }
                            Some(first) => {
                                for (g, tally) in f.link.iter().zip(&mut tallies) {
                                    tally.count(f.t_s, g.outcome());
                                }
                                if let Some(feed) = &options.spy_feed {
                                    let in_view = !matches!(
                                        first.reception,
                                        crate::link::Reception::NotInView
                                    );
                                    let snr = Some(first.budget.snr_db);
                                    put_on_air(feed, &f.frame.bytes, in_view, snr, air);
                                }
                                feeds.set_snr_db(
                                    Some(first.budget.snr_db).filter(|s| s.is_finite()),
                                );
                                match &first.reception {
                                    crate::link::Reception::Heard { on_air, .. } => {
                                        let mut b = on_air.clone();
                                        crate::downlink::scramble::xor_mask(&mut b);
                                        Some(b)
                                    }
                                    crate::link::Reception::NotInView => None,
                                }
                            }
                        };
                        if let Some(Ok(d)) = heard.map(|b| decoder.decode(&b)) {
                            if let Some(json) = d.json {
                                if let Err(e) = feeds.send(&json) {
                                    tracing::debug!("UDP feed: {e}");
                                }
                            }
                        }
                    }
                    emit(&o, launch_ns, &mut sink);
                }
                Item::WindAccepted { t_s, field } => {
                    let ns = crate::node::messages::sim_utc_ns(launch_ns, t_s);
                    sink.record(Topic::WindField, ns, &*field);
                }
                Item::WindRejected { t_s, field } => {
                    if let Some(field) = field {
                        let ns = crate::node::messages::sim_utc_ns(launch_ns, t_s);
                        sink.record(Topic::WindFieldRejected, ns, &*field);
                    }
                }
            }
        }
        status.winds = (
            counters.winds_applied.load(Ordering::Relaxed),
            counters.winds_rejected.load(Ordering::Relaxed),
        );
        reporter.tick(&status, Instant::now());
        // Publish lateness of each frame: from its wall-clock deadline to its last message out.
        if let (Some(d), true) = (deadline, had_frame) {
            lateness.observe(Instant::now().saturating_duration_since(d).as_secs_f64());
        }
        drops.check(&mut sink, &counters, launch_ns, false);
    }
    // The flight has stopped: the burst's prediction, if it is still being flown or waits, is
    // finished and published (on a signal, stopped), then the predictor ends and closes its
    // channel.
    let prediction_counts = match predictor {
        Some(p) => {
            let mut aborted = shutdown.is_cancelled();
            if aborted {
                p.abort();
            } else if p.close() {
                tracing::info!(
                    "the flight has ended; finishing the landing prediction from the burst state (a signal stops it)"
                );
            }
            while predictions.is_some() {
                tokio::select! {
                    // None: the channel has closed, and the loop ends.
                    r = next_prediction(&mut predictions) => if let Some(r) = r {
                        publish_prediction(&mut sink, &r, launch_ns, &counters);
                    },
                    _ = shutdown.cancelled(), if !aborted => {
                        aborted = true;
                        p.abort();
                    }
                }
            }
            Some(tokio::task::block_in_place(|| p.join()))
        }
        None => None,
    };
    drops.check(&mut sink, &counters, launch_ns, true);
    reporter.finish();
    for (name, t) in station_names.iter().zip(&tallies) {
        tracing::info!("{}", t.describe(name));
    }
    let (frames, failures) = (sink.frames, sink.failures);
    drop(sink);
    // The flight thread catches its own panics, so joining it cannot fail in practice; should
    // it, the recording is still finished below.
    let joined = flight_thread.join();

    let dropped_by_transports = transports.dropped_wind_inputs().max(drops.reported);
    // Ordered shutdown, bounded: Zenoh, then DDS, then the recording.
    if tokio::time::timeout(Duration::from_secs(2), transports.close())
        .await
        .is_err()
    {
        tracing::warn!("closing the transports took over 2 s; going on");
    }
    let recording = recorder.map(Recorder::finish);
    if let Some(r) = &recording {
        match &r.error {
            Some(e) => tracing::error!("recording: {e}"),
            None => tracing::info!(
                "recording {} finished: {} messages",
                r.path.display(),
                r.messages_written
            ),
        }
    }
    let end = match joined {
        Ok((_, end)) => end,
        Err(_) => FlightEnd {
            sim_time_s: f64::from_bits(counters.sim_time_bits.load(Ordering::Relaxed)),
            wall_s: f64::NAN,
            reason: "the flight thread panicked".into(),
            failure: Some("the flight thread panicked".into()),
        },
    };
    Ok(NodeSummary {
        reason: end.reason,
        failure: end.failure,
        sim_time_s: end.sim_time_s,
        wall_time_s: started.elapsed().as_secs_f64(),
        flight_wall_time_s: end.wall_s,
        frames,
        winds_applied: counters.winds_applied.load(Ordering::Relaxed),
        winds_rejected: counters.winds_rejected.load(Ordering::Relaxed),
        winds_dropped: dropped_by_transports
            + counters.winds_left_over.load(Ordering::Relaxed)
            + counters.winds_superseded.load(Ordering::Relaxed),
        publish_failures: failures,
        recording,
        max_lag_s: counters.max_lag_us.load(Ordering::Relaxed) as f64 * 1e-6,
        lateness_p50_s: lateness.quantile(0.5),
        lateness_p99_s: lateness.quantile(0.99),
        predictions: prediction_counts,
    })
}

/// The predictor, if `prediction.enabled`: its thread, the flight's end for offers, and the
/// publisher's end of its results.
#[allow(clippy::type_complexity)]
fn start_predictor(
    loaded: &Loaded,
) -> anyhow::Result<(
    Option<Predictor>,
    Option<PredictionOffers>,
    Option<mpsc::Receiver<PredictionResult>>,
)> {
    let c = &loaded.config;
    if !c.prediction.enabled {
        return Ok((None, None, None));
    }
    let (tx, rx) = mpsc::channel(super::prediction::RESULT_QUEUE_DEPTH);
    let site = crate::downlink::gps::Geodetic {
        lat_deg: c.launch.latitude_deg,
        lon_deg: c.launch.longitude_deg,
        alt_m: c.launch.altitude_m,
    };
    let (p, offers) = Predictor::start(&c.prediction, c.seed, site, c.flight.scatter, tx)
        .map_err(|e| anyhow::anyhow!("cannot start the predictor thread: {e}"))?;
    tracing::info!(
        "prediction: {} members every {} s of flight{}, {} thread(s) at the lowest priority",
        c.prediction.runs,
        c.prediction.interval_s,
        if c.prediction.at_burst {
            " and at burst"
        } else {
            ""
        },
        c.prediction.threads
    );
    Ok((Some(p), Some(offers), Some(rx)))
}

/// The next prediction, or never (no predictor, or it has closed its channel: then none is
/// waited for again).
async fn next_prediction(
    rx: &mut Option<mpsc::Receiver<PredictionResult>>,
) -> Option<PredictionResult> {
    match rx {
        Some(r) => {
            let next = r.recv().await;
            if next.is_none() {
                *rx = None;
            }
            next
        }
        None => std::future::pending().await,
    }
}

/// Publishes and records a prediction: stamped with the time it predicts from, logged at the
/// simulated time it became available.
fn publish_prediction(
    sink: &mut Publisher<'_>,
    r: &PredictionResult,
    launch_ns: i64,
    counters: &Counters,
) {
    let now_s = f64::from_bits(counters.sim_time_bits.load(Ordering::Relaxed)).max(r.start_time_s);
    let stamp = crate::node::messages::stamp(launch_ns, r.start_time_s);
    let message = crate::node::messages::landing_prediction(r, stamp);
    let burst = match &r.prediction.burst_altitude_m {
        Some(b) if r.burst_ahead => format!(", burst {:.0} ± {:.0} m", b.mean, b.sd),
        _ => String::new(),
    };
    match &r.prediction.landing {
        Some(l) => tracing::info!(
            "prediction from t = {:.1} s ({} members, {:.1} s): landing {:.5}°, {:.5}° ({:.1} km east, {:.1} km north), 95 % ellipse {:.1} × {:.1} km{burst}",
            r.start_time_s,
            r.prediction.runs,
            r.wall_s,
            l.mean_lat_deg,
            l.mean_lon_deg,
            l.mean_east_m / 1000.0,
            l.mean_north_m / 1000.0,
            l.ellipse_95.semi_major_m / 1000.0,
            l.ellipse_95.semi_minor_m / 1000.0,
        ),
        None => tracing::info!(
            "prediction from t = {:.1} s ({} members, {:.1} s): {} landed{burst}",
            r.start_time_s,
            r.prediction.runs,
            r.wall_s,
            r.prediction.landed
        ),
    }
    sink.put(
        Topic::Prediction,
        crate::node::messages::sim_utc_ns(launch_ns, now_s),
        &message,
    );
}

/// Puts a frame on the SpyServer's air: the clean on-air bytes (the band's noise makes the
/// errors a station gets), or only noise when the station cannot hear the sonde at all.
/// `air` is the sonde's frequency and the first station's receiver bandwidth, Hz.
fn put_on_air(
    (feed, sonde): &(SpyFeed, u32),
    frame: &[u8],
    in_view: bool,
    snr_db: Option<f64>,
    (frequency_hz, bandwidth_hz): (f64, f64),
) {
    feed.send(AirFrame {
        sonde: *sonde,
        frequency_hz,
        on_air: in_view.then(|| crate::downlink::scramble::scrambled(frame).into()),
        snr_db,
        bandwidth_hz,
    });
}

fn advertise_all(t: &mut Transports) -> anyhow::Result<()> {
    use crate::msg::rosgraph_msgs::Clock;
    use crate::msg::sensor_msgs::{FluidPressure, Imu, NavSatFix, RelativeHumidity, Temperature};
    use crate::msg::{FlightEvent, FlightState, Rs41Frame, Telemetry};
    // Declared up front so peers discover every topic before the first message.
    t.advertise::<Telemetry>(Topic::Telemetry.name(), Topic::Telemetry.qos())?;
    t.advertise::<NavSatFix>(Topic::Fix.name(), Topic::Fix.qos())?;
    t.advertise::<Imu>(Topic::Imu.name(), Topic::Imu.qos())?;
    t.advertise::<FluidPressure>(Topic::Pressure.name(), Topic::Pressure.qos())?;
    t.advertise::<Temperature>(Topic::Temperature.name(), Topic::Temperature.qos())?;
    t.advertise::<RelativeHumidity>(Topic::Humidity.name(), Topic::Humidity.qos())?;
    t.advertise::<Rs41Frame>(Topic::Downlink.name(), Topic::Downlink.qos())?;
    t.advertise::<FlightState>(Topic::State.name(), Topic::State.qos())?;
    t.advertise::<FlightEvent>(Topic::Events.name(), Topic::Events.qos())?;
    t.advertise::<Clock>(Topic::Clock.name(), Topic::Clock.qos())?;
    use crate::msg::tf2_msgs::TFMessage;
    use crate::msg::visualization_msgs::MarkerArray;
    t.advertise::<TFMessage>(Topic::Tf.name(), Topic::Tf.qos())?;
    t.advertise::<TFMessage>(Topic::TfStatic.name(), Topic::TfStatic.qos())?;
    t.advertise::<MarkerArray>(Topic::Markers.name(), Topic::Markers.qos())?;
    t.advertise::<crate::msg::LandingPrediction>(
        Topic::Prediction.name(),
        Topic::Prediction.qos(),
    )?;
    Ok(())
}

/// Turns the transports' count of dropped wind inputs into warnings (rate-limited) and events.
struct DropReport {
    reported: u64,
    log: LogLimiter,
}

impl Default for DropReport {
    fn default() -> Self {
        Self {
            reported: 0,
            log: LogLimiter::new(Duration::from_secs(1), 3),
        }
    }
}

impl DropReport {
    /// Reports drops since the last call; `last` reports them whatever the log's rate.
    fn check(&mut self, sink: &mut Publisher<'_>, counters: &Counters, launch_ns: i64, last: bool) {
        let total = sink.transports.dropped_wind_inputs();
        if total <= self.reported {
            return;
        }
        let new = total - self.reported;
        let t = f64::from_bits(counters.sim_time_bits.load(Ordering::Relaxed));
        let note = format!(
            "{new} wind inputs dropped: the queue to the flight ({WIND_QUEUE_DEPTH} inputs) was full, or DDS lost them on the way ({total} in all)"
        );
        match self.log.allow(Instant::now()) {
            Some(n) => tracing::warn!("{note}{}", suppressed_note(n)),
            None if last => tracing::warn!("{note}"),
            None => return, // counted on the next report
        }
        self.reported = total;
        let event = Output::Event {
            t_s: t,
            event: Event::WindRejected { reason: note },
        };
        emit(&event, launch_ns, sink);
    }
}

/// The message of a panic payload.
fn panic_text(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| (*s).to_owned())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "(no message)".into())
}

struct Publisher<'a> {
    transports: &'a mut Transports,
    recorder: Option<RecordHandle>,
    failures: u64,
    frames: u64,
}

impl Publisher<'_> {
    fn record<M: RosMessage>(&mut self, topic: Topic, stamp_ns: i64, message: &M) {
        if let Some(r) = &self.recorder {
            let ns = stamp_ns.max(0) as u64;
            // Blocks while the writer's queue is full: the recording loses nothing.
            tokio::task::block_in_place(|| r.message(topic.index(), ns, ns, message.to_cdr()));
        }
    }
}

impl MessageSink for Publisher<'_> {
    fn put<M: RosMessage>(&mut self, topic: Topic, stamp_ns: i64, message: &M) {
        if let Err(e) = self.transports.publish(topic.name(), topic.qos(), message) {
            self.failures += 1;
            if self.failures.is_power_of_two() {
                tracing::warn!(
                    "publishing on {}: {e} ({} failures so far)",
                    topic.name(),
                    self.failures
                );
            }
        }
        self.record(topic, stamp_ns, message);
    }
}

/// The flight thread's loop. Returns why it stopped; whatever stopped it, the final state
/// (unless the twin failed) and a shutdown event saying why are sent before it returns.
/// `offers`: where copies of the flight go to predict from, every interval and at burst.
#[allow(clippy::too_many_arguments)]
fn fly(
    twin: &mut Twin,
    options: &RunOptions,
    state_rate_hz: f64,
    mut wind_rx: mpsc::Receiver<WindInput>,
    out: &mpsc::Sender<(Option<Instant>, Vec<Item>)>,
    shutdown: &CancellationToken,
    counters: &Counters,
    offers: Option<&PredictionOffers>,
) -> FlightEnd {
    let mut prediction_due_s = offers.map_or(f64::INFINITY, PredictionOffers::first_due_s);
    let tick = 1.0 / state_rate_hz;
    let flight_started = Instant::now();
    let pacer = Pacer::new(options.speed, Instant::now(), twin.time_s());
    let mut lag = LagMonitor::new(Duration::from_secs(1), Duration::from_secs(10));
    let mut wind_log = WindLog::default();
    let horizon = options.duration_s.unwrap_or(f64::INFINITY);
    let mut k: u64 = 0;
    let mut reached = twin.time_s();
    let outcome: Result<String, String> = loop {
        counters
            .sim_time_bits
            .store(reached.to_bits(), Ordering::Relaxed);
        if shutdown.is_cancelled() {
            break Ok("signal".to_owned());
        }
        let mut batch = Vec::new();
        let mut inputs = Vec::new();
        while let Ok(input) = wind_rx.try_recv() {
            inputs.push(input);
        }
        take_winds(twin, inputs, &mut batch, counters, &mut wind_log);
        k += 1;
        // The last tick lands on the horizon exactly, so a run of 30 s ends at 30 s.
        let t_next = (k as f64 * tick).min(horizon);
        let mut outputs = Vec::new();
        let stepped = twin.advance_to(t_next, &mut outputs);
        if let (Some(o), true) = (offers, stepped.is_ok() && twin.flight().landing().is_none()) {
            let burst = outputs.iter().any(|x| {
                matches!(
                    x,
                    Output::Event {
                        event: Event::Burst { .. },
                        ..
                    }
                )
            });
            if burst && o.at_burst() {
                o.offer(twin.flight(), true);
            } else if t_next >= prediction_due_s {
                o.offer(twin.flight(), false);
            }
            while prediction_due_s <= t_next {
                prediction_due_s += o.interval_s();
            }
        }
        batch.extend(outputs.into_iter().map(Item::Output));
        if let Err(e) = stepped {
            // What was computed before the failure still goes out.
            let _ = out.blocking_send((None, batch));
            break Err(format!(
                "flight failed at t = {:.3} s: {e:#}",
                twin.time_s()
            ));
        }
        reached = t_next;
        let deadline = pacer.deadline(t_next);
        if let Some(deadline) = deadline {
            // Sleep in short pieces so a signal is honoured within 50 ms.
            while Instant::now() < deadline && !shutdown.is_cancelled() {
                std::thread::sleep((deadline - Instant::now()).min(Duration::from_millis(50)));
            }
            if let Some(late) = lag.observe(deadline, Instant::now()) {
                tracing::warn!(
                    "cannot keep up with --speed {}: {:.1} s behind, achieved {:.1}× real time; the flight stays correct, only slower",
                    pacer.speed(),
                    late.as_secs_f64(),
                    pacer.achieved_factor(twin.time_s(), Instant::now())
                );
            }
            counters
                .max_lag_us
                .fetch_max(lag.max_lag.as_micros() as u64, Ordering::Relaxed);
        }
        if out.blocking_send((deadline, batch)).is_err() {
            break Ok("publisher stopped".to_owned());
        }
        if twin.ended().is_some() {
            if options.keep_running_after_landing {
                tracing::info!(
                    "landed and transmitted; keep_running_after_landing is set: waiting for a signal"
                );
                while !shutdown.is_cancelled() {
                    std::thread::sleep(Duration::from_millis(50));
                }
            }
            break Ok("landed".to_owned());
        }
        if t_next >= horizon {
            break Ok("duration reached".to_owned());
        }
    };
    wind_log.flush();
    // Inputs that arrived too late for the flight are counted, not silently lost.
    wind_rx.close();
    let mut left_over = 0;
    while wind_rx.try_recv().is_ok() {
        left_over += 1;
    }
    counters.winds_left_over.store(left_over, Ordering::Relaxed);
    let t = if twin.ended().is_some() {
        twin.time_s()
    } else {
        reached
    };
    counters.sim_time_bits.store(t.to_bits(), Ordering::Relaxed);
    let mut batch = Vec::new();
    if left_over > 0 {
        let reason =
            format!("{left_over} wind inputs dropped: they arrived after the flight stopped");
        tracing::warn!("{reason}");
        batch.push(Item::Output(Output::Event {
            t_s: t,
            event: Event::WindRejected { reason },
        }));
    }
    let reason = match &outcome {
        Ok(reason) => {
            if twin.ended().is_none() {
                let mut closing = Vec::new();
                twin.finish_flags(&mut closing);
                batch.extend(closing.into_iter().map(Item::Output));
            }
            reason.clone()
        }
        Err(failure) => {
            tracing::error!("{failure}");
            failure.clone()
        }
    };
    // The final state went out with the last tick (every tick emits one; burst emits its own),
    // so the recording ends at the tick, not at the end of the solver's last slab.
    batch.push(Item::Output(Output::Event {
        t_s: t,
        event: Event::Shutdown {
            reason: reason.clone(),
        },
    }));
    let _ = out.blocking_send((None, batch));
    tracing::info!("flight stopped at t = {t:.1} s: {reason}");
    FlightEnd {
        sim_time_s: t,
        wall_s: flight_started.elapsed().as_secs_f64(),
        reason,
        failure: outcome.err(),
    }
}

/// Rate-limited logging of wind inputs: a flood of fields, good or bad, gets a few lines a
/// second; the counts and the events keep every one.
struct WindLog {
    applied: LogLimiter,
    rejected: LogLimiter,
}

impl Default for WindLog {
    fn default() -> Self {
        Self {
            applied: LogLimiter::new(Duration::from_secs(1), 3),
            rejected: LogLimiter::new(Duration::from_secs(1), 3),
        }
    }
}

impl WindLog {
    fn flush(&mut self) {
        for (what, l) in [("applied", &self.applied), ("rejected", &self.rejected)] {
            if l.pending() > 0 {
                tracing::info!(
                    "{} more wind fields {what} (not logged one by one)",
                    l.pending()
                );
            }
        }
    }
}

/// The wind inputs that arrived during one tick: every one is validated (rejections counted,
/// logged and recorded), and only the newest valid one is applied: the others would apply at
/// the same simulation time and be replaced at once, so they are counted as superseded
/// (dropped) instead. A flood therefore costs one application per tick, never the pace.
fn take_winds(
    twin: &mut Twin,
    inputs: Vec<WindInput>,
    batch: &mut Vec<Item>,
    counters: &Counters,
    log: &mut WindLog,
) {
    let t = twin.time_s();
    let mut valid: Vec<WindInput> = Vec::new();
    for input in inputs {
        let (reason, field) = match &input.decoded {
            Err(e) => (e.to_string(), None),
            Ok(field) => match field.validate() {
                Ok(()) => {
                    valid.push(input);
                    continue;
                }
                Err(e) => (e.to_string(), Some(Box::new(field.clone()))),
            },
        };
        reject(&input, reason, field, t, batch, counters, log);
    }
    let Some(newest) = valid.pop() else {
        return;
    };
    if !valid.is_empty() {
        let n = valid.len() as u64;
        counters.winds_superseded.fetch_add(n, Ordering::Relaxed);
        batch.push(Item::Output(Output::Event {
            t_s: t,
            event: Event::WindRejected {
                reason: format!(
                    "{n} wind inputs dropped: superseded by a newer field in the same tick"
                ),
            },
        }));
    }
    let Ok(field) = &newest.decoded else {
        return;
    };
    match twin.apply_wind(field) {
        Ok(t_applied) => {
            counters.winds_applied.fetch_add(1, Ordering::Relaxed);
            if let Some(n) = log.applied.allow(Instant::now()) {
                tracing::info!(
                    "wind field from {} applied from t = {t_applied:.2} s ({} levels){}",
                    newest.transport,
                    field.altitude_m.len(),
                    suppressed_note(n)
                );
            }
            batch.push(Item::WindAccepted {
                t_s: t_applied,
                field: Box::new(field.clone()),
            });
        }
        Err(e) => {
            let field = Some(Box::new(field.clone()));
            reject(&newest, e.to_string(), field, t, batch, counters, log);
        }
    }
}

fn reject(
    input: &WindInput,
    reason: String,
    field: Option<Box<WindField>>,
    t: f64,
    batch: &mut Vec<Item>,
    counters: &Counters,
    log: &mut WindLog,
) {
    counters.winds_rejected.fetch_add(1, Ordering::Relaxed);
    if let Some(n) = log.rejected.allow(Instant::now()) {
        tracing::warn!(
            "rejected wind field from {} on {}: {reason}{}",
            input.transport,
            input.topic,
            suppressed_note(n)
        );
    }
    batch.push(Item::WindRejected { t_s: t, field });
    batch.push(Item::Output(Output::Event {
        t_s: t,
        event: Event::WindRejected {
            reason: format!("{} via {}: {reason}", input.topic, input.transport),
        },
    }));
}
