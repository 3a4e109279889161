//! Complex baseband (IQ) through the project's own demodulator and decoder: a 10 min flight as
//! IQ at 48 kHz and at 2.4 MHz, made and demodulated a frame period at a time, decodes to the
//! frames of the hex output; frames are lost as the SNR falls (the sweep is printed); and
//! `frames --format iq` → `decode --format iq` round trips through the binary.

use crate::cli_frames::sondetwin;
use std::path::Path;
use std::process::Command;
use std::sync::OnceLock;
use std::time::Instant;

use sondetwin::cli::simulate::build_twin;
use sondetwin::config;
use sondetwin::downlink::decoder::Rs41Decoder;
use sondetwin::downlink::formats::rawhex_line;
use sondetwin::downlink::iq::{Iq, IqDemodulator, IqModulator, IqParams};
use sondetwin::downlink::scramble;
use sondetwin::link::{GroundStation, LinkBudget, Receiver, Reception};
use sondetwin::twin::Output;

/// 2026-06-01T11:00:00Z, a fixed launch time for reproducible frames.
const LAUNCH_UNIX_S: f64 = 1_780_311_600.0;
/// Seconds of flight in the long cases.
const FLIGHT_S: f64 = 600.0;

fn default_config() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("launch-config/default.yaml")
}

/// The descrambled frames of 10 min of default.yaml without its fluctuation models (the
/// frames, not the physics, are under test), flown once for the module.
fn flight_frames() -> &'static [Vec<u8>] {
    static FRAMES: OnceLock<Vec<Vec<u8>>> = OnceLock::new();
    FRAMES.get_or_init(|| {
        let sets: Vec<String> = super::interop_peers::WITHOUT_FLUCTUATIONS
            .iter()
            .filter(|a| **a != "--set")
            .map(|s| s.to_string())
            .collect();
        let loaded = config::load(&default_config(), &sets).unwrap();
        let mut twin = build_twin(&loaded, LAUNCH_UNIX_S).unwrap();
        let mut out = Vec::new();
        twin.advance_to(FLIGHT_S, &mut out).unwrap();
        out.iter()
            .filter_map(|o| match o {
                Output::Frame(f) => Some(f.frame.bytes.clone()),
                _ => None,
            })
            .collect()
    })
}

/// Decoder JSON lines of descrambled frames, as `decode` prints them (undecodable ones left
/// out).
fn json_lines<'a>(frames: impl IntoIterator<Item = &'a Vec<u8>>) -> Vec<String> {
    let mut d = Rs41Decoder::new();
    frames
        .into_iter()
        .filter_map(|f| d.decode(f).ok()?.json)
        .map(|j| serde_json::to_string(&j).unwrap())
        .collect()
}

/// What came back out of the IQ of a run of frames.
struct Run {
    /// Descrambled frames the demodulator found.
    frames: Vec<Vec<u8>>,
    samples: u64,
    /// CPU time of the modulator's and the demodulator's threads, s (the wall time on shared
    /// cores says more about the neighbours than about the code).
    make_cpu_s: f64,
    demodulate_cpu_s: f64,
    wall_s: f64,
}

/// CPU time of the calling thread, s.
fn thread_cpu_s() -> f64 {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `t` is a valid timespec for the call to fill.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) };
    assert_eq!(rc, 0, "clock_gettime(CLOCK_THREAD_CPUTIME_ID)");
    t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9
}

