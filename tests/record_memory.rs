//! What the MCAP recorder keeps in memory per chunk, measured as live heap (the counting
//! allocator of [`crate::heap`]) in a child process of this test binary, so that the tests
//! running beside it in the suite do not blur the figures.

use std::process::Command;

use sondetwin::node::topics::Topic;
use sondetwin::record::{ChannelSpec, Recorder, RecorderOptions};

use crate::heap::live_bytes;

/// The node's own channel set, as `sondetwin run` declares it.
fn node_channels() -> Vec<ChannelSpec> {
    Topic::ALL
        .iter()
        .map(|t| t.channel_spec(&format!("/radiosonde/{}", t.name())))
        .collect()
}

/// Live heap after every flush listed in `marks` (ascending): each flush closes one chunk
/// holding one message on every channel, the worst case for the per-channel index of a
/// chunk.
fn heap_after_flushes(options: RecorderOptions, marks: &[u64]) -> Vec<(u64, i64)> {
    let dir = tempfile::tempdir().unwrap();
    let channels = node_channels();
    let options_chunks = options.chunks_per_file;
    let rec = Recorder::start(&dir.path().join("m.mcap"), &channels, options).unwrap();
    let h = rec.handle();
    let payload = vec![0u8; 120];
    let mut out = Vec::new();
    let last = *marks.last().unwrap();
    for flush in 1..=last {
        let ns = flush * 500_000_000;
        for channel in 0..channels.len() {
            assert!(h.message(channel, ns, ns, payload.clone()));
        }
        assert!(h.flush_and_wait());
        if marks.contains(&flush) {
            out.push((flush, live_bytes()));
        }
    }
    drop(h);
    let summary = rec.finish();
    assert_eq!(summary.error, None);
    assert_eq!(summary.flushes, last);
    // A part's first chunk holds the schemas and channels, the rest one flush each.
    let parts = if options_chunks < last {
        last / (options_chunks - 1)
    } else {
        0
    };
    assert_eq!(summary.more_parts.len() as u64, parts);
    out
}

/// Runs one `#[ignore]`d test of this module alone in a child process; returns its stdout.
fn in_child(test: &str) -> String {
    let out = Command::new(std::env::current_exe().unwrap())
        .args([
            test,
            "--exact",
            "--ignored",
            "--nocapture",
            "--test-threads=1",
        ])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "{test} failed:\n{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
}

#[test]
#[ignore = "run alone in a child process by recorder_heap_stays_bounded_across_parts (it measures the process's heap)"]
fn recorder_heap_child() {
    let flushes = 10_000u64;
    let marks: Vec<u64> = (1..=flushes / 250).map(|i| i * 250).collect();
    // Only the test's own flushes close chunks.
    let options = |chunks_per_file| RecorderOptions {
        flush_interval: std::time::Duration::from_secs(3600),
        compress: true,
        chunks_per_file,
    };
    let baseline = live_bytes();
    let one_file = heap_after_flushes(options(u64::MAX), &marks);
    let at = |heap: &[(u64, i64)], flush: u64| heap.iter().find(|h| h.0 == flush).unwrap().1;
    let per_chunk = (at(&one_file, 10_000) - at(&one_file, 5000)) as f64 / 5000.0;
    println!(
        "heap: one file: {} bytes live after 1000 flushes, {} after 5000, {} after 10 000 \
         (above {baseline} before): {per_chunk:.0} bytes kept per chunk ({} channels)",
        at(&one_file, 1000) - baseline,
        at(&one_file, 5000) - baseline,
        at(&one_file, 10_000) - baseline,
        node_channels().len()
    );
    // If the mcap crate ever stops keeping its chunk indexes, this says so, and the parts are
    // no longer needed for memory.
    assert!(
        per_chunk > 100.0,
        "the mcap writer keeps {per_chunk:.0} bytes per chunk"
    );

    let parts = heap_after_flushes(options(1000), &marks);
    let peak = |heap: &[(u64, i64)], range: std::ops::RangeInclusive<u64>| {
        heap.iter()
            .filter(|h| range.contains(&h.0))
            .map(|h| h.1)
            .max()
            .unwrap()
    };
    let (first_half, second_half) = (peak(&parts, 0..=5000), peak(&parts, 5001..=10_000));
    println!(
        "heap: parts of 1000 chunks: peak {} bytes live over flushes 1–5000, {} over \
         5001–10 000 (above {baseline} before)",
        first_half - baseline,
        second_half - baseline
    );
    // Bounded: the second 5000 chunks keep no more than the first (64 KiB for the allocator's
    // and the channel's slack), where one file grew by 5000 × per_chunk.
    assert!(
        second_half <= first_half + 64 * 1024,
        "the heap grew from {first_half} to {second_half} bytes across parts"
    );
}

#[test]
fn recorder_heap_stays_bounded_across_parts() {
    let out = in_child("record_memory::recorder_heap_child");
    // The harness prints its "test … " prefix on the line of the first figure.
    let figures: Vec<&str> = out
        .lines()
        .filter_map(|l| l.find("heap: ").map(|i| &l[i..]))
        .collect();
    assert_eq!(figures.len(), 2, "{out}");
    for line in figures {
        println!("{line}");
    }
}

