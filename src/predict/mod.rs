//! Landing prediction: a seeded Monte Carlo ensemble of whole flights with the full train's
//! dynamics, each member drawing its burst diameter, drag, fill and mean-wind error
//! ([`crate::flight::scatter`]), flown on all cores; and the statistics of where they burst
//! and land (mean, 50 % and 95 % ellipses).
//!
//! # Design
//! - A member is an ordinary [`Flight`]: built from the config with its own seed (from launch),
//!   or a copy of a flight in progress given a fresh draw of what is still ahead
//!   ([`Flight::rescatter`]). Nothing here is a reduced model.
//! - Members run on scoped threads taking the next index from a shared counter; results are
//!   kept by index, so the ensemble is the same whatever the number of threads.
//! - Pure apart from the threads: no I/O, no clock.

pub mod plot;

use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use serde::Serialize;

use crate::downlink::gps::{Geodetic, local_to_geodetic};
use crate::flight::scatter::ScatterParams;
use crate::flight::{Flight, FlightError, FlightParams, StepOutcome};

/// How to fly an ensemble.
#[derive(Debug, Clone, PartialEq)]
pub struct EnsembleOptions {
    /// Members.
    pub runs: usize,
    /// Worker threads (at least 1).
    pub threads: usize,
    /// The scatter each member draws.
    pub scatter: ScatterParams,
    /// Scatter the burst diameter too (Weibull, [`crate::flight::descent`]).
    pub burst_scatter: bool,
    /// Keep the config's fluctuation models (gusts, vertical air motion, the wake); off, a
    /// member flies the mean wind and its error only, about six times faster.
    pub fluctuations: bool,
    /// Nominal slab length of members that fly without the fluctuation models, s (default:
    /// `1.0`; never shorter than the config's). Without gusts, vertical air motion and wake
    /// the flight is smooth between its events, which keep their own short slabs
    /// (`flight.event_step_s`): the default flight then bursts at the same 34 336.1 m and
    /// lands at the same point to 0.1 m at slabs of 0.1, 0.2, 0.4 and 1 s, in half the time
    /// at 1 s (the flight bench's `--window 0 9000` with the models off and
    /// `flight.solver.dt_s` set). Members that fly the fluctuation models keep the config's
    /// slab, which their 2 Hz gusts need.
    pub smooth_slab_s: f64,
    /// Elements of each line of members that fly without the fluctuation models, at most
    /// (default: `4`; a line with fewer keeps its own). The smooth flight's landing does not
    /// depend on how finely the line is cut: the default flight at 1 s slabs bursts at the
    /// same 34 336.1 m and lands at the same point to 0.1 m with 20, 8 and 4 elements (the
    /// flight bench's `--window 0 9000` with the models off and `flight.string.elements` set),
    /// and a 20-element line's slack modes after the burst were most of a member's time.
    /// Members started from a flight in progress keep that flight's lines.
    pub smooth_line_elements: usize,
    /// Interval of the tracks kept for the plot, s of simulated time.
    pub track_interval_s: f64,
    /// A member that has not landed by this simulated time is given up, s.
    pub max_time_s: f64,
}

impl Default for EnsembleOptions {
    fn default() -> Self {
        Self {
            runs: 100,
            threads: std::thread::available_parallelism().map_or(1, |n| n.get()),
            scatter: ScatterParams::ENSEMBLE,
            burst_scatter: false,
            fluctuations: false,
            smooth_slab_s: 1.0,
            smooth_line_elements: 4,
            track_interval_s: 30.0,
            max_time_s: 6.0 * 3600.0,
        }
    }
}

impl EnsembleOptions {
    /// The slab of a member without the fluctuation models whose config has `config_dt_s`.
    fn smooth_slab(&self, config_dt_s: f64) -> f64 {
        config_dt_s.max(self.smooth_slab_s)
    }
}

/// The seed of member `index` of an ensemble whose config has seed `base`.
pub fn member_seed(base: u64, index: usize) -> u64 {
    base.wrapping_add(1 + index as u64)
}