/// `frames` through IQ at `snr_db`, streamed one frame period at a time from a modulator
/// thread to the demodulator through a channel of two periods: memory holds a few periods of
/// samples and the demodulator's window, never the whole stream (2.9 GB at 2.4 MHz as u8).
fn through_iq(frames: &[Vec<u8>], params: IqParams, snr_db: f64, seed: u64) -> Run {
    let wall = Instant::now();
    let (to_demodulator, periods) = std::sync::mpsc::sync_channel::<Vec<Iq>>(2);
    let (recycle, spare) = std::sync::mpsc::sync_channel::<Vec<Iq>>(4);
    let (found, demodulate_cpu_s, (samples, make_cpu_s)) = std::thread::scope(|s| {
        let maker = s.spawn(move || {
            let cpu = thread_cpu_s();
            let mut m = IqModulator::new(params, seed).unwrap();
            let mut samples = 0u64;
            for f in frames {
                let mut buf = spare.try_recv().unwrap_or_default();
                buf.clear();
                m.push_frame(Some(&scramble::scrambled(f)), snr_db, &mut buf);
                samples += buf.len() as u64;
                to_demodulator.send(buf).unwrap();
            }
            (samples, thread_cpu_s() - cpu)
        });
        let cpu = thread_cpu_s();
        let mut d = IqDemodulator::new(params).unwrap();
        let mut found = Vec::new();
        for buf in periods {
            found.extend(d.push(&buf));
            let _ = recycle.try_send(buf);
        }
        found.extend(d.finish());
        (found, thread_cpu_s() - cpu, maker.join().unwrap())
    });
    Run {
        frames: found
            .into_iter()
            .map(|f| {
                let mut b = f.bytes;
                scramble::xor_mask(&mut b);
                b
            })
            .collect(),
        samples,
        make_cpu_s,
        demodulate_cpu_s,
        wall_s: wall.elapsed().as_secs_f64(),
    }
}

