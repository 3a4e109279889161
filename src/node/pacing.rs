//! Pacing: when simulated instants are due on the wall clock, and whether the machine keeps up.
//!
//! Pacing decides only *when* steps run, never their length, so a flight is the same in every
//! mode; a machine that cannot keep up makes the run slower, never different.

use std::fmt;
use std::str::FromStr;
use std::time::{Duration, Instant};

/// How fast simulated time runs against the wall clock.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Speed {
    /// Simulated time locked to the wall clock times this factor (1 = real time).
    Factor(f64),
    /// As fast as the machine can go.
    Max,
}

impl fmt::Display for Speed {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Speed::Factor(x) => write!(f, "{x}"),
            Speed::Max => f.write_str("max"),
        }
    }
}

impl Speed {
    /// Slowest factor accepted: a thousandth of real time (one simulated tick of 0.1 s every
    /// 100 s of wall time). Smaller factors put deadlines beyond what a clock can hold.
    pub const MIN_FACTOR: f64 = 1e-3;
    /// Fastest factor accepted; beyond it a factor is no different from `max`.
    pub const MAX_FACTOR: f64 = 1e6;
}

impl FromStr for Speed {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        if s.eq_ignore_ascii_case("max") {
            return Ok(Speed::Max);
        }
        match s.parse::<f64>() {
            Ok(x) if (Self::MIN_FACTOR..=Self::MAX_FACTOR).contains(&x) => Ok(Speed::Factor(x)),
            _ => Err(format!(
                "speed `{s}`: expected a factor within [{}, {}] (1 = real time, 10, 100) or `max`",
                Self::MIN_FACTOR,
                Self::MAX_FACTOR
            )),
        }
    }
}

/// Maps simulated time to wall-clock deadlines.
#[derive(Debug, Clone)]
pub struct Pacer {
    speed: Speed,
    wall_origin: Instant,
    sim_origin_s: f64,
}

impl Pacer {
    /// Simulated time `sim_origin_s` is due at `wall_origin`.
    pub fn new(speed: Speed, wall_origin: Instant, sim_origin_s: f64) -> Self {
        Self {
            speed,
            wall_origin,
            sim_origin_s,
        }
    }

    /// The requested speed.
    pub fn speed(&self) -> Speed {
        self.speed
    }

    /// When simulated time `sim_s` is due; `None` at maximum speed (always due).
    pub fn deadline(&self, sim_s: f64) -> Option<Instant> {
        match self.speed {
            Speed::Max => None,
            Speed::Factor(x) => {
                let wall = ((sim_s - self.sim_origin_s) / x).max(0.0);
                Some(self.wall_origin + Duration::from_secs_f64(wall))
            }
        }
    }

    /// The speed achieved so far: simulated seconds per wall second.
    pub fn achieved_factor(&self, sim_s: f64, now: Instant) -> f64 {
        let wall = now
            .saturating_duration_since(self.wall_origin)
            .as_secs_f64();
        if wall <= 0.0 {
            f64::INFINITY
        } else {
            (sim_s - self.sim_origin_s) / wall
        }
    }
}

/// Watches the lag behind the pacer's deadlines and says when to warn that the machine cannot
/// keep up (at most once per `every` of wall time, and only past `threshold` of lag).
#[derive(Debug, Clone)]
pub struct LagMonitor {
    threshold: Duration,
    every: Duration,
    last_warning: Option<Instant>,
    /// Largest lag seen.
    pub max_lag: Duration,
}

impl LagMonitor {
    /// Warn past `threshold` of lag, at most once per `every`.
    pub fn new(threshold: Duration, every: Duration) -> Self {
        Self {
            threshold,
            every,
            last_warning: None,
            max_lag: Duration::ZERO,
        }
    }

    /// Records that an instant due at `deadline` was reached at `now`; returns the lag when a
    /// warning is due.
    pub fn observe(&mut self, deadline: Instant, now: Instant) -> Option<Duration> {
        let lag = now.saturating_duration_since(deadline);
        self.max_lag = self.max_lag.max(lag);
        if lag < self.threshold {
            return None;
        }
        if self
            .last_warning
            .is_some_and(|t| now.duration_since(t) < self.every)
        {
            return None;
        }
        self.last_warning = Some(now);
        Some(lag)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn speed_parses_factors_and_max_and_explains_bad_values() {
        assert_eq!("max".parse::<Speed>().unwrap(), Speed::Max);
        assert_eq!("10".parse::<Speed>().unwrap(), Speed::Factor(10.0));
        let err = "-1".parse::<Speed>().unwrap_err();
        assert!(err.contains("-1") && err.contains("max"), "{err}");
        assert!("fast".parse::<Speed>().is_err());
    }

    #[test]
    fn speed_1e_20_is_refused_not_a_panic_later() {
        let err = "1e-20".parse::<Speed>().unwrap_err();
        assert!(err.contains("0.001"), "{err}");
        assert!("1e300".parse::<Speed>().is_err());
        let p = Pacer::new("0.001".parse().unwrap(), Instant::now(), 0.0);
        assert!(p.deadline(1e6).is_some());
    }

    #[test]
    fn deadlines_scale_with_speed() {
        let t0 = Instant::now();
        let p = Pacer::new(Speed::Factor(100.0), t0, 5.0);
        assert_eq!(p.deadline(5.0), Some(t0));
        assert_eq!(p.deadline(605.0), Some(t0 + Duration::from_secs(6)));
        assert_eq!(Pacer::new(Speed::Max, t0, 0.0).deadline(1e9), None);
    }

    #[test]
    fn lag_warnings_are_rate_limited() {
        let t0 = Instant::now();
        let mut m = LagMonitor::new(Duration::from_millis(500), Duration::from_secs(5));
        assert_eq!(m.observe(t0, t0 + Duration::from_millis(100)), None);
        assert!(m.observe(t0, t0 + Duration::from_secs(1)).is_some());
        assert_eq!(
            m.observe(t0, t0 + Duration::from_secs(2)),
            None,
            "second warning too soon"
        );
        assert!(m.observe(t0, t0 + Duration::from_secs(7)).is_some());
        assert_eq!(m.max_lag, Duration::from_secs(7));
    }
}
