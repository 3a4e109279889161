//! The twin as ground-station software sees it: every decoder-JSON object, from `decode` of
//! every input format and from the live UDP feed, held against the station's documented
//! contract (`../shared/reference/rs41-downlink.md`, "What ground-station software expects");
//! the payload summary field by field; frame time in accelerated runs; `bits` air time.

use std::net::UdpSocket;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

use serde_json::Value;

use crate::cli_frames::sondetwin;
use crate::interop_peers::free_port;

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_sondetwin")
}

fn default_config() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("launch-config/default.yaml")
}

fn now_unix_s() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_secs_f64()
}

/// Unix seconds of `YYYY-MM-DDTHH:MM:SS[.sss]Z`, written independently of the crate.
fn unix_s_of_iso(s: &str) -> Option<f64> {
    let s = s.strip_suffix('Z')?;
    let (date, time) = s.split_once('T')?;
    let d: Vec<i64> = date
        .split('-')
        .map(|p| p.parse().ok())
        .collect::<Option<_>>()?;
    let t: Vec<f64> = time
        .split(':')
        .map(|p| p.parse().ok())
        .collect::<Option<_>>()?;
    let (y, m, day) = (d[0], d[1], d[2]);
    // Days since 1970 by counting (slow but obviously right for 1970..2100).
    let leap = |y: i64| (y % 4 == 0 && y % 100 != 0) || y % 400 == 0;
    let mut days = 0i64;
    for yy in 1970..y {
        days += if leap(yy) { 366 } else { 365 };
    }
    let month_days = [
        31,
        if leap(y) { 29 } else { 28 },
        31,
        30,
        31,
        30,
        31,
        31,
        30,
        31,
        30,
        31,
    ];
    days += month_days[..(m - 1) as usize].iter().sum::<i64>() + day - 1;
    Some(days as f64 * 86_400.0 + t[0] * 3600.0 + t[1] * 60.0 + t[2])
}

const GPS_MINUS_UTC_S: f64 = 18.0;

/// The contract of the widely used station's UDP input, as documented: one datagram, one
/// JSON object ending in a newline, under 1024 bytes; required `type, frame, id, datetime,
/// lat, lon, alt, version`; optional fields of the right types; dropped when more than 3 h
/// from `now`, with fewer than 4 satellites, above 50 km, at lat = lon = 0, or with a serial
/// not `[C-Z]\d{7}`. Also holds the reference decoder's printed precision. Returns the object.
fn station_accepts(datagram: &[u8], now_unix_s: f64) -> Result<Value, String> {
    if datagram.len() >= 1024 {
        return Err(format!("{} bytes, not under 1024", datagram.len()));
    }
    let Some(body) = datagram.strip_suffix(b"\n") else {
        return Err("no newline at the end".into());
    };
    if body.contains(&b'\n') {
        return Err("more than one line".into());
    }
    let v: Value = serde_json::from_slice(body).map_err(|e| format!("not JSON: {e}"))?;
    let o = v.as_object().ok_or("not an object")?;
    for key in [
        "type", "frame", "id", "datetime", "lat", "lon", "alt", "version",
    ] {
        if !o.contains_key(key) {
            return Err(format!("JSON object missing required field {key}"));
        }
    }
    let is = |key: &str, ok: fn(&Value) -> bool| -> Result<(), String> {
        match o.get(key) {
            Some(x) if !ok(x) => Err(format!("{key} = {x}: wrong type")),
            _ => Ok(()),
        }
    };
    let int = |x: &Value| x.is_u64();
    let num = |x: &Value| x.is_number();
    let text = |x: &Value| x.is_string();
    for key in [
        "type",
        "id",
        "datetime",
        "version",
        "subtype",
        "rs41_mainboard",
        "aux",
    ] {
        is(key, text)?;
    }
    for key in [
        "frame",
        "sats",
        "bt",
        "freq",
        "tx_frequency",
        "rs41_mainboard_fw",
    ] {
        is(key, int)?;
    }
    for key in [
        "lat", "lon", "alt", "vel_h", "heading", "vel_v", "batt", "temp", "humidity", "pressure",
    ] {
        is(key, num)?;
    }
    is("dev", Value::is_boolean)?;
    for (key, want) in [
        ("ref_datetime", "GPS"),
        ("ref_position", "GPS"),
        ("type", "RS41"),
    ] {
        if o.get(key).and_then(Value::as_str) != Some(want) {
            return Err(format!("{key} is not {want:?}"));
        }
    }
    let known = [
        "type",
        "frame",
        "id",
        "datetime",
        "lat",
        "lon",
        "alt",
        "vel_h",
        "heading",
        "vel_v",
        "sats",
        "bt",
        "batt",
        "temp",
        "humidity",
        "pressure",
        "aux",
        "subtype",
        "freq",
        "rs41_mainboard",
        "rs41_mainboard_fw",
        "tx_frequency",
        "ref_datetime",
        "ref_position",
        "version",
        "dev",
    ];
    if let Some(k) = o.keys().find(|k| !known.contains(&k.as_str())) {
        return Err(format!("unknown key {k}"));
    }
    for (key, decimals) in [
        ("lat", 5),
        ("lon", 5),
        ("alt", 5),
        ("vel_h", 5),
        ("heading", 5),
        ("vel_v", 5),
        ("batt", 2),
        ("temp", 1),
        ("humidity", 1),
        ("pressure", 2),
    ] {
        if let Some(x) = o.get(key).and_then(Value::as_f64) {
            let scaled = x * 10f64.powi(decimals);
            if (scaled - scaled.round()).abs() > 1e-6 * scaled.abs().max(1.0) {
                return Err(format!("{key} = {x}: more than {decimals} decimals"));
            }
        }
    }
    let id = o["id"].as_str().unwrap();
    let b = id.as_bytes();
    if !(b.len() == 8 && (b'C'..=b'Z').contains(&b[0]) && b[1..].iter().all(u8::is_ascii_digit)) {
        return Err(format!("serial {id:?} is not [C-Z]\\d{{7}}"));
    }
    let dt = o["datetime"].as_str().unwrap();
    let t = unix_s_of_iso(dt).ok_or_else(|| format!("datetime {dt:?} does not parse"))?;
    if (t - GPS_MINUS_UTC_S - now_unix_s).abs() > 3.0 * 3600.0 {
        return Err(format!("datetime {dt} more than 3 h from now"));
    }
    if o.get("sats").and_then(Value::as_u64).unwrap_or(0) < 4 {
        return Err("fewer than 4 satellites".into());
    }
    if o["alt"].as_f64().unwrap() > 50_000.0 {
        return Err("above 50 km".into());
    }
    if o["lat"].as_f64() == Some(0.0) && o["lon"].as_f64() == Some(0.0) {
        return Err("lat = lon = 0".into());
    }
    Ok(v)
}

