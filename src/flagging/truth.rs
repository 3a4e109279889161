//! Per-frame ground truth of the radio's acceleration, for scoring acceleration-limit flaggers:
//! for both quantities (specific force |ẍ − g| and kinematic |ẍ|) the peak over the frame's
//! measurement window, whether it went above its limit, and for how long.
//!
//! The samples come from the flight's equations of motion at the accelerometer rate (see
//! [`crate::twin::OutputRates::accel_sample_rate_hz`]). Between samples the magnitude is taken
//! as linear, so the time above a limit is the exact measure of that piecewise-linear curve
//! above it, split at the frame boundaries; the peak is the largest sample, the same rule as
//! the downlink's own flag ([`crate::downlink::accel_flag`]) so the two never disagree.

use std::collections::VecDeque;

use crate::downlink::accel_flag::{AccelFlagConfig, AccelQuantity, AccelSample};

/// The limit of each quantity, m/s².
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TruthLimits {
    /// Limit on |ẍ − g|, m/s².
    pub specific_force_mps2: f64,
    /// Limit on |ẍ|, m/s².
    pub kinematic_mps2: f64,
}

impl TruthLimits {
    /// The limits a launch config's `accel_flag` block sets.
    pub fn from_config(config: &AccelFlagConfig) -> Self {
        let (specific_force_mps2, kinematic_mps2) = config.truth_limits_mps2();
        Self {
            specific_force_mps2,
            kinematic_mps2,
        }
    }

    /// The limit of `quantity`, m/s².
    pub fn of(&self, quantity: AccelQuantity) -> f64 {
        match quantity {
            AccelQuantity::SpecificForce => self.specific_force_mps2,
            AccelQuantity::Kinematic => self.kinematic_mps2,
        }
    }
}

/// One quantity's truth over one frame's window.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct QuantityTruth {
    /// Largest sampled magnitude, m/s².
    pub peak_mps2: f64,
    /// When it was sampled, s.
    pub peak_t_s: f64,
    /// Whether the peak is above the limit.
    pub exceeded: bool,
    /// Time the magnitude (linear between samples) spent above the limit within the window,
    /// s; zero unless `exceeded`.
    pub time_above_s: f64,
}

impl QuantityTruth {
    fn start(t: f64, m: f64) -> Self {
        Self {
            peak_mps2: m,
            peak_t_s: t,
            exceeded: false,
            time_above_s: 0.0,
        }
    }

    fn sample(&mut self, t: f64, m: f64) {
        if m > self.peak_mps2 {
            self.peak_mps2 = m;
            self.peak_t_s = t;
        }
    }
}

/// The truth of one frame's window [start, end).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FrameTruth {
    /// Frame index: the window is [epoch + index·period, epoch + (index + 1)·period).
    pub frame_index: i64,
    /// Window start, s.
    pub start_s: f64,
    /// Window end, s.
    pub end_s: f64,
    /// Number of samples in the window.
    pub samples: usize,
    /// The limits the flags below are against.
    pub limits: TruthLimits,
    /// |ẍ − g|.
    pub specific_force: QuantityTruth,
    /// |ẍ|.
    pub kinematic: QuantityTruth,
}

impl FrameTruth {
    /// The truth of `quantity`.
    pub fn of(&self, quantity: AccelQuantity) -> &QuantityTruth {
        match quantity {
            AccelQuantity::SpecificForce => &self.specific_force,
            AccelQuantity::Kinematic => &self.kinematic,
        }
    }
}

/// Time a linear segment from (t0, m0) to (t1, m1) spends above `limit` within [a, b].
fn time_above(t0: f64, m0: f64, t1: f64, m1: f64, limit: f64, a: f64, b: f64) -> f64 {
    let (lo, hi) = (t0.max(a), t1.min(b));
    if hi <= lo {
        return 0.0;
    }
    let at = |t: f64| {
        if t1 > t0 {
            m0 + (m1 - m0) * (t - t0) / (t1 - t0)
        } else {
            m1
        }
    };
    let (ma, mb) = (at(lo), at(hi));
    match (ma > limit, mb > limit) {
        (true, true) => hi - lo,
        (false, false) => 0.0,
        // One crossing inside: the part on the side above the limit.
        (up_first, _) => {
            let tc = lo + (limit - ma) / (mb - ma) * (hi - lo);
            if up_first { tc - lo } else { hi - tc }
        }
    }
}

#[derive(Debug, Clone, Copy)]
struct Open {
    truth: FrameTruth,
}

/// Incremental per-frame truth: push samples in time order, pop completed frames, and
/// [`finish`](FrameTruthTracker::finish) at the end of the run.
#[derive(Debug, Clone)]
pub struct FrameTruthTracker {
    period_s: f64,
    epoch_s: f64,
    limits: TruthLimits,
    last: Option<(f64, [f64; 2])>,
    open: Option<Open>,
    done: VecDeque<FrameTruth>,
}

