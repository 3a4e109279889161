//! Recordings on disk: a synthetic flight written with `Recorder` + `Topic::channel_spec` +
//! `emit`, read back by our reader, `inspect`, `plot`, and by the independent Python readers,
//! whole and cut short at random offsets past the last flush.

use std::collections::BTreeMap;
use std::path::Path;
use std::time::{Duration, Instant};

use sondetwin::downlink::encoder::{Rs41Encoder, SondeTruth};
use sondetwin::downlink::gps::Geodetic;
use sondetwin::downlink::params::DownlinkParams;
use sondetwin::msg::std_msgs::Header;
use sondetwin::msg::{RosMessage, WindField};
use sondetwin::node::topics::{MessageSink, Topic, emit};
use sondetwin::record::reader::Recording;
use sondetwin::record::{RecordHandle, Recorder, RecorderOptions};
use sondetwin::twin::{BodySample, Event, FrameSample, Output, StateSample};

use crate::interop_peers::{python, repo};

/// 2026-06-01T11:30:00Z.
pub const LAUNCH_UTC_NS: i64 = 1_780_313_400_000_000_000;
/// The acceleration limit the synthetic exceedance names.
pub const LIMIT_MPS2: f64 = 20.0;
/// Peak of the synthetic exceedance.
pub const PEAK_MPS2: f64 = 27.5;

/// Writes into a recording, topic index = channel index (channels in `Topic::ALL` order).
pub struct RecordSink(pub RecordHandle);

impl MessageSink for RecordSink {
    fn put<M: RosMessage>(&mut self, topic: Topic, stamp_ns: i64, message: &M) {
        assert!(self.0.message(
            topic.index(),
            stamp_ns as u64,
            stamp_ns as u64,
            message.to_cdr()
        ));
    }
}

pub fn channel_specs() -> Vec<sondetwin::record::ChannelSpec> {
    Topic::ALL
        .iter()
        .map(|t| {
            let name = if t.name().starts_with('/') {
                t.name().to_owned()
            } else {
                format!("/radiosonde/{}", t.name())
            };
            t.channel_spec(&name)
        })
        .collect()
}

fn accel_at(t_s: f64) -> f64 {
    // A bump through the limit between 3 s and 4 s, peaking at 3.5 s.
    let x = (t_s - 3.5) / 0.5;
    if x.abs() < 1.0 {
        LIMIT_MPS2 + (PEAK_MPS2 - LIMIT_MPS2) * (1.0 - x * x)
    } else {
        2.0
    }
}

fn state(t_s: f64) -> StateSample {
    let z = 5.0 * t_s;
    let a = accel_at(t_s);
    let radio = BodySample {
        position_m: [0.5 * t_s, 0.2 * t_s, z],
        orientation_xyzw: [0.0, 0.0, 0.0, 1.0],
        velocity_mps: [0.5, 0.2, 5.0],
        acceleration_mps2: [0.0, 0.0, a],
        angular_velocity_radps: [0.0, 0.0, 0.1],
    };
    let ball = BodySample {
        position_m: [0.5 * t_s, 0.2 * t_s, z + 30.0],
        ..radio
    };
    StateSample {
        t_s,
        ball,
        radio,
        radio_specific_force_mps2: [0.0, 0.0, a + 9.81],
        string_nodes_m: vec![ball.position_m, radio.position_m],
        string_tensions_n: vec![3.0],
        string_length_m: 30.0,
        balloon_diameter_m: 2.0 + 0.01 * t_s,
        air_density_kgpm3: 1.2,
        wind_at_ball_mps: [0.5, 0.2, 0.0],
        link: Vec::new(),
    }
}