/// One member's flight.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Member {
    /// Its seed.
    pub seed: u64,
    /// Burst time, s, and altitude of the ball above the launch point, m (none: it had
    /// burst before the ensemble started, or never did).
    pub burst: Option<(f64, f64)>,
    /// Landing time, s, and position east, north of the launch point, m (none: not landed
    /// by [`EnsembleOptions::max_time_s`]).
    pub landing: Option<(f64, [f64; 2])>,
    /// The radio's positions (east, north, up; m) every [`EnsembleOptions::track_interval_s`].
    #[serde(skip)]
    pub track: Vec<[f64; 3]>,
}

/// Why an ensemble failed.
#[derive(Debug, thiserror::Error)]
pub enum PredictError {
    /// A member could not be built or flown.
    #[error("ensemble member {index} (seed {seed}): {source}")]
    Member {
        /// Its index.
        index: usize,
        /// Its seed.
        seed: u64,
        /// What failed.
        source: FlightError,
    },
    /// Nothing to fly.
    #[error("--runs must be at least 3 (a prediction ellipse needs three members), got {0}")]
    TooFewRuns(usize),
}

/// The flight parameters every member flies: `params` with the ensemble's scatter and, unless
/// asked to keep them, without the fluctuation models.
pub fn member_params(params: &FlightParams, opts: &EnsembleOptions) -> FlightParams {
    let mut p = params.clone();
    p.scatter = opts.scatter;
    p.descent.burst_scatter = opts.burst_scatter;
    if !opts.fluctuations {
        p.wind.gusts.enabled = false;
        p.wind.vertical.enabled = false;
        p.balloon.wake.enabled = false;
        p.solver.dt_s = opts.smooth_slab(p.solver.dt_s);
        // Only lines already resolved from a `train` list (as the config loader leaves them):
        // `Flight::new` would rebuild them from the list.
        if p.train.is_none() {
            let n = opts.smooth_line_elements.max(1);
            p.string.elements = p.string.elements.min(n);
            for seg in &mut p.payloads {
                seg.line.elements = seg.line.elements.min(n);
            }
        }
    }
    p
}

/// Flies one member to its landing (or `max_time_s`), keeping its track; none if `stop` was
/// raised first.
fn fly(
    mut f: Flight,
    opts: &EnsembleOptions,
    stop: &AtomicBool,
) -> Result<Option<Member>, FlightError> {
    let mut burst = None;
    let mut landing = None;
    let mut track = Vec::new();
    let mut next_track = f.time_s();
    let sample = |f: &Flight| {
        let q = f.solver().positions();
        [q[0], q[1], q[2]]
    };
    while landing.is_none() && f.time_s() < opts.max_time_s {
        if stop.load(Ordering::Relaxed) {
            return Ok(None);
        }
        while f.time_s() >= next_track {
            track.push(sample(&f));
            next_track += opts.track_interval_s;
        }
        match f.step()? {
            StepOutcome::Burst {
                time_s, altitude_m, ..
            } => burst = Some((time_s, altitude_m)),
            StepOutcome::Landed(l) => {
                landing = Some((l.time_s, [l.position_m[0], l.position_m[1]]))
            }
            _ => {}
        }
    }
    track.push(sample(&f));
    Ok(Some(Member {
        seed: f.seed(),
        burst,
        landing,
        track,
    }))
}