fn lines_as_datagrams(stdout: &[u8]) -> Vec<Vec<u8>> {
    String::from_utf8_lossy(stdout)
        .lines()
        .map(|l| format!("{l}\n").into_bytes())
        .collect()
}

/// Checks every object of one path; returns them.
fn all_accepted(path: &str, datagrams: &[Vec<u8>], now: f64) -> Vec<Value> {
    datagrams
        .iter()
        .enumerate()
        .map(|(k, d)| {
            station_accepts(d, now).unwrap_or_else(|e| {
                panic!(
                    "{path}: object {k} dropped: {e}\n{}",
                    String::from_utf8_lossy(d)
                )
            })
        })
        .collect()
}

#[test]
fn every_frame_of_a_10_min_flight_is_accepted_on_every_path() {
    use sondetwin::downlink::formats::{BitEncoding, frame_second_bits, rawhex_line, xorhex_line};
    use sondetwin::downlink::fsk::{FskParams, modulate, write_wav};
    use sondetwin::downlink::iq::{IqModulator, IqParams, IqSampleType};
    let dir = tempfile::tempdir().unwrap();
    // One flight near now (the station's clock window), written in every form `frames`
    // writes (the same library calls), then decoded by the real `decode` command.
    let frames: Vec<Vec<u8>> = twin_frames(&[], 600.0)
        .into_iter()
        .map(|f| f.frame.bytes)
        .collect();
    let write = |name: &str, bytes: Vec<u8>| {
        let path = dir.path().join(name);
        std::fs::write(&path, bytes).unwrap();
        path.to_str().unwrap().to_owned()
    };
    let text = |line: fn(&[u8]) -> String| {
        frames
            .iter()
            .map(|f| line(f) + "\n")
            .collect::<String>()
            .into_bytes()
    };
    let bits = |e| {
        frames
            .iter()
            .flat_map(|f| frame_second_bits(f, e))
            .collect()
    };
    let params = FskParams {
        noise_rms: 0.1,
        ..FskParams::default()
    };
    let on_air: Vec<Vec<u8>> = frames
        .iter()
        .map(|f| sondetwin::downlink::scramble::scrambled(f))
        .collect();
    let mut wav = std::io::Cursor::new(Vec::new());
    write_wav(
        &modulate(&on_air, &params, 7).unwrap(),
        params.sample_rate_hz,
        &mut wav,
    )
    .unwrap();
    let wav = wav.into_inner();
    // IQ at 48 kHz, the sonde 10 kHz above the tuned centre, 30 dB SNR in 10 kHz, 8-bit.
    let iq_params = IqParams {
        offset_hz: 10_000.0,
        ..IqParams::default()
    };
    let mut iq_mod = IqModulator::new(iq_params, 7).unwrap();
    let (mut iq, mut iq_bytes) = (Vec::new(), Vec::new());
    for f in &on_air {
        iq.clear();
        iq_mod.push_frame(Some(f), 30.0, &mut iq);
        IqSampleType::U8.encode(&iq, &mut iq_bytes);
    }
    let iq_file = write("f.iq", iq_bytes);
    let inputs = [
        ("rawhex", write("f.rawhex", text(rawhex_line))),
        ("xorhex", write("f.xorhex", text(xorhex_line))),
        ("bits", write("f.bits", bits(BitEncoding::Bytes))),
        ("bits", write("f.ascii", bits(BitEncoding::Ascii))),
        ("wav", write("f.wav", wav)),
    ];
    let mut reference: Option<Vec<Value>> = None;
    let iq_args = [
        "--iq-sample-type",
        "u8",
        "--sample-rate",
        "48000",
        "--centre-frequency",
        "402.49",
        "--tx-frequency",
        "402.5",
    ];
    for (format, file) in inputs.iter().chain([&("iq", iq_file)]) {
        let mut args = vec!["decode", "--format", format, "--freq", "402.5"];
        if *format == "iq" {
            args.extend(iq_args);
        }
        args.push(file);
        let out = sondetwin(&args);
        let path = format!("decode --format {format} {file}");
        let objects = all_accepted(&path, &lines_as_datagrams(&out.stdout), now_unix_s());
        assert_eq!(objects.len(), 601, "{path}: frames 0..=600");
        for (k, o) in objects.iter().enumerate() {
            assert_eq!(o["frame"], k, "{path}");
            assert_eq!(o["freq"], 402_500, "{path}");
        }
        match &reference {
            None => reference = Some(objects),
            Some(r) => assert_eq!(r, &objects, "{path} decodes differently from rawhex"),
        }
    }
    println!(
        "decode: 601 frames accepted from rawhex, xorhex, bits (bytes, ascii), wav and iq (u8, 48 kHz)"
    );
}

