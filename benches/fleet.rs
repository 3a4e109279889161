//! Fleet benchmark: how many sondes one core flies at real time. A fleet of `SONDES` runs
//! flat out (`--speed max`) pinned to one core with `taskset`, Zenoh and DDS on, no recording;
//! sondes per core at real time = simulated seconds of all sondes / wall seconds.
//! Run with `cargo bench --bench fleet`.

use std::process::Command;
use std::time::Instant;

const SONDES: usize = 4;
const SIM_S: f64 = 600.0;

fn main() {
    let dir = tempfile::tempdir().expect("a temporary folder");
    let mut yaml = String::from("fleet:\n  sondes:\n");
    for k in 0..SONDES {
        yaml.push_str(&format!(
            "    - {{namespace: /bench/s{k}, serial: S40000{k:02}, seed: {k}}}\n"
        ));
    }
    let fleet = dir.path().join("fleet.yaml");
    std::fs::write(&fleet, yaml).expect("write the fleet file");
    let started = Instant::now();
    let out = Command::new("taskset")
        .args(["-c", "0"])
        .arg(env!("CARGO_BIN_EXE_sondetwin"))
        .current_dir(dir.path())
        .arg("run")
        .arg(&fleet)
        .args(["--speed", "max", "--duration", &SIM_S.to_string()])
        .args(["--no-record", "--zenoh-port", "0"])
        .env("ROS_DOMAIN_ID", "59")
        .output()
        .expect("run the fleet under taskset");
    let wall = started.elapsed().as_secs_f64();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "fleet failed:\n{stderr}");
    let stopped = stderr
        .lines()
        .filter(|l| l.contains("stopped (duration reached)"))
        .count();
    assert_eq!(
        stopped, SONDES,
        "not every sonde flew its {SIM_S} s:\n{stderr}"
    );
    let per_core = SONDES as f64 * SIM_S / wall;
    println!(
        "fleet of {SONDES} × {SIM_S} s at --speed max on one core (DDS + Zenoh, no recording): {wall:.1} s wall → one core flies {per_core:.0} sondes at real time"
    );
}
