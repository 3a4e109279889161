//! The baseline flagger: what a ground station can do with the frames alone. It estimates the
//! radio's acceleration from consecutive frames' GNSS velocities and flags a frame when the
//! estimate comes near the limit, so users have a reference figure for every scenario.
//!
//! Method, per frame k with a previous frame j at most `max_gap_frames` before it (RS41 frames
//! are one second apart, so Δt = k − j seconds):
//! - kinematic estimate |a| with a = (v_k − v_j)/Δt (east, north, up from the frame's speed,
//!   heading and vertical rate);
//! - specific-force estimate |a − g| with g = (0, 0, −9.80665 m/s²);
//! - a frame is flagged when the kinematic estimate exceeds `ratio`·limit, or the specific-force
//!   estimate exceeds g + `ratio`·(limit − g): the ratio scales the excess over what the
//!   quantity reads at rest (0 and 1 g). A one-second difference of velocity is the mean
//!   acceleration over the second, which is well below the peak of a short pulse or of a fast
//!   swing, hence a ratio below 1 (default 0.5).
//!
//! The first frame, and any after a longer gap, has no estimate and is not flagged.

use crate::downlink::accel_flag::{AccelQuantity, STANDARD_GRAVITY_MPS2};
use crate::flagging::truth::TruthLimits;

/// Parameters of the baseline.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaselineParams {
    /// The limits the truth uses, m/s².
    pub limits: TruthLimits,
    /// Share of the limit's excess over rest that the one-second estimate must reach.
    pub ratio: f64,
    /// Largest frame gap an estimate is taken over, frames.
    pub max_gap_frames: u32,
}

impl BaselineParams {
    /// The baseline for these limits with the default ratio (0.5) and gap (3 frames).
    pub fn new(limits: TruthLimits) -> Self {
        Self {
            limits,
            ratio: 0.5,
            max_gap_frames: 3,
        }
    }

    /// The threshold the estimate of `quantity` is compared with, m/s².
    pub fn threshold_mps2(&self, quantity: AccelQuantity) -> f64 {
        match quantity {
            AccelQuantity::Kinematic => self.ratio * self.limits.kinematic_mps2,
            AccelQuantity::SpecificForce => {
                STANDARD_GRAVITY_MPS2
                    + self.ratio * (self.limits.specific_force_mps2 - STANDARD_GRAVITY_MPS2)
            }
        }
    }
}

/// What a station sees of one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameObservation {
    /// RS41 frame number.
    pub frame: u32,
    /// GNSS velocity east, north, up, m/s.
    pub velocity_enu_mps: [f64; 3],
}

impl FrameObservation {
    /// From a decoder's horizontal speed, heading (degrees from north, clockwise) and vertical
    /// speed.
    pub fn from_speed_heading(frame: u32, vel_h: f64, heading_deg: f64, vel_v: f64) -> Self {
        let (s, c) = heading_deg.to_radians().sin_cos();
        Self {
            frame,
            velocity_enu_mps: [vel_h * s, vel_h * c, vel_v],
        }
    }
}

/// The baseline's verdict on one frame.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct BaselineFlag {
    /// RS41 frame number.
    pub frame: u32,
    /// Estimated |ẍ − g|, m/s² (none without a previous frame close enough).
    pub specific_force_est_mps2: Option<f64>,
    /// Estimated |ẍ|, m/s².
    pub kinematic_est_mps2: Option<f64>,
    /// Flag against the specific-force limit.
    pub specific_force: bool,
    /// Flag against the kinematic limit.
    pub kinematic: bool,
}

