//! Acceleration flag: the radio's acceleration against a configurable limit, as a peak and an
//! exceeded flag per frame second and as exceedance events (start, end, peak), computed
//! incrementally from the fine-rate truth acceleration of the flight.
//!
//! Which acceleration is compared is configurable:
//! - `kinematic`: |ẍ|, the magnitude of the radio's acceleration in the inertial frame (0 at
//!   rest or in steady ascent);
//! - `specific_force` (the default): |ẍ − g|, what an accelerometer on the radio reads (1 g at
//!   rest, pointing up). This is what the sensor boom and the electronics feel, and what
//!   published radiosonde accelerometer records report (for example "above 5 g in strong
//!   turbulence", Marlton et al. 2015). Because it reads 1 g at rest, a specific-force limit
//!   must be above 1 g to mean anything; the default is 2 g.
//!
//! Crossings are located by linear interpolation between the samples either side, so event
//! start and end are accurate to well within one sample spacing; peaks are the largest sample.
//! There is no hysteresis: every crossing of the limit opens or closes an event.

use std::collections::VecDeque;

use serde::Deserialize;

/// Standard gravity, m/s², the size of 1 g.
pub const STANDARD_GRAVITY_MPS2: f64 = 9.80665;

/// Unit of the configured limit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AccelUnit {
    /// m/s².
    Mps2,
    /// Multiples of standard gravity, 9.80665 m/s².
    #[default]
    G,
}

/// Which acceleration is compared with the limit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AccelQuantity {
    /// |ẍ|, the radio's inertial acceleration.
    Kinematic,
    /// |ẍ − g|, what an accelerometer on the radio reads.
    #[default]
    SpecificForce,
}

/// The launch config's `downlink.accel_flag` block.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AccelFlagConfig {
    /// The limit, in `unit` (default: `2.0`).
    pub limit: f64,
    /// `g` or `mps2` (default: `g`).
    pub unit: AccelUnit,
    /// `specific_force` or `kinematic` (default: `specific_force`).
    pub quantity: AccelQuantity,
    /// Length of one frame's interval, s (default: `1.0`, one RS41 frame per second).
    pub frame_period_s: f64,
    /// Simulation time at which frame 0's interval starts, s (default: `0.0`).
    pub frame_epoch_s: f64,
    /// Limit of the per-frame ground truth on |ẍ − g|, in `unit` (default: `limit` when
    /// `quantity` is `specific_force`, else `limit` + 1 g).
    pub specific_force_limit: Option<f64>,
    /// Limit of the per-frame ground truth on |ẍ|, in `unit` (default: `limit` when `quantity`
    /// is `kinematic`, else `limit` − 1 g, floored at 0.1 g). The truth of the configured
    /// quantity always uses `limit`, so it agrees with the downlink's flag.
    pub kinematic_limit: Option<f64>,
}

impl Default for AccelFlagConfig {
    fn default() -> Self {
        Self {
            limit: 2.0,
            unit: AccelUnit::G,
            quantity: AccelQuantity::SpecificForce,
            frame_period_s: 1.0,
            frame_epoch_s: 0.0,
            specific_force_limit: None,
            kinematic_limit: None,
        }
    }
}

impl AccelFlagConfig {
    /// The limits of the per-frame truth of both quantities, m/s² (specific force, kinematic).
    pub fn truth_limits_mps2(&self) -> (f64, f64) {
        let scale = match self.unit {
            AccelUnit::Mps2 => 1.0,
            AccelUnit::G => STANDARD_GRAVITY_MPS2,
        };
        let limit = self.limit_mps2();
        let g = STANDARD_GRAVITY_MPS2;
        let (sf, kin) = match self.quantity {
            AccelQuantity::SpecificForce => (limit, (limit - g).max(0.1 * g)),
            AccelQuantity::Kinematic => (limit + g, limit),
        };
        (
            self.specific_force_limit.map_or(sf, |v| v * scale),
            self.kinematic_limit.map_or(kin, |v| v * scale),
        )
    }

    /// The limit in m/s².
    pub fn limit_mps2(&self) -> f64 {
        match self.unit {
            AccelUnit::Mps2 => self.limit,
            AccelUnit::G => self.limit * STANDARD_GRAVITY_MPS2,
        }
    }

