//! Prediction while flying (issue 13): a whole `run --speed max` with `prediction` off and
//! on, in one run of this bench: the flight's own real-time factor both ways and their ratio
//! (target: with prediction at least 80 % of without), and where the prediction made at
//! burst put the landing against where the flight landed (Mahalanobis distance within the
//! prediction's own 95 % ellipse).
//!
//! `cargo bench --bench prediction` flies `launch-config/default.yaml` (every model on);
//! `-- --short` the test suite's short flight (a 1.7 m burst diameter without the film, at
//! Δt = 0.5 s); `-- --set KEY=VALUE` overrides a key of either (repeatable).

use std::path::Path;
use std::process::Command;

#[path = "../tests/recorded.rs"]
mod recorded;

use sondetwin::msg::{FlightEvent, FlightState, LandingPrediction};

use recorded::recorded;

const SHORT: [&str; 5] = [
    "flight.balloon.model.gas.burst_diameter_m=1.7",
    "flight.balloon.model.gas.film.model=none",
    "flight.solver.dt_s=0.5",
    "downlink.after_landing_s=1",
    "seed=7",
];

/// Runs the node; returns its summary lines.
fn run(cfg: &str, rec: &Path, prediction: bool, sets: &[String]) -> String {
    let mut args: Vec<String> = [
        "run",
        cfg,
        "--speed",
        "max",
        "--zenoh-port",
        "0",
        "--record",
        rec.to_str().unwrap(),
        "--set",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    args.push(format!("prediction.enabled={prediction}"));
    for s in sets {
        args.extend(["--set".to_owned(), s.clone()]);
    }
    let out = Command::new(env!("CARGO_BIN_EXE_sondetwin"))
        .args(&args)
        .output()
        .expect("run sondetwin");
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "sondetwin {args:?} failed:\n{err}");
    err.lines()
        .filter(|l| l.starts_with("stopped") || l.starts_with("predictions:"))
        .collect::<Vec<_>>()
        .join("\n")
}

/// "stopped (…): X s simulated in Y s wall (the flight Z s, …" → (X, Y, Z).
fn times(summary: &str) -> (f64, f64, f64) {
    let line = summary.lines().find(|l| l.starts_with("stopped")).unwrap();
    let nums: Vec<f64> = line
        .split_whitespace()
        .filter_map(|w| w.trim_end_matches(',').parse().ok())
        .collect();
    (nums[0], nums[1], nums[2])
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut sets: Vec<String> = Vec::new();
    if args.iter().any(|a| a == "--short") {
        sets.extend(SHORT.iter().map(|s| s.to_string()));
    }
    for w in args.windows(2) {
        if w[0] == "--set" {
            sets.push(w[1].clone());
        }
    }
    let cfg = Path::new(env!("CARGO_MANIFEST_DIR")).join("launch-config/default.yaml");
    let cfg = cfg.to_str().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let (off_rec, on_rec) = (dir.path().join("off.mcap"), dir.path().join("on.mcap"));
    println!("default.yaml {sets:?}, run --speed max, DDS and Zenoh on, recording");
    let off = run(cfg, &off_rec, false, &sets);
    let (sim, wall, flight) = times(&off);
    let rtf_off = sim / flight;
    println!(
        "prediction off: {sim:.1} s simulated, the flight {flight:.1} s wall (node {wall:.1} s): real-time factor {rtf_off:.1}"
    );
    let on = run(cfg, &on_rec, true, &sets);
    let (sim, wall, flight) = times(&on);
    let rtf_on = sim / flight;
    println!(
        "prediction on:  {sim:.1} s simulated, the flight {flight:.1} s wall (node {wall:.1} s, finishing the last prediction): real-time factor {rtf_on:.1}"
    );
    if let Some(l) = on.lines().find(|l| l.starts_with("predictions:")) {
        println!("                {l}");
    }
    println!(
        "real-time factor with prediction / without: {:.1} % (target >= 80 %)",
        100.0 * rtf_on / rtf_off
    );

    let predictions: Vec<LandingPrediction> = recorded(&on_rec, "/radiosonde/prediction");
    let states: Vec<FlightState> = recorded(&on_rec, "/radiosonde/state");
    let events: Vec<FlightEvent> = recorded(&on_rec, "/radiosonde/events");
    let landed = events.iter().any(|e| e.kind == FlightEvent::LANDED);
    let last = &states.last().unwrap().radio_pose.position;
    for p in &predictions {
        let (x, y) = (last.x - p.landing_east_m, last.y - p.landing_north_m);
        let k = sondetwin::predict::prediction_ellipse_k(0.95, p.landed as usize);
        let m2 = sondetwin::predict::mahalanobis2(
            p.landing_sd_east_m,
            p.landing_sd_north_m,
            p.landing_correlation,
            [x, y],
        );
        println!(
            "prediction from t = {:7.1} s{}: mean landing {:6.0} m east, {:6.0} m north; the flight's {} {:6.0} m east, {:6.0} m north of it; Mahalanobis² {m2:5.2} ({} the 95 % ellipse, k = {k:.2}; semi-axes {:.0} × {:.0} m)",
            p.start_time_s,
            if p.burst_ahead { "" } else { " (after burst)" },
            p.landing_east_m,
            p.landing_north_m,
            if landed { "landing" } else { "last position" },
            x,
            y,
            if m2 <= k { "inside" } else { "outside" },
            p.ellipse_95.semi_major_m,
            p.ellipse_95.semi_minor_m
        );
    }
}
