//! Landing prediction while flying: the `predictor` thread flies an ensemble
//! ([`crate::predict`]) from a copy of the flight's state and hands what it predicts to the
//! publisher (the `prediction` topic, recorded).
//!
//! - The flight thread *offers* a copy of its flight every `prediction.interval_s` of
//!   simulated time and right after burst; offering never waits. One request waits at most:
//!   an offer made while another waits replaces it (counted as superseded), except that the
//!   request made at burst is never replaced by a later interval's. The burst's request also
//!   stops an interval's ensemble being flown (counted as preempted): after burst, what
//!   the chase needs is the descent from the state at burst, at once. The flight is
//!   therefore never slowed by the prediction, however slow the ensemble.
//! - The predictor and the ensemble's workers run at the lowest scheduling priority (nice 19),
//!   so on a machine with few cores the flight and the publisher keep theirs.
//! - A prediction is deterministic in its start state: member i of every ensemble flies seed
//!   `seed + 1 + i` ([`crate::predict::member_seed`]); only *when* it is published depends on
//!   the machine.
//! - Shutdown: [`Predictor::close`] after the flight thread has stopped. At the end of the
//!   flight (landing, duration) the burst's prediction, being flown or waiting, is finished
//!   and published: it is the one a landing is scored against. An interval's is stopped or
//!   dropped: it can tell nothing the flight's end has not, and at a high speed it could keep
//!   the node up for minutes. On a signal [`Predictor::abort`] stops the ensemble at its next
//!   slab and drops the rest.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::Instant;

use tokio::sync::mpsc;

use crate::config::PredictionParams;
use crate::downlink::gps::Geodetic;
use crate::flight::Flight;
use crate::flight::scatter::ScatterParams;
use crate::predict::{self, EnsembleOptions, Prediction};

/// Predictions that may wait for the publisher (they are rare: one per interval at most).
pub const RESULT_QUEUE_DEPTH: usize = 8;

/// What the predictor hands to the publisher.
#[derive(Debug, Clone)]
pub struct PredictionResult {
    /// Simulated time of the state the members started from, s.
    pub start_time_s: f64,
    /// Whether the flight had not burst yet at that time.
    pub burst_ahead: bool,
    /// The ensemble's statistics.
    pub prediction: Prediction,
    /// Wall time the ensemble took, s (for the log only: it is not deterministic).
    pub wall_s: f64,
}

/// Counts of what happened to the offers.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PredictorCounts {
    /// Ensembles flown and handed on.
    pub published: u64,
    /// Requests replaced by a newer one before they started, or refused while the burst's
    /// request waited.
    pub superseded: u64,
    /// Interval ensembles stopped, unfinished, for the burst's request.
    pub preempted: u64,
    /// Requests dropped or ensembles stopped at the end of the flight or on a signal.
    pub unfinished: u64,
    /// Ensembles that failed (a member's flight failed; logged).
    pub failed: u64,
}

struct Request {
    flight: Box<Flight>,
    at_burst: bool,
}

#[derive(Default)]
struct SlotState {
    pending: Option<Request>,
    /// Whether the ensemble being flown, if any, is the burst's.
    running: Option<bool>,
    /// The ensemble being flown was stopped for the burst's request.
    preempting: bool,
    closed: bool,
    aborted: bool,
    counts: PredictorCounts,
}

#[derive(Default)]
struct Shared {
    state: Mutex<SlotState>,
    ready: Condvar,
    /// Stops the ensemble being flown at its next slab.
    stop: AtomicBool,
}

/// The flight thread's end of the predictor: offers never wait.
#[derive(Clone)]
pub struct PredictionOffers {
    shared: Arc<Shared>,
    params: PredictionParams,
}

impl PredictionOffers {
    /// The simulated time of the first interval's prediction, s.
    pub fn first_due_s(&self) -> f64 {
        self.params.interval_s
    }

    /// The interval between predictions, s.
    pub fn interval_s(&self) -> f64 {
        self.params.interval_s
    }

    /// Whether a prediction is made right after burst.
    pub fn at_burst(&self) -> bool {
        self.params.at_burst
    }

    /// Offers a copy of `flight` to predict from (`at_burst`: the state right after burst,
    /// which a later offer does not replace). Returns at once.
    pub fn offer(&self, flight: &Flight, at_burst: bool) {
        let mut s = self.shared.state.lock().expect("predictor lock");
        if s.closed {
            return;
        }
        if let Some(p) = &s.pending {
            if p.at_burst && !at_burst {
                s.counts.superseded += 1;
                return;
            }
            s.counts.superseded += 1;
        }
        if at_burst && s.running == Some(false) {
            s.preempting = true;
            self.shared.stop.store(true, Ordering::Relaxed);
        }
        s.pending = Some(Request {
            flight: Box::new(flight.clone()),
            at_burst,
        });
        self.shared.ready.notify_one();
    }
}

