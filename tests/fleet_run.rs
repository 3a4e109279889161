//! A fleet in one process: ten sondes on one Zenoh session and one DDS participant, through a
//! router, each complete at an independent subscriber.

use std::collections::BTreeMap;
use std::time::Duration;

use sondetwin::msg::{RosMessage, Telemetry};

use crate::interop_peers::{Peer, python, read_jsonl};
use crate::zenoh_router::{lock_7447, recorded, start_router};

const SONDES: usize = 10;

#[test]
fn a_fleet_of_ten_at_speed_10_delivers_every_sondes_telemetry_through_the_router() {
    let Some(py) =
        python("a_fleet_of_ten_at_speed_10_delivers_every_sondes_telemetry_through_the_router")
    else {
        return;
    };
    let _lock = lock_7447();
    let dir = tempfile::tempdir().unwrap();
    let _router = start_router(&py);
    // Launches 2 s apart (0.2 s at speed 10) from ten sites along a line of latitude.
    let now = chrono::Utc::now();
    let mut yaml = String::from("fleet:\n  sondes:\n");
    for k in 0..SONDES {
        let launch = (now + chrono::Duration::seconds(2 * k as i64))
            .to_rfc3339_opts(chrono::SecondsFormat::Millis, true);
        yaml.push_str(&format!(
            "    - {{namespace: /fleet/s{k}, serial: S30000{k:02}, frequency_mhz: {}, seed: {}, \
             latitude_deg: 60.8, longitude_deg: {}, altitude_m: 100, launch_time: \"{launch}\"}}\n",
            402.0 + 0.1 * k as f64,
            100 + k,
            20.0 + k as f64,
        ));
    }
    let fleet = dir.path().join("fleet.yaml");
    std::fs::write(&fleet, yaml).unwrap();
    let (out, seen, ready) = (
        dir.path().join("tm.jsonl"),
        dir.path().join("tokens.json"),
        dir.path().join("ready"),
    );
    let frames = 21; // a 20 s flight: frames 0..=20
    let sub = Peer::spawn(
        &py,
        "sub_zenoh.py",
        &[
            "--connect",
            "tcp/127.0.0.1:7447",
            "--domain",
            "58",
            "--topic",
            "/fleet/*/telemetry",
            "--type",
            Telemetry::TYPE_NAME,
            "--count",
            &(SONDES * frames).to_string(),
            "--timeout",
            "60",
            "--out",
            out.to_str().unwrap(),
            "--liveliness-seen",
            seen.to_str().unwrap(),
            "--ready-file",
            ready.to_str().unwrap(),
        ],
    );
    let start = std::time::Instant::now();
    while !ready.exists() {
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "subscriber not ready"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    // DDS on a domain of its own (one participant for the fleet), Zenoh with no options.
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_sondetwin"))
        .current_dir(dir.path())
        .arg("run")
        .arg(&fleet)
        .args(["--speed", "10", "--duration", "20"])
        .env("ROS_DOMAIN_ID", "58")
        .env_remove("ZENOH_CONFIG_OVERRIDE")
        .env_remove("ZENOH_SESSION_CONFIG_URI")
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{err}");
    let (code, sub_err) = sub.wait(Duration::from_secs(40));
    assert_eq!(code, 0, "{sub_err}\n{err}");

    let mut per_sonde: BTreeMap<String, Vec<u32>> = BTreeMap::new();
    for line in read_jsonl(&out) {
        let key = line["key"].as_str().unwrap().to_owned();
        let frame = line["message"]["frame_number"].as_u64().unwrap() as u32;
        per_sonde.entry(key).or_default().push(frame);
    }
    assert_eq!(per_sonde.len(), SONDES, "{:?}", per_sonde.keys());
    for (k, (key, got)) in per_sonde.iter().enumerate() {
        assert!(
            key.starts_with(&format!("58/fleet/s{k}/telemetry/")),
            "{key}"
        );
        assert_eq!(got, &(0..frames as u32).collect::<Vec<_>>(), "{key}");
    }
    // One session: every node token carries the same Zenoh id.
    let tokens: Vec<String> =
        serde_json::from_str(&std::fs::read_to_string(&seen).unwrap()).unwrap();
    let nodes: Vec<&String> = tokens.iter().filter(|t| t.contains("/NN/")).collect();
    assert_eq!(nodes.len(), SONDES, "{nodes:#?}");
    let zids: std::collections::BTreeSet<&str> =
        nodes.iter().map(|t| t.split('/').nth(2).unwrap()).collect();
    assert_eq!(zids.len(), 1, "one Zenoh session for the fleet: {zids:?}");
    // Every sonde recorded its own flight, with its own serial.
    let files: Vec<_> = std::fs::read_dir(dir.path().join("runs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(files.len(), SONDES, "{files:?}");
    for k in 0..SONDES {
        let file = files
            .iter()
            .find(|f| {
                f.file_name()
                    .unwrap()
                    .to_string_lossy()
                    .starts_with(&format!("fleet_s{k}-S30000{k:02}-"))
            })
            .unwrap_or_else(|| panic!("no recording of /fleet/s{k} among {files:?}"));
        let tm: Vec<Telemetry> = recorded(file, &format!("/fleet/s{k}/telemetry"));
        assert_eq!(tm.len(), frames, "{}", file.display());
        assert_eq!(tm[0].serial, format!("S30000{k:02}"));
    }
    println!(
        "fleet of {SONDES} at speed 10: {} telemetry messages, every sonde 0..={} at the subscriber through the router, one session ({} node tokens)",
        SONDES * frames,
        frames - 1,
        nodes.len()
    );
}
