//! The node's SpyServer as a ground station's radio chain meets it: a client written here from
//! the protocol's description (`spyserver_protocol.h` of the public command-line client, and
//! how that client drives a server), not from the server's code, connects to the real binary on
//! loopback, negotiates, and receives IQ and FFT; the IQ is demodulated live to the flight's
//! frames, compared byte for byte with the recording.

use std::io::{Read, Write};
use std::net::{Shutdown, TcpStream};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use sondetwin::downlink::iq::{Iq, IqParams, demodulate_iq};
use sondetwin::msg::{RosMessage, Rs41Frame};

use crate::interop_peers::{WITHOUT_FLUCTUATIONS, free_port};

// The protocol's numbers, as its header lays them out.
const VERSION: u32 = (2 << 24) | 1700;
const CMD_HELLO: u32 = 0;
const CMD_SET: u32 = 2;
const SET_MODE: u32 = 0;
const SET_ENABLED: u32 = 1;
const SET_GAIN: u32 = 2;
const SET_IQ_FORMAT: u32 = 100;
const SET_IQ_FREQ: u32 = 101;
const SET_IQ_DECIM: u32 = 102;
const SET_FFT_FORMAT: u32 = 200;
const SET_FFT_FREQ: u32 = 201;
const SET_FFT_DECIM: u32 = 202;
const SET_FFT_OFFSET: u32 = 203;
const SET_FFT_RANGE: u32 = 204;
const SET_FFT_PIXELS: u32 = 205;
const MODE_IQ: u32 = 1;
const MODE_FFT: u32 = 4;
const FORMAT_UINT8: u32 = 1;
const FORMAT_INT16: u32 = 2;
const FORMAT_FLOAT: u32 = 4;
const MSG_DEVICE_INFO: u32 = 0;
const MSG_CLIENT_SYNC: u32 = 1;
const MSG_UINT8_IQ: u32 = 100;
const MSG_INT16_IQ: u32 = 101;
const MSG_FLOAT_IQ: u32 = 103;
const MSG_UINT8_FFT: u32 = 301;

const SONDE_HZ: f64 = 402.5e6;

fn words(b: &[u8]) -> Vec<u32> {
    b.chunks_exact(4)
        .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect()
}

/// A client of the protocol: blocking socket, one message at a time.
struct Client {
    socket: TcpStream,
}

struct Message {
    protocol: u32,
    kind: u32,
    sequence: u32,
    body: Vec<u8>,
}

impl Client {
    fn connect(port: u16, timeout: Duration) -> Client {
        let started = Instant::now();
        loop {
            match TcpStream::connect(("127.0.0.1", port)) {
                Ok(socket) => {
                    socket
                        .set_read_timeout(Some(Duration::from_secs(10)))
                        .unwrap();
                    return Client { socket };
                }
                Err(e) if started.elapsed() < timeout => {
                    let _ = e;
                    std::thread::sleep(Duration::from_millis(100));
                }
                Err(e) => panic!("no SpyServer on 127.0.0.1:{port} after {timeout:?}: {e}"),
            }
        }
    }

    fn command(&mut self, kind: u32, body: &[u8]) {
        let mut m = kind.to_le_bytes().to_vec();
        m.extend_from_slice(&(body.len() as u32).to_le_bytes());
        m.extend_from_slice(body);
        self.socket.write_all(&m).unwrap();
    }

    fn set(&mut self, setting: u32, value: u32) {
        let mut b = setting.to_le_bytes().to_vec();
        b.extend_from_slice(&value.to_le_bytes());
        self.command(CMD_SET, &b);
    }

    /// The next message, `None` once the server has closed the connection.
    fn next(&mut self) -> Option<Message> {
        let mut h = [0u8; 20];
        if let Err(e) = self.socket.read_exact(&mut h) {
            assert!(
                matches!(
                    e.kind(),
                    std::io::ErrorKind::UnexpectedEof | std::io::ErrorKind::ConnectionReset
                ),
                "reading a message header: {e}"
            );
            return None;
        }
        let w = words(&h);
        assert!(
            w[4] <= 1 << 20,
            "a {}-byte body is over the protocol's limit",
            w[4]
        );
        let mut body = vec![0u8; w[4] as usize];
        self.socket.read_exact(&mut body).ok()?;
        Some(Message {
            protocol: w[0],
            kind: w[1] & 0xFFFF,
            sequence: w[3],
            body,
        })
    }