#[test]
fn every_frame_of_the_live_feed_of_a_10_min_flight_is_accepted() {
    let rx = UdpSocket::bind("127.0.0.1:0").unwrap();
    rx.set_read_timeout(Some(Duration::from_secs(20))).unwrap();
    let target = format!(
        "downlink.udp.decoder_json.address={}",
        rx.local_addr().unwrap()
    );
    let zenoh_port = free_port().to_string();
    let mut child = Command::new(bin())
        .arg("run")
        .arg(default_config())
        .args([
            "--speed",
            "max",
            "--duration",
            "600",
            "--no-dds",
            "--no-record",
            "--zenoh-port",
            &zenoh_port,
            "--set",
            &target,
            "--set",
            "downlink.udp.payload_summary.enabled=false",
        ])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut datagrams = Vec::new();
    let mut buf = [0u8; 65_536];
    while datagrams.len() < 601 {
        match rx.recv(&mut buf) {
            Ok(n) => datagrams.push(buf[..n].to_vec()),
            Err(e) => {
                let _ = child.kill();
                panic!("after {} datagrams: {e}", datagrams.len());
            }
        }
    }
    let status = child.wait().unwrap();
    let mut stderr = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut stderr).unwrap();
    assert!(status.success(), "{stderr}");
    let objects = all_accepted("live feed", &datagrams, now_unix_s());
    for (k, o) in objects.iter().enumerate() {
        assert_eq!(o["frame"], k);
        assert_eq!(o["freq"], 402_500);
        assert_eq!(o["dev"], true);
    }
    println!("live feed: 601 of 601 frames accepted");
}

/// The frames of a short twin flight from a launch config, flown in-process.
fn twin_frames(overrides: &[&str], seconds: f64) -> Vec<sondetwin::twin::FrameSample> {
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    let loaded = sondetwin::config::load(&default_config(), &overrides).unwrap();
    let mut twin = sondetwin::cli::simulate::build_twin(&loaded, now_unix_s()).unwrap();
    let mut frames = Vec::new();
    sondetwin::cli::simulate::fly(
        &mut twin,
        Some(seconds),
        false,
        &mut Vec::new().into_iter().peekable(),
        |o| {
            if let sondetwin::twin::Output::Frame(f) = o {
                frames.push((**f).clone());
            }
            Ok(())
        },
    )
    .unwrap();
    frames
}

/// Latitude of the station 10 km north of the default launch site.
const NORTH_10_KM_LAT: f64 = 60.8108 + 10_000.0 / 111_200.0;

/// A station at the launch site with a deaf receiver (noise figure 62 dB): it loses the
/// sonde as it climbs away, after some 165 s.
const DEAF: &str = "{name: deaf, latitude_deg: 60.8108, longitude_deg: 23.498, altitude_m: 104.0, \
                    noise_figure_db: 62.0}";
/// A station 400 km north of the launch: the sonde stays below its horizon.
const FAR: &str = "{name: far, latitude_deg: 64.41, longitude_deg: 23.498, altitude_m: 100.0}";

/// The whole default flight (ascent, burst, descent, landing) without the fluctuation
/// models, heard by a station 10 km north of the launch with its antenna 10 m up: flown once,
/// shared by the tests that need a whole flight.
fn whole_flight() -> &'static (Vec<sondetwin::twin::FrameSample>, Vec<[f64; 2]>) {
    static FLIGHT: std::sync::OnceLock<(Vec<sondetwin::twin::FrameSample>, Vec<[f64; 2]>)> =
        std::sync::OnceLock::new();
    FLIGHT.get_or_init(|| {
        let mut overrides: Vec<String> = crate::interop_peers::WITHOUT_FLUCTUATIONS
            .iter()
            .filter(|s| **s != "--set")
            .map(|s| s.to_string())
            .collect();
        overrides.push(format!(
            "link.stations=[{{name: north, latitude_deg: {NORTH_10_KM_LAT}, longitude_deg: 23.498, \
             altitude_m: 104.0, antenna_height_m: 10.0}}]"
        ));
        let loaded = sondetwin::config::load(&default_config(), &overrides).unwrap();
        let mut twin = sondetwin::cli::simulate::build_twin(&loaded, now_unix_s()).unwrap();
        let mut frames = Vec::new();
        sondetwin::cli::simulate::fly(
            &mut twin,
            Some(20_000.0),
            false,
            &mut Vec::new().into_iter().peekable(),
            |o| {
                if let sondetwin::twin::Output::Frame(f) = o {
                    frames.push((**f).clone());
                }
                Ok(())
            },
        )
        .unwrap();
        (frames, loaded.config.downlink.ptu.humidity_profile.clone())
    })
}

