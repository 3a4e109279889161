//! `sondetwin frames` and `sondetwin decode` as a user runs them: the wav output, with added
//! noise, decodes with the project's own demodulator to the same frames as the hex output.

use std::path::Path;
use std::process::Command;

/// Runs the binary, failing the test with its stderr when it fails.
pub fn sondetwin(args: &[&str]) -> std::process::Output {
    let out = Command::new(env!("CARGO_BIN_EXE_sondetwin"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "sondetwin {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

#[test]
fn wav_frames_with_noise_decode_to_the_hex_frames() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = Path::new(env!("CARGO_MANIFEST_DIR")).join("launch-config/paper-takeoff.yaml");
    let cfg = cfg.to_str().unwrap();
    let (hex, wav) = (dir.path().join("f.txt"), dir.path().join("f.wav"));
    let fixed = "launch.time=2026-06-01T11:30:00Z";
    sondetwin(&[
        "frames",
        cfg,
        "--format",
        "rawhex",
        "--out",
        hex.to_str().unwrap(),
        "--duration",
        "12",
        "--set",
        fixed,
    ]);
    sondetwin(&[
        "frames",
        cfg,
        "--format",
        "wav",
        "--noise",
        "0.15",
        "--out",
        wav.to_str().unwrap(),
        "--duration",
        "12",
        "--set",
        fixed,
    ]);
    let wav_bytes = std::fs::read(&wav).unwrap();
    assert_eq!(&wav_bytes[..4], b"RIFF");
    let from_hex = sondetwin(&["decode", "--format", "rawhex", hex.to_str().unwrap()]);
    let from_wav = sondetwin(&["decode", "--format", "wav", wav.to_str().unwrap()]);
    let lines = |o: &std::process::Output| {
        String::from_utf8_lossy(&o.stdout)
            .lines()
            .map(str::to_owned)
            .collect::<Vec<_>>()
    };
    let (a, b) = (lines(&from_hex), lines(&from_wav));
    assert_eq!(a.len(), 13, "frames 0..=12");
    assert_eq!(a, b, "the audio path changed the decoded frames");
    println!(
        "13 frames through 48 kHz audio with noise rms 0.15: identical decoder JSON ({})",
        String::from_utf8_lossy(&from_wav.stderr).trim()
    );
}

#[test]
fn simulate_prints_the_json_summary_and_writes_the_csv() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = Path::new(env!("CARGO_MANIFEST_DIR")).join("launch-config/validation/case-b.yaml");
    let csv = dir.path().join("b.csv");
    let out = sondetwin(&[
        "simulate",
        cfg.to_str().unwrap(),
        "--duration",
        "30",
        "--json",
        "--out",
        csv.to_str().unwrap(),
    ]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in [
        "outcome",
        "sim_time_s",
        "wall_time_s",
        "real_time_factor",
        "steps",
        "newton_iterations",
        "mean_ascent_rate_mps",
        "burst_time_s",
        "burst_altitude_m",
        "peak_radio_accel_mps2",
    ] {
        assert!(v.get(key).is_some(), "summary lacks {key}: {v}");
    }
    assert_eq!(v["outcome"], "duration");
    assert!((v["sim_time_s"].as_f64().unwrap() - 30.0).abs() < 1e-6);
    let text = std::fs::read_to_string(&csv).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    for col in [
        "t_s",
        "ball_x_m",
        "ball_y_m",
        "ball_z_m",
        "ball_vx_mps",
        "ball_vy_mps",
        "ball_vz_mps",
        "radio_x_m",
        "radio_y_m",
        "radio_z_m",
        "radio_vx_mps",
        "radio_vy_mps",
        "radio_vz_mps",
        "radio_ax_mps2",
        "radio_ay_mps2",
        "radio_az_mps2",
        "string_length_m",
        "tension_top_n",
        "tension_bottom_n",
        "air_density_kgpm3",
        "balloon_diameter_m",
    ] {
        assert!(header.contains(&col), "CSV lacks {col}");
    }
    assert_eq!(
        text.lines().count(),
        1 + 31,
        "header and one row per second, 0..=30"
    );
}