/// The twin outputs of a synthetic flight of `frames` seconds: a frame each second, a
/// state every 0.5 s, launch, one exceedance (3 s – 4 s, limit 20, peak 27.5) and a burst
/// one second before the end.
pub fn outputs(frames: usize) -> Vec<Output> {
    let site = Geodetic {
        lat_deg: 60.2,
        lon_deg: 24.9,
        alt_m: 30.0,
    };
    let mut encoder = Rs41Encoder::new(DownlinkParams::default(), site, 7).unwrap();
    let mut out = vec![Output::Event {
        t_s: 0.0,
        event: Event::Launch,
    }];
    for k in 0..frames * 2 {
        let t_s = k as f64 * 0.5;
        out.push(Output::State(Box::new(state(t_s))));
        if k % 2 == 0 {
            let s = state(t_s);
            let truth = SondeTruth {
                utc_ns: LAUNCH_UTC_NS + (t_s * 1e9) as i64,
                position_enu_m: s.radio.position_m,
                velocity_enu_mps: s.radio.velocity_mps,
                temperature_k: 288.0 - 0.0065 * s.radio.position_m[2],
                pressure_pa: 101_325.0 - 12.0 * s.radio.position_m[2],
                in_flight: true,
                descending: false,
                xdata: None,
            };
            let mut frame = encoder.encode(&truth).unwrap();
            let peak = (0..10)
                .map(|i| accel_at(t_s - 1.0 + 0.1 * f64::from(i + 1)))
                .fold(0.0, f64::max);
            frame.telemetry.peak_accel_mps2 = Some(peak);
            frame.telemetry.accel_limit_exceeded = Some(peak > LIMIT_MPS2);
            out.push(Output::Frame(Box::new(FrameSample {
                t_s,
                frame,
                truth,
                accel_truth: Default::default(),
                link: Vec::new(),
            })));
        }
        if k == 6 {
            out.push(Output::Event {
                t_s: 3.0,
                event: Event::AccelLimitExceeded {
                    limit_mps2: LIMIT_MPS2,
                },
            });
        }
        if k == 8 {
            out.push(Output::Event {
                t_s: 4.0,
                event: Event::AccelLimitCleared {
                    start_s: 3.0,
                    peak_mps2: PEAK_MPS2,
                },
            });
        }
        if k == (frames - 1) * 2 {
            out.push(Output::Event {
                t_s,
                event: Event::Burst {
                    altitude_m: s_z(t_s) + 30.0,
                    diameter_m: 6.0,
                },
            });
        }
    }
    out
}

fn s_z(t_s: f64) -> f64 {
    5.0 * t_s
}

/// A wind field with `u` m/s everywhere.
pub fn wind(u: f64, t_ns: i64) -> WindField {
    WindField {
        header: Header {
            stamp: sondetwin::msg::builtin_interfaces::Time::from_nanos(t_ns),
            frame_id: "launch".into(),
        },
        altitude_m: vec![0.0, 10_000.0],
        u_mps: vec![u, u],
        v_mps: vec![0.0, 0.0],
        w_mps: vec![],
        gust_intensity_mps: -1.0,
    }
}

/// What a synthetic recording holds, for the checks.
pub struct Synthetic {
    /// Messages per topic index.
    pub counts: BTreeMap<usize, u64>,
    /// Total messages.
    pub total: u64,
    /// File length right after the last flush, and the messages written by then.
    pub flushed: Option<(u64, u64)>,
}