impl FrameTruthTracker {
    /// Frames of `period_s` from `epoch_s`, with the given limits.
    pub fn new(period_s: f64, epoch_s: f64, limits: TruthLimits) -> Self {
        Self {
            period_s,
            epoch_s,
            limits,
            last: None,
            open: None,
            done: VecDeque::new(),
        }
    }

    /// The limits.
    pub fn limits(&self) -> TruthLimits {
        self.limits
    }

    fn index_of(&self, t: f64) -> i64 {
        ((t - self.epoch_s) / self.period_s).floor() as i64
    }

    fn window(&self, index: i64) -> (f64, f64) {
        let a = self.epoch_s + index as f64 * self.period_s;
        (a, a + self.period_s)
    }

    fn fresh(&self, index: i64, t: f64, m: [f64; 2]) -> Open {
        let (start_s, end_s) = self.window(index);
        Open {
            truth: FrameTruth {
                frame_index: index,
                start_s,
                end_s,
                samples: 0,
                limits: self.limits,
                specific_force: QuantityTruth::start(t, m[0]),
                kinematic: QuantityTruth::start(t, m[1]),
            },
        }
    }

    fn close(&mut self) {
        if let Some(mut o) = self.open.take() {
            o.truth.specific_force.exceeded =
                o.truth.specific_force.peak_mps2 > self.limits.specific_force_mps2;
            o.truth.kinematic.exceeded = o.truth.kinematic.peak_mps2 > self.limits.kinematic_mps2;
            // The flag is the samples' (as the radio's own); the interpolated segment towards
            // the next window's first sample can cross the limit before the boundary while
            // every sample of this window stays below it: that sliver belongs to no exceeded
            // frame, so time above is kept only where the frame is flagged.
            for q in [&mut o.truth.specific_force, &mut o.truth.kinematic] {
                if !q.exceeded {
                    q.time_above_s = 0.0;
                }
            }
            self.done.push_back(o.truth);
        }
    }

    /// Adds the time above the limits of the segment from the last sample to `(t, m)` to the
    /// open frame (the part inside its window).
    fn add_segment(&mut self, t: f64, m: [f64; 2]) {
        let (Some((t0, m0)), Some(open)) = (self.last, self.open.as_mut()) else {
            return;
        };
        let (a, b) = (open.truth.start_s, open.truth.end_s);
        open.truth.specific_force.time_above_s +=
            time_above(t0, m0[0], t, m[0], self.limits.specific_force_mps2, a, b);
        open.truth.kinematic.time_above_s +=
            time_above(t0, m0[1], t, m[1], self.limits.kinematic_mps2, a, b);
    }

    /// Takes one sample (times must not decrease).
    pub fn push(&mut self, sample: AccelSample) {
        let t = sample.t_s;
        let m = [
            sample.magnitude_mps2(AccelQuantity::SpecificForce),
            sample.magnitude_mps2(AccelQuantity::Kinematic),
        ];
        let index = self.index_of(t);
        // Close every window the segment leaves, crediting each with its share.
        while let Some(open) = self.open {
            if open.truth.frame_index >= index {
                break;
            }
            self.add_segment(t, m);
            let next = open.truth.frame_index + 1;
            self.close();
            if next < index {
                // A window the samples skip entirely (a gap longer than a frame): it still gets
                // its share of the segment; its peak is the interpolated segment's larger end.
                let (lo, hi) = self.window(next);
                if let Some((t0, m0)) = self.last {
                    let at = |tt: f64, k: usize| {
                        if t > t0 {
                            m0[k] + (m[k] - m0[k]) * (tt - t0) / (t - t0)
                        } else {
                            m[k]
                        }
                    };
                    let (sa, sb) = (at(lo, 0), at(hi, 0));
                    let (ka, kb) = (at(lo, 1), at(hi, 1));
                    let mut o = self.fresh(next, lo, [sa, ka]);
                    o.truth.specific_force.sample(hi, sb);
                    o.truth.kinematic.sample(hi, kb);
                    self.open = Some(o);
                }
            } else {
                self.open = Some(self.fresh(index, t, m));
            }
        }
        match self.open.as_mut() {
            Some(_) => {
                self.add_segment(t, m);
                let open = self.open.as_mut().expect("just checked");
                open.truth.specific_force.sample(t, m[0]);
                open.truth.kinematic.sample(t, m[1]);
                open.truth.samples += 1;
            }
            None => {
                let mut o = self.fresh(index, t, m);
                o.truth.samples = 1;
                self.open = Some(o);
            }
        }
        self.last = Some((t, m));
    }