/// The predictor thread.
pub struct Predictor {
    shared: Arc<Shared>,
    thread: std::thread::JoinHandle<()>,
}

impl Predictor {
    /// Starts the thread. `seed` is the config's; `site` the launch point; results go to
    /// `results` (the thread waits when it is full: it is not the flight).
    pub fn start(
        params: &PredictionParams,
        seed: u64,
        site: Geodetic,
        scatter: ScatterParams,
        results: mpsc::Sender<PredictionResult>,
    ) -> std::io::Result<(Self, PredictionOffers)> {
        let shared = Arc::new(Shared::default());
        let opts = EnsembleOptions {
            runs: params.runs,
            threads: params.threads,
            scatter: if scatter.is_none() {
                ScatterParams::ENSEMBLE
            } else {
                scatter
            },
            burst_scatter: params.burst_scatter,
            fluctuations: params.fluctuations,
            ..EnsembleOptions::default()
        };
        let thread = {
            let shared = shared.clone();
            std::thread::Builder::new()
                .name("predictor".into())
                .spawn(move || {
                    lowest_priority();
                    work(&shared, &opts, seed, site, &results)
                })?
        };
        let offers = PredictionOffers {
            shared: shared.clone(),
            params: params.clone(),
        };
        Ok((Self { shared, thread }, offers))
    }

    /// No more offers: the burst's ensemble, being flown or waiting, is finished and handed
    /// on; an interval's is stopped at its next slab, or dropped. The thread ends after that;
    /// the results channel closes with it. Returns whether the burst's is still to finish.
    pub fn close(&self) -> bool {
        let mut s = self.shared.state.lock().expect("predictor lock");
        s.closed = true;
        if s.pending.as_ref().is_some_and(|p| !p.at_burst) {
            s.pending = None;
            s.counts.unfinished += 1;
        }
        if s.running == Some(false) && !s.preempting {
            self.shared.stop.store(true, Ordering::Relaxed);
        }
        self.shared.ready.notify_one();
        s.running == Some(true) || s.pending.is_some()
    }

    /// No more offers, and nothing more flown: the ensemble being flown stops at its next
    /// slab, a waiting request is dropped.
    pub fn abort(&self) {
        let mut s = self.shared.state.lock().expect("predictor lock");
        s.closed = true;
        s.aborted = true;
        self.shared.stop.store(true, Ordering::Relaxed);
        if s.pending.take().is_some() {
            s.counts.unfinished += 1;
        }
        self.shared.ready.notify_one();
    }

    /// Waits for the thread and returns the counts.
    pub fn join(self) -> PredictorCounts {
        if self.thread.join().is_err() {
            tracing::error!("the predictor thread panicked");
        }
        self.shared.state.lock().expect("predictor lock").counts
    }
}

/// Nice 19 for the calling thread (Linux: niceness is per thread, and the threads it starts
/// inherit it). Elsewhere, or if refused, the thread keeps the normal priority.
fn lowest_priority() {
    #[cfg(target_os = "linux")]
    // SAFETY: plain system calls on the calling thread's own id; no memory is shared.
    unsafe {
        let tid = libc::syscall(libc::SYS_gettid) as libc::id_t;
        if libc::setpriority(libc::PRIO_PROCESS, tid, 19) != 0 {
            tracing::debug!("predictor: cannot lower its priority; it runs at the normal one");
        }
    }
}