#[test]
fn the_payload_summary_has_the_stations_fields_and_formats() {
    use sondetwin::downlink::decoder::Rs41Decoder;
    use sondetwin::output::udp::{PayloadSummary, SummaryContext};
    let frames = twin_frames(&[], 60.0);
    let mut decoder = Rs41Decoder::new().with_frequency_khz(402_500);
    let ctx = SummaryContext {
        station: "GS-TEST".into(),
        freq_khz: Some(402_500),
        snr_db: Some(21.04),
    };
    // The station's summary exporter: its fields, then the extra fields it passes on.
    let station_fields = [
        "type",
        "station",
        "callsign",
        "latitude",
        "longitude",
        "altitude",
        "speed",
        "heading",
        "time",
        "comment",
        "model",
        "freq",
        "temp",
        "frame",
        "datetime",
    ];
    let extra_fields = [
        "bt", "humidity", "pressure", "sats", "batt", "snr", "subtype", "vel_v", "vel_h",
    ];
    for (k, f) in frames.iter().enumerate() {
        let json = decoder.decode(&f.frame.bytes).unwrap().json.unwrap();
        let s = serde_json::to_value(PayloadSummary::from_decoder_json(&json, &ctx)).unwrap();
        let o = s.as_object().unwrap();
        for key in station_fields.iter().chain(&extra_fields) {
            assert!(o.contains_key(*key), "frame {k}: no {key}: {s}");
        }
        let mut keys: Vec<&str> = o.keys().map(String::as_str).collect();
        keys.retain(|key| !station_fields.contains(key) && !extra_fields.contains(key));
        assert_eq!(keys, ["dev"], "frame {k}: keys the station does not send");
        assert_eq!(o["type"], "PAYLOAD_SUMMARY");
        assert_eq!(o["station"], "GS-TEST");
        assert_eq!(o["callsign"], json.id.as_str());
        assert_eq!(o["model"], "RS41", "frame {k}");
        assert_eq!(
            o["subtype"],
            if k >= 34 { "RS41-SGP" } else { "RS41" },
            "frame {k}"
        );
        assert_eq!(o["freq"], "402.5000 MHz", "frame {k}");
        assert_eq!(o["snr"], 21.0);
        assert_eq!(o["frame"], k);
        assert_eq!(o["dev"], true);
        assert!(o["bt"].is_u64() && o["sats"].is_u64() && o["frame"].is_u64());
        for key in [
            "latitude",
            "longitude",
            "altitude",
            "speed",
            "heading",
            "temp",
            "humidity",
            "pressure",
            "batt",
            "vel_v",
            "vel_h",
        ] {
            assert!(o[key].is_number(), "frame {k}: {key} = {}", o[key]);
        }
        assert!((o["speed"].as_f64().unwrap() - json.vel_h * 3.6).abs() < 1e-9);
        // Missing PTU as the station's placeholders, real values once the calibration is in.
        let temp = o["temp"].as_f64().unwrap();
        match json.temp {
            Some(t) => assert_eq!(temp, t),
            None => assert_eq!(temp, -273.0, "frame {k}"),
        }
        if k >= 6 {
            assert!(
                json.temp.is_some(),
                "frame {k}: no temperature after 6 frames"
            );
        }
        assert_eq!(o["humidity"].as_f64(), Some(json.humidity.unwrap_or(-1.0)));
        assert_eq!(o["pressure"].as_f64(), Some(json.pressure.unwrap_or(-1.0)));
        let heading = o["heading"].as_f64().unwrap();
        if json.vel_h == 0.0 {
            assert_eq!(heading, -1.0, "frame {k}: heading before any movement");
        } else {
            assert_eq!(heading, json.heading);
        }
        // time HH:MM:SS and datetime in UTC (the frame is GPS time, 18 s ahead).
        let gps = unix_s_of_iso(&json.datetime).unwrap();
        let utc = (gps - GPS_MINUS_UTC_S).floor() as i64;
        let hms = format!(
            "{:02}:{:02}:{:02}",
            utc.rem_euclid(86_400) / 3600,
            utc.rem_euclid(3600) / 60,
            utc.rem_euclid(60)
        );
        assert_eq!(o["time"], hms.as_str());
        let dt = o["datetime"].as_str().unwrap();
        assert!(dt.ends_with("+00:00"), "{dt}");
        let iso_z = format!("{}Z", dt.trim_end_matches("+00:00"));
        assert!((unix_s_of_iso(&iso_z).unwrap() - (gps - GPS_MINUS_UTC_S)).abs() < 1e-3);
    }
    let first = frames[0].frame.bytes.clone();
    let mut fresh = Rs41Decoder::new();
    let j = fresh.decode(&first).unwrap().json.unwrap();
    let s = PayloadSummary::from_decoder_json(&j, &ctx);
    println!(
        "frame 0 summary: {}",
        String::from_utf8_lossy(&s.datagram().unwrap()).trim()
    );
}

#[test]
fn a_20_min_flight_at_speed_20_keeps_the_station_clock_under_wall_clock_frame_time() {
    let loaded = sondetwin::config::load(
        &default_config(),
        &["downlink.frame_time=wall_clock".to_string()],
    )
    .unwrap();
    let launch_s = now_unix_s().floor();
    let mut twin = sondetwin::cli::simulate::build_twin(&loaded, launch_s).unwrap();
    // What the node does at --speed 20 with downlink.frame_time: wall_clock. The claim is
    // per frame (each carries its send time), so the first 20 min of the flight stand for it.
    twin.set_frame_clock((launch_s * 1e9) as i64, 1.0 / 20.0);
    let mut decoder = sondetwin::downlink::decoder::Rs41Decoder::new();
    let (mut n, mut last_gps, mut worst) = (0usize, f64::NEG_INFINITY, 0f64);
    sondetwin::cli::simulate::fly(
        &mut twin,
        Some(1200.0),
        false,
        &mut Vec::new().into_iter().peekable(),
        |o| {
            if let sondetwin::twin::Output::Frame(f) = o {
                let json = decoder.decode(&f.frame.bytes).unwrap().json.unwrap();
                let mut d = serde_json::to_vec(&json).unwrap();
                d.push(b'\n');
                // The wall clock at which a node paced at speed 20 sends this frame.
                let sent = launch_s + f.t_s / 20.0;
                let v = station_accepts(&d, sent)
                    .unwrap_or_else(|e| panic!("frame {} (t = {} s): {e}", json.frame, f.t_s));
                let gps = unix_s_of_iso(v["datetime"].as_str().unwrap()).unwrap();
                assert!(gps > last_gps, "frame {}: time not increasing", json.frame);
                last_gps = gps;
                worst = worst.max((gps - GPS_MINUS_UTC_S - sent).abs());
                n += 1;
            }
            Ok(())
        },
    )
    .unwrap();
    assert!(worst < 0.001, "frame time off the wall clock by {worst} s");
    println!(
        "speed 20, frame_time wall_clock: {n} frames to t = {:.0} s accepted; \
         frame time within {:.1} ms of the send time",
        twin.time_s(),
        worst * 1e3
    );
}

#[test]
fn a_live_run_at_speed_20_with_wall_clock_frame_time_stays_on_the_stations_clock() {
    let rx = UdpSocket::bind("127.0.0.1:0").unwrap();
    rx.set_read_timeout(Some(Duration::from_secs(20))).unwrap();
    let target = format!(
        "downlink.udp.decoder_json.address={}",
        rx.local_addr().unwrap()
    );
    let zenoh_port = free_port().to_string();
    let mut child = Command::new(bin())
        .arg("run")
        .arg(default_config())
        .args([
            "--speed",
            "20",
            "--duration",
            "60",
            "--no-dds",
            "--no-record",
            "--zenoh-port",
            &zenoh_port,
            "--set",
            &target,
            "--set",
            "downlink.frame_time=wall_clock",
        ])
        // The clock mapping is the question, not the physics: with the calibrated fluctuation
        // models default.yaml falls behind speed 20 and frames go out late (5.08 s once in a
        // suite run); without them the node keeps its speed.
        .args(crate::interop_peers::WITHOUT_FLUCTUATIONS)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut buf = [0u8; 65_536];
    let mut worst = 0f64;
    for k in 0..=60u64 {
        let n = rx.recv(&mut buf).unwrap_or_else(|e| {
            let _ = child.kill();
            panic!("frame {k}: {e}")
        });
        let now = now_unix_s();
        let v = station_accepts(&buf[..n], now).unwrap();
        assert_eq!(v["frame"], k);
        let gps = unix_s_of_iso(v["datetime"].as_str().unwrap()).unwrap();
        worst = worst.max((gps - GPS_MINUS_UTC_S - now).abs());
    }
    assert!(child.wait().unwrap().success());
    // Frames carry the moment the node is due to send them; a loaded machine (CI, shared
    // cores) delivers some late, which is still far inside the station's 3 h window.
    assert!(worst < 5.0, "frame time {worst} s from the receive time");
    println!(
        "live speed 20, wall_clock: 61 frames within {:.0} ms of arrival",
        worst * 1e3
    );
}