    /// Hello, then the device info and the client sync the server owes: (device, sync).
    fn hello(&mut self, name: &str) -> (Vec<u32>, Vec<u32>) {
        let mut b = VERSION.to_le_bytes().to_vec();
        b.extend_from_slice(name.as_bytes());
        self.command(CMD_HELLO, &b);
        let (mut device, mut sync) = (None, None);
        while device.is_none() || sync.is_none() {
            let m = self
                .next()
                .expect("the server closed before its device info and sync");
            assert_eq!(m.protocol >> 16, VERSION >> 16, "protocol 2.0");
            match m.kind {
                MSG_DEVICE_INFO => device = Some(words(&m.body)),
                MSG_CLIENT_SYNC => sync = Some(words(&m.body)),
                k => panic!("message {k} before the handshake ended"),
            }
        }
        (device.unwrap(), sync.unwrap())
    }
}

fn iq_of(kind: u32, body: &[u8]) -> Vec<Iq> {
    match kind {
        MSG_INT16_IQ => body
            .chunks_exact(4)
            .map(|c| {
                Iq::new(
                    f32::from(i16::from_le_bytes([c[0], c[1]])) / 32767.0,
                    f32::from(i16::from_le_bytes([c[2], c[3]])) / 32767.0,
                )
            })
            .collect(),
        MSG_UINT8_IQ => body
            .chunks_exact(2)
            .map(|c| {
                Iq::new(
                    (f32::from(c[0]) - 127.5) / 127.5,
                    (f32::from(c[1]) - 127.5) / 127.5,
                )
            })
            .collect(),
        MSG_FLOAT_IQ => body
            .chunks_exact(8)
            .map(|c| {
                Iq::new(
                    f32::from_le_bytes([c[0], c[1], c[2], c[3]]),
                    f32::from_le_bytes([c[4], c[5], c[6], c[7]]),
                )
            })
            .collect(),
        k => panic!("not an IQ message: {k}"),
    }
}

/// What one client asks for.
#[derive(Clone, Copy)]
struct Tuning {
    name: &'static str,
    iq_format: u32,
    iq_centre_hz: u32,
    iq_stage: u32,
    fft_centre_hz: u32,
    fft_stage: u32,
    fft_pixels: u32,
    /// Vanish (drop the socket without a word) after this many IQ blocks.
    vanish_after: Option<usize>,
    /// Keep every IQ sample.
    keep_samples: bool,
    /// Read nothing for this long after streaming starts (a client that stalls).
    stall: Option<Duration>,
}

/// What one client got.
#[derive(Default)]
struct Got {
    rate_hz: f64,
    iq_samples: usize,
    iq_blocks: usize,
    sequence_gaps: u32,
    fft_lines: usize,
    fft_peak_hz: Vec<f64>,
    frames: Vec<Vec<u8>>,
    first_frame_after_s: Option<f64>,
    samples: Vec<Iq>,
}