    /// The truth of a frame whose window holds no sample (the first frame, stamped at the
    /// start): the instant's magnitudes, nothing above the limits for any time.
    pub fn instant(&self, index: i64, sample: AccelSample) -> FrameTruth {
        let m = [
            sample.magnitude_mps2(AccelQuantity::SpecificForce),
            sample.magnitude_mps2(AccelQuantity::Kinematic),
        ];
        let mut t = self.fresh(index, sample.t_s, m).truth;
        t.specific_force.exceeded = m[0] > self.limits.specific_force_mps2;
        t.kinematic.exceeded = m[1] > self.limits.kinematic_mps2;
        t
    }

    /// The oldest completed frame, if any.
    pub fn pop(&mut self) -> Option<FrameTruth> {
        self.done.pop_front()
    }

    /// Closes the open frame at the end of a run (its window is cut at the last sample).
    pub fn finish(&mut self) {
        self.close();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn kin(t: f64, a: f64) -> AccelSample {
        // Horizontal acceleration only, standard gravity: |ẍ| = a, |ẍ − g| = √(a² + g²).
        AccelSample::new(t, [a, 0.0, 0.0])
    }

    const LIMITS: TruthLimits = TruthLimits {
        specific_force_mps2: 20.0,
        kinematic_mps2: 5.0,
    };

    #[test]
    fn time_above_of_a_ramp_is_exact() {
        // 0 → 10 over [0, 1]: above 5 for the last half.
        assert!((time_above(0.0, 0.0, 1.0, 10.0, 5.0, 0.0, 1.0) - 0.5).abs() < 1e-15);
        // The same ramp seen through the window [0.25, 0.75]: 0.25 s above.
        assert!((time_above(0.0, 0.0, 1.0, 10.0, 5.0, 0.25, 0.75) - 0.25).abs() < 1e-15);
        // Falling ramp: the first half.
        assert!((time_above(0.0, 10.0, 1.0, 0.0, 5.0, 0.0, 1.0) - 0.5).abs() < 1e-15);
        assert_eq!(time_above(0.0, 6.0, 1.0, 7.0, 5.0, 0.0, 1.0), 1.0);
        assert_eq!(time_above(0.0, 1.0, 1.0, 2.0, 5.0, 0.0, 1.0), 0.0);
    }

    #[test]
    fn a_triangle_pulse_splits_across_frames() {
        // Samples every 0.1 s; kinematic |a| rises 0 → 10 from t = 0.5 to 1.0, falls back by 1.5.
        let mut tr = FrameTruthTracker::new(1.0, 0.0, LIMITS);
        for k in 0..=30 {
            let t = k as f64 * 0.1;
            let a = if t <= 0.5 || t >= 1.5 {
                0.0
            } else if t <= 1.0 {
                (t - 0.5) * 20.0
            } else {
                (1.5 - t) * 20.0
            };
            tr.push(kin(t, a));
        }
        tr.finish();
        let frames: Vec<FrameTruth> = std::iter::from_fn(|| tr.pop()).collect();
        assert_eq!(frames.len(), 4, "{frames:?}");
        // Above 5 from 0.75 to 1.25: 0.25 s in frame 0, 0.25 s in frame 1.
        assert!(
            (frames[0].kinematic.time_above_s - 0.25).abs() < 1e-9,
            "{frames:?}"
        );
        assert!(
            (frames[1].kinematic.time_above_s - 0.25).abs() < 1e-9,
            "{frames:?}"
        );
        assert_eq!(frames[2].kinematic.time_above_s, 0.0);
        // The peak sample (t = 1.0, 10 m/s²) opens frame 1; frame 0's largest is t = 0.9.
        assert!((frames[1].kinematic.peak_mps2 - 10.0).abs() < 1e-9);
        assert!((frames[0].kinematic.peak_mps2 - 8.0).abs() < 1e-9);
        assert!(frames[0].kinematic.exceeded && frames[1].kinematic.exceeded);
        assert!(!frames[2].kinematic.exceeded);
        // √(10² + g²) ≈ 14 < 20: the specific force never exceeds its limit.
        assert!(frames.iter().all(|f| !f.specific_force.exceeded));
        assert_eq!(frames[0].samples, 10);
    }

    #[test]
    fn a_gap_longer_than_a_frame_still_credits_the_skipped_window() {
        let mut tr = FrameTruthTracker::new(1.0, 0.0, LIMITS);
        tr.push(kin(0.5, 10.0));
        tr.push(kin(2.5, 10.0));
        tr.finish();
        let frames: Vec<FrameTruth> = std::iter::from_fn(|| tr.pop()).collect();
        assert_eq!(
            frames.iter().map(|f| f.frame_index).collect::<Vec<_>>(),
            [0, 1, 2]
        );
        let above: Vec<f64> = frames.iter().map(|f| f.kinematic.time_above_s).collect();
        assert!(
            (above[0] - 0.5).abs() < 1e-12 && (above[1] - 1.0).abs() < 1e-12,
            "{above:?}"
        );
        assert_eq!(frames[1].samples, 0);
        assert!(frames[1].kinematic.exceeded);
    }
}
