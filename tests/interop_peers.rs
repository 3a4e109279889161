//! Helpers for the interop tests: the pinned Python peers in `tests/python/` run from the
//! `.venv` that `tests/run.sh` creates; every wait is bounded.

use std::io::BufRead;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use sondetwin::msg::builtin_interfaces::Time;
use sondetwin::msg::std_msgs::Header;
use sondetwin::msg::{Telemetry, WindField, sensor_msgs};

pub fn repo() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The venv's Python, or `None` (with a printed SKIP) when the venv is absent.
pub fn python(test: &str) -> Option<PathBuf> {
    let py = repo().join(".venv/bin/python");
    if py.exists() {
        Some(py)
    } else {
        println!(
            "SKIP {test}: {} is absent (tests/run.sh creates it)",
            py.display()
        );
        None
    }
}

/// A peer process, killed when dropped.
pub struct Peer {
    pub name: String,
    child: Child,
}

impl Peer {
    pub fn spawn(py: &Path, script: &str, args: &[&str]) -> Peer {
        let child = Command::new(py)
            .arg(repo().join("tests/python").join(script))
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap_or_else(|e| panic!("starting {script}: {e}"));
        Peer {
            name: script.to_owned(),
            child,
        }
    }

    /// Whether the process has ended.
    pub fn finished(&mut self) -> bool {
        matches!(self.child.try_wait(), Ok(Some(_)))
    }