/// Connects, negotiates as the public clients do, streams and demodulates live.
fn listen(port: u16, t: Tuning) -> Got {
    let started = Instant::now();
    let mut c = Client::connect(port, Duration::from_secs(20));
    let (device, sync) = c.hello(t.name);
    assert_eq!(device.len(), 12, "device info is twelve words");
    assert_ne!(device[0], 0, "a device is there");
    let (max_rate, stages) = (device[2], device[4]);
    assert!(t.iq_stage < stages && t.fft_stage < stages);
    assert_eq!(sync.len(), 9, "client sync is nine words");
    assert_eq!(sync[0], 1, "the client may tune");
    let rate_hz = f64::from(max_rate) / f64::from(1u32 << t.iq_stage);
    let fft_rate_hz = f64::from(max_rate) / f64::from(1u32 << t.fft_stage);
    c.set(SET_MODE, MODE_IQ | MODE_FFT);
    c.set(SET_FFT_PIXELS, t.fft_pixels);
    c.set(SET_FFT_OFFSET, 0);
    c.set(SET_FFT_RANGE, 127);
    c.set(SET_FFT_FORMAT, FORMAT_UINT8);
    c.set(SET_IQ_FORMAT, t.iq_format);
    c.set(SET_FFT_FREQ, t.fft_centre_hz);
    c.set(SET_IQ_FREQ, t.iq_centre_hz);
    c.set(SET_FFT_DECIM, t.fft_stage);
    c.set(SET_IQ_DECIM, t.iq_stage);
    c.set(SET_GAIN, 12);
    c.set(SET_ENABLED, 1);
    if let Some(d) = t.stall {
        std::thread::sleep(d);
    }
    let params = IqParams {
        sample_rate_hz: rate_hz,
        offset_hz: SONDE_HZ - f64::from(t.iq_centre_hz),
        ..IqParams::default()
    };
    let mut got = Got {
        rate_hz,
        ..Got::default()
    };
    let mut synced_to = None;
    let mut last_seq: Option<u32> = None;
    let mut buffer: Vec<Iq> = Vec::new();
    let period = rate_hz as usize;
    let keep = |frames: Vec<sondetwin::downlink::fsk::DemodFrame>, got: &mut Got| {
        for f in frames {
            if !got.frames.contains(&f.bytes) {
                got.first_frame_after_s
                    .get_or_insert(started.elapsed().as_secs_f64());
                got.frames.push(f.bytes);
            }
        }
    };
    while let Some(m) = c.next() {
        match m.kind {
            MSG_CLIENT_SYNC => synced_to = Some(words(&m.body)[3]),
            MSG_INT16_IQ | MSG_UINT8_IQ | MSG_FLOAT_IQ => {
                if let Some(l) = last_seq {
                    got.sequence_gaps += m.sequence.wrapping_sub(l).wrapping_sub(1);
                }
                last_seq = Some(m.sequence);
                let samples = iq_of(m.kind, &m.body);
                got.iq_samples += samples.len();
                got.iq_blocks += 1;
                if t.keep_samples {
                    got.samples.extend_from_slice(&samples);
                }
                buffer.extend(samples);
                // Live: demodulate two periods at a time, keeping one of overlap so a frame
                // across the cut is whole in the next window.
                if buffer.len() >= 2 * period {
                    keep(demodulate_iq(&buffer, &params), &mut got);
                    buffer.drain(..period);
                }
                if t.vanish_after.is_some_and(|n| got.iq_blocks >= n) {
                    // Gone without a word, mid-stream.
                    let _ = c.socket.shutdown(Shutdown::Both);
                    return got;
                }
            }
            MSG_UINT8_FFT => {
                assert_eq!(m.body.len(), t.fft_pixels as usize, "one byte per pixel");
                got.fft_lines += 1;
                let (peak, _) = m.body.iter().enumerate().max_by_key(|(_, v)| **v).unwrap();
                // The line shows the middle 80 % of the FFT's band.
                let span = 0.8 * fft_rate_hz;
                got.fft_peak_hz.push(
                    f64::from(t.fft_centre_hz) - span / 2.0
                        + (peak as f64 + 0.5) * span / f64::from(t.fft_pixels),
                );
            }
            k => panic!("{}: unexpected message {k}", t.name),
        }
    }
    keep(demodulate_iq(&buffer, &params), &mut got);
    assert_eq!(
        synced_to,
        Some(t.iq_centre_hz),
        "{}: the sync follows the tuning",
        t.name
    );
    got
}

/// Runs the default flight with `args` and the SpyServer on `port`, recording to `rec`.
fn node(port: u16, rec: &Path, args: &[&str]) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_sondetwin"))
        .arg("run")
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("launch-config/default.yaml"))
        .args(["--no-dds", "--zenoh-port", &free_port().to_string()])
        .args(["--record", rec.to_str().unwrap()])
        .arg(format!("--spyserver={port}"))
        .args(WITHOUT_FLUCTUATIONS)
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn recorded_frames(path: &Path) -> Vec<Vec<u8>> {
    let bytes = std::fs::read(path).unwrap();
    mcap::MessageStream::new(&bytes)
        .unwrap()
        .filter_map(|m| m.ok())
        .filter(|m| m.channel.topic == "/radiosonde/downlink")
        .map(|m| Rs41Frame::from_cdr(&m.data).unwrap().data)
        .collect()
}

