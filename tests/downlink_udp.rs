//! The UDP feeds received on loopback: sizes, framing and fields.

use std::net::UdpSocket;
use std::time::Duration;

use sondetwin::downlink::decoder::Rs41Decoder;
use sondetwin::downlink::encoder::{Rs41Encoder, SondeTruth};
use sondetwin::downlink::gps::Geodetic;
use sondetwin::downlink::params::{DownlinkParams, UdpOutput, UdpOutputs};
use sondetwin::output::udp::{self, GroundStationFeeds, MAX_DATAGRAM_LEN};

fn receiver() -> UdpSocket {
    let s = UdpSocket::bind("127.0.0.1:0").unwrap();
    s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    s
}

fn receive(s: &UdpSocket) -> Vec<u8> {
    let mut buf = [0u8; 65_536];
    let n = s.recv(&mut buf).expect("datagram within 5 s");
    buf[..n].to_vec()
}

#[test]
fn feeds_arrive_on_loopback_within_limits_and_marked_dev() {
    let (json_rx, summary_rx) = (receiver(), receiver());
    let outputs = UdpOutputs {
        decoder_json: UdpOutput {
            enabled: true,
            address: json_rx.local_addr().unwrap().to_string(),
        },
        payload_summary: UdpOutput {
            enabled: true,
            address: summary_rx.local_addr().unwrap().to_string(),
        },
        ..UdpOutputs::default()
    };
    let feeds = GroundStationFeeds::new(&outputs).unwrap();
    let site = Geodetic {
        lat_deg: -34.95,
        lon_deg: 138.52,
        alt_m: 10.0,
    };
    let params = DownlinkParams {
        extended_frames: true,
        xdata: true,
        ..DownlinkParams::default()
    };
    let mut enc = Rs41Encoder::new(params.clone(), site, 5).unwrap();
    let mut dec = Rs41Decoder::new();
    for k in 0..50i64 {
        let truth = SondeTruth {
            utc_ns: 1_780_000_000_000_000_000 + k * 1_000_000_000,
            position_enu_m: [3.0 * k as f64, 4.0 * k as f64, 5.0 * k as f64],
            velocity_enu_mps: [3.0, 4.0, 5.0],
            temperature_k: 290.0,
            pressure_pa: 100_000.0,
            in_flight: true,
            descending: false,
            // Long XDATA so the decoder JSON would pass 1024 bytes with it.
            xdata: Some("X".repeat(200)),
        };
        let frame = enc.encode(&truth).unwrap();
        let json = dec.decode(&frame.bytes).unwrap().json.unwrap();
        feeds.send(&json).unwrap();

        let d = receive(&json_rx);
        assert!(d.len() <= MAX_DATAGRAM_LEN, "{} bytes", d.len());
        assert_eq!(d.last(), Some(&b'\n'));
        assert_eq!(d.iter().filter(|&&b| b == b'\n').count(), 1);
        let v: serde_json::Value = serde_json::from_slice(&d).unwrap();
        assert_eq!(v["type"], "RS41");
        assert_eq!(v["id"], frame.telemetry.serial.as_str());
        assert_eq!(v["frame"], k);
        assert_eq!(v["dev"], true);
        assert_eq!(v["ref_datetime"], "GPS");
        assert!(v["sats"].as_u64().unwrap() >= 4);

        let s = receive(&summary_rx);
        assert!(s.len() <= MAX_DATAGRAM_LEN && s.ends_with(b"\n"));
        let p: serde_json::Value = serde_json::from_slice(&s).unwrap();
        assert_eq!(p["type"], "PAYLOAD_SUMMARY");
        assert_eq!(p["callsign"], frame.telemetry.serial.as_str());
        assert_eq!(p["frame"], k);
        assert_eq!(p["dev"], true);
        assert!((p["speed"].as_f64().unwrap() - 5.0 * 3.6).abs() < 0.05);
        assert!(
            (p["heading"].as_f64().unwrap() - 36.869_9).abs() < 0.15,
            "{p}"
        ); // 1 cm/s ECEF steps at 5 m/s
        let time = p["time"].as_str().unwrap();
        assert_eq!(time.len(), 8, "{time}");
        // Truth 1_780_000_000 + k s UTC is 20:26:40 + k.
        let sec = 20 * 3600 + 26 * 60 + 40 + k;
        assert_eq!(
            time,
            format!("{:02}:{:02}:{:02}", sec / 3600, sec / 60 % 60, sec % 60)
        );
        if k > 0 {
            assert_eq!(p["freq"], "402.5000 MHz");
            assert_eq!(p["model"], "RS41");
            assert_eq!(p["subtype"], if k >= 34 { "RS41-SGP" } else { "RS41" });
        }
        for key in [
            "latitude",
            "longitude",
            "altitude",
            "sats",
            "batt",
            "vel_v",
            "vel_h",
            "comment",
        ] {
            assert!(p.get(key).is_some(), "{key}");
        }
    }
}

#[test]
fn an_object_that_cannot_fit_is_refused_not_cut() {
    let site = Geodetic {
        lat_deg: 1.0,
        lon_deg: 1.0,
        alt_m: 0.0,
    };
    let mut enc = Rs41Encoder::new(DownlinkParams::default(), site, 1).unwrap();
    let truth = SondeTruth {
        utc_ns: 1_780_000_000_000_000_000,
        position_enu_m: [0.0; 3],
        velocity_enu_mps: [0.0; 3],
        temperature_k: 290.0,
        pressure_pa: 100_000.0,
        in_flight: false,
        descending: false,
        xdata: None,
    };
    let mut json = Rs41Decoder::new()
        .decode(&enc.encode(&truth).unwrap().bytes)
        .unwrap()
        .json
        .unwrap();
    json.aux = Some("A".repeat(2000));
    let d = udp::decoder_json_datagram(&json).unwrap();
    assert!(d.len() <= MAX_DATAGRAM_LEN);
    assert!(!String::from_utf8_lossy(&d).contains("aux"));
    json.id = "S".repeat(1100);
    assert!(matches!(
        udp::decoder_json_datagram(&json),
        Err(udp::UdpError::TooLarge { .. })
    ));
}