/// One in-process node run at `--speed max`, fed a wind field every 10 ms over Zenoh as the
/// soak does; returns (wall s, live heap bytes) every half second and the run's summary.
async fn node_heap_over_a_flight(
    sim_s: f64,
    record: Option<u64>,
) -> (Vec<(f64, i64)>, sondetwin::node::run::NodeSummary) {
    use sondetwin::msg::{RosMessage, WindField};
    use sondetwin::node::pacing::Speed;
    use sondetwin::node::run::{RunOptions, run};
    use sondetwin::transport::zenoh::ZenohOptions;
    use sondetwin::transport::{NodeIdentity, RosArgs};
    use std::time::{Duration, Instant};

    let dir = tempfile::tempdir().unwrap();
    let config =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("launch-config/default.yaml");
    // The soak's pre-calibration turbulence, for the same reason: wall time.
    let overrides = [
        "flight.wind.gusts.sigma_mps=0.3",
        "flight.wind.gusts.vertical_ratio=1.0",
        "flight.wind.vertical.enabled=false",
        "flight.balloon.wake.enabled=false",
    ]
    .map(String::from);
    let loaded = sondetwin::config::load(&config, &overrides).unwrap();
    let twin = sondetwin::cli::simulate::build_twin(&loaded, 1_780_313_400.0).unwrap();
    let port = crate::interop_peers::free_port();
    let options = RunOptions {
        speed: Speed::Max,
        duration_s: Some(sim_s),
        record: record.map(|_| dir.path().join("n.mcap")),
        flush_interval: Duration::from_millis(500),
        chunks_per_file: record.unwrap_or(u64::MAX),
        identity: NodeIdentity::new(&RosArgs::default(), None).unwrap(),
        dds: None,
        zenoh: Some(ZenohOptions {
            listen_port: Some(port),
            ..ZenohOptions::default()
        }),
        keep_running_after_landing: false,
        spyserver: None,
        spy_feed: None,
    };
    let shutdown = tokio_util::sync::CancellationToken::new();
    let node = tokio::spawn(run(loaded, twin, options, shutdown));
    let config = crate::interop_peers::zenoh_loopback_peer(port);
    tokio::time::sleep(Duration::from_millis(500)).await;
    let session = zenoh::open(config).await.unwrap();
    let key = crate::interop_peers::wind_field_key();
    let publisher = session.declare_publisher(key).await.unwrap();
    let started = Instant::now();
    let mut samples = Vec::new();
    let mut sent = 0u64;
    while !node.is_finished() {
        let field = WindField {
            altitude_m: (0..100).map(|i| f64::from(i) * 400.0).collect(),
            u_mps: vec![5.0 + (sent % 20) as f64; 100],
            v_mps: vec![-2.0; 100],
            gust_intensity_mps: if sent % 60 == 0 { 0.3 } else { f64::NAN },
            ..WindField::default()
        };
        let _ = publisher.put(field.to_cdr()).await;
        sent += 1;
        if sent % 50 == 0 {
            samples.push((started.elapsed().as_secs_f64(), live_bytes()));
        }
        tokio::time::sleep(Duration::from_millis(10)).await;
        assert!(started.elapsed() < Duration::from_secs(1200), "no end");
    }
    let summary = node.await.unwrap().unwrap();
    session.close().await.unwrap();
    (samples, summary)
}

/// `cargo test --test tests record_memory::node_heap -- --ignored --nocapture --test-threads=1`:
/// the whole node's live heap over a flight at `--speed max` with winds, without a recording,
/// with one recording file, and with parts of 100 chunks (50 s of wall time), to tell the
/// recorder's growth from anything else's.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "minutes of flight; measures the process's heap, so run it alone"]
async fn node_heap_over_a_flight_with_and_without_the_recording() {
    for (what, record) in [
        ("no recording", None),
        ("one file", Some(u64::MAX)),
        ("parts of 100 chunks", Some(100)),
    ] {
        let (samples, summary) = node_heap_over_a_flight(600.0, record).await;
        let n = samples.len();
        assert!(n >= 10, "{n} samples");
        let mb = |b: i64| b as f64 / 1e6;
        let (t0, h0) = samples[n / 10];
        let (t1, h1) = samples[n - 1];
        println!(
            "node heap, {what}: {:.0} s simulated in {:.1} s wall, {} winds applied, {}; \
             live heap {:.2} MB at {t0:.0} s, {:.2} MB at {:.0} s, {:.2} MB at the end ({t1:.0} s): \
             {:.0} bytes per wall second from a tenth in",
            summary.sim_time_s,
            summary.wall_time_s,
            summary.winds_applied,
            summary
                .recording
                .as_ref()
                .map_or("no recording".to_owned(), |r| format!(
                    "{} messages in {} files, {} flushes",
                    r.messages_written,
                    1 + r.more_parts.len(),
                    r.flushes
                )),
            mb(h0),
            mb(samples[n / 2].1),
            samples[n / 2].0,
            mb(h1),
            (h1 - h0) as f64 / (t1 - t0)
        );
    }
}
