//! The bench's inputs from files: the per-frame truth and a flagger's `FrameFlag` topic from a
//! recording, and what a ground station sees of the frames (decoded from a recording's
//! downlink or from decoder JSON).

use crate::downlink::accel_flag::AccelQuantity;
use crate::downlink::decoder::{DecoderJson, Rs41Decoder};
use crate::flagging::baseline::FrameObservation;
use crate::flagging::score::{FlagKey, FlagRow, TruthFrame};
use crate::msg::{FrameFlag, FrameTruth, RosMessage, Rs41Frame};
use crate::node::topics::Topic;
use crate::record::Recording;

/// The recording's `frame_truth` messages, in log-time order, and how many did not decode.
pub fn frame_truths(rec: &Recording) -> (Vec<FrameTruth>, usize) {
    let (msgs, bad) = rec.decoded::<FrameTruth>(Topic::FrameTruth);
    (msgs.into_iter().map(|(_, m)| m).collect(), bad)
}

/// One quantity's truth frames for the scorer.
pub fn truth_frames(truths: &[FrameTruth], quantity: AccelQuantity) -> Vec<TruthFrame> {
    truths
        .iter()
        .map(|t| {
            let stamp_ns = t.header.stamp.as_nanos();
            match quantity {
                AccelQuantity::SpecificForce => TruthFrame {
                    frame: t.frame_number,
                    stamp_ns,
                    exceeded: t.specific_force_exceeded,
                    peak_mps2: t.specific_force_peak_mps2,
                    time_above_s: t.specific_force_time_above_s,
                },
                AccelQuantity::Kinematic => TruthFrame {
                    frame: t.frame_number,
                    stamp_ns,
                    exceeded: t.kinematic_exceeded,
                    peak_mps2: t.kinematic_peak_mps2,
                    time_above_s: t.kinematic_time_above_s,
                },
            }
        })
        .collect()
}

/// Flag rows from every `radiosonde_msgs/msg/FrameFlag` channel (or only `topic`), in log-time
/// order, and how many messages did not decode.
pub fn flag_rows(rec: &Recording, topic: Option<&str>) -> (Vec<FlagRow>, usize) {
    let mut bad = 0;
    let rows = rec
        .iter()
        .filter(|(c, _)| {
            c.schema_name == FrameFlag::TYPE_NAME && topic.is_none_or(|t| c.topic == t)
        })
        .filter_map(|(_, m)| match FrameFlag::from_cdr(&m.data) {
            Ok(f) => Some(FlagRow {
                key: FlagKey::Frame(f.frame_number),
                flag: f.flagged,
            }),
            Err(_) => {
                bad += 1;
                None
            }
        })
        .collect();
    (rows, bad)
}

/// What a station's decoder prints of a frame, as the baseline reads it.
pub fn observation_of(json: &DecoderJson) -> FrameObservation {
    FrameObservation::from_speed_heading(json.frame, json.vel_h, json.heading, json.vel_v)
}

/// The recording's downlink frames decoded as a station would (frames that do not decode are
/// counted, not used).
pub fn observations_from_downlink(rec: &Recording) -> (Vec<FrameObservation>, usize) {
    let (frames, mut bad) = rec.decoded::<Rs41Frame>(Topic::Downlink);
    let mut decoder = Rs41Decoder::new();
    let mut out = Vec::with_capacity(frames.len());
    for (_, f) in frames {
        match decoder.decode(&f.data) {
            Ok(d) => match &d.json {
                Some(j) => out.push(observation_of(j)),
                None => bad += 1,
            },
            Err(_) => bad += 1,
        }
    }
    (out, bad)
}