#[test]
fn spyserver_two_clients_at_two_rates_decode_the_flight_live_and_one_vanishing_disturbs_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let rec = dir.path().join("run.mcap");
    let port = free_port();
    let duration_s = 16;
    let started = Instant::now();
    let node = Command::new(env!("CARGO_BIN_EXE_sondetwin"))
        .arg("run")
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("launch-config/default.yaml"))
        .args([
            "--speed",
            "1",
            "--duration",
            &duration_s.to_string(),
            "--no-dds",
        ])
        .args(["--zenoh-port", &free_port().to_string()])
        .args(["--record", rec.to_str().unwrap()])
        .arg(format!("--spyserver={port}"))
        .args(WITHOUT_FLUCTUATIONS)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let sonde = SONDE_HZ as u32;
    let a = Tuning {
        name: "test-a (48 kHz int16)",
        iq_format: FORMAT_INT16,
        iq_centre_hz: sonde - 12_000,
        iq_stage: 6,
        fft_centre_hz: sonde - 100_000,
        fft_stage: 3,
        fft_pixels: 1024,
        vanish_after: None,
        keep_samples: false,
        stall: None,
    };
    let b = Tuning {
        name: "test-b (96 kHz float)",
        iq_format: FORMAT_FLOAT,
        iq_centre_hz: sonde + 20_000,
        iq_stage: 5,
        fft_centre_hz: 401_525_000,
        fft_stage: 0,
        fft_pixels: 16_384,
        vanish_after: None,
        keep_samples: false,
        stall: None,
    };
    let c = Tuning {
        name: "test-c (768 kHz uint8, vanishes)",
        iq_format: FORMAT_UINT8,
        iq_centre_hz: sonde,
        iq_stage: 2,
        fft_centre_hz: sonde,
        fft_stage: 2,
        fft_pixels: 512,
        vanish_after: Some(30),
        keep_samples: false,
        stall: None,
    };
    let d = Tuning {
        name: "test-d (768 kHz float, stalls 6 s)",
        iq_format: FORMAT_FLOAT,
        iq_centre_hz: sonde,
        iq_stage: 2,
        fft_centre_hz: sonde,
        fft_stage: 6,
        fft_pixels: 256,
        vanish_after: None,
        keep_samples: false,
        stall: Some(Duration::from_secs(6)),
    };
    let clients: Vec<_> = [a, b, c, d]
        .into_iter()
        .map(|t| std::thread::spawn(move || listen(port, t)))
        .collect();
    let got: Vec<Got> = clients.into_iter().map(|h| h.join().unwrap()).collect();
    let out = node.wait_with_output().unwrap();
    let wall = started.elapsed().as_secs_f64();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("stopped (duration"), "{stderr}");
    let recorded = recorded_frames(&rec);
    assert_eq!(
        recorded.len(),
        duration_s + 1,
        "the flight sent every frame"
    );
    for (t, g) in [a, b, c, d].iter().zip(&got) {
        println!(
            "{}: {:.0} Hz, {} IQ samples in {} blocks, {} sequence gaps, {} FFT lines (peak at {:.0} Hz), \
             {} frames decoded, the first {:.1} s after connecting",
            t.name,
            g.rate_hz,
            g.iq_samples,
            g.iq_blocks,
            g.sequence_gaps,
            g.fft_lines,
            g.fft_peak_hz.last().copied().unwrap_or(f64::NAN),
            g.frames.len(),
            g.first_frame_after_s.unwrap_or(f64::NAN)
        );
    }
    println!(
        "node: {duration_s} s flown in {wall:.1} s wall, {} frames recorded",
        recorded.len()
    );
    for (t, g) in [a, b].iter().zip(&got) {
        assert_eq!(g.sequence_gaps, 0, "{}: lost IQ blocks", t.name);
        // Whole periods of samples, one per frame since streaming started.
        assert_eq!(g.iq_samples % g.rate_hz as usize, 0, "{}", t.name);
        let periods = g.iq_samples / g.rate_hz as usize;
        // Clients connect within a couple of seconds of the node's start; everything after
        // is theirs.
        assert!(
            periods + 4 >= recorded.len(),
            "{}: {periods} periods",
            t.name
        );
        assert!(
            g.fft_lines >= 10 * periods.saturating_sub(1),
            "{}: {} lines",
            t.name,
            g.fft_lines
        );
        let near = g
            .fft_peak_hz
            .iter()
            .filter(|f| (**f - SONDE_HZ).abs() < 3_000.0)
            .count();
        assert!(
            near * 2 > g.fft_lines,
            "{}: the spectrum peaks at the sonde in only {near} of {} lines",
            t.name,
            g.fft_lines
        );
        // Every frame the IQ carried is the flight's, in order, none missing.
        let on_air: Vec<Vec<u8>> = g
            .frames
            .iter()
            .map(|f| {
                let mut b = f.clone();
                sondetwin::downlink::scramble::xor_mask(&mut b);
                b
            })
            .collect();
        let first = recorded
            .iter()
            .position(|r| *r == on_air[0])
            .unwrap_or_else(|| panic!("{}: the first decoded frame is not the flight's", t.name));
        assert_eq!(
            on_air,
            recorded[first..first + on_air.len()],
            "{}: decoded frames differ from the recording",
            t.name
        );
        assert_eq!(
            first + on_air.len(),
            recorded.len(),
            "{}: frames lost at the end",
            t.name
        );
        assert_eq!(on_air.len(), periods, "{}: one frame per period", t.name);
    }
    // 6 s of 768 kHz float is 37 MB: past its socket and its outbox the stalled client lost
    // its oldest blocks, and says so by the gaps in the sequence numbers.
    assert!(got[3].sequence_gaps > 0, "the stalled client lost nothing?");
    let vanished = &got[2];
    assert_eq!(
        vanished.iq_blocks, 30,
        "the third client left after 30 blocks"
    );
    assert!(
        stderr.contains(&format!("({}) left", c.name)),
        "the server saw the third client go\n{stderr}"
    );
}