/// Writes a synthetic flight of `frames` seconds to `path`. With `flush_at`, the recording
/// is flushed after that many outputs, the file length noted once the flush is on disk, and
/// the rest written afterwards; the file is finished either way.
pub fn write_synthetic(path: &Path, frames: usize, flush_at: Option<usize>) -> Synthetic {
    let rec = Recorder::start(
        path,
        &channel_specs(),
        RecorderOptions {
            flush_interval: Duration::from_secs(3600),
            compress: true,
            ..RecorderOptions::default()
        },
    )
    .unwrap();
    let h = rec.handle();
    h.metadata(
        "sondetwin",
        BTreeMap::from([
            ("config_yaml".into(), "launch: {}\n".into()),
            ("seed".into(), "7".into()),
            ("version".into(), "test".into()),
            ("launch_time_utc".into(), "2026-06-01T11:30:00.000Z".into()),
            ("launch_utc_ns".into(), LAUNCH_UTC_NS.to_string()),
        ]),
    );
    let mut sink = RecordSink(h.clone());
    let mut counter = CountingSink::default();
    let outs = outputs(frames);
    let mut flushed = None;
    let winds = [(1.5, 2.0, true), (99.0, 2.5, false), (-3.0, 6.0, true)];
    for (i, o) in outs.iter().enumerate() {
        emit(o, LAUNCH_UTC_NS, &mut sink);
        emit(o, LAUNCH_UTC_NS, &mut counter);
        for &(u, t, ok) in &winds {
            if (o.t_s() - t).abs() < 1e-9 && matches!(o, Output::State(_)) {
                let ns = LAUNCH_UTC_NS + (t * 1e9) as i64;
                let topic = if ok {
                    Topic::WindField
                } else {
                    Topic::WindFieldRejected
                };
                sink.put(topic, ns, &wind(u, ns));
                counter.put(topic, ns, &wind(u, ns));
            }
        }
        if Some(i + 1) == flush_at {
            h.flush();
            let expected = counter.total;
            let deadline = Instant::now() + Duration::from_secs(20);
            // The flush is on disk once our reader finds every message sent so far.
            loop {
                if let Ok(r) = Recording::open(path)
                    && r.messages.len() as u64 == expected
                {
                    flushed = Some((std::fs::metadata(path).unwrap().len(), expected));
                    break;
                }
                assert!(
                    Instant::now() < deadline,
                    "the flush never reached the disk"
                );
                std::thread::sleep(Duration::from_millis(20));
            }
        }
    }
    drop(sink);
    drop(h);
    let summary = rec.finish();
    assert_eq!(summary.error, None);
    assert_eq!(summary.messages_written, counter.total);
    Synthetic {
        counts: counter.counts,
        total: counter.total,
        flushed,
    }
}

#[derive(Default)]
struct CountingSink {
    counts: BTreeMap<usize, u64>,
    total: u64,
}

impl MessageSink for CountingSink {
    fn put<M: RosMessage>(&mut self, topic: Topic, _stamp_ns: i64, _message: &M) {
        *self.counts.entry(topic.index()).or_default() += 1;
        self.total += 1;
    }
}

pub(crate) fn check_mcap(py: &Path, file: &Path) -> serde_json::Value {
    let out = std::process::Command::new(py)
        .arg(repo().join("tests/python/check_mcap.py"))
        .arg(file)
        .output()
        .expect("running check_mcap.py");
    let text = String::from_utf8_lossy(&out.stdout);
    serde_json::from_str(text.trim()).unwrap_or_else(|e| {
        panic!(
            "check_mcap.py printed no JSON ({e}): {text}\n{}",
            String::from_utf8_lossy(&out.stderr)
        )
    })
}

#[test]
fn the_reader_gets_every_message_channel_and_the_metadata_back() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("flight.mcap");
    let written = write_synthetic(&path, 10, None);
    let rec = Recording::open(&path).unwrap();
    assert!(rec.recovery.finished, "{}", rec.recovery);
    assert_eq!(rec.messages.len() as u64, written.total);
    assert!(
        rec.messages
            .windows(2)
            .all(|w| w[0].log_time_ns <= w[1].log_time_ns)
    );
    for (t, ch) in Topic::ALL.iter().zip(1u16..) {
        let c = rec
            .channel_of(*t)
            .unwrap_or_else(|| panic!("{t:?} missing"));
        assert_eq!(c.schema_name, t.type_name());
        assert!(c.metadata["topic_type_hash"].starts_with("RIHS01_"));
        let n = rec.messages.iter().filter(|m| m.channel_id == c.id).count() as u64;
        assert_eq!(
            n,
            written.counts.get(&t.index()).copied().unwrap_or(0),
            "{t:?} (channel {ch})"
        );
    }
    let meta = rec.sondetwin_metadata().expect("sondetwin metadata");
    assert_eq!(meta["seed"], "7");
    assert_eq!(meta["launch_utc_ns"], LAUNCH_UTC_NS.to_string());
    // Accepted winds only, at the time they were logged.
    let winds = sondetwin::record::recorded_winds(&path).unwrap();
    let got: Vec<(u64, f64)> = winds.iter().map(|(t, w)| (*t, w.u_mps[0])).collect();
    let at = |s: f64| (LAUNCH_UTC_NS + (s * 1e9) as i64) as u64;
    assert_eq!(got, vec![(at(2.0), 1.5), (at(6.0), -3.0)]);
}