#[test]
fn each_run_gets_a_fresh_serial_unless_the_config_pins_one() {
    let id = |sets: &[&str]| twin_frames(sets, 1.0)[0].frame.telemetry.serial.clone();
    let a = id(&["launch.time=2026-06-01T11:30:00Z"]);
    let b = id(&["launch.time=2026-06-01T11:30:01Z"]);
    assert_ne!(a, b, "two launches, one serial");
    assert_eq!(
        a,
        id(&["launch.time=2026-06-01T11:30:00Z"]),
        "not reproducible"
    );
    let pinned = [
        "launch.time=2026-06-01T11:30:01Z",
        "downlink.serial=S1234567",
    ];
    assert_eq!(id(&pinned), "S1234567");
    println!("serials: {a} and {b} for launches 1 s apart; pinned S1234567 kept");
}

#[test]
fn bits_frames_are_4800_bits_apart_and_a_fixed_518_byte_reader_decodes_every_one() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("f.bits");
    let cfg = default_config();
    sondetwin(&[
        "frames",
        cfg.to_str().unwrap(),
        "--format",
        "bits",
        "--out",
        out.to_str().unwrap(),
        "--duration",
        "30",
        "--set",
        "launch.time=2026-06-01T11:30:00Z",
    ]);
    let bits = std::fs::read(&out).unwrap();
    assert!(bits.iter().all(|&b| b <= 1), "bytes 0x00/0x01 by default");
    assert_eq!(bits.len(), 31 * 4800, "one second of air time per frame");
    // A reader that knows only the on-air header and reads a fixed 518 bytes after it.
    let header: Vec<u8> = [0x10u8, 0xB6, 0xCA, 0x11, 0x22, 0x96, 0x12, 0xF8]
        .iter()
        .flat_map(|b| (0..8).map(move |k| (b >> k) & 1))
        .collect();
    let mut decoder = sondetwin::downlink::decoder::Rs41Decoder::new();
    let (mut starts, mut decoded, mut i) = (Vec::new(), 0, 0);
    while i + 64 <= bits.len() {
        if bits[i..i + 64] != header[..] {
            i += 1;
            continue;
        }
        starts.push(i);
        let end = (i + 518 * 8).min(bits.len());
        let bytes: Vec<u8> = bits[i..end]
            .chunks(8)
            .map(|c| c.iter().enumerate().fold(0u8, |a, (k, &b)| a | (b << k)))
            .collect();
        if bytes.len() >= 320 {
            let json = decoder
                .decode_on_air(&bytes[..320])
                .ok()
                .and_then(|d| d.json);
            decoded += usize::from(json.is_some());
        }
        i = end;
    }
    let gaps: Vec<usize> = starts.windows(2).map(|w| w[1] - w[0]).collect();
    assert!(gaps.iter().all(|&g| g == 4800), "{gaps:?}");
    assert_eq!((starts.len(), decoded), (31, 31));
    println!("bits: 31 headers 4800 bits apart; the 518-byte reader decoded 31 of 31");
}

#[test]
fn remote_udp_targets_need_the_opt_in_and_loopback_stays_the_default() {
    use sondetwin::downlink::params::{DownlinkParams, UdpOutputs};
    use sondetwin::output::udp::GroundStationFeeds;
    let mut udp = UdpOutputs::default();
    assert!(!udp.allow_remote, "loopback only by default");
    // A documentation address (TEST-NET-1): the feed is only opened, nothing is sent.
    udp.decoder_json.address = "192.0.2.10:50000".into();
    let e = GroundStationFeeds::new(&udp).unwrap_err().to_string();
    assert!(e.contains("allow_remote"), "{e}");
    let mut p = DownlinkParams {
        udp: udp.clone(),
        ..DownlinkParams::default()
    };
    assert!(
        p.validate()
            .unwrap_err()
            .to_string()
            .contains("decoder_json")
    );
    p.udp.allow_remote = true;
    p.validate().unwrap();
    udp.allow_remote = true;
    let feeds = GroundStationFeeds::new(&udp).unwrap();
    assert_eq!(feeds.targets().0, Some("192.0.2.10:50000".parse().unwrap()));
    // With the opt-in a second loopback address works end to end.
    let rx = UdpSocket::bind("127.0.0.2:0").unwrap();
    rx.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    let feed =
        sondetwin::output::udp::UdpFeed::with_remote(rx.local_addr().unwrap(), true).unwrap();
    feed.send(b"{}\n").unwrap();
    let mut buf = [0u8; 16];
    assert_eq!(rx.recv(&mut buf).unwrap(), 3);
    println!(
        "192.0.2.10 refused without downlink.udp.allow_remote, opened with it; 127.0.0.2 received"
    );
}

