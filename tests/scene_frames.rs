//! REP-103/REP-145 frames as an independent reader (rosbags) decodes them from a recording:
//! the IMU in the radio's body frame, TF from the launch frame to the train, the markers, and
//! the Foxglove layout showing them.

use std::collections::BTreeMap;
use std::process::Command;

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use serde_json::Value;
use sondetwin::node::topics::Topic;

use crate::interop_peers::{python, repo};

fn v3(v: &Value) -> Vector3<f64> {
    Vector3::new(
        v["x"].as_f64().unwrap(),
        v["y"].as_f64().unwrap(),
        v["z"].as_f64().unwrap(),
    )
}

fn quat(q: &Value) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(
        q["w"].as_f64().unwrap(),
        q["x"].as_f64().unwrap(),
        q["y"].as_f64().unwrap(),
        q["z"].as_f64().unwrap(),
    ))
}

fn stamp_ns(m: &Value) -> i64 {
    m["header"]["stamp"]["sec"].as_i64().unwrap() * 1_000_000_000
        + m["header"]["stamp"]["nanosec"].as_i64().unwrap()
}

#[test]
fn rosbags_decodes_tf_markers_and_a_body_frame_imu_from_a_recording() {
    let Some(py) = python("rosbags_decodes_tf_markers_and_a_body_frame_imu_from_a_recording")
    else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let rec = dir.path().join("scene.mcap");
    // The gusty config swings the train, so the radio's orientation is far from identity.
    let run = Command::new(env!("CARGO_BIN_EXE_sondetwin"))
        .arg("simulate")
        .arg(repo().join("launch-config/gusty-accel.yaml"))
        .args(["--duration", "30", "--out", rec.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let out = Command::new(&py)
        .arg(repo().join("tests/python/read_scene.py"))
        .arg(&rec)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let scene: BTreeMap<String, Vec<Value>> = serde_json::from_slice(&out.stdout).unwrap();
    let topic = |t: &str| {
        scene
            .get(t)
            .unwrap_or_else(|| panic!("{t} not in the recording: {:?}", scene.keys()))
    };
    let (imu, state, tf, tf_static, markers) = (
        topic("/radiosonde/imu"),
        topic("/radiosonde/state"),
        topic("/tf"),
        topic("/tf_static"),
        topic("/radiosonde/markers"),
    );
    assert_eq!(imu[0]["type"], "sensor_msgs/msg/Imu");
    assert_eq!(tf[0]["type"], "tf2_msgs/msg/TFMessage");
    assert_eq!(markers[0]["type"], "visualization_msgs/msg/MarkerArray");
    assert_eq!(imu.len(), state.len());
    assert!(imu.len() >= 300, "{} IMU samples in 30 s", imu.len());

    // IMU: body frame, specific force = world value rotated by the published orientation.
    let mut worst = 0.0f64;
    let mut tilt_max = 0.0f64;
    for (i, s) in imu.iter().zip(state) {
        let (i, s) = (&i["message"], &s["message"]);
        assert_eq!(i["header"]["frame_id"], "radio");
        assert_eq!(stamp_ns(i), stamp_ns(s));
        let q = quat(&i["orientation"]);
        let world = v3(&s["radio_specific_force_mps2"]);
        let body = v3(&i["linear_acceleration"]);
        worst = worst.max((q * body - world).norm());
        tilt_max = tilt_max.max(q.angle());
        assert_eq!(
            quat(&s["radio_pose"]["orientation"]),
            q,
            "the IMU's orientation is the radio's pose"
        );
    }
    assert!(
        worst < 1e-9,
        "body-frame specific force off by {worst} m/s²"
    );
    assert!(
        tilt_max > 1e-3,
        "the radio never tilted ({tilt_max} rad): the rotation would not be tested"
    );

    // TF: the launch frame to every body and line node; the static map → launch.
    let st = &tf_static[0]["message"]["transforms"][0];
    assert_eq!(
        (
            st["header"]["frame_id"].as_str(),
            st["child_frame_id"].as_str()
        ),
        (Some("map"), Some("launch"))
    );
    assert_eq!(tf.len(), state.len());
    for (t, s) in tf.iter().zip(state) {
        let (t, s) = (&t["message"], &s["message"]);
        let by_name: BTreeMap<&str, &Value> = t["transforms"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| (x["child_frame_id"].as_str().unwrap(), x))
            .collect();
        for x in by_name.values() {
            assert_eq!(x["header"]["frame_id"], "launch");
        }
        let radio = by_name["radio"];
        assert_eq!(
            v3(&radio["transform"]["translation"]),
            v3(&s["radio_pose"]["position"])
        );
        assert_eq!(
            v3(&by_name["balloon"]["transform"]["translation"]),
            v3(&s["ball_pose"]["position"])
        );
        let nodes = s["string_node_positions_m"].as_array().unwrap();
        for (k, p) in nodes.iter().enumerate() {
            let frame = format!("line_node_{k}");
            assert_eq!(
                v3(&by_name[frame.as_str()]["transform"]["translation"]),
                v3(p)
            );
        }
    }

    // Markers: the balloon at its diameter, the line through its nodes, a track dot a second.
    let mut track_ids = Vec::new();
    for (m, s) in markers.iter().zip(state) {
        let (m, s) = (&m["message"]["markers"], &s["message"]);
        assert_eq!(
            m[0]["scale"]["x"].as_f64(),
            s["balloon_diameter_m"].as_f64()
        );
        assert_eq!(
            m[1]["points"].as_array().unwrap().len(),
            s["string_node_positions_m"].as_array().unwrap().len()
        );
        if let Some(dot) = m.as_array().unwrap().get(3) {
            assert_eq!(dot["ns"], "track");
            track_ids.push(dot["id"].as_i64().unwrap());
        }
    }
    assert_eq!(track_ids, (0..=30).collect::<Vec<i64>>());
    println!(
        "rosbags: {} IMU samples in the radio frame (tilt up to {:.3} rad, |R·f_body − f_world| ≤ {worst:.1e}), {} TF messages, {} marker arrays, {} track dots",
        imu.len(),
        tilt_max,
        tf.len(),
        markers.len(),
        track_ids.len()
    );
}

#[test]
fn the_foxglove_layout_shows_only_topics_the_node_publishes() {
    let text = std::fs::read_to_string(repo().join("launch-config/foxglove-layout.json")).unwrap();
    let layout: Value = serde_json::from_str(&text).unwrap();
    let published: Vec<String> = Topic::ALL
        .iter()
        .map(|t| {
            let n = t.name();
            if n.starts_with('/') {
                n.to_owned()
            } else {
                format!("/radiosonde/{n}")
            }
        })
        .collect();
    let panels = layout["configById"].as_object().unwrap();
    let three_d = panels
        .iter()
        .find(|(k, _)| k.starts_with("3D!"))
        .map(|(_, v)| v)
        .expect("a 3D panel");
    let shown: Vec<&String> = three_d["topics"].as_object().unwrap().keys().collect();
    assert!(
        shown.contains(&&"/radiosonde/markers".to_owned()),
        "{shown:?}"
    );
    for t in shown {
        assert!(
            published.contains(t),
            "the 3D panel shows {t}, which nothing publishes"
        );
    }
    assert_eq!(three_d["followTf"], "balloon");
    let map = panels
        .iter()
        .find(|(k, _)| k.starts_with("map!"))
        .map(|(_, v)| v)
        .expect("a map panel");
    for t in map["topicColors"].as_object().unwrap().keys() {
        assert!(
            published.contains(t),
            "the map shows {t}, which nothing publishes"
        );
    }
}