fn work(
    shared: &Shared,
    opts: &EnsembleOptions,
    seed: u64,
    site: Geodetic,
    results: &mpsc::Sender<PredictionResult>,
) {
    loop {
        let request = {
            let mut s = shared.state.lock().expect("predictor lock");
            loop {
                if let Some(r) = s.pending.take() {
                    // Under the lock, so a burst's offer made from now on stops this one.
                    s.running = Some(r.at_burst);
                    s.preempting = false;
                    if !s.aborted {
                        shared.stop.store(false, Ordering::Relaxed);
                    }
                    break r;
                }
                if s.closed {
                    return;
                }
                s = shared.ready.wait(s).expect("predictor lock");
            }
        };
        let started = Instant::now();
        let mut start = *request.flight;
        if !opts.fluctuations {
            start.without_fluctuations();
        }
        let start_time_s = start.time_s();
        let burst_ahead = start.burst_time_s().is_none();
        let flown = predict::run_ensemble_until(
            &start.system().params,
            seed,
            Some(&start),
            opts,
            &|_| {},
            &shared.stop,
        );
        let mut s = shared.state.lock().expect("predictor lock");
        s.running = None;
        match flown {
            Ok(Some(members)) => {
                s.counts.published += 1;
                drop(s);
                let result = PredictionResult {
                    start_time_s,
                    burst_ahead,
                    prediction: predict::summarize(&members, site),
                    wall_s: started.elapsed().as_secs_f64(),
                };
                if results.blocking_send(result).is_err() {
                    return;
                }
            }
            // Stopped for the burst's offer, or by the flight's end or a signal.
            Ok(None) if s.preempting && !s.aborted => s.counts.preempted += 1,
            Ok(None) => s.counts.unfinished += 1,
            Err(e) => {
                s.counts.failed += 1;
                tracing::warn!("prediction from t = {start_time_s:.1} s failed: {e}");
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;
    use std::time::Duration;

    use super::*;

    /// The test suite's short flight: burst near 5 km, at Δt = 0.5 s.
    const SHORT: [&str; 4] = [
        "flight.balloon.model.gas.burst_diameter_m=1.7",
        "flight.balloon.model.gas.film.model=none",
        "flight.solver.dt_s=0.5",
        "seed=7",
    ];

    /// Three members on one thread, from the short flight 60 s after launch.
    fn start() -> (
        Predictor,
        PredictionOffers,
        mpsc::Receiver<PredictionResult>,
        Flight,
    ) {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("launch-config/default.yaml");
        let sets: Vec<String> = SHORT.iter().map(|s| s.to_string()).collect();
        let c = crate::config::load(&path, &sets).unwrap().config;
        let mut f = Flight::new(c.flight.clone(), c.seed).unwrap();
        while f.time_s() < 60.0 {
            f.step().unwrap();
        }
        let params = PredictionParams {
            runs: 3,
            threads: 1,
            ..c.prediction.clone()
        };
        let site = Geodetic {
            lat_deg: c.launch.latitude_deg,
            lon_deg: c.launch.longitude_deg,
            alt_m: c.launch.altitude_m,
        };
        let (tx, rx) = mpsc::channel(RESULT_QUEUE_DEPTH);
        let (p, offers) = Predictor::start(&params, c.seed, site, c.flight.scatter, tx).unwrap();
        (p, offers, rx, f)
    }

    /// Waits until an ensemble is being flown (the first offer has been taken).
    fn wait_running(p: &Predictor) {
        let t0 = Instant::now();
        while p.shared.state.lock().unwrap().running.is_none() {
            assert!(t0.elapsed() < Duration::from_secs(60), "nothing started");
            std::thread::sleep(Duration::from_millis(2));
        }
    }

    #[test]
    fn the_bursts_request_stops_an_interval_ensemble_and_is_flown_even_after_close() {
        let (p, offers, mut rx, f) = start();
        offers.offer(&f, false);
        wait_running(&p);
        offers.offer(&f, true);
        // Closed at once: the burst's request is still flown and handed on.
        assert!(p.close());
        let mut results = Vec::new();
        while let Some(r) = rx.blocking_recv() {
            results.push(r);
        }
        let counts = p.join();
        assert_eq!(
            counts,
            PredictorCounts {
                published: 1,
                preempted: 1,
                ..PredictorCounts::default()
            }
        );
        let [r] = &results[..] else {
            panic!("{results:?}")
        };
        // From the ascent, the prediction says where it bursts and lands.
        assert!(
            r.burst_ahead && (r.start_time_s - 60.0).abs() < 0.5,
            "{r:?}"
        );
        let burst = r.prediction.burst_altitude_m.as_ref().unwrap();
        assert!(burst.mean > 3000.0, "{burst:?}");
        assert_eq!((r.prediction.runs, r.prediction.landed), (3, 3));
        assert!(r.prediction.landing.is_some());
    }

    #[test]
    fn the_flights_end_stops_an_interval_ensemble() {
        let (p, offers, mut rx, f) = start();
        offers.offer(&f, false);
        wait_running(&p);
        offers.offer(&f, false);
        // Nothing of the burst's to finish: the node need not wait.
        assert!(!p.close());
        assert!(rx.blocking_recv().is_none());
        assert_eq!(
            p.join(),
            PredictorCounts {
                unfinished: 2,
                ..PredictorCounts::default()
            }
        );
    }

    #[test]
    fn abort_stops_the_ensemble_and_drops_what_waits() {
        let (p, offers, mut rx, f) = start();
        offers.offer(&f, false);
        wait_running(&p);
        // An interval's offer waits without stopping the one being flown.
        offers.offer(&f, false);
        p.abort();
        // Offers after the end are ignored.
        offers.offer(&f, true);
        assert!(rx.blocking_recv().is_none());
        assert_eq!(
            p.join(),
            PredictorCounts {
                unfinished: 2,
                ..PredictorCounts::default()
            }
        );
    }
}