#[test]
fn snr_against_distance_follows_the_path_loss_law() {
    use sondetwin::downlink::gps::Geodetic;
    use sondetwin::link::{GroundStation, free_space_path_loss_db};
    let st = GroundStation {
        latitude_deg: 60.0,
        longitude_deg: 24.0,
        altitude_m: 100.0,
        antenna_height_m: 10.0,
        ..GroundStation::default()
    };
    let f_hz = 402.5e6;
    let mut worst = 0f64;
    let mut rows = Vec::new();
    // A sonde at 20 km altitude moving north from overhead to 300 km out.
    for km in [1.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 300.0] {
        let sonde = Geodetic {
            lat_deg: 60.0 + km / 111.2,
            lon_deg: 24.0,
            alt_m: 20_100.0,
        };
        let b = st.budget(sonde, 17.8, f_hz);
        assert!(b.in_view, "{km} km");
        // Independent expectation: received = EIRP + G − 20 log10(4πd/λ), noise = kTB·F.
        let lambda = 299_792_458.0 / f_hz;
        let fspl = 20.0 * (4.0 * std::f64::consts::PI * b.distance_m / lambda).log10();
        let noise = -174.0 + 10.0 * st.bandwidth_hz.log10() + st.noise_figure_db;
        let want = 17.8 + st.antenna_gain_dbi - fspl - noise;
        worst = worst.max((b.snr_db - want).abs());
        assert!((b.path_loss_db - free_space_path_loss_db(b.distance_m, f_hz)).abs() < 1e-9);
        rows.push(format!(
            "{km:>5} km: d {:.1} km, el {:.1}°, FSPL {:.1} dB, Prx {:.1} dBm, SNR {:.1} dB",
            b.distance_m / 1e3,
            b.elevation_deg,
            b.path_loss_db,
            b.received_dbm,
            b.snr_db
        ));
    }
    assert!(worst < 1.0, "SNR off the path-loss law by {worst} dB");
    println!(
        "SNR vs distance (worst {worst:.2e} dB off the law):\n{}",
        rows.join("\n")
    );
}

#[test]
fn a_station_10_km_from_launch_loses_the_descending_sonde_at_its_horizon() {
    use sondetwin::link::{StationTally, horizon_height_m, radio_horizon_m};
    // The whole default flight: the descent carries the sonde beyond the horizon of a
    // station 10 km north of the launch, which loses it on the way down.
    let (frames, _) = whole_flight();
    let mut tally = StationTally::default();
    let mut last_heard = None;
    for f in frames {
        let got = &f.link[0];
        tally.count(f.t_s, got.outcome());
        if got.decoded {
            last_heard = Some(f);
        }
    }
    let last = last_heard.expect("never heard");
    let lost = frames
        .iter()
        .find(|f| f.t_s > last.t_s)
        .expect("the station kept the sonde to the landing");
    assert!(
        lost.truth.descending,
        "lost at {} s, before the burst",
        lost.t_s
    );
    let got = &lost.link[0];
    assert!(!got.budget.in_view, "lost in view: {got:?}");
    // The horizon formula at the ground distance from the station where it was lost.
    let [east, north, up] = lost.truth.position_enu_m;
    let ground = (east.powi(2) + (north - 10_000.0).powi(2)).sqrt();
    let formula = horizon_height_m(ground, 10.0);
    let err = (up - formula).abs() / formula;
    assert!(
        err < 0.2,
        "lost at {up:.0} m, horizon formula {formula:.0} m"
    );
    assert!((got.budget.horizon_m - radio_horizon_m(10.0, up)).abs() < 0.01 * got.budget.horizon_m);
    println!(
        "station 10 km from launch: lost the descending sonde at t = {:.0} s, {up:.0} m, {:.0} km \
         away; 4/3-Earth horizon formula {formula:.0} m ({:.1} % off); frames: {} clean, {} \
         repaired, {} undecodable, {} below the horizon",
        lost.t_s,
        ground / 1e3,
        err * 100.0,
        tally.clean,
        tally.repaired,
        tally.undecodable,
        tally.not_in_view
    );
}

#[test]
fn frames_holds_what_the_chosen_station_heard() {
    let dir = tempfile::tempdir().unwrap();
    // The default flight with two stations: one 10 km north, one 400 km north (the sonde
    // near the ground is far below its horizon).
    let mut yaml = std::fs::read_to_string(default_config()).unwrap();
    yaml.push_str(
        "    link:\n      stations:\n\
         \x20       - {name: near, latitude_deg: 60.9007, longitude_deg: 23.498, altitude_m: 100.0}\n\
         \x20       - {name: far, latitude_deg: 64.41, longitude_deg: 23.498, altitude_m: 100.0}\n",
    );
    let cfg = dir.path().join("two-stations.yaml");
    std::fs::write(&cfg, yaml).unwrap();
    let run = |station: &str| {
        let out = dir.path().join(format!("{station}.txt"));
        let o = sondetwin(&[
            "frames",
            cfg.to_str().unwrap(),
            "--format",
            "rawhex",
            "--out",
            out.to_str().unwrap(),
            "--duration",
            "30",
            "--station",
            station,
        ]);
        let lines = std::fs::read_to_string(&out).unwrap().lines().count();
        (lines, String::from_utf8_lossy(&o.stderr).into_owned())
    };
    let (near, report) = run("near");
    let (far, _) = run("far");
    assert_eq!((near, far), (31, 0), "{report}");
    assert!(report.contains("station near: 31 frames clean"), "{report}");
    assert!(
        report.contains("station far: 0 frames clean") && report.contains("31 below the horizon")
    );
    println!("{}", report.trim());
}