    /// Waits at most `timeout`; returns the exit code and stderr. Panics on timeout.
    pub fn wait(mut self, timeout: Duration) -> (i32, String) {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(status) = self.child.try_wait().expect("try_wait") {
                let mut err = String::new();
                if let Some(e) = self.child.stderr.take() {
                    for line in std::io::BufReader::new(e).lines().map_while(Result::ok) {
                        err.push_str(&line);
                        err.push('\n');
                    }
                }
                return (status.code().unwrap_or(-1), err);
            }
            assert!(
                Instant::now() < deadline,
                "{} did not finish within {timeout:?}",
                self.name
            );
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

impl Drop for Peer {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Runs a peer to completion within `timeout`; panics with its stderr on failure.
pub fn run(py: &Path, script: &str, args: &[&str], timeout: Duration) -> String {
    let (code, err) = Peer::spawn(py, script, args).wait(timeout);
    assert_eq!(code, 0, "{script} failed:\n{err}");
    err
}

pub fn read_jsonl(path: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(path)
        .unwrap_or_default()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{}: {e}: {l}", path.display())))
        .collect()
}

/// A port that was free on 127.0.0.1 a moment ago.
pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// A telemetry message whose every field differs from its zero value.
/// A Zenoh peer that talks to the node on `127.0.0.1:port` only: no listener of its own, no
/// multicast scouting (nothing leaves the machine).
pub fn zenoh_loopback_peer(port: u16) -> zenoh::Config {
    let mut config = zenoh::Config::default();
    for (k, v) in [
        ("mode", "\"peer\"".to_owned()),
        ("listen/endpoints", "[]".to_owned()),
        ("connect/endpoints", format!("[\"tcp/127.0.0.1:{port}\"]")),
        ("scouting/multicast/enabled", "false".to_owned()),
    ] {
        config.insert_json5(k, &v).unwrap();
    }
    config
}

/// The rmw_zenoh key of the default node's wind-field topic.
pub fn wind_field_key() -> String {
    use sondetwin::msg::RosMessage;
    sondetwin::transport::zenoh::data_key(
        0,
        "/radiosonde/wind_field",
        &WindField::dds_type_name(),
        &WindField::type_hash(),
    )
}

/// `--set` arguments that fly default.yaml without its fluctuation models (gusts, vertical
/// air motion, wake), for tests of the node's pacing rather than the physics: with them the
/// node flies at about 10x real time on two shared cores.
pub const WITHOUT_FLUCTUATIONS: [&str; 6] = [
    "--set",
    "flight.wind.gusts.enabled=false",
    "--set",
    "flight.wind.vertical.enabled=false",
    "--set",
    "flight.balloon.wake.enabled=false",
];

pub fn telemetry(frame: u32) -> Telemetry {
    Telemetry {
        header: Header {
            stamp: Time::from_secs_f64(f64::from(frame) + 0.25),
            frame_id: "S7654321".into(),
        },
        frame_number: frame,
        serial: "S7654321".into(),
        gps_time: Time {
            sec: 1_765_000_000 + frame as i32,
            nanosec: 125_000_000,
        },
        latitude_deg: 60.123_456_789,
        longitude_deg: 24.987_654_321,
        altitude_m: 1000.0 + f64::from(frame) * 5.125,
        velocity_east_mps: 3.5,
        velocity_north_mps: -1.25,
        velocity_up_mps: 5.0625,
        pressure_hpa: 898.7,
        temperature_c: -3.4,
        humidity_percent: 71.5,
        battery_v: 2.875,
        satellites: 9,
        frame_peak_acceleration_mps2: 12.75,
        acceleration_limit_exceeded: frame % 2 == 1,
        link: vec![sondetwin::msg::StationLink {
            station: "home".into(),
            distance_m: 10_000.0 + f64::from(frame),
            elevation_deg: 5.5,
            horizon_m: 180_000.0,
            in_view: true,
            path_loss_db: 104.5,
            received_power_dbm: -86.75,
            noise_dbm: -128.0,
            snr_db: 41.25,
            reception: sondetwin::msg::StationLink::RECEPTION_REPAIRED,
            byte_errors: frame % 7,
        }],
    }
}

pub fn fix(frame: u32) -> sensor_msgs::NavSatFix {
    sensor_msgs::NavSatFix {
        header: Header {
            stamp: Time::from_secs_f64(f64::from(frame)),
            frame_id: "gps".into(),
        },
        status: sensor_msgs::NavSatStatus {
            status: sensor_msgs::NavSatStatus::STATUS_FIX,
            service: sensor_msgs::NavSatStatus::SERVICE_GPS
                | sensor_msgs::NavSatStatus::SERVICE_GALILEO,
        },
        latitude: 60.5,
        longitude: 25.25,
        altitude: 1234.0 + f64::from(frame),
        position_covariance: [4.0, 0.0, 0.0, 0.0, 4.0, 0.0, 0.0, 0.0, 9.0],
        position_covariance_type: sensor_msgs::NavSatFix::COVARIANCE_TYPE_DIAGONAL_KNOWN,
    }
}

/// The wind field the Python publishers send, as JSON and as the struct it must decode to.
pub fn wind_field() -> (String, WindField) {
    let w = WindField {
        header: Header {
            stamp: Time {
                sec: 12,
                nanosec: 500,
            },
            frame_id: "ecmwf".into(),
        },
        altitude_m: vec![0.0, 1500.0, 10000.0],
        u_mps: vec![2.0, 8.5, 30.25],
        v_mps: vec![-1.0, 0.5, 4.0],
        w_mps: vec![],
        gust_intensity_mps: 1.5,
    };
    (serde_json::to_string(&w).unwrap(), w)
}

/// Compares a decoded message (JSON from a peer) with ours, field by field, naming the first
/// difference. Numbers compare as f64 (exact: Python writes floats round-trip exactly).
pub fn assert_same(path: &str, ours: &serde_json::Value, theirs: &serde_json::Value) {
    use serde_json::Value;
    match (ours, theirs) {
        (Value::Object(a), Value::Object(b)) => {
            let ka: Vec<_> = a.keys().collect();
            let kb: Vec<_> = b.keys().collect();
            assert_eq!(ka, kb, "{path}: field names differ");
            for (k, v) in a {
                assert_same(&format!("{path}.{k}"), v, &b[k]);
            }
        }
        (Value::Array(a), Value::Array(b)) => {
            assert_eq!(a.len(), b.len(), "{path}: lengths differ");
            for (i, (x, y)) in a.iter().zip(b).enumerate() {
                assert_same(&format!("{path}[{i}]"), x, y);
            }
        }
        (Value::Number(a), Value::Number(b)) => {
            assert_eq!(a.as_f64(), b.as_f64(), "{path}");
        }
        (a, b) => assert_eq!(a, b, "{path}"),
    }
}