/// Flies the ensemble: from launch (`start` none: each member built from `params` with
/// [`member_seed`]), or from a copy of the flight `start` in progress, each copy given its
/// member's draw of what is still ahead. `progress` is told each member that finishes.
pub fn run_ensemble(
    params: &FlightParams,
    base_seed: u64,
    start: Option<&Flight>,
    opts: &EnsembleOptions,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Vec<Member>, PredictError> {
    let never = AtomicBool::new(false);
    run_ensemble_until(params, base_seed, start, opts, progress, &never)
        .map(|m| m.expect("never stopped"))
}

/// As [`run_ensemble`], giving up as soon as `stop` is raised (checked at every slab of every
/// member): then none.
pub fn run_ensemble_until(
    params: &FlightParams,
    base_seed: u64,
    start: Option<&Flight>,
    opts: &EnsembleOptions,
    progress: &(dyn Fn(usize) + Sync),
    stop: &AtomicBool,
) -> Result<Option<Vec<Member>>, PredictError> {
    if opts.runs < 3 {
        return Err(PredictError::TooFewRuns(opts.runs));
    }
    let member = member_params(params, opts);
    let next = AtomicUsize::new(0);
    let failed = AtomicBool::new(false);
    let done = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<Result<Member, PredictError>>>> =
        Mutex::new((0..opts.runs).map(|_| None).collect());
    std::thread::scope(|scope| {
        for _ in 0..opts.threads.clamp(1, opts.runs) {
            scope.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    if i >= opts.runs || failed.load(Ordering::Relaxed) {
                        break;
                    }
                    let seed = member_seed(base_seed, i);
                    let flight = match start {
                        None => Flight::new(member.clone(), seed),
                        Some(f) => {
                            let mut f = f.clone();
                            f.rescatter(&opts.scatter, opts.burst_scatter, seed);
                            // Its own gusts ahead, not the flight's; without any, the
                            // members' longer slab.
                            let dt = opts.smooth_slab(f.system().params.solver.dt_s);
                            f.reseed_fluctuations(seed).and_then(|()| {
                                if !f.has_fluctuations() {
                                    f.set_nominal_slab(dt)?;
                                }
                                Ok(f)
                            })
                        }
                    };
                    let r = flight.and_then(|f| fly(f, opts, stop));
                    let r = match r {
                        Ok(None) => break,
                        Ok(Some(m)) => Ok(m),
                        Err(e) => Err(e),
                    };
                    let r = r.map_err(|source| {
                        failed.store(true, Ordering::Relaxed);
                        PredictError::Member {
                            index: i,
                            seed,
                            source,
                        }
                    });
                    results.lock().unwrap()[i] = Some(r);
                    progress(done.fetch_add(1, Ordering::Relaxed) + 1);
                }
            });
        }
    });
    if stop.load(Ordering::Relaxed) {
        return Ok(None);
    }
    let mut out = Vec::with_capacity(opts.runs);
    for r in results.into_inner().unwrap() {
        match r {
            Some(r) => out.push(r?),
            // Skipped after another member failed; that failure is returned below.
            None => continue,
        }
    }
    Ok(Some(out))
}

/// Mean, standard deviation and range of a sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Spread {
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation.
    pub sd: f64,
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
}

impl Spread {
    /// The spread of `values` (none when empty).
    pub fn of(values: &[f64]) -> Option<Self> {
        if values.is_empty() {
            return None;
        }
        let n = values.len() as f64;
        let mean = values.iter().sum::<f64>() / n;
        let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
        Some(Self {
            mean,
            sd: var.sqrt(),
            min: values.iter().copied().fold(f64::INFINITY, f64::min),
            max: values.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        })
    }
}

/// A prediction ellipse of the landing: the region that holds the sonde's own landing with
/// probability p, given the members' landing points under a bivariate normal law. The
/// semi-axes are √(λ·k) with λ the eigenvalues of the members' sample covariance and
/// k = (n + 1)(n − 1)/n · ((1 − p)^(−2/(n − 2)) − 1) for n points: Hotelling's prediction
/// region for a new draw, whose F(2, n − 2) quantile has that closed form. It allows for the
/// mean and covariance being estimated from n members: for n = 8 and p = 0.95, k = 13.5
/// against the χ² quantile −2·ln(1 − p) = 5.99 it tends to as n grows (6.3 at n = 100).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Ellipse {
    /// Probability p that a landing falls inside.
    pub probability: f64,
    /// Semi-major axis, m.
    pub semi_major_m: f64,
    /// Semi-minor axis, m.
    pub semi_minor_m: f64,
    /// Bearing of the major axis, degrees clockwise from north, in [0, 180).
    pub major_axis_bearing_deg: f64,
    /// Half the ellipse's extent in latitude, degrees.
    pub half_extent_lat_deg: f64,
    /// Half the ellipse's extent in longitude, degrees.
    pub half_extent_lon_deg: f64,
}

/// The landing points' statistics.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LandingSpread {
    /// Mean landing point east and north of the launch point, m.
    pub mean_east_m: f64,
    /// See `mean_east_m`.
    pub mean_north_m: f64,
    /// Mean landing point, WGS84 latitude, degrees.
    pub mean_lat_deg: f64,
    /// Mean landing point, WGS84 longitude, degrees.
    pub mean_lon_deg: f64,
    /// Standard deviation east, m.
    pub sd_east_m: f64,
    /// Standard deviation north, m.
    pub sd_north_m: f64,
    /// East–north correlation.
    pub correlation: f64,
    /// Landing points the statistics are made of (at least 3).
    pub points: usize,
    /// The 50 % ellipse.
    pub ellipse_50: Ellipse,
    /// The 95 % ellipse.
    pub ellipse_95: Ellipse,
}