    /// Checks every field, naming the first one out of range.
    pub fn validate(&self) -> Result<(), AccelFlagError> {
        let bad = |key, value, requirement| {
            Err(AccelFlagError::Invalid {
                key,
                value,
                requirement,
            })
        };
        if !(self.limit.is_finite() && self.limit > 0.0) {
            return bad("limit", self.limit, "must be finite and > 0");
        }
        if !(self.frame_period_s.is_finite() && self.frame_period_s > 0.0) {
            return bad(
                "frame_period_s",
                self.frame_period_s,
                "must be finite and > 0",
            );
        }
        if !self.frame_epoch_s.is_finite() {
            return bad("frame_epoch_s", self.frame_epoch_s, "must be finite");
        }
        for (key, value) in [
            ("specific_force_limit", self.specific_force_limit),
            ("kinematic_limit", self.kinematic_limit),
        ] {
            if let Some(v) = value
                && !(v.is_finite() && v > 0.0)
            {
                return bad(key, v, "must be finite and > 0");
            }
        }
        let configured = match self.quantity {
            AccelQuantity::SpecificForce => ("specific_force_limit", self.specific_force_limit),
            AccelQuantity::Kinematic => ("kinematic_limit", self.kinematic_limit),
        };
        if let (key, Some(v)) = configured
            && v != self.limit
        {
            return bad(
                key,
                v,
                "must equal `limit` (or be left out) for the configured quantity",
            );
        }
        Ok(())
    }
}

/// Why the flagger rejected its configuration or a sample.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AccelFlagError {
    /// A configuration field out of range.
    #[error("accel_flag.{key} = {value}: {requirement}")]
    Invalid {
        /// The field.
        key: &'static str,
        /// Its value.
        value: f64,
        /// What it must satisfy.
        requirement: &'static str,
    },
    /// Samples must come in strictly increasing time.
    #[error(
        "acceleration sample at t = {t_s} s does not follow the previous one at {previous_s} s"
    )]
    TimeNotIncreasing {
        /// The sample's time.
        t_s: f64,
        /// The previous sample's time.
        previous_s: f64,
    },
    /// A NaN or infinite value.
    #[error("acceleration sample at t = {t_s} s: {quantity} is not finite")]
    NonFinite {
        /// The sample's time.
        t_s: f64,
        /// What was not finite.
        quantity: &'static str,
    },
}

/// One truth sample of the radio's motion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AccelSample {
    /// Simulation time, s.
    pub t_s: f64,
    /// Inertial acceleration ẍ (east, north, up), m/s².
    pub kinematic_mps2: [f64; 3],
    /// Local gravitational acceleration (magnitude, pointing down), m/s².
    pub gravity_mps2: f64,
}

impl AccelSample {
    /// A sample under standard gravity.
    pub fn new(t_s: f64, kinematic_mps2: [f64; 3]) -> Self {
        Self {
            t_s,
            kinematic_mps2,
            gravity_mps2: STANDARD_GRAVITY_MPS2,
        }
    }

    /// Magnitude of the selected quantity, m/s².
    pub fn magnitude_mps2(&self, quantity: AccelQuantity) -> f64 {
        let [x, y, z] = self.kinematic_mps2;
        // ẍ − g with g = (0, 0, −g): the vertical component gains +g.
        let z = match quantity {
            AccelQuantity::Kinematic => z,
            AccelQuantity::SpecificForce => z + self.gravity_mps2,
        };
        (x * x + y * y + z * z).sqrt()
    }
}

/// The flag for one frame's interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameAccel {
    /// Frame index: the interval is [epoch + index·period, epoch + (index + 1)·period).
    pub frame_index: i64,
    /// Largest magnitude of the samples in the interval, m/s².
    pub peak_mps2: f64,
    /// Time of that sample, s.
    pub peak_t_s: f64,
    /// Whether the peak is above the limit.
    pub exceeded: bool,
    /// Number of samples in the interval.
    pub samples: usize,
}

/// An interval during which the acceleration exceeded the limit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AccelEvent {
    /// Upward crossing of the limit (interpolated), s; the first sample's time if the run
    /// started above the limit.
    pub start_s: f64,
    /// Downward crossing (interpolated), s; the last sample's time if the run ended above it.
    pub end_s: f64,
    /// Largest magnitude in the interval, m/s².
    pub peak_mps2: f64,
    /// Time of the peak, s.
    pub peak_t_s: f64,
    /// Whether the event was cut by the end of the run (its `end_s` is not a crossing).
    pub open_at_end: bool,
}

#[derive(Debug, Clone, Copy)]
struct OpenFrame {
    index: i64,
    peak: f64,
    peak_t: f64,
    samples: usize,
}