#[test]
fn inspect_reports_duration_topics_burst_peak_and_exceedances() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("flight.mcap");
    write_synthetic(&path, 10, None);
    // A copy to look at by hand: SONDETWIN_RECORD_DEMO=/tmp/demo.mcap.
    if let Ok(keep) = std::env::var("SONDETWIN_RECORD_DEMO") {
        std::fs::copy(&path, keep).unwrap();
    }
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_sondetwin"))
        .args(["inspect", "--json"])
        .arg(&path)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(j["finished"], true);
    assert_eq!(j["duration_s"], 9.5);
    assert_eq!(j["launch_time_utc"], "2026-06-01T11:30:00.000Z");
    assert_eq!(j["seed"], "7");
    let topics = j["topics"].as_array().unwrap();
    assert_eq!(topics.len(), Topic::ALL.len());
    let count = |name: &str| {
        topics
            .iter()
            .find(|t| t["topic"] == name)
            .unwrap_or_else(|| panic!("{name} missing"))["messages"]
            .as_u64()
            .unwrap()
    };
    assert_eq!(count("/radiosonde/telemetry"), 10);
    assert_eq!(count("/radiosonde/state"), 20);
    assert_eq!(count("/clock"), 20);
    assert_eq!(count("/radiosonde/wind_field"), 2);
    assert_eq!(count("/radiosonde/wind_field/rejected"), 1);
    assert_eq!(count("/radiosonde/events"), 4);
    let burst = &j["burst"];
    assert_eq!(burst["t_s"], 9.0);
    assert_eq!(burst["altitude_m"], 75.0);
    assert_eq!(j["acceleration_limit_mps2"], LIMIT_MPS2);
    assert_eq!(j["peak_acceleration"]["mps2"], PEAK_MPS2);
    assert_eq!(j["peak_acceleration"]["t_s"], 3.5);
    let x = j["exceedances"].as_array().unwrap();
    assert_eq!(x.len(), 1);
    assert_eq!(x[0]["start_s"], 3.0);
    assert_eq!(x[0]["end_s"], 4.0);
    assert_eq!(x[0]["peak_mps2"], PEAK_MPS2);
    assert!(j["flagged_frames"].as_u64().unwrap() >= 1);
    // The text form carries the same figures.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_sondetwin"))
        .arg("inspect")
        .arg(&path)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    println!("{text}");
    for needle in [
        "9.5 s",
        "2026-06-01T11:30:00.000Z",
        "27.50 m/s²",
        "limit 20.00",
        "/radiosonde/telemetry",
    ] {
        assert!(text.contains(needle), "`{needle}` not in:\n{text}");
    }
}

/// A tiny deterministic generator for cut offsets (xorshift64).
fn offsets(seed: u64, n: usize, lo: u64, hi: u64) -> Vec<u64> {
    let mut x = seed;
    (0..n)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            lo + x % (hi - lo)
        })
        .collect()
}