#[test]
fn spyserver_iq_carries_the_links_snr_over_one_noise_floor_and_still_decodes() {
    let dir = tempfile::tempdir().unwrap();
    let rec = dir.path().join("run.mcap");
    let port = free_port();
    let summaries = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    summaries
        .set_read_timeout(Some(Duration::from_millis(200)))
        .unwrap();
    let summary_addr = summaries.local_addr().unwrap();
    // A station 10 km north with a poor receiver (noise figure 20 dB): about 30 dB of SNR,
    // under the SpyServer's 40 dB ceiling, so the level is the link's own.
    let station = "link.stations=[{name: north, latitude_deg: 60.9008, longitude_deg: 23.498, \
                   altitude_m: 104.0, noise_figure_db: 20.0}]";
    let summary_key = format!("downlink.udp.payload_summary.address={summary_addr}");
    let node = node(
        port,
        &rec,
        &[
            "--speed",
            "2",
            "--duration",
            "12",
            "--set",
            station,
            "--set",
            &summary_key,
        ],
    );
    let sonde = SONDE_HZ as u32;
    let t = Tuning {
        name: "test-snr (48 kHz int16)",
        iq_format: FORMAT_INT16,
        iq_centre_hz: sonde - 10_000,
        iq_stage: 6,
        fft_centre_hz: sonde,
        fft_stage: 4,
        fft_pixels: 2048,
        vanish_after: None,
        keep_samples: true,
        stall: None,
    };
    let client = std::thread::spawn(move || listen(port, t));
    let mut snr = Vec::new();
    let mut buf = [0u8; 2048];
    while !client.is_finished() {
        if let Ok(n) = summaries.recv(&mut buf) {
            let v: serde_json::Value = serde_json::from_slice(&buf[..n]).unwrap();
            snr.push(v["snr"].as_f64().expect("summaries carry the link's snr"));
        }
    }
    let got = client.join().unwrap();
    let out = node.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    snr.sort_by(f64::total_cmp);
    let link_snr = snr[snr.len() / 2];
    // The second- and fourth-moment estimator: for a constant envelope S in complex Gaussian
    // noise N, M2 = S + N and M4 = S² + 4SN + 2N², so S = √(2·M2² − M4). FSK keeps its
    // envelope, so every sample counts, whatever the bits.
    let rate = got.rate_hz;
    let n = got.samples.len() as f64;
    let m2 = got
        .samples
        .iter()
        .map(|s| f64::from(s.norm_sqr()))
        .sum::<f64>()
        / n;
    let m4 = got
        .samples
        .iter()
        .map(|s| f64::from(s.norm_sqr()).powi(2))
        .sum::<f64>()
        / n;
    let carrier = (2.0 * m2 * m2 - m4).sqrt();
    let noise = m2 - carrier;
    // SNR in the station's 10 kHz: carrier power over the noise density times 10 kHz.
    let iq_snr = 10.0 * (carrier / (noise / rate * 10_000.0)).log10();
    let recorded = recorded_frames(&rec);
    println!(
        "link SNR {link_snr:.1} dB (median of {} summaries), IQ carrier-to-noise {iq_snr:.1} dB \
         in 10 kHz over {:.1} s of samples, {} of {} frames decoded",
        snr.len(),
        n / rate,
        got.frames.len(),
        recorded.len()
    );
    assert!(
        (25.0..40.0).contains(&link_snr),
        "the station was meant to hear about 30 dB: {link_snr:.1}"
    );
    assert!(
        (iq_snr - link_snr).abs() < 1.0,
        "the IQ's SNR {iq_snr:.1} dB is not the link's {link_snr:.1} dB"
    );
    assert!(!got.frames.is_empty() && got.frames.len() + 3 >= recorded.len());
    for f in &got.frames {
        let mut b = f.clone();
        sondetwin::downlink::scramble::xor_mask(&mut b);
        assert!(recorded.contains(&b), "a decoded frame is not the flight's");
    }
}