#[test]
fn iq_of_a_10_min_flight_at_48_khz_and_2_4_mhz_decodes_to_the_hex_frames() {
    let t = Instant::now();
    let frames = flight_frames();
    assert!(frames.len() >= 600);
    let hex: Vec<String> = frames.iter().map(|f| rawhex_line(f)).collect();
    let hex_json = json_lines(frames);
    assert_eq!(hex_json.len(), frames.len());
    let cases = [(48_000.0, 0.0, 20.0), (2.4e6, 120_000.0, 20.0)];
    let runs: Vec<Run> = std::thread::scope(|s| {
        let handles: Vec<_> = cases
            .iter()
            .map(|&(rate, offset_hz, snr_db)| {
                let params = IqParams {
                    sample_rate_hz: rate,
                    offset_hz,
                    ..IqParams::default()
                };
                s.spawn(move || through_iq(frames, params, snr_db, 5))
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for ((rate, offset_hz, snr_db), run) in cases.into_iter().zip(runs) {
        println!(
            "{rate} Hz, sonde at {offset_hz:+} Hz, SNR {snr_db} dB in 10 kHz: {} samples made in {:.1} s CPU ({:.1} ns a sample), demodulated in {:.1} s CPU ({:.1} ns a sample), {:.1} s wall; {} of {} frames found",
            run.samples,
            run.make_cpu_s,
            1e9 * run.make_cpu_s / run.samples as f64,
            run.demodulate_cpu_s,
            1e9 * run.demodulate_cpu_s / run.samples as f64,
            run.wall_s,
            run.frames.len(),
            frames.len()
        );
        assert_eq!(
            run.samples,
            (frames.len() as f64 * rate) as u64,
            "one second of samples per frame"
        );
        let got: Vec<String> = run.frames.iter().map(|f| rawhex_line(f)).collect();
        assert_eq!(got.len(), hex.len(), "{rate} Hz: frames found");
        for (k, (g, h)) in got.iter().zip(&hex).enumerate() {
            assert_eq!(g, h, "{rate} Hz: frame {k} differs from the hex output");
        }
        assert_eq!(json_lines(&run.frames), hex_json, "{rate} Hz: decoder JSON");
    }
    println!("the whole case in {:.1} s wall", t.elapsed().as_secs_f64());
}

#[test]
fn iq_loses_frames_as_the_snr_falls() {
    let frames = &flight_frames()[..80];
    let params = IqParams::default();
    // The link model's own picture of the same SNR: independent bit errors at the
    // non-coherent FSK error rate, for comparison with what the demodulator makes of noise.
    let station = GroundStation::default();
    let mut rows = Vec::new();
    let t = Instant::now();
    println!("SNR in 10 kHz (dB) | frames decoded from 48 kHz IQ | link model (bit errors)");
    for snr_db in [20.0, 10.0, 8.0, 7.5, 7.0, 6.0, 4.0] {
        let run = through_iq(frames, params, snr_db, 9);
        let decoded = json_lines(&run.frames).len();
        let mut receiver = Receiver::new(station.clone(), 9, 0);
        let budget = LinkBudget {
            distance_m: 0.0,
            elevation_deg: 0.0,
            horizon_m: 0.0,
            in_view: true,
            path_loss_db: 0.0,
            received_dbm: 0.0,
            noise_dbm: 0.0,
            snr_db,
        };
        let mut d = Rs41Decoder::new();
        let model = frames
            .iter()
            .filter(|f| {
                let Reception::Heard { on_air, .. } =
                    receiver.receive(&scramble::scrambled(f), &budget)
                else {
                    return false;
                };
                d.decode_on_air(&on_air).is_ok()
            })
            .count();
        println!("{snr_db:>18} | {decoded:>29} | {model:>23}");
        rows.push((snr_db, decoded));
    }
    println!(
        "{} frames at each of {} SNRs in {:.1} s",
        frames.len(),
        rows.len(),
        t.elapsed().as_secs_f64()
    );
    assert_eq!(rows[0].1, frames.len(), "every frame at 20 dB");
    for w in rows.windows(2) {
        assert!(
            w[1].1 <= w[0].1 + 2,
            "more frames at {} dB ({}) than at {} dB ({})",
            w[1].0,
            w[1].1,
            w[0].0,
            w[0].1
        );
    }
    let last = rows.last().unwrap();
    assert!(
        last.1 < frames.len() / 2,
        "at {} dB {} of {} frames still decode",
        last.0,
        last.1,
        frames.len()
    );
}

#[test]
fn frames_iq_decodes_to_the_rawhex_frames_at_both_sample_types_and_an_offset() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = default_config();
    let cfg = cfg.to_str().unwrap();
    let fixed = ["--set", "launch.time=2026-06-01T11:30:00Z"];
    let common: Vec<&str> = [cfg, "--duration", "12"]
        .into_iter()
        .chain(fixed)
        .chain(super::interop_peers::WITHOUT_FLUCTUATIONS)
        .collect();
    let hex = dir.path().join("f.txt");
    let mut args = vec![
        "frames",
        "--format",
        "rawhex",
        "--out",
        hex.to_str().unwrap(),
    ];
    args.extend(&common);
    sondetwin(&args);
    let from_hex = sondetwin(&["decode", "--format", "rawhex", hex.to_str().unwrap()]);
    let lines = |o: &std::process::Output| {
        String::from_utf8_lossy(&o.stdout)
            .lines()
            .map(str::to_owned)
            .collect::<Vec<_>>()
    };
    let want = lines(&from_hex);
    assert_eq!(want.len(), 13, "frames 0..=12");
    // The sonde sends on 402.5 MHz (default.yaml).
    for (kind, rate, centre, snr) in [
        ("u8", "2400000", "402.45", "15"),
        ("s16", "48000", "402.51", "15"),
        ("u8", "48000", "402.5", "30"),
    ] {
        let t = Instant::now();
        let iq = dir.path().join(format!("f-{kind}-{rate}.iq"));
        let mut args = vec![
            "frames",
            "--format",
            "iq",
            "--iq-sample-type",
            kind,
            "--sample-rate",
            rate,
            "--centre-frequency",
            centre,
            "--snr",
            snr,
            "--out",
            iq.to_str().unwrap(),
        ];
        args.extend(&common);
        sondetwin(&args);
        let bytes = std::fs::metadata(&iq).unwrap().len();
        let per_sample = if kind == "u8" { 2 } else { 4 };
        assert_eq!(
            bytes,
            13 * rate.parse::<u64>().unwrap() * per_sample,
            "13 s of {kind} samples"
        );
        let from_iq = sondetwin(&[
            "decode",
            "--format",
            "iq",
            "--iq-sample-type",
            kind,
            "--sample-rate",
            rate,
            "--centre-frequency",
            centre,
            "--tx-frequency",
            "402.5",
            iq.to_str().unwrap(),
        ]);
        assert_eq!(
            lines(&from_iq),
            want,
            "{kind} at {rate} Hz tuned to {centre} MHz, SNR {snr} dB"
        );
        println!(
            "{kind} IQ at {rate} Hz tuned to {centre} MHz, SNR {snr} dB: {bytes} bytes, the 13 frames decode as from rawhex ({:.1} s, {})",
            t.elapsed().as_secs_f64(),
            String::from_utf8_lossy(&from_iq.stderr).trim()
        );
    }
    // Tuned too far from the sonde for the sample rate: the error names the key and the fix.
    let iq = dir.path().join("far.iq");
    let mut args = vec![
        "frames",
        "--format",
        "iq",
        "--centre-frequency",
        "402.4",
        "--out",
        iq.to_str().unwrap(),
    ];
    args.extend(&common);
    let out = Command::new(env!("CARGO_BIN_EXE_sondetwin"))
        .args(&args)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.contains("iq.offset_hz = 100000") && err.contains("sampled band"),
        "{err}"
    );
}

#[test]
fn frames_iq_with_a_station_has_its_snr_and_nothing_below_its_horizon() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = default_config();
    // 200 km north of the launch, with a poor receiver: the sonde rises into view after some
    // 340 s, at an SNR near the demodulator's threshold.
    let station = "link.stations=[{name: far, latitude_deg: 62.6, longitude_deg: 23.498, altitude_m: 100.0, noise_figure_db: 16}]";
    let mut common: Vec<&str> = vec![
        cfg.to_str().unwrap(),
        "--duration",
        "600",
        "--set",
        "launch.time=2026-06-01T11:30:00Z",
    ];
    common.extend(super::interop_peers::WITHOUT_FLUCTUATIONS);
    let hex = dir.path().join("all.txt");
    let mut args = vec![
        "frames",
        "--format",
        "rawhex",
        "--out",
        hex.to_str().unwrap(),
    ];
    args.extend(&common);
    sondetwin(&args);
    let frame_numbers = |o: &std::process::Output| -> Vec<u64> {
        String::from_utf8_lossy(&o.stdout)
            .lines()
            .map(|l| {
                let v: serde_json::Value = serde_json::from_str(l).unwrap();
                v["frame"].as_u64().unwrap()
            })
            .collect()
    };
    let all = frame_numbers(&sondetwin(&[
        "decode",
        "--format",
        "rawhex",
        hex.to_str().unwrap(),
    ]));
    assert_eq!(all.len(), 601);
    let iq = dir.path().join("far.iq");
    let mut args = vec!["frames", "--format", "iq", "--out", iq.to_str().unwrap()];
    args.extend(&common);
    args.extend(["--set", station]);
    let written = sondetwin(&args);
    let stderr = String::from_utf8_lossy(&written.stderr);
    let heard: usize = stderr
        .split(" frames heard)")
        .next()
        .and_then(|s| s.rsplit('(').next())
        .and_then(|s| s.trim().parse().ok())
        .unwrap_or_else(|| panic!("no count of frames heard in {stderr}"));
    assert_eq!(
        std::fs::metadata(&iq).unwrap().len(),
        601 * 48_000 * 2,
        "every second written, heard or not"
    );
    let decoded = sondetwin(&["decode", "--format", "iq", iq.to_str().unwrap()]);
    let got = frame_numbers(&decoded);
    let first_in_view = all[all.len() - heard];
    println!(
        "station 200 km away, noise figure 16 dB: {heard} of 601 frames above its horizon (from frame {first_in_view}), {} decoded from its IQ; the link model: {}; decode: {}",
        got.len(),
        stderr
            .lines()
            .find(|l| l.starts_with("station far"))
            .unwrap_or(""),
        String::from_utf8_lossy(&decoded.stderr)
            .lines()
            .last()
            .unwrap_or("")
    );
    assert!(heard > 100 && heard < 500, "{heard} frames heard");
    assert!(
        got.iter().all(|n| *n >= first_in_view),
        "a frame decoded from below the horizon: {got:?}"
    );
    assert!(
        got.len() > heard / 2 && got.len() < heard,
        "{} of {heard} frames heard decoded: the SNR should cost some, not most",
        got.len()
    );
}