#[derive(Debug, Clone, Copy)]
struct OpenEvent {
    start: f64,
    peak: f64,
    peak_t: f64,
}

/// Incremental flagger for a long-running node: push samples in time order, pop the frames
/// and events that have completed, and [`finish`](AccelFlagger::finish) at the end of the run.
#[derive(Debug, Clone)]
pub struct AccelFlagger {
    config: AccelFlagConfig,
    limit_mps2: f64,
    last: Option<(f64, f64)>,
    frame: Option<OpenFrame>,
    event: Option<OpenEvent>,
    frames: VecDeque<FrameAccel>,
    events: VecDeque<AccelEvent>,
}

impl AccelFlagger {
    /// A flagger with a validated configuration.
    pub fn new(config: AccelFlagConfig) -> Result<Self, AccelFlagError> {
        config.validate()?;
        Ok(Self {
            config,
            limit_mps2: config.limit_mps2(),
            last: None,
            frame: None,
            event: None,
            frames: VecDeque::new(),
            events: VecDeque::new(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &AccelFlagConfig {
        &self.config
    }

    /// The limit in m/s².
    pub fn limit_mps2(&self) -> f64 {
        self.limit_mps2
    }

    /// Whether the last sample was above the limit.
    pub fn exceeding(&self) -> bool {
        self.event.is_some()
    }

    /// Takes one sample. A sample in a later frame than the previous one completes that frame
    /// (frames without samples are not reported).
    pub fn push(&mut self, sample: AccelSample) -> Result<(), AccelFlagError> {
        let t = sample.t_s;
        if !t.is_finite() {
            return Err(AccelFlagError::NonFinite {
                t_s: t,
                quantity: "time",
            });
        }
        if !(sample.kinematic_mps2.iter().all(|a| a.is_finite()) && sample.gravity_mps2.is_finite())
        {
            return Err(AccelFlagError::NonFinite {
                t_s: t,
                quantity: "acceleration",
            });
        }
        if let Some((previous_s, _)) = self.last {
            if t <= previous_s {
                return Err(AccelFlagError::TimeNotIncreasing { t_s: t, previous_s });
            }
        }
        let m = sample.magnitude_mps2(self.config.quantity);

        let index = ((t - self.config.frame_epoch_s) / self.config.frame_period_s).floor() as i64;
        if self.frame.is_some_and(|f| f.index != index) {
            self.close_frame();
        }
        let f = self.frame.get_or_insert(OpenFrame {
            index,
            peak: m,
            peak_t: t,
            samples: 0,
        });
        f.samples += 1;
        if m > f.peak {
            f.peak = m;
            f.peak_t = t;
        }

        let above = m > self.limit_mps2;
        let cross = self.crossing(t, m);
        match (self.event.as_mut(), above) {
            (Some(e), true) => {
                if m > e.peak {
                    e.peak = m;
                    e.peak_t = t;
                }
            }
            (Some(e), false) => {
                let done = AccelEvent {
                    start_s: e.start,
                    end_s: cross,
                    peak_mps2: e.peak,
                    peak_t_s: e.peak_t,
                    open_at_end: false,
                };
                self.events.push_back(done);
                self.event = None;
            }
            (None, true) => {
                let start = if self.last.is_some() { cross } else { t };
                self.event = Some(OpenEvent {
                    start,
                    peak: m,
                    peak_t: t,
                });
            }
            (None, false) => {}
        }
        self.last = Some((t, m));
        Ok(())
    }

    /// Where the line from the previous sample to (t, m) meets the limit.
    fn crossing(&self, t: f64, m: f64) -> f64 {
        match self.last {
            Some((t0, m0)) if m != m0 => {
                let s = ((self.limit_mps2 - m0) / (m - m0)).clamp(0.0, 1.0);
                t0 + s * (t - t0)
            }
            _ => t,
        }
    }

    fn close_frame(&mut self) {
        if let Some(f) = self.frame.take() {
            self.frames.push_back(FrameAccel {
                frame_index: f.index,
                peak_mps2: f.peak,
                peak_t_s: f.peak_t,
                exceeded: f.peak > self.limit_mps2,
                samples: f.samples,
            });
        }
    }

    /// The oldest completed frame not yet taken.
    pub fn pop_frame(&mut self) -> Option<FrameAccel> {
        self.frames.pop_front()
    }

    /// The oldest completed event not yet taken.
    pub fn pop_event(&mut self) -> Option<AccelEvent> {
        self.events.pop_front()
    }

    /// Ends the run: completes the current frame and closes an open event at the last sample
    /// (marked `open_at_end`). Further samples start afresh, as a new run.
    pub fn finish(&mut self) {
        self.close_frame();
        if let (Some(e), Some((t, _))) = (self.event.take(), self.last.take()) {
            self.events.push_back(AccelEvent {
                start_s: e.start,
                end_s: t,
                peak_mps2: e.peak,
                peak_t_s: e.peak_t,
                open_at_end: true,
            });
        }
    }
}

/// Flags a whole series at once: its frames and events.
pub fn flag_series(
    config: AccelFlagConfig,
    samples: &[AccelSample],
) -> Result<(Vec<FrameAccel>, Vec<AccelEvent>), AccelFlagError> {
    let mut f = AccelFlagger::new(config)?;
    for s in samples {
        f.push(*s)?;
    }
    f.finish();
    Ok((
        f.frames.into_iter().collect(),
        f.events.into_iter().collect(),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn specific_force_reads_one_g_at_rest() {
        let s = AccelSample::new(0.0, [0.0; 3]);
        assert_eq!(
            s.magnitude_mps2(AccelQuantity::SpecificForce),
            STANDARD_GRAVITY_MPS2
        );
        assert_eq!(s.magnitude_mps2(AccelQuantity::Kinematic), 0.0);
        // Free fall: an accelerometer reads nothing.
        let fall = AccelSample::new(0.0, [0.0, 0.0, -STANDARD_GRAVITY_MPS2]);
        assert_eq!(fall.magnitude_mps2(AccelQuantity::SpecificForce), 0.0);
    }

    #[test]
    fn units_convert() {
        let c = AccelFlagConfig {
            limit: 3.0,
            unit: AccelUnit::G,
            ..Default::default()
        };
        assert!((c.limit_mps2() - 29.41995).abs() < 1e-9);
        let c = AccelFlagConfig {
            limit: 3.0,
            unit: AccelUnit::Mps2,
            ..Default::default()
        };
        assert_eq!(c.limit_mps2(), 3.0);
    }

    use std::f64::consts::PI;

    /// a_x = 10 + 8·sin(2πt/3) m/s², sampled every `dt_s` over [0, duration).
    fn sinusoid(dt_s: f64, duration_s: f64) -> Vec<AccelSample> {
        (0..(duration_s / dt_s).round() as usize)
            .map(|i| {
                let t = i as f64 * dt_s;
                AccelSample::new(t, [10.0 + 8.0 * (2.0 * PI * t / 3.0).sin(), 0.0, 0.0])
            })
            .collect()
    }

    fn kinematic_limit(limit_mps2: f64) -> AccelFlagConfig {
        AccelFlagConfig {
            limit: limit_mps2,
            unit: AccelUnit::Mps2,
            quantity: AccelQuantity::Kinematic,
            ..Default::default()
        }
    }

    #[test]
    fn crossings_of_a_sinusoid_are_found_within_the_sample_spacing() {
        let dt = 0.01;
        let (frames, events) = flag_series(kinematic_limit(15.0), &sinusoid(dt, 12.0)).unwrap();
        // 10 + 8 sin φ = 15 at φ = asin(5/8) and π − asin(5/8); period 3 s.
        let phi = (5.0f64 / 8.0).asin();
        let (t_up, t_down) = (3.0 * phi / (2.0 * PI), 3.0 * (PI - phi) / (2.0 * PI));
        assert_eq!(events.len(), 4, "{events:?}");
        for (k, e) in events.iter().enumerate() {
            let k = k as f64;
            assert!(
                (e.start_s - (t_up + 3.0 * k)).abs() < 0.1 * dt,
                "start {k}: {}",
                e.start_s
            );
            assert!(
                (e.end_s - (t_down + 3.0 * k)).abs() < 0.1 * dt,
                "end {k}: {}",
                e.end_s
            );
            assert!((e.peak_mps2 - 18.0).abs() < 1e-3, "peak {}", e.peak_mps2);
            assert!(
                (e.peak_t_s - (0.75 + 3.0 * k)).abs() <= dt,
                "peak time {}",
                e.peak_t_s
            );
            assert!(!e.open_at_end);
        }
        // Frame k is flagged iff [k, k+1) meets an exceedance interval: yes, yes, no, …
        assert_eq!(frames.len(), 12);
        for f in &frames {
            let expected = f.frame_index % 3 != 2;
            assert_eq!(
                f.exceeded, expected,
                "frame {}: peak {}",
                f.frame_index, f.peak_mps2
            );
            assert_eq!(f.samples, 100);
        }
    }

    #[test]
    fn the_incremental_api_agrees_with_the_batch() {
        let samples = sinusoid(0.003, 20.0);
        let (frames, events) = flag_series(kinematic_limit(16.0), &samples).unwrap();
        let mut f = AccelFlagger::new(kinematic_limit(16.0)).unwrap();
        let (mut got_frames, mut got_events) = (Vec::new(), Vec::new());
        for chunk in samples.chunks(97) {
            for s in chunk {
                f.push(*s).unwrap();
            }
            got_frames.extend(std::iter::from_fn(|| f.pop_frame()));
            got_events.extend(std::iter::from_fn(|| f.pop_event()));
        }
        // Before the flush the last frame is still open.
        assert_eq!(got_frames.len(), frames.len() - 1);
        f.finish();
        got_frames.extend(std::iter::from_fn(|| f.pop_frame()));
        got_events.extend(std::iter::from_fn(|| f.pop_event()));
        assert_eq!(got_frames, frames);
        assert_eq!(got_events, events);
    }

    #[test]
    fn specific_force_and_kinematic_differ_by_gravity() {
        // Accelerating upward at 6 m/s²: kinematic 6, specific force 15.8 m/s² = 1.61 g.
        let samples: Vec<AccelSample> = (0..200)
            .map(|i| {
                let t = i as f64 * 0.01;
                let az = if (0.5..1.5).contains(&t) { 6.0 } else { 0.0 };
                AccelSample::new(t, [0.0, 0.0, az])
            })
            .collect();
        let sf = AccelFlagConfig {
            limit: 1.5,
            ..Default::default()
        };
        let (frames, events) = flag_series(sf, &samples).unwrap();
        assert_eq!(events.len(), 1);
        assert!((events[0].start_s - 0.5).abs() <= 0.01 && (events[0].end_s - 1.5).abs() <= 0.01);
        assert!((events[0].peak_mps2 - 15.80665).abs() < 1e-9);
        assert!(frames.iter().all(|f| f.exceeded));
        let kin = AccelFlagConfig {
            quantity: AccelQuantity::Kinematic,
            ..sf
        };
        let (frames, events) = flag_series(kin, &samples).unwrap();
        assert!(events.is_empty() && frames.iter().all(|f| !f.exceeded));
    }

    #[test]
    fn a_run_that_starts_and_ends_above_the_limit() {
        let samples: Vec<AccelSample> = (0..50)
            .map(|i| AccelSample::new(0.1 * i as f64, [30.0, 0.0, 0.0]))
            .collect();
        let (_, events) = flag_series(kinematic_limit(20.0), &samples).unwrap();
        assert_eq!(events.len(), 1);
        assert_eq!(events[0].start_s, 0.0);
        assert!((events[0].end_s - 4.9).abs() < 1e-12 && events[0].open_at_end);
    }

    #[test]
    fn bad_samples_and_configs_are_named() {
        let mut f = AccelFlagger::new(AccelFlagConfig::default()).unwrap();
        f.push(AccelSample::new(1.0, [0.0; 3])).unwrap();
        assert_eq!(
            f.push(AccelSample::new(1.0, [0.0; 3])).unwrap_err(),
            AccelFlagError::TimeNotIncreasing {
                t_s: 1.0,
                previous_s: 1.0
            }
        );
        assert!(matches!(
            f.push(AccelSample::new(2.0, [f64::NAN, 0.0, 0.0])),
            Err(AccelFlagError::NonFinite {
                quantity: "acceleration",
                ..
            })
        ));
        let e = AccelFlagger::new(AccelFlagConfig {
            limit: -1.0,
            ..Default::default()
        })
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "accel_flag.limit = -1: must be finite and > 0"
        );
        let cfg: AccelFlagConfig =
            serde_json::from_str(r#"{"limit": 30, "unit": "mps2", "quantity": "kinematic"}"#)
                .unwrap();
        assert_eq!(cfg.limit_mps2(), 30.0);
        assert_eq!(cfg.frame_period_s, 1.0);
        assert!(serde_json::from_str::<AccelFlagConfig>(r#"{"limt": 3}"#).is_err());
        assert!(serde_json::from_str::<AccelFlagConfig>(r#"{"unit": "ft"}"#).is_err());
    }
}
