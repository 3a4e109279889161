//! A live run with wind from an independent Python publisher over Zenoh (and a malformed
//! one), re-flown by `simulate --wind-from`: the wind changes the drift as expected, the bad
//! input is rejected without disturbing the flight, and the re-flight reproduces the recorded
//! state bit for bit.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

use sondetwin::msg::std_msgs::Header;
use sondetwin::msg::{FlightEvent, FlightState, RosMessage, WindField};

use crate::interop_peers::{Peer, free_port, python};

fn raw(path: &Path, topic: &str) -> Vec<Vec<u8>> {
    let bytes = std::fs::read(path).unwrap();
    let mut v: Vec<(u64, Vec<u8>)> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .filter_map(|m| m.ok())
        .filter(|m| m.channel.topic == topic)
        .map(|m| (m.log_time, m.data.into_owned()))
        .collect();
    v.sort_by_key(|(t, _)| *t);
    v.into_iter().map(|(_, d)| d).collect()
}

/// Every message of `topic`, decoded, in log-time order.
fn decoded<M: RosMessage>(path: &Path, topic: &str) -> Vec<M> {
    raw(path, topic)
        .iter()
        .map(|d| M::from_cdr(d).unwrap())
        .collect()
}

/// Publishes a good wind field, then bytes that do not decode, with the Python peer `script`.
fn publish_good_then_garbage(py: &Path, script: &str, common: &[&str], timeout: Duration) {
    let json = serde_json::to_string(&east_wind(25.0)).unwrap();
    for extra in [&["--json", json.as_str()][..], &["--garbage"][..]] {
        let (code, err) = Peer::spawn(py, script, &[common, extra].concat()).wait(timeout);
        assert_eq!(code, 0, "{script}: {err}");
    }
}

/// A uniform wind towards the east at every level, no gusts.
fn east_wind(speed_mps: f64) -> WindField {
    WindField {
        header: Header::default(),
        altitude_m: vec![0.0, 40_000.0],
        u_mps: vec![speed_mps, speed_mps],
        v_mps: vec![0.0, 0.0],
        w_mps: vec![],
        gust_intensity_mps: 0.0,
    }
}

