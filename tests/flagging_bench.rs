//! The flagging bench as a user runs it: `simulate` records a gusty launch, `flag` runs the
//! baseline on the recorded downlink, `score` scores it against the recording's truth.

use crate::cli_frames::sondetwin;
use std::path::Path;
use std::process::Command;

use sondetwin::msg::{FrameTruth, RosMessage, Telemetry};
use sondetwin::record::Recording;

fn decoded<M: RosMessage>(rec: &Recording, suffix: &str) -> Vec<M> {
    rec.iter()
        .filter(|(c, _)| c.topic.ends_with(suffix))
        .map(|(_, m)| M::from_cdr(&m.data).unwrap())
        .collect()
}

#[test]
fn frame_truth_agrees_with_the_downlink_flag_and_scores_the_baseline() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = Path::new(env!("CARGO_MANIFEST_DIR")).join("launch-config/gusty-accel.yaml");
    let rec_path = dir.path().join("gusty.mcap");
    let rec = rec_path.to_str().unwrap();
    sondetwin(&[
        "simulate",
        cfg.to_str().unwrap(),
        "--duration",
        "120",
        "--out",
        rec,
    ]);
    let recording = Recording::open(&rec_path).unwrap();
    let truths: Vec<FrameTruth> = decoded(&recording, "/frame_truth");
    let telemetry: Vec<Telemetry> = decoded(&recording, "/telemetry");
    assert_eq!(truths.len(), telemetry.len());
    assert!(truths.len() >= 120, "{} frames", truths.len());
    // The truth of the configured quantity (specific force, 2 g) is the downlink's own flag.
    for (t, m) in truths.iter().zip(&telemetry) {
        assert_eq!(t.frame_number, m.frame_number);
        assert_eq!(t.header.stamp, m.header.stamp);
        assert_eq!(
            t.specific_force_exceeded, m.acceleration_limit_exceeded,
            "{t:?}"
        );
        assert_eq!(t.specific_force_peak_mps2, m.frame_peak_acceleration_mps2);
        assert!((t.specific_force_limit_mps2 - 2.0 * 9.80665).abs() < 1e-12);
        assert!((t.kinematic_limit_mps2 - 9.80665).abs() < 1e-12);
        // Time above lies within the window and is positive only where the peak is above.
        for (above, exceeded) in [
            (t.specific_force_time_above_s, t.specific_force_exceeded),
            (t.kinematic_time_above_s, t.kinematic_exceeded),
        ] {
            assert!((0.0..=1.0 + 1e-9).contains(&above), "{t:?}");
            if !exceeded {
                assert_eq!(above, 0.0, "{t:?}");
            }
        }
    }
    let exceeded = truths.iter().filter(|t| t.specific_force_exceeded).count();
    assert!(exceeded > 0, "the gusty launch exceeds 2 g at times");

    let flags_path = dir.path().join("flags.jsonl");
    sondetwin(&["flag", rec, "--out", flags_path.to_str().unwrap()]);
    let flags = std::fs::read_to_string(&flags_path).unwrap();
    assert_eq!(flags.lines().count(), truths.len());
    let out = sondetwin(&[
        "score",
        "--truth",
        rec,
        "--flags",
        flags_path.to_str().unwrap(),
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for q in ["specific_force", "kinematic"] {
        let s = &v[q];
        let n = |k: &str| s[k].as_u64().unwrap();
        assert_eq!(n("truth_frames"), truths.len() as u64, "{q}");
        assert_eq!(n("missing"), 0, "{q}");
        assert_eq!(
            n("true_positives") + n("false_positives") + n("true_negatives") + n("false_negatives"),
            truths.len() as u64,
            "{q}"
        );
        println!(
            "baseline on gusty-accel (120 s), {q}: TP {} FP {} TN {} FN {}, events {} of {}",
            n("true_positives"),
            n("false_positives"),
            n("true_negatives"),
            n("false_negatives"),
            n("events_detected"),
            s["events"].as_array().unwrap().len()
        );
    }
    assert_eq!(
        v["specific_force"]["truth_exceeded"].as_u64().unwrap(),
        exceeded as u64
    );
    // Text output and a figure.
    let png = dir.path().join("score.png");
    let out = sondetwin(&[
        "score",
        "--truth",
        rec,
        "--flags",
        flags_path.to_str().unwrap(),
        "--plot",
        png.to_str().unwrap(),
    ]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("specific_force:") && text.contains("confusion: TP"),
        "{text}"
    );
    assert!(
        std::fs::metadata(&png)
            .map(|m| m.len() > 1000)
            .unwrap_or(false)
            || {
                eprintln!("no figure: {}", String::from_utf8_lossy(&out.stderr));
                false
            }
    );
}

#[test]
fn score_names_what_is_wrong_with_its_inputs() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("flags.csv");
    std::fs::write(&bad, "frame,flag\n1,yes\n").unwrap();
    let cfg = Path::new(env!("CARGO_MANIFEST_DIR")).join("launch-config/gusty-accel.yaml");
    let rec_path = dir.path().join("r.mcap");
    sondetwin(&[
        "simulate",
        cfg.to_str().unwrap(),
        "--duration",
        "5",
        "--out",
        rec_path.to_str().unwrap(),
    ]);
    let out = Command::new(env!("CARGO_BIN_EXE_sondetwin"))
        .args([
            "score",
            "--truth",
            rec_path.to_str().unwrap(),
            "--flags",
            bad.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("flags.csv") && err.contains("line 2: flag `yes`"),
        "{err}"
    );
}

#[test]
fn an_independent_live_flagger_is_scored_against_the_recording_of_the_same_run() {
    use crate::interop_peers::{Peer, free_port, python};
    use std::time::Duration;
    let Some(py) = python("an_independent_live_flagger_is_scored_against_the_recording") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let rec = dir.path().join("live.mcap");
    let flags = dir.path().join("live-flags.jsonl");
    let port = free_port();
    let cfg = Path::new(env!("CARGO_MANIFEST_DIR")).join("launch-config/gusty-accel.yaml");
    let node = Command::new(env!("CARGO_BIN_EXE_sondetwin"))
        .arg("run")
        .arg(&cfg)
        .args(["--speed", "10", "--duration", "60", "--no-dds"])
        .args(["--zenoh-port", &port.to_string()])
        .arg("--record")
        .arg(&rec)
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(300));
    let connect = format!("tcp/127.0.0.1:{port}");
    let peer = Peer::spawn(
        &py,
        "flag_live.py",
        &[
            "--connect",
            &connect,
            "--count",
            "30",
            "--timeout",
            "30",
            "--out",
            flags.to_str().unwrap(),
        ],
    );
    let out = node.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (code, err) = peer.wait(Duration::from_secs(40));
    assert_eq!(code, 0, "{err}");
    let rows = std::fs::read_to_string(&flags).unwrap().lines().count() as u64;
    let out = sondetwin(&[
        "score",
        "--truth",
        rec.to_str().unwrap(),
        "--flags",
        flags.to_str().unwrap(),
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for q in ["specific_force", "kinematic"] {
        let s = &v[q];
        let n = |k: &str| s[k].as_u64().unwrap();
        // Every live frame is a frame of the recording; the ones the subscriber joined too late
        // for are lost frames, left out of the counts.
        assert_eq!(n("flag_rows"), rows, "{q}");
        assert_eq!(n("unknown"), 0, "{q}");
        assert_eq!(n("duplicates"), 0, "{q}");
        assert_eq!(n("matched"), rows, "{q}");
        assert_eq!(n("missing"), n("truth_frames") - rows, "{q}");
        assert_eq!(
            n("true_positives") + n("false_positives") + n("true_negatives") + n("false_negatives"),
            rows,
            "{q}"
        );
        println!(
            "live Python flagger, {q}: {rows} of {} frames received; TP {} FP {} TN {} FN {}",
            n("truth_frames"),
            n("true_positives"),
            n("false_positives"),
            n("true_negatives"),
            n("false_negatives")
        );
    }
}

/// Issue 14's convergence claim for the whole library: every scenario flown at its step and
/// at half of it gives every frame the same truth on both quantities (so the same exceedance
/// events, no end moved by even one frame).
#[test]
fn every_scenario_s_truth_converges_when_the_step_is_halved() {
    use sondetwin::downlink::accel_flag::AccelQuantity;
    use sondetwin::flagging::scenario::{Convergence, configured_step_s, fly, scenario_files};
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("launch-config/scenarios");
    let files = scenario_files(&dir).unwrap();
    assert!(files.len() >= 7, "{files:?}");
    let mut wrong = Vec::new();
    for path in &files {
        let name = path.file_stem().unwrap().to_string_lossy().to_string();
        let dt = configured_step_s(path).unwrap();
        let start = std::time::Instant::now();
        let coarse = fly(path, dt).unwrap();
        let fine = fly(path, dt / 2.0).unwrap();
        assert!(
            coarse.truth.len() > 5,
            "{name}: {} frames",
            coarse.truth.len()
        );
        for q in [AccelQuantity::SpecificForce, AccelQuantity::Kinematic] {
            let c = Convergence::of(&coarse, &fine, q);
            println!(
                "{name} {q:?}: {:.0} s at Δt {dt} and {} ({:.1} s wall): events {:?}, frames differing {:?}",
                coarse.sim_s,
                dt / 2.0,
                start.elapsed().as_secs_f64(),
                c.coarse_events,
                c.differing_frames
            );
            if !c.differing_frames.is_empty() || c.largest_event_shift() != Some(0) {
                wrong.push(format!("{name} {q:?}: {c:?}"));
            }
        }
    }
    assert!(wrong.is_empty(), "{wrong:#?}");
}
