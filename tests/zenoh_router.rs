//! The node among other Zenoh processes on one machine, as rmw_zenoh users run it: a router on
//! 127.0.0.1:7447 (eclipse-zenoh in router mode) or none, and two nodes side by side.
//!
//! Every test here uses port 7447, so they hold one lock and never run at the same time; the
//! other tests give their nodes `--zenoh-port` and never touch 7447.

use std::net::{SocketAddr, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::{Mutex, MutexGuard};
use std::time::{Duration, Instant};

use sondetwin::msg::{RosMessage, Telemetry};
use sondetwin::transport::zenoh::gid;

use crate::interop_peers::{Peer, python, read_jsonl};

static PORT_7447: Mutex<()> = Mutex::new(());

/// Serialises the tests that use port 7447 (a failed one must not poison the others).
pub fn lock_7447() -> MutexGuard<'static, ()> {
    PORT_7447.lock().unwrap_or_else(|e| e.into_inner())
}

fn port_7447_answers() -> bool {
    let address: SocketAddr = "127.0.0.1:7447".parse().unwrap();
    TcpStream::connect_timeout(&address, Duration::from_millis(200)).is_ok()
}

fn wait_for(what: &str, timeout: Duration, mut done: impl FnMut() -> bool) {
    let start = Instant::now();
    while !done() {
        assert!(start.elapsed() < timeout, "{what}: not within {timeout:?}");
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// A router of the pinned eclipse-zenoh on 127.0.0.1:7447, up and accepting.
pub fn start_router(py: &Path) -> Peer {
    assert!(
        !port_7447_answers(),
        "another process holds 127.0.0.1:7447; these tests need it free"
    );
    let router = Peer::spawn(
        py,
        "zenoh_router.py",
        &["--listen", "tcp/127.0.0.1:7447", "--timeout", "300"],
    );
    wait_for(
        "the router on 7447",
        Duration::from_secs(30),
        port_7447_answers,
    );
    router
}

/// `sondetwin run` on the default config with no Zenoh options at all, in `dir`.
pub fn node(dir: &Path, args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_sondetwin"));
    c.current_dir(dir)
        .arg("run")
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("launch-config/default.yaml"))
        .args(["--no-dds"])
        .args(args)
        .env_remove("ZENOH_CONFIG_OVERRIDE")
        .env_remove("ZENOH_SESSION_CONFIG_URI")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    c
}

/// Every message of one topic in a recording, decoded.
pub fn recorded<M: RosMessage>(path: &Path, topic: &str) -> Vec<M> {
    let bytes = std::fs::read(path).unwrap();
    mcap::MessageStream::new(&bytes)
        .unwrap()
        .filter_map(|m| m.ok())
        .filter(|m| m.channel.topic == topic)
        .map(|m| M::from_cdr(&m.data).unwrap())
        .collect()
}

/// A telemetry subscriber of the pinned eclipse-zenoh connected to 127.0.0.1:7447, declared
/// (its ready file written) before this returns.
pub fn subscriber(py: &Path, dir: &Path, topic: &str, count: usize) -> (Peer, PathBuf, PathBuf) {
    let name = topic.trim_matches('/').replace('/', "_");
    let (out, seen, ready) = (
        dir.join(format!("{name}.jsonl")),
        dir.join(format!("{name}-tokens.json")),
        dir.join(format!("{name}.ready")),
    );
    let peer = Peer::spawn(
        py,
        "sub_zenoh.py",
        &[
            "--connect",
            "tcp/127.0.0.1:7447",
            "--topic",
            topic,
            "--type",
            Telemetry::TYPE_NAME,
            "--count",
            &count.to_string(),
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
    wait_for(
        "the subscriber's declaration",
        Duration::from_secs(30),
        || ready.exists(),
    );
    (peer, out, seen)
}

fn attachment(line: &serde_json::Value) -> (i64, [u8; 16]) {
    let hex = line["attachment"].as_str().unwrap();
    assert_eq!(hex.len(), 66, "a 33-byte attachment: {hex}");
    let b: Vec<u8> = (0..33)
        .map(|i| u8::from_str_radix(&hex[2 * i..2 * i + 2], 16).unwrap())
        .collect();
    assert_eq!(b[16], 0x10, "GID length byte");
    (
        i64::from_le_bytes(b[..8].try_into().unwrap()),
        b[17..].try_into().unwrap(),
    )
}

fn stderr_of(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn with_a_router_on_7447_a_plain_run_delivers_every_telemetry_message_through_it() {
    let Some(py) =
        python("with_a_router_on_7447_a_plain_run_delivers_every_telemetry_message_through_it")
    else {
        return;
    };
    let _lock = lock_7447();
    let dir = tempfile::tempdir().unwrap();
    let _router = start_router(&py);
    let (sub, out, seen) = subscriber(&py, dir.path(), "/radiosonde/telemetry", 31);
    let rec = dir.path().join("run.mcap");
    let run = node(
        dir.path(),
        &[
            "--speed",
            "10",
            "--duration",
            "30",
            "--record",
            rec.to_str().unwrap(),
        ],
    )
    .output()
    .unwrap();
    let err = stderr_of(&run);
    assert!(run.status.success(), "{err}");
    assert!(
        err.contains("connected to tcp/127.0.0.1:7447"),
        "the node did not say it joined the router:\n{err}"
    );
    let (code, sub_err) = sub.wait(Duration::from_secs(30));
    assert_eq!(code, 0, "{sub_err}");

    let sent: Vec<u32> = recorded::<Telemetry>(&rec, "/radiosonde/telemetry")
        .iter()
        .map(|t| t.frame_number)
        .collect();
    assert_eq!(
        sent,
        (0..=30).collect::<Vec<u32>>(),
        "frames of a 30 s flight"
    );
    let lines = read_jsonl(&out);
    let got: Vec<u32> = lines
        .iter()
        .map(|l| {
            l["message"]["frame_number"]
                .as_u64()
                .expect("decoded by rosbags") as u32
        })
        .collect();
    assert_eq!(
        got, sent,
        "every telemetry message, in order, through the router"
    );

    // rmw_zenoh's key, attachment and tokens.
    let key = format!(
        "0/radiosonde/telemetry/{}/{}",
        Telemetry::dds_type_name(),
        Telemetry::type_hash()
    );
    let tokens: Vec<String> =
        serde_json::from_str(&std::fs::read_to_string(&seen).unwrap()).unwrap();
    let publisher = tokens
        .iter()
        .find(|t| {
            t.contains("/MP/")
                && t.ends_with(&format!(
                    "/%radiosonde/radiosonde_twin/%radiosonde%telemetry/{}/{}/::,10:,:,:,,",
                    Telemetry::dds_type_name(),
                    Telemetry::type_hash()
                ))
        })
        .unwrap_or_else(|| panic!("no telemetry publisher token among {tokens:#?}"));
    let zid = publisher.split('/').nth(2).unwrap();
    let node_token = format!("@ros2_lv/0/{zid}/0/0/NN/%/%radiosonde/radiosonde_twin");
    assert!(
        tokens.contains(&node_token),
        "{node_token} not among {tokens:#?}"
    );
    for (k, line) in lines.iter().enumerate() {
        assert_eq!(line["key"], key);
        let (seq, g) = attachment(line);
        assert_eq!(seq, k as i64 + 1, "sequence numbers from 1 without gaps");
        assert_eq!(g, gid(publisher), "GID = XXH3-128 of {publisher}");
    }
    println!(
        "router on 7447: {} of {} telemetry messages through it, rmw_zenoh keys, attachments, {} tokens",
        got.len(),
        sent.len(),
        tokens.len()
    );
}

#[test]
fn without_a_router_a_plain_run_hosts_7447_and_a_subscriber_there_receives_it() {
    let Some(py) =
        python("without_a_router_a_plain_run_hosts_7447_and_a_subscriber_there_receives_it")
    else {
        return;
    };
    let _lock = lock_7447();
    assert!(
        !port_7447_answers(),
        "127.0.0.1:7447 must be free for this test"
    );
    let dir = tempfile::tempdir().unwrap();
    let rec = dir.path().join("run.mcap");
    let child = node(
        dir.path(),
        &[
            "--speed",
            "10",
            "--duration",
            "60",
            "--record",
            rec.to_str().unwrap(),
        ],
    )
    .spawn()
    .unwrap();
    wait_for(
        "the node on 7447",
        Duration::from_secs(20),
        port_7447_answers,
    );
    let (sub, out, _) = subscriber(&py, dir.path(), "/radiosonde/telemetry", 10);
    let run = child.wait_with_output().unwrap();
    let err = stderr_of(&run);
    assert!(run.status.success(), "{err}");
    assert!(
        err.contains("listening on tcp/127.0.0.1:7447 (no router there)"),
        "{err}"
    );
    // A sign of life every 5 s when stderr is not a terminal (this run lasts about 6 s).
    let status = err
        .lines()
        .find(|l| l.contains("ascent: t = ") && l.contains("× real time, wind fields"))
        .unwrap_or_else(|| panic!("no status line:\n{err}"));
    assert!(status.contains(" frames, "), "{status}");
    let (code, sub_err) = sub.wait(Duration::from_secs(30));
    assert_eq!(code, 0, "{sub_err}");
    let got: Vec<u32> = read_jsonl(&out)
        .iter()
        .map(|l| {
            l["message"]["frame_number"]
                .as_u64()
                .expect("decoded by rosbags") as u32
        })
        .collect();
    let sent: Vec<u32> = recorded::<Telemetry>(&rec, "/radiosonde/telemetry")
        .iter()
        .map(|t| t.frame_number)
        .collect();
    assert_eq!(got.len(), 10);
    assert!(
        got.windows(2).all(|w| w[1] == w[0] + 1) && got.iter().all(|f| sent.contains(f)),
        "contiguous frames of the recorded flight: {got:?}"
    );
    println!(
        "no router: the node held 127.0.0.1:7447; a subscriber there got frames {}..={}",
        got[0],
        got[got.len() - 1]
    );
}

fn two_nodes_in_one_second(with_router: bool) {
    let test = format!("two_nodes_in_one_second (router: {with_router})");
    let Some(py) = python(&test) else {
        return;
    };
    let _lock = lock_7447();
    let dir = tempfile::tempdir().unwrap();
    let router = with_router.then(|| start_router(&py));
    if !with_router {
        assert!(
            !port_7447_answers(),
            "127.0.0.1:7447 must be free for this test"
        );
    }
    let sub = router
        .as_ref()
        .map(|_| subscriber(&py, dir.path(), "/sonde_b/telemetry", 21));
    let started = Instant::now();
    let children: Vec<_> = ["/sonde_a", "/sonde_b"]
        .iter()
        .map(|ns| {
            let remap = format!("__ns:={ns}");
            node(
                dir.path(),
                &[
                    "--speed",
                    "10",
                    "--duration",
                    "20",
                    "--ros-args",
                    "-r",
                    &remap,
                ],
            )
            .spawn()
            .unwrap()
        })
        .collect();
    let spawned = started.elapsed();
    let errs: Vec<String> = children
        .into_iter()
        .map(|c| {
            let out = c.wait_with_output().unwrap();
            let err = stderr_of(&out);
            assert!(out.status.success(), "{err}");
            err
        })
        .collect();
    if !with_router {
        let hosts = errs
            .iter()
            .filter(|e| e.contains("listening on tcp/127.0.0.1:7447"))
            .count();
        let joins = errs
            .iter()
            .filter(|e| e.contains("connected to tcp/127.0.0.1:7447"))
            .count();
        assert_eq!(
            (hosts, joins),
            (1, 1),
            "one hosts 7447, one joins it:\n{errs:#?}"
        );
    }
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir.path().join("runs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    assert_eq!(files.len(), 2, "two recordings: {files:?}");
    for (file, ns) in files.iter().zip(["sonde_a", "sonde_b"]) {
        let name = file.file_name().unwrap().to_string_lossy().into_owned();
        assert!(name.starts_with(&format!("{ns}-T")), "{name}");
        let topic = format!("/{ns}/telemetry");
        let frames: Vec<u32> = recorded::<Telemetry>(file, &topic)
            .iter()
            .map(|t| t.frame_number)
            .collect();
        assert_eq!(frames, (0..=20).collect::<Vec<u32>>(), "{name}");
        let j = crate::record_files::check_mcap(&py, file);
        assert_eq!(j["mcap"]["complete"], true, "{j}");
        assert_eq!(j["mcap"]["decoded"], j["mcap"]["messages"], "{j}");
        assert_eq!(j["rosbags"]["opened"], "original", "{j}");
        assert_eq!(j["rosbags"]["messages"], j["mcap"]["messages"], "{j}");
        assert_eq!(j["rosbags"]["decoded"], j["rosbags"]["messages"], "{j}");
    }
    if let Some((peer, out, _)) = sub {
        let (code, err) = peer.wait(Duration::from_secs(30));
        assert_eq!(code, 0, "{err}");
        assert_eq!(
            read_jsonl(&out).len(),
            21,
            "all of /sonde_b's telemetry via the router"
        );
    }
    println!(
        "two nodes started {:.0} ms apart (router: {with_router}): both flew, recordings {:?}",
        spawned.as_secs_f64() * 1e3,
        files
            .iter()
            .map(|f| f.file_name().unwrap())
            .collect::<Vec<_>>()
    );
}

#[test]
fn two_nodes_started_in_one_second_with_a_router_both_record_distinct_files() {
    two_nodes_in_one_second(true);
}

#[test]
fn two_nodes_started_in_one_second_without_a_router_both_record_distinct_files() {
    two_nodes_in_one_second(false);
}