#[test]
fn spyserver_a_fleets_sondes_share_one_air_each_decoded_at_its_own_frequency() {
    let dir = tempfile::tempdir().unwrap();
    let port = free_port();
    let launch = chrono::Utc::now().to_rfc3339_opts(chrono::SecondsFormat::Millis, true);
    let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("launch-config/default.yaml");
    let sondes = [
        ("/fleet/a", "S3000001", 402.47e6),
        ("/fleet/b", "S3000002", 402.53e6),
    ];
    let mut yaml = format!("fleet:\n  base: {}\n  sondes:\n", base.display());
    for (k, (ns, serial, f)) in sondes.iter().enumerate() {
        yaml.push_str(&format!(
            "    - {{namespace: {ns}, serial: {serial}, frequency_mhz: {}, seed: {}, \
             launch_time: \"{launch}\"}}\n",
            f / 1e6,
            10 + k
        ));
    }
    let fleet = dir.path().join("fleet.yaml");
    std::fs::write(&fleet, yaml).unwrap();
    let node = Command::new(env!("CARGO_BIN_EXE_sondetwin"))
        .current_dir(dir.path())
        .arg("run")
        .arg(&fleet)
        .args(["--speed", "2", "--duration", "10", "--no-dds"])
        .args(["--zenoh-port", &free_port().to_string()])
        .arg(format!("--spyserver={port}"))
        .args(WITHOUT_FLUCTUATIONS)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // One receiver at 96 kHz between the two: each sonde 30 kHz off its centre.
    let t = Tuning {
        name: "test-fleet (96 kHz int16)",
        iq_format: FORMAT_INT16,
        iq_centre_hz: 402_500_000,
        iq_stage: 5,
        fft_centre_hz: 402_500_000,
        fft_stage: 4,
        fft_pixels: 1024,
        vanish_after: None,
        keep_samples: true,
        stall: None,
    };
    let got = listen(port, t);
    let out = node.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let runs: Vec<_> = std::fs::read_dir(dir.path().join("runs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    for (ns, serial, f) in sondes {
        let file = runs
            .iter()
            .find(|p| p.file_name().unwrap().to_string_lossy().contains(serial))
            .unwrap_or_else(|| panic!("no recording of {ns} among {runs:?}"));
        let bytes = std::fs::read(file).unwrap();
        let topic = format!("{ns}/downlink");
        let recorded: Vec<Vec<u8>> = mcap::MessageStream::new(&bytes)
            .unwrap()
            .filter_map(|m| m.ok())
            .filter(|m| m.channel.topic == topic)
            .map(|m| Rs41Frame::from_cdr(&m.data).unwrap().data)
            .collect();
        let params = IqParams {
            sample_rate_hz: got.rate_hz,
            offset_hz: f - f64::from(t.iq_centre_hz),
            ..IqParams::default()
        };
        let decoded: Vec<Vec<u8>> = demodulate_iq(&got.samples, &params)
            .into_iter()
            .map(|d| {
                let mut b = d.bytes;
                sondetwin::downlink::scramble::xor_mask(&mut b);
                b
            })
            .collect();
        let theirs = decoded.iter().filter(|d| recorded.contains(d)).count();
        println!(
            "{ns} at {:.2} MHz: {} frames decoded at its offset {:+.0} Hz, {theirs} of them its \
             own, {} recorded",
            f / 1e6,
            decoded.len(),
            params.offset_hz,
            recorded.len()
        );
        assert_eq!(
            theirs,
            decoded.len(),
            "{ns}: frames of the other sonde got through"
        );
        assert!(
            theirs + 2 >= recorded.len(),
            "{ns}: {theirs} of {}",
            recorded.len()
        );
    }
}