#[test]
fn a_copy_cut_past_the_last_flush_still_yields_every_flushed_message() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("flight.mcap");
    let written = write_synthetic(&path, 12, Some(20));
    let (flushed_len, flushed_msgs) = written.flushed.unwrap();
    println!(
        "flushed: {flushed_msgs} of {} messages, {flushed_len} bytes",
        written.total
    );
    let bytes = std::fs::read(&path).unwrap();
    let full = Recording::from_bytes(&bytes, &path).unwrap();
    assert!(
        flushed_len < bytes.len() as u64 && flushed_msgs < written.total,
        "flushed {flushed_msgs} of {} messages, {flushed_len} of {} bytes",
        written.total,
        bytes.len()
    );
    // Messages in the order they were written (the reader sorts by log time, stably).
    let py = python("a_copy_cut_past_the_last_flush_still_yields_every_flushed_message");
    // Half the cuts fall in the data written after the flush (a crash mid-chunk), half in
    // the summary (a crash while finishing).
    let summary_start = mcap::read::footer(&bytes).unwrap().summary_start;
    let mut cuts = offsets(0x5eed, 6, flushed_len, summary_start);
    cuts.extend(offsets(0xcafe, 6, summary_start, bytes.len() as u64));
    let mut exactly_flushed = 0;
    for (k, cut) in cuts.into_iter().enumerate() {
        let part = &bytes[..cut as usize];
        let rec = Recording::from_bytes(part, &path).unwrap();
        println!("cut at {cut}: {}", rec.recovery);
        assert!(!rec.recovery.finished);
        assert!(
            rec.messages.len() as u64 >= flushed_msgs,
            "cut at {cut}: {}",
            rec.recovery
        );
        assert!(rec.recovery.stopped_at.is_some() || rec.recovery.good_until == cut);
        exactly_flushed += usize::from(rec.messages.len() as u64 == flushed_msgs);
        // What was recovered is what was written, nothing invented or damaged.
        for m in &rec.messages {
            assert!(full.messages.contains(m), "cut at {cut}: a message differs");
        }
        if k % 6 < 2
            && let Some(py) = &py
        {
            let cut_path = dir.path().join(format!("cut{k}.mcap"));
            std::fs::write(&cut_path, part).unwrap();
            let j = check_mcap(py, &cut_path);
            println!("check_mcap on the cut copy: {j}");
            let n = j["mcap"]["messages"].as_u64().unwrap();
            assert_eq!(n, rec.messages.len() as u64, "cut at {cut}: {j}");
            assert_eq!(j["mcap"]["decoded"], j["mcap"]["messages"], "{j}");
            assert_eq!(j["rosbags"]["messages"].as_u64().unwrap(), n, "{j}");
            assert_eq!(j["rosbags"]["decoded"], j["rosbags"]["messages"], "{j}");
        }
    }
    assert!(
        exactly_flushed > 0,
        "no cut fell inside the unflushed chunk; the test would not see a crash mid-chunk"
    );
}

#[test]
fn independent_readers_decode_every_message_of_every_channel() {
    let Some(py) = python("independent_readers_decode_every_message_of_every_channel") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("flight.mcap");
    let written = write_synthetic(&path, 10, None);
    let j = check_mcap(&py, &path);
    println!("check_mcap: {j}");
    for reader in ["mcap", "rosbags"] {
        assert_eq!(
            j[reader]["messages"].as_u64(),
            Some(written.total),
            "{reader}: {j}"
        );
        assert_eq!(
            j[reader]["decoded"].as_u64(),
            Some(written.total),
            "{reader}: {j}"
        );
        assert_eq!(
            j[reader]["per_topic"].as_object().unwrap().len(),
            written.counts.len(),
            "{reader}: {j}"
        );
    }
    assert_eq!(j["mcap"]["complete"], true);
    assert_eq!(j["rosbags"]["opened"], "original");
    assert_eq!(j["mcap"]["metadata"]["sondetwin"]["seed"], "7");
    let types = j["rosbags"]["types"].as_array().unwrap();
    assert!(
        types.iter().any(|t| t == "radiosonde_msgs/msg/FlightState"),
        "{j}"
    );
}

#[test]
fn plot_draws_a_recording_into_a_png_of_the_asked_size() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("flight.mcap");
    write_synthetic(&path, 10, None);
    let rec = Recording::open(&path).unwrap();
    let s = sondetwin::plot::series_from_mcap(&rec, None).unwrap();
    assert_eq!(s.t_s.len(), 20);
    assert_eq!(s.t_s[1], 0.5);
    assert_eq!(s.accel_limit_mps2, Some(LIMIT_MPS2));
    assert_eq!(s.exceedances, vec![(3.0, 4.0)]);
    assert_eq!(s.radio_accel_mps2[7], PEAK_MPS2);
    let png = dir.path().join("flight.png");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_sondetwin"))
        .args(["plot", "--size", "640x480", "--out"])
        .arg(&png)
        .arg(&path)
        .output()
        .unwrap();
    if String::from_utf8_lossy(&out.stderr).contains("no TrueType font") {
        println!("SKIP plot png: no font installed");
        return;
    }
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    assert_eq!(u32::from_be_bytes(bytes[16..20].try_into().unwrap()), 640);
    assert_eq!(u32::from_be_bytes(bytes[20..24].try_into().unwrap()), 480);
}