/// Flags every frame (sorted by frame number; repeated frames keep their first observation).
pub fn flag_frames(frames: &[FrameObservation], params: &BaselineParams) -> Vec<BaselineFlag> {
    let mut sorted: Vec<FrameObservation> = frames.to_vec();
    sorted.sort_by_key(|f| f.frame);
    sorted.dedup_by_key(|f| f.frame);
    let sf_threshold = params.threshold_mps2(AccelQuantity::SpecificForce);
    let kin_threshold = params.threshold_mps2(AccelQuantity::Kinematic);
    let mut out = Vec::with_capacity(sorted.len());
    for (i, f) in sorted.iter().enumerate() {
        let estimate = i
            .checked_sub(1)
            .map(|j| sorted[j])
            .filter(|p| f.frame - p.frame <= params.max_gap_frames)
            .map(|p| {
                let dt = f64::from(f.frame - p.frame);
                let a: [f64; 3] =
                    std::array::from_fn(|k| (f.velocity_enu_mps[k] - p.velocity_enu_mps[k]) / dt);
                let kin = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
                let z = a[2] + STANDARD_GRAVITY_MPS2;
                let sf = (a[0] * a[0] + a[1] * a[1] + z * z).sqrt();
                (sf, kin)
            });
        out.push(BaselineFlag {
            frame: f.frame,
            specific_force_est_mps2: estimate.map(|e| e.0),
            kinematic_est_mps2: estimate.map(|e| e.1),
            specific_force: estimate.is_some_and(|e| e.0 > sf_threshold),
            kinematic: estimate.is_some_and(|e| e.1 > kin_threshold),
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const LIMITS: TruthLimits = TruthLimits {
        specific_force_mps2: 2.0 * STANDARD_GRAVITY_MPS2,
        kinematic_mps2: STANDARD_GRAVITY_MPS2,
    };

    #[test]
    fn a_velocity_jump_is_flagged_on_the_frame_after_it() {
        // Steady 5 m/s ascent, then a 10 m/s vertical jump between frames 12 and 13.
        let frames: Vec<FrameObservation> = (10..16)
            .map(|k| FrameObservation {
                frame: k,
                velocity_enu_mps: [0.0, 0.0, if k >= 13 { 15.0 } else { 5.0 }],
            })
            .collect();
        let flags = flag_frames(&frames, &BaselineParams::new(LIMITS));
        assert_eq!(flags[0].kinematic_est_mps2, None);
        let kin: Vec<bool> = flags.iter().map(|f| f.kinematic).collect();
        assert_eq!(kin, [false, false, false, true, false, false]);
        // 10 m/s² up: |a − g| = 19.8 > g + 0.5·g.
        assert!(flags[3].specific_force);
        assert!((flags[3].specific_force_est_mps2.unwrap() - 19.80665).abs() < 1e-9);
        assert!((flags[1].specific_force_est_mps2.unwrap() - STANDARD_GRAVITY_MPS2).abs() < 1e-12);
    }

    #[test]
    fn gaps_and_duplicates() {
        let f = |frame, w| FrameObservation {
            frame,
            velocity_enu_mps: [0.0, 0.0, w],
        };
        let flags = flag_frames(
            &[f(5, 0.0), f(1, 0.0), f(1, 50.0), f(2, 1.0), f(9, 0.0)],
            &BaselineParams::new(LIMITS),
        );
        assert_eq!(
            flags.iter().map(|x| x.frame).collect::<Vec<_>>(),
            [1, 2, 5, 9]
        );
        // 2 after 1: 1 m/s² (the duplicate of 1 with 50 m/s is dropped); 5 after 2: three
        // frames, allowed; 9 after 5: four frames, no estimate.
        assert!((flags[1].kinematic_est_mps2.unwrap() - 1.0).abs() < 1e-12);
        assert!((flags[2].kinematic_est_mps2.unwrap() - 1.0 / 3.0).abs() < 1e-12);
        assert_eq!(flags[3].kinematic_est_mps2, None);
    }

    #[test]
    fn heading_convention() {
        let o = FrameObservation::from_speed_heading(1, 10.0, 90.0, -2.0);
        assert!((o.velocity_enu_mps[0] - 10.0).abs() < 1e-12);
        assert!(o.velocity_enu_mps[1].abs() < 1e-12);
        assert_eq!(o.velocity_enu_mps[2], -2.0);
    }
}