/// Both of the reference decoder's humidity methods read the simulated humidity over a
/// whole flight (ascent, burst, descent), and the frames carry every calibration fragment a
/// real sonde fills.
#[test]
fn both_humidity_methods_read_the_simulated_humidity_over_a_whole_flight() {
    use sondetwin::downlink::calibration::{FRAGMENTS, ZERO_FRAGMENTS};
    use sondetwin::downlink::decoder::Rs41Decoder;
    use sondetwin::downlink::ptu::profile_humidity_pct;
    let (frames, profile) = whole_flight();
    assert!(
        frames.iter().any(|f| f.truth.descending),
        "the flight has no descent"
    );
    let mut dec = Rs41Decoder::new();
    let mut fragments = [false; FRAGMENTS];
    let (mut n, mut worst_matrix, mut worst_empirical) = (0usize, (0.0f64, 0.0), (0.0f64, 0.0));
    let (mut sum_matrix, mut sum_empirical) = (0.0, 0.0);
    for f in frames {
        let d = dec.decode(&f.frame.bytes).unwrap();
        if let Some(s) = &d.status {
            if s.fragment.iter().any(|&b| b != 0) {
                fragments[usize::from(s.subframe)] = true;
            }
        }
        let (Some(matrix), Some(empirical)) = (d.ptu.humidity_pct, d.ptu.humidity_empirical_pct)
        else {
            continue;
        };
        let truth = profile_humidity_pct(profile, f.truth.position_enu_m[2]);
        let z = f.truth.position_enu_m[2];
        let (em, ee) = ((matrix - truth).abs(), (empirical - truth).abs());
        if em > worst_matrix.0 {
            worst_matrix = (em, z);
        }
        if ee > worst_empirical.0 {
            worst_empirical = (ee, z);
        }
        sum_matrix += em;
        sum_empirical += ee;
        n += 1;
    }
    println!(
        "{n} frames with humidity of {}: matrix method mean error {:.3} %RH, worst {:.3} at {:.0} m; \
         empirical method mean {:.3} %RH, worst {:.3} at {:.0} m",
        frames.len(),
        sum_matrix / n as f64,
        worst_matrix.0,
        worst_matrix.1,
        sum_empirical / n as f64,
        worst_empirical.0,
        worst_empirical.1
    );
    assert!(
        n + 60 > frames.len(),
        "humidity missing from {} frames",
        frames.len() - n
    );
    assert!(worst_matrix.0 < 5.0 && worst_empirical.0 < 5.0);
    let empty: Vec<usize> = (0..FRAGMENTS).filter(|&i| !fragments[i]).collect();
    assert_eq!(empty, ZERO_FRAGMENTS.to_vec(), "fragments without data");
}

#[test]
fn battery_satellites_and_the_burst_kill_countdown_vary_as_on_a_real_sonde() {
    use sondetwin::downlink::decoder::Rs41Decoder;
    use sondetwin::downlink::encoder::{Rs41Encoder, SondeTruth};
    use sondetwin::downlink::params::DownlinkParams;
    let site = sondetwin::downlink::gps::Geodetic {
        lat_deg: 60.8,
        lon_deg: 23.5,
        alt_m: 100.0,
    };
    let mut enc = Rs41Encoder::new(DownlinkParams::default(), site, 1).unwrap();
    let mut dec = Rs41Decoder::new();
    let (mut batt, mut sats, mut bt) = (Vec::new(), Vec::new(), Vec::new());
    // Two hours of a synthetic ascent at 5 m/s; the air cools 6.5 K/km to −56.5 °C.
    for k in 0..7200i64 {
        let z = 5.0 * k as f64;
        let truth = SondeTruth {
            utc_ns: 1_800_000_000_000_000_000 + k * 1_000_000_000,
            position_enu_m: [0.5 * z, 0.2 * z, z],
            velocity_enu_mps: [2.5, 1.0, 5.0],
            temperature_k: (288.15 - 0.0065 * z).max(216.65),
            pressure_pa: 101_325.0 * (-z / 7400.0).exp(),
            in_flight: k > 0,
            descending: false,
            xdata: None,
        };
        let frame = enc.encode(&truth).unwrap();
        let json = dec.decode(&frame.bytes).unwrap().json.unwrap();
        batt.push(json.batt);
        sats.push(json.sats);
        bt.push(json.bt);
    }
    let (bmin, bmax) = batt
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &v| (a.min(v), b.max(v)));
    assert!(bmax - bmin >= 0.2, "battery {bmin}..{bmax} V");
    assert!(batt[7199] < batt[0], "the battery does not discharge");
    assert!(
        sats.iter().all(|&s| s >= 4),
        "a fix with fewer than 4 satellites"
    );
    let mut distinct = sats.clone();
    distinct.sort_unstable();
    distinct.dedup();
    assert!(distinct.len() >= 3, "satellites {distinct:?}");
    // The countdown: known from frame 0x32 on, one second less per second of flight.
    let known: Vec<(usize, u16)> = bt
        .iter()
        .copied()
        .enumerate()
        .filter(|&(_, b)| b != 0xFFFF)
        .collect();
    assert!(known.len() > 7000);
    for w in known.windows(2) {
        let ((i, a), (j, b)) = (w[0], w[1]);
        assert!(b <= a, "countdown went up at frame {j}");
        if (j - i) == 1 && j % 51 == 0x32 {
            assert!(i64::from(a) - i64::from(b) <= 51);
        }
    }
    let (first, last) = (known[0], known[known.len() - 1]);
    assert!((i64::from(first.1) - i64::from(last.1) - (last.0 - first.0) as i64).abs() <= 51);
    println!(
        "battery {bmin:.1}..{bmax:.1} V (start {:.1}, end {:.1}); satellites {distinct:?}; \
         burst-kill countdown {} s at frame {} → {} s at frame {}",
        batt[0], batt[7199], first.1, first.0, last.1, last.0
    );
}

#[test]
fn weak_frames_arrive_damaged_then_reed_solomon_gives_up_as_snr_falls() {
    use sondetwin::downlink::decoder::Rs41Decoder;
    use sondetwin::link::{GroundStation, LinkBudget, Receiver, Reception};
    let frame = twin_frames(&[], 5.0).remove(3).frame.bytes;
    let on_air = sondetwin::downlink::scramble::scrambled(&frame);
    let mut rx = Receiver::new(GroundStation::default(), 7, 0);
    let mut rows = Vec::new();
    let mut decoded_at = Vec::new();
    for snr in [14.0, 10.0, 9.0, 8.0, 7.0, 6.0, 5.0, 3.0] {
        let budget = LinkBudget {
            distance_m: 1.0,
            elevation_deg: 0.0,
            horizon_m: 1.0,
            in_view: true,
            path_loss_db: 0.0,
            received_dbm: 0.0,
            noise_dbm: 0.0,
            snr_db: snr,
        };
        let (mut ok, mut repaired, mut errors) = (0, 0, 0);
        for _ in 0..50 {
            let Reception::Heard {
                on_air: got,
                byte_errors,
            } = rx.receive(&on_air, &budget)
            else {
                unreachable!("in view")
            };
            errors += byte_errors;
            if let Ok(d) = Rs41Decoder::new().decode_on_air(&got) {
                assert_eq!(d.bytes, frame, "a frame decoded to other bytes");
                ok += 1;
                repaired += usize::from(byte_errors > 0);
            }
        }
        decoded_at.push(ok);
        rows.push(format!(
            "SNR {snr:>4.1} dB: {ok:>2}/50 decoded ({repaired} repaired), {:.1} byte errors per frame",
            errors as f64 / 50.0
        ));
    }
    assert_eq!(decoded_at[0], 50, "clean at 14 dB");
    assert_eq!(*decoded_at.last().unwrap(), 0, "nothing at 3 dB");
    assert!(decoded_at.windows(2).all(|w| w[1] <= w[0] + 2), "{rows:?}");
    println!("{}", rows.join("\n"));
}