/// The squared-Mahalanobis radius k of the prediction ellipse of probability `p` from `n`
/// points (see [`Ellipse`]); `n` must be at least 3.
pub fn prediction_ellipse_k(probability: f64, n: usize) -> f64 {
    let n = n as f64;
    (n + 1.0) * (n - 1.0) / n * ((1.0 - probability).powf(-2.0 / (n - 2.0)) - 1.0)
}

/// What `predict` reports.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Prediction {
    /// Members flown.
    pub runs: usize,
    /// Members that landed.
    pub landed: usize,
    /// Burst altitudes above the launch point, m (of the members that burst while flown).
    pub burst_altitude_m: Option<Spread>,
    /// Burst times, s.
    pub burst_time_s: Option<Spread>,
    /// Landing times, s.
    pub landing_time_s: Option<Spread>,
    /// Where they landed (none: fewer than three landed).
    pub landing: Option<LandingSpread>,
}

/// Sample covariance (cee, cen, cnn) of points.
fn covariance(points: &[[f64; 2]]) -> ([f64; 2], [f64; 3]) {
    let n = points.len() as f64;
    let m = [0, 1].map(|k| points.iter().map(|p| p[k]).sum::<f64>() / n);
    let mut c = [0.0; 3];
    for p in points {
        let (e, nn) = (p[0] - m[0], p[1] - m[1]);
        c[0] += e * e;
        c[1] += e * nn;
        c[2] += nn * nn;
    }
    let d = (n - 1.0).max(1.0);
    (m, c.map(|x| x / d))
}

/// The `probability` ellipse of covariance `c` (cee, cen, cnn), with metres per degree of
/// latitude and longitude at the mean point.
fn ellipse(c: [f64; 3], probability: f64, n: usize, m_per_deg: [f64; 2]) -> Ellipse {
    let k = prediction_ellipse_k(probability, n);
    let (a, b, d) = (c[0], c[1], c[2]);
    let mid = 0.5 * (a + d);
    let rad = (0.25 * (a - d).powi(2) + b * b).sqrt();
    let (l1, l2) = (mid + rad, (mid - rad).max(0.0));
    // Angle of the major axis from east, counter-clockwise; bearing is from north, clockwise.
    let theta = 0.5 * (2.0 * b).atan2(a - d);
    let bearing = (90.0 - theta.to_degrees()).rem_euclid(180.0);
    Ellipse {
        probability,
        semi_major_m: (l1 * k).sqrt(),
        semi_minor_m: (l2 * k).sqrt(),
        major_axis_bearing_deg: bearing,
        half_extent_lat_deg: (d * k).sqrt() / m_per_deg[0],
        half_extent_lon_deg: (a * k).sqrt() / m_per_deg[1],
    }
}

/// The statistics of an ensemble launched from `site`.
pub fn summarize(members: &[Member], site: Geodetic) -> Prediction {
    let bursts: Vec<(f64, f64)> = members.iter().filter_map(|m| m.burst).collect();
    let landings: Vec<(f64, [f64; 2])> = members.iter().filter_map(|m| m.landing).collect();
    let points: Vec<[f64; 2]> = landings.iter().map(|l| l.1).collect();
    let landing = (points.len() >= 3).then(|| {
        let (m, c) = covariance(&points);
        let g = local_to_geodetic(site, [m[0], m[1], 0.0]);
        // Metres per degree at the mean point, from the geodetic conversion itself.
        let north = local_to_geodetic(site, [m[0], m[1] + 1000.0, 0.0]);
        let east = local_to_geodetic(site, [m[0] + 1000.0, m[1], 0.0]);
        let m_per_deg = [
            1000.0 / (north.lat_deg - g.lat_deg),
            1000.0 / (east.lon_deg - g.lon_deg),
        ];
        let (se, sn) = (c[0].sqrt(), c[2].sqrt());
        LandingSpread {
            mean_east_m: m[0],
            mean_north_m: m[1],
            mean_lat_deg: g.lat_deg,
            mean_lon_deg: g.lon_deg,
            sd_east_m: se,
            sd_north_m: sn,
            correlation: if se * sn > 0.0 { c[1] / (se * sn) } else { 0.0 },
            points: points.len(),
            ellipse_50: ellipse(c, 0.5, points.len(), m_per_deg),
            ellipse_95: ellipse(c, 0.95, points.len(), m_per_deg),
        }
    });
    Prediction {
        runs: members.len(),
        landed: landings.len(),
        burst_altitude_m: Spread::of(&bursts.iter().map(|b| b.1).collect::<Vec<_>>()),
        burst_time_s: Spread::of(&bursts.iter().map(|b| b.0).collect::<Vec<_>>()),
        landing_time_s: Spread::of(&landings.iter().map(|l| l.0).collect::<Vec<_>>()),
        landing,
    }
}