#[test]
fn zenoh_wind_changes_the_drift_and_simulate_wind_from_reproduces_the_run_bit_for_bit() {
    let Some(py) = python(
        "zenoh_wind_changes_the_drift_and_simulate_wind_from_reproduces_the_run_bit_for_bit",
    ) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("live.mcap"), dir.path().join("again.mcap"));
    let port = free_port();
    let cfg = Path::new(env!("CARGO_MANIFEST_DIR")).join("launch-config/default.yaml");
    let node = Command::new(env!("CARGO_BIN_EXE_sondetwin"))
        .args([
            "run",
            cfg.to_str().unwrap(),
            "--speed",
            "20",
            "--duration",
            "120",
            "--no-dds",
        ])
        .args([
            "--zenoh-port",
            &port.to_string(),
            "--record",
            a.to_str().unwrap(),
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    let connect = format!("tcp/127.0.0.1:{port}");
    let common = [
        "--connect",
        &connect,
        "--topic",
        "/radiosonde/wind_field",
        "--type",
        WindField::TYPE_NAME,
    ];
    publish_good_then_garbage(&py, "pub_zenoh.py", &common, Duration::from_secs(20));
    let out = node.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");

    let events: Vec<FlightEvent> = decoded(&a, "/radiosonde/events");
    assert!(
        events
            .iter()
            .any(|e| e.kind == FlightEvent::WIND_REJECTED && e.detail.contains("does not decode")),
        "{events:?}"
    );
    let winds = raw(&a, "/radiosonde/wind_field");
    assert!(!winds.is_empty(), "no accepted field recorded\n{stderr}");
    let states: Vec<FlightState> = decoded(&a, "/radiosonde/state");
    let last = states.last().unwrap();
    // Under the default profile the radio drifts at a few m/s; the field pushes it east.
    assert!(
        last.radio_velocity_mps.x > 15.0,
        "radio east velocity {} m/s after a 25 m/s field",
        last.radio_velocity_mps.x
    );

    let again = Command::new(env!("CARGO_BIN_EXE_sondetwin"))
        .args([
            "simulate",
            "--wind-from",
            a.to_str().unwrap(),
            "--duration",
            "120",
            "--json",
            "--out",
            b.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(
        again.status.success(),
        "{}",
        String::from_utf8_lossy(&again.stderr)
    );
    let (live, replayed) = (raw(&a, "/radiosonde/state"), raw(&b, "/radiosonde/state"));
    // Every state of the live run is on the grid; each must agree with the re-flight.
    assert!(replayed.len() >= 1200, "{} states re-flown", replayed.len());
    assert!(live.len() >= replayed.len());
    for (i, (x, y)) in live.iter().zip(&replayed).enumerate() {
        assert!(
            x == y,
            "state {i} differs between the live run and its re-flight"
        );
    }
    println!(
        "live run with a Zenoh wind field re-flown: {} states identical bit for bit; radio east velocity {:.2} m/s",
        replayed.len(),
        last.radio_velocity_mps.x
    );
}

#[test]
fn dds_wind_from_cyclonedds_changes_the_drift_and_garbage_is_rejected() {
    let Some(py) = python("dds_wind_from_cyclonedds_changes_the_drift_and_garbage_is_rejected")
    else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("dds.mcap");
    let cfg = Path::new(env!("CARGO_MANIFEST_DIR")).join("launch-config/default.yaml");
    let domain = "63";
    let node = Command::new(env!("CARGO_BIN_EXE_sondetwin"))
        .args([
            "run",
            cfg.to_str().unwrap(),
            "--speed",
            "10",
            "--duration",
            "120",
            "--no-zenoh",
        ])
        .args(["--record", a.to_str().unwrap()])
        .env("ROS_DOMAIN_ID", domain)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let common = [
        "--topic",
        "/radiosonde/wind_field",
        "--type",
        WindField::TYPE_NAME,
        "--domain",
        domain,
    ];
    publish_good_then_garbage(&py, "pub_dds.py", &common, Duration::from_secs(30));
    let out = node.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let events: Vec<FlightEvent> = decoded(&a, "/radiosonde/events");
    assert!(
        events.iter().any(|e| e.kind == FlightEvent::WIND_REJECTED),
        "no rejection event\n{stderr}"
    );
    assert!(
        !raw(&a, "/radiosonde/wind_field").is_empty(),
        "no accepted field\n{stderr}"
    );
    let states: Vec<FlightState> = decoded(&a, "/radiosonde/state");
    let last = states.last().unwrap();
    assert!(
        last.radio_velocity_mps.x > 15.0,
        "radio east velocity {} m/s after a 25 m/s field over DDS",
        last.radio_velocity_mps.x
    );
    assert!(
        states.iter().all(|s| s.radio_pose.position.z.is_finite()),
        "the garbage disturbed the flight"
    );
    println!(
        "DDS wind from cyclonedds: radio east velocity {:.2} m/s at the end; garbage rejected",
        last.radio_velocity_mps.x
    );
}

/// `simulate --wind-from` of a recording split into parts reads the wind inputs of every
/// part; pointed at a later part it says which file to re-fly from.
#[test]
fn wind_from_a_recording_in_parts_reads_every_part() {
    use sondetwin::node::topics::Topic;
    use sondetwin::record::writer::{Recorder, RecorderOptions};
    use std::collections::BTreeMap;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    let options = RecorderOptions {
        flush_interval: Duration::from_secs(3600),
        chunks_per_file: 10,
        ..RecorderOptions::default()
    };
    let spec = Topic::WindField.channel_spec("/radiosonde/wind_field");
    let rec = Recorder::start(&path, &[spec], options).unwrap();
    let h = rec.handle();
    let launch_ns: u64 = 1_800_000_000_000_000_000;
    let yaml = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("launch-config/default.yaml"),
    )
    .unwrap();
    h.metadata(
        "sondetwin",
        BTreeMap::from([
            ("config_yaml".to_owned(), yaml),
            ("launch_utc_ns".to_owned(), launch_ns.to_string()),
        ]),
    );
    for k in 0..25u64 {
        let t = launch_ns + k * 1_000_000_000;
        assert!(h.message(0, t, t, east_wind(k as f64).to_cdr()));
        assert!(h.flush());
    }
    drop(h);
    let summary = rec.finish();
    assert_eq!(summary.more_parts.len(), 2, "{}", summary.describe());

    let (_, replayed) =
        sondetwin::cli::simulate::load_recorded(&path, &[], false).expect("the first part");
    let times: Vec<f64> = replayed.winds.iter().map(|(t, _)| *t).collect();
    assert_eq!(times.len(), 25);
    assert!(
        times
            .iter()
            .enumerate()
            .all(|(k, t)| (t - k as f64).abs() < 1e-9),
        "{times:?}"
    );
    assert_eq!(replayed.winds[24].1.u_mps[0], 24.0);

    let err = sondetwin::cli::simulate::load_recorded(&summary.more_parts[0], &[], false)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("later part") && err.contains("run.mcap"),
        "{err}"
    );
}