/// The state and telemetry topics carry each station's link figures, and `inspect` reports
/// when each station lost the sonde and why: a station at the launch with a deaf receiver
/// (noise figure 62 dB) loses it as it climbs away, one 400 km north never has it in view.
#[test]
fn the_topics_carry_the_link_and_inspect_reports_each_stations_loss() {
    use sondetwin::msg::{FlightState, StationLink, Telemetry};
    use sondetwin::node::topics::Topic;
    let dir = tempfile::tempdir().unwrap();
    let cfg = default_config();
    let stations = format!("link.stations=[{DEAF}, {FAR}]");
    let rec = dir.path().join("stations.mcap");
    let mut args = vec![
        "simulate",
        cfg.to_str().unwrap(),
        "--duration",
        "300",
        "--out",
        rec.to_str().unwrap(),
        "--set",
        &stations,
    ];
    args.extend(crate::interop_peers::WITHOUT_FLUCTUATIONS);
    let o = sondetwin(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));

    let recording = sondetwin::record::reader::Recording::open(&rec).unwrap();
    let (telemetry, _) = recording.decoded::<Telemetry>(Topic::Telemetry);
    let (states, _) = recording.decoded::<FlightState>(Topic::State);
    assert_eq!(telemetry.len(), 301);
    assert!(states.len() > 2000);
    for (_, s) in &states {
        let names: Vec<&str> = s.link.iter().map(|l| l.station.as_str()).collect();
        assert_eq!(names, ["deaf", "far"]);
        assert!(
            s.link
                .iter()
                .all(|l| l.reception == StationLink::RECEPTION_NONE)
        );
    }
    for (_, t) in &telemetry {
        let [deaf, far] = &t.link[..] else {
            panic!("{:?}", t.link)
        };
        assert!(deaf.in_view && !far.in_view);
        assert_eq!(far.reception, StationLink::RECEPTION_NOT_IN_VIEW);
        assert!((deaf.snr_db - (deaf.received_power_dbm - deaf.noise_dbm)).abs() < 1e-9);
        assert_ne!(deaf.reception, StationLink::RECEPTION_NONE);
    }

    let out = sondetwin(&["inspect", rec.to_str().unwrap(), "--json"]);
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let (deaf, far) = (&v["stations"][0], &v["stations"][1]);
    assert_eq!(deaf["station"], "deaf");
    assert_eq!(deaf["lost_because"], "too weak", "{deaf}");
    let lost_at = deaf["lost_at_s"].as_f64().unwrap();
    assert!((60.0..300.0).contains(&lost_at), "{deaf}");
    assert!(deaf["repaired"].as_u64().unwrap() > 0, "{deaf}");
    let counted = ["clean", "repaired", "undecodable", "not_in_view"]
        .iter()
        .map(|k| deaf[*k].as_u64().unwrap())
        .sum::<u64>();
    assert_eq!(counted, 301);
    assert_eq!(far["not_in_view"], 301);
    assert_eq!(far["lost_at_s"], 0.0);
    assert_eq!(far["lost_because"], "below the horizon");
    let text = sondetwin(&["inspect", rec.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&text.stdout);
    let lines: Vec<&str> = text
        .lines()
        .filter(|l| l.trim_start().starts_with("station "))
        .collect();
    assert_eq!(lines.len(), 2, "{text}");
    assert!(lines[0].contains("lost the sonde at") && lines[0].contains("(too weak)"));
    assert!(lines[1].contains("301 frames lost of 301 (301 below the horizon"));
    println!("{}", lines.join("\n"));
}

/// `frames --format wav` with a station holds what that station received, on the flight's
/// clock: one frame period per frame, the frames with the link's byte errors, noise where it
/// heard nothing; decoding the audio gives the frames the station decoded.
#[test]
fn wav_frames_carry_what_the_station_received_on_the_flights_clock() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = default_config();
    let stations = format!("link.stations=[{DEAF}]");
    let wav = dir.path().join("deaf.wav");
    let mut args = vec![
        "frames",
        cfg.to_str().unwrap(),
        "--format",
        "wav",
        "--out",
        wav.to_str().unwrap(),
        "--duration",
        "300",
        "--set",
        &stations,
    ];
    args.extend(crate::interop_peers::WITHOUT_FLUCTUATIONS);
    let o = sondetwin(&args);
    let report = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(o.status.success(), "{report}");
    // "station deaf: C frames clean, R repaired by Reed-Solomon, …"
    let line = report
        .lines()
        .find(|l| l.starts_with("station deaf:"))
        .unwrap_or_else(|| panic!("{report}"));
    let number_before = |label: &str| -> usize {
        let head = &line[..line.find(label).unwrap()];
        head.split_whitespace().last().unwrap().parse().unwrap()
    };
    let decoded_by_station = number_before(" frames clean") + number_before(" repaired");
    let (samples, rate) =
        sondetwin::downlink::fsk::read_wav(std::fs::File::open(&wav).unwrap()).unwrap();
    assert_eq!(
        samples.len(),
        301 * rate as usize,
        "one frame period per frame"
    );
    let out = sondetwin(&["decode", "--format", "wav", wav.to_str().unwrap()]);
    let decoded_from_audio = String::from_utf8_lossy(&out.stdout).lines().count();
    println!(
        "{line}\naudio: {} s, {decoded_from_audio} frames decode from it",
        samples.len() / rate as usize
    );
    assert!(decoded_by_station < 301);
    assert_eq!(decoded_from_audio, decoded_by_station);
}