/// Whether `point` (east, north, m) lies inside the prediction ellipse of probability `p`:
/// its squared Mahalanobis distance from the members' mean is at most
/// [`prediction_ellipse_k`].
pub fn inside_ellipse(spread: &LandingSpread, probability: f64, point: [f64; 2]) -> bool {
    let offset = [
        point[0] - spread.mean_east_m,
        point[1] - spread.mean_north_m,
    ];
    let m2 = mahalanobis2(
        spread.sd_east_m,
        spread.sd_north_m,
        spread.correlation,
        offset,
    );
    // A degenerate spread gives NaN or infinity: outside.
    m2 <= prediction_ellipse_k(probability, spread.points)
}

/// Squared Mahalanobis distance of `offset_m` (east, north, m, from the landing mean) under
/// a spread of standard deviations `sd_east_m`, `sd_north_m` and their `correlation`; NaN or
/// infinite when the spread is degenerate.
pub fn mahalanobis2(sd_east_m: f64, sd_north_m: f64, correlation: f64, offset_m: [f64; 2]) -> f64 {
    let (x, y) = (offset_m[0] / sd_east_m, offset_m[1] / sd_north_m);
    let r = correlation;
    (x * x - 2.0 * r * x * y + y * y) / (1.0 - r * r)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn site() -> Geodetic {
        Geodetic {
            lat_deg: 60.0,
            lon_deg: 25.0,
            alt_m: 0.0,
        }
    }

    fn member(landing: [f64; 2]) -> Member {
        Member {
            seed: 0,
            burst: Some((5000.0, 33_000.0)),
            landing: Some((7000.0, landing)),
            track: Vec::new(),
        }
    }

    #[test]
    fn ellipses_of_a_tilted_normal_cloud_hold_their_share_of_points() {
        // A deterministic cloud: sd 3 km along 30° east of north, 1 km across.
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(3);
        let normal = crate::physics::normal;
        let (s, c) = (30f64.to_radians().sin(), 30f64.to_radians().cos());
        let members: Vec<Member> = (0..4000)
            .map(|_| {
                let (u, v) = (3000.0 * normal(&mut rng), 1000.0 * normal(&mut rng));
                member([10_000.0 + u * s + v * c, -5_000.0 + u * c - v * s])
            })
            .collect();
        let p = summarize(&members, site());
        let l = p.landing.unwrap();
        println!("{l:?}");
        assert!((l.ellipse_95.major_axis_bearing_deg - 30.0).abs() < 2.0);
        let k95 = prediction_ellipse_k(0.95, members.len()).sqrt();
        assert!((l.ellipse_95.semi_major_m / (3000.0 * k95) - 1.0).abs() < 0.05);
        assert!((l.ellipse_95.semi_minor_m / (1000.0 * k95) - 1.0).abs() < 0.05);
        for (prob, want) in [(0.5, 0.5), (0.95, 0.95)] {
            let inside = members
                .iter()
                .filter(|m| inside_ellipse(&l, prob, m.landing.unwrap().1))
                .count() as f64
                / members.len() as f64;
            assert!((inside - want).abs() < 0.02, "{prob}: {inside}");
        }
        // About 111.4 km per degree of latitude, 55.8 km per degree of longitude at 60° N.
        let lat = l.ellipse_95.half_extent_lat_deg * 111_400.0;
        let lon = l.ellipse_95.half_extent_lon_deg * 55_800.0;
        let (se, sn) = (l.sd_east_m * k95, l.sd_north_m * k95);
        assert!((lat / sn - 1.0).abs() < 0.01 && (lon / se - 1.0).abs() < 0.01);
        assert_eq!(p.burst_altitude_m.unwrap().mean, 33_000.0);
    }

    #[test]
    fn a_member_from_a_flight_in_progress_meets_gusts_of_its_own() {
        let mut params = FlightParams::default();
        params.wind.gusts.enabled = true;
        let mut f = Flight::new(params, 3).unwrap();
        while f.time_s() < 5.0 {
            f.step().unwrap();
        }
        let fly = |mut m: Flight| {
            while m.time_s() < 40.0 {
                m.step().unwrap();
            }
            m.solver().positions()[..3].to_vec()
        };
        let reseeded = |seed| {
            let mut m = f.clone();
            m.reseed_fluctuations(seed).unwrap();
            fly(m)
        };
        let (same, a, a_again, b) = (fly(f.clone()), reseeded(11), reseeded(11), reseeded(12));
        assert_eq!(a, a_again, "a member's gusts follow from its seed");
        for other in [&same, &b] {
            let d: f64 = (0..3)
                .map(|k| (a[k] - other[k]).powi(2))
                .sum::<f64>()
                .sqrt();
            assert!(d > 0.05, "{a:?} vs {other:?}: {d} m");
        }
    }

    #[test]
    fn the_prediction_ellipse_widens_small_ensembles_and_tends_to_chi_square() {
        // Hotelling's prediction region: (n+1)(n-1)/(n(n-2)) * 2 * F(2, n-2; p), with
        // F(2, 6; 0.95) = 5.143 from the tables.
        let n8 = 2.0 * 9.0 * 7.0 / (8.0 * 6.0) * 5.143;
        assert!((prediction_ellipse_k(0.95, 8) / n8 - 1.0).abs() < 1e-3);
        let chi2 = -2.0 * 0.05f64.ln();
        assert!((prediction_ellipse_k(0.95, 100_000) / chi2 - 1.0).abs() < 1e-3);
        assert!(prediction_ellipse_k(0.95, 100) > chi2);
        // Its coverage of a new draw, by simulation: 8 normal points, then a ninth.
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(5);
        let normal = crate::physics::normal;
        let trials = 20_000;
        let mut inside = 0;
        for _ in 0..trials {
            let members: Vec<Member> = (0..8)
                .map(|_| member([normal(&mut rng), 0.5 * normal(&mut rng)]))
                .collect();
            let l = summarize(&members, site()).landing.unwrap();
            if inside_ellipse(&l, 0.95, [normal(&mut rng), 0.5 * normal(&mut rng)]) {
                inside += 1;
            }
        }
        let share = inside as f64 / trials as f64;
        assert!((share - 0.95).abs() < 0.005, "{share}");
    }

    #[test]
    fn smooth_members_fly_coarser_lines_and_fluctuating_members_the_configs() {
        let mut params = FlightParams::default();
        params.string.elements = 20;
        params.payloads.push(crate::flight::train::PayloadSegment {
            payload: crate::flight::train::PayloadParams::default(),
            line: crate::flight::params::StringParams {
                elements: 3,
                ..Default::default()
            },
        });
        let opts = EnsembleOptions::default();
        let m = member_params(&params, &opts);
        assert_eq!(m.string.elements, opts.smooth_line_elements);
        // A line already coarser keeps its own.
        assert_eq!(m.payloads[0].line.elements, 3);
        let m = member_params(
            &params,
            &EnsembleOptions {
                fluctuations: true,
                ..opts
            },
        );
        assert_eq!((m.string.elements, m.payloads[0].line.elements), (20, 3));
    }

    #[test]
    fn too_few_runs_are_refused() {
        let opts = EnsembleOptions {
            runs: 2,
            ..Default::default()
        };
        let e = run_ensemble(&FlightParams::default(), 1, None, &opts, &|_| {}).unwrap_err();
        assert!(e.to_string().contains("--runs"), "{e}");
    }
}
