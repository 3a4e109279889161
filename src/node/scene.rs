//! The train as a 3D scene (REP-103 axes, REP-105 frame names): TF from the local ENU frame at
//! the launch site to each body and line node, and markers of the train and its track.
//!
//! Frames: `map` (static, ENU at the launch point) → `launch` (the same point; the frame the
//! twin computes in) → `balloon`, `radio` (and every other body of the train, by name) and
//! `line_node_<k>` (k = 0 at the balloon end). Everything walks [`bodies`] and the line nodes,
//! so a new part of the train shows up without new code here.

use crate::msg::builtin_interfaces::{Duration, Time};
use crate::msg::geometry_msgs::{Point, Pose, Quaternion, Transform, TransformStamped, Vector3};
use crate::msg::std_msgs::{ColorRGBA, Header};
use crate::msg::tf2_msgs::TFMessage;
use crate::msg::visualization_msgs::{Marker, MarkerArray};
use crate::node::messages::LAUNCH_FRAME;
use crate::twin::{BodySample, StateSample};

/// The fixed world frame of the scene (REP-105), ENU at the launch point.
pub const MAP_FRAME: &str = "map";
/// Marker namespace of the train's parts.
pub const TRAIN_NS: &str = "train";
/// Marker namespace of the track (one dot per second of flight).
pub const TRACK_NS: &str = "track";
/// Drawn width of the line, m (the real line is millimetres thick; this keeps it visible).
pub const LINE_WIDTH_M: f64 = 0.05;
/// Drawn size of the radio, m (an RS41 is about this big).
pub const RADIO_SIZE_M: [f64; 3] = [0.09, 0.06, 0.27];
/// Diameter of a track dot, m.
pub const TRACK_DOT_M: f64 = 1.0;

/// The rigid bodies of the train, each with its frame name, balloon first.
pub fn bodies(s: &StateSample) -> Vec<(&'static str, &BodySample)> {
    vec![("balloon", &s.ball), ("radio", &s.radio)]
}

/// The frame name of line node `k` (0 at the balloon end).
pub fn line_node_frame(k: usize) -> String {
    format!("line_node_{k}")
}

fn header(stamp: Time, frame_id: &str) -> Header {
    Header {
        stamp,
        frame_id: frame_id.to_owned(),
    }
}

fn quaternion(xyzw: [f64; 4]) -> Quaternion {
    let [x, y, z, w] = xyzw;
    Quaternion { x, y, z, w }
}

fn child(stamp: Time, name: String, position: [f64; 3], rotation: Quaternion) -> TransformStamped {
    TransformStamped {
        header: header(stamp, LAUNCH_FRAME),
        child_frame_id: name,
        transform: Transform {
            translation: Vector3 {
                x: position[0],
                y: position[1],
                z: position[2],
            },
            rotation,
        },
    }
}

/// `/tf`: every body (its pose) and every line node (its position) in the launch frame.
pub fn tf(s: &StateSample, stamp: Time) -> TFMessage {
    let mut transforms: Vec<TransformStamped> = bodies(s)
        .into_iter()
        .map(|(name, b)| {
            child(
                stamp,
                name.to_owned(),
                b.position_m,
                quaternion(b.orientation_xyzw),
            )
        })
        .collect();
    transforms.extend(
        s.string_nodes_m
            .iter()
            .enumerate()
            .map(|(k, p)| child(stamp, line_node_frame(k), *p, Quaternion::default())),
    );
    TFMessage { transforms }
}

/// `/tf_static`: the launch frame in the map frame (the same point and axes), sent once.
pub fn tf_static(stamp: Time) -> TFMessage {
    TFMessage {
        transforms: vec![TransformStamped {
            header: header(stamp, MAP_FRAME),
            child_frame_id: LAUNCH_FRAME.to_owned(),
            transform: Transform::default(),
        }],
    }
}

fn point(p: [f64; 3]) -> Point {
    Point {
        x: p[0],
        y: p[1],
        z: p[2],
    }
}

fn marker(stamp: Time, ns: &str, id: i32, type_: i32, color: [f32; 4]) -> Marker {
    let [r, g, b, a] = color;
    Marker {
        header: header(stamp, LAUNCH_FRAME),
        ns: ns.to_owned(),
        id,
        type_,
        action: Marker::ADD,
        color: ColorRGBA { r, g, b, a },
        lifetime: Duration::default(),
        ..Marker::default()
    }
}

