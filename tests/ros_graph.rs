//! The node as the ROS 2 graph sees it over DDS: what CycloneDDS discovers through its builtin
//! topics, and a start and shutdown without ERROR lines.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

use crate::interop_peers::{Peer, free_port, python};

/// A domain of its own, so that other tests' participants are not in the picture.
const DOMAIN: &str = "57";

#[test]
fn cyclonedds_sees_rt_clock_with_one_type_and_the_run_logs_no_error() {
    let Some(py) = python("cyclonedds_sees_rt_clock_with_one_type_and_the_run_logs_no_error")
    else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let topics = dir.path().join("topics.json");
    let watcher = Peer::spawn(
        &py,
        "dds_topics.py",
        &[
            "--domain",
            DOMAIN,
            "--seconds",
            "9",
            "--out",
            topics.to_str().unwrap(),
        ],
    );
    let port = free_port().to_string();
    let run = Command::new(env!("CARGO_BIN_EXE_sondetwin"))
        .current_dir(dir.path())
        .arg("run")
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("launch-config/default.yaml"))
        .args(["--speed", "10", "--duration", "60", "--no-record"])
        .args(["--zenoh-port", &port])
        .env("ROS_DOMAIN_ID", DOMAIN)
        .env_remove("RUST_LOG")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{stderr}");
    let (code, err) = watcher.wait(Duration::from_secs(30));
    assert_eq!(code, 0, "{err}");
    let seen: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&topics).unwrap()).unwrap();
    let on_clock = |kind: &str| -> Vec<String> {
        seen[kind]
            .as_array()
            .unwrap()
            .iter()
            .filter(|pair| pair[0] == "rt/clock")
            .map(|pair| pair[1].as_str().unwrap().to_owned())
            .collect()
    };
    let (publications, subscriptions) = (on_clock("publications"), on_clock("subscriptions"));
    assert_eq!(
        publications,
        ["rosgraph_msgs::msg::dds_::Clock_"],
        "rt/clock publications: {seen}"
    );
    assert!(
        subscriptions
            .iter()
            .all(|t| t == "rosgraph_msgs::msg::dds_::Clock_"),
        "rt/clock subscriptions of another type: {subscriptions:?}"
    );
    assert!(
        seen["publications"]
            .as_array()
            .unwrap()
            .iter()
            .any(|p| p[0] == "rt/radiosonde/telemetry"),
        "the node's telemetry was not discovered: {seen}"
    );
    let errors: Vec<&str> = stderr.lines().filter(|l| l.contains("ERROR")).collect();
    assert!(
        errors.is_empty(),
        "ERROR lines at start or shutdown:\n{stderr}"
    );
    println!(
        "CycloneDDS: rt/clock published as {publications:?}, subscribed as {subscriptions:?}; no ERROR line in {} lines of stderr",
        stderr.lines().count()
    );
}