/// `markers`: the balloon at its current diameter, the line through its nodes, the radio; on
/// whole seconds also a dot of the track (its own id, kept forever, so the track builds up in
/// the viewer without the node keeping a history).
pub fn markers(s: &StateSample, stamp: Time) -> MarkerArray {
    let d = s.balloon_diameter_m;
    let mut markers = vec![
        Marker {
            pose: Pose {
                position: point(s.ball.position_m),
                orientation: quaternion(s.ball.orientation_xyzw),
            },
            scale: Vector3 { x: d, y: d, z: d },
            ..marker(stamp, TRAIN_NS, 0, Marker::SPHERE, [0.95, 0.95, 0.9, 0.8])
        },
        Marker {
            scale: Vector3 {
                x: LINE_WIDTH_M,
                ..Vector3::default()
            },
            points: s.string_nodes_m.iter().copied().map(point).collect(),
            ..marker(stamp, TRAIN_NS, 1, Marker::LINE_STRIP, [0.9, 0.6, 0.1, 1.0])
        },
        Marker {
            pose: Pose {
                position: point(s.radio.position_m),
                orientation: quaternion(s.radio.orientation_xyzw),
            },
            scale: Vector3 {
                x: RADIO_SIZE_M[0],
                y: RADIO_SIZE_M[1],
                z: RADIO_SIZE_M[2],
            },
            ..marker(stamp, TRAIN_NS, 2, Marker::CUBE, [0.2, 0.5, 1.0, 1.0])
        },
    ];
    let whole_s = s.t_s.round();
    if (s.t_s - whole_s).abs() < 1e-6 {
        markers.push(Marker {
            pose: Pose {
                position: point(s.radio.position_m),
                orientation: Quaternion::default(),
            },
            scale: Vector3 {
                x: TRACK_DOT_M,
                y: TRACK_DOT_M,
                z: TRACK_DOT_M,
            },
            ..marker(
                stamp,
                TRACK_NS,
                whole_s as i32,
                Marker::SPHERE,
                [1.0, 0.2, 0.2, 0.9],
            )
        });
    }
    MarkerArray { markers }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(t_s: f64) -> StateSample {
        StateSample {
            t_s,
            ball: BodySample {
                position_m: [1.0, 2.0, 100.0],
                orientation_xyzw: [0.0, 0.0, 0.0, 1.0],
                ..BodySample::default()
            },
            radio: BodySample {
                position_m: [1.0, 2.0, 50.0],
                orientation_xyzw: [0.0, 0.0, 0.0, 1.0],
                ..BodySample::default()
            },
            string_nodes_m: vec![[1.0, 2.0, 99.0], [1.0, 2.0, 75.0], [1.0, 2.0, 51.0]],
            balloon_diameter_m: 1.5,
            ..StateSample::default()
        }
    }

    #[test]
    fn tf_names_every_body_and_line_node_in_the_launch_frame() {
        let m = tf(&sample(0.5), Time::default());
        let names: Vec<&str> = m
            .transforms
            .iter()
            .map(|t| t.child_frame_id.as_str())
            .collect();
        assert_eq!(
            names,
            [
                "balloon",
                "radio",
                "line_node_0",
                "line_node_1",
                "line_node_2"
            ]
        );
        assert!(m.transforms.iter().all(|t| t.header.frame_id == "launch"));
        assert_eq!(m.transforms[1].transform.translation.z, 50.0);
    }

    #[test]
    fn markers_draw_the_train_and_a_track_dot_on_whole_seconds() {
        let m = markers(&sample(0.5), Time::default());
        assert_eq!(m.markers.len(), 3);
        assert_eq!(m.markers[0].scale.x, 1.5, "the balloon at its diameter");
        assert_eq!(m.markers[1].points.len(), 3, "the line through its nodes");
        let m = markers(&sample(12.0), Time::default());
        assert_eq!(m.markers.len(), 4);
        assert_eq!((m.markers[3].ns.as_str(), m.markers[3].id), ("track", 12));
    }
}
