//! Round trip of a synthetic flight through the encoder, the on-air bytes and the decoder,
//! and Reed–Solomon repair of corrupted frames.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sondetwin::downlink::decoder::{DecodeError, Rs41Decoder};
use sondetwin::downlink::encoder::{EncodedFrame, Rs41Encoder, SondeTruth};
use sondetwin::downlink::formats::{self, InputFormat};
use sondetwin::downlink::gps::{self, Geodetic, GpsTime};
use sondetwin::downlink::params::DownlinkParams;
use sondetwin::downlink::ptu::profile_humidity_pct;
use sondetwin::downlink::reed_solomon::RsError;

const SITE: Geodetic = Geodetic {
    lat_deg: 48.0,
    lon_deg: 11.0,
    alt_m: 520.0,
};
/// 2026-06-01T11:00:00Z.
const START_UTC_NS: i64 = 1_780_311_600_000_000_000;
const VELOCITY_ENU_MPS: [f64; 3] = [8.3, -3.1, 5.0];

/// A simple layered atmosphere: (K, Pa) at height `z` m above sea level.
fn air(z: f64) -> (f64, f64) {
    let g_over_r = 9.806_65 / 287.053;
    if z < 11_000.0 {
        let t = 288.15 - 0.0065 * z;
        (t, 101_325.0 * (t / 288.15).powf(g_over_r / 0.0065))
    } else if z < 20_000.0 {
        (
            216.65,
            22_632.0 * (-(z - 11_000.0) * g_over_r / 216.65).exp(),
        )
    } else {
        let t = 216.65 + 0.001 * (z - 20_000.0);
        (t, 5474.9 * (t / 216.65).powf(-g_over_r / 0.001))
    }
}

/// A straight-line ascent with drift, one truth per second.
fn truth(k: i64) -> SondeTruth {
    let s = k as f64;
    let pos = VELOCITY_ENU_MPS.map(|v| v * s);
    let (t, p) = air(SITE.alt_m + pos[2]);
    SondeTruth {
        utc_ns: START_UTC_NS + k * 1_000_000_000 + 250_000, // a little off the second
        position_enu_m: pos,
        velocity_enu_mps: VELOCITY_ENU_MPS,
        temperature_k: t,
        pressure_pa: p,
        in_flight: k > 0,
        descending: false,
        xdata: None,
    }
}

fn flight(seconds: i64) -> (DownlinkParams, Vec<(SondeTruth, EncodedFrame)>) {
    let params = DownlinkParams::default();
    let mut enc = Rs41Encoder::new(params.clone(), SITE, 42).unwrap();
    let frames = (0..seconds)
        .map(|k| {
            let t = truth(k);
            let f = enc.encode(&t).unwrap();
            (t, f)
        })
        .collect();
    (params, frames)
}

#[test]
fn synthetic_ascent_decodes_to_the_simulated_state() {
    // 6400 s at 5 m/s reaches 32.5 km.
    let (params, frames) = flight(6400);
    let mut decoder = Rs41Decoder::new();
    let (mut max_pos_deg, mut max_alt, mut max_vel) = (0f64, 0f64, 0f64);
    let (mut max_t, mut max_rh, mut max_p) = (0f64, 0f64, 0f64);
    for (k, (truth, frame)) in frames.iter().enumerate() {
        let d = decoder.decode_on_air(&frame.on_air()).unwrap();
        assert_eq!(d.rs_corrected, [0, 0]);
        let json = d.json.as_ref().expect("every frame prints");
        assert_eq!(json.id, frame.telemetry.serial);
        assert!(sondetwin::downlink::params::serial_is_standard(&json.id));
        assert_eq!(json.frame as usize, k);

        // Time: exact to the millisecond, GPS = UTC + 18 s.
        let utc_ms = (truth.utc_ns + 500_000).div_euclid(1_000_000);
        assert_eq!(json.datetime, gps::iso_from_unix_ms(utc_ms + 18_000));
        assert_eq!(d.gps_info.unwrap().time, GpsTime::from_utc_ns(truth.utc_ns));

        // Position: the ECEF centimetre grid moves a point by at most 0.87 cm; the JSON
        // rounds degrees to 1e-5.
        let want = gps::local_to_geodetic(SITE, truth.position_enu_m);
        let (got, v) = d.gps_pos.unwrap().geodetic();
        max_pos_deg = max_pos_deg
            .max((got.lat_deg - want.lat_deg).abs())
            .max((got.lon_deg - want.lon_deg).abs());
        max_alt = max_alt.max((got.alt_m - want.alt_m).abs());
        assert!(
            (json.lat - want.lat_deg).abs() <= 0.5e-5 + 2e-7,
            "frame {k} lat"
        );
        assert!(
            (json.lon - want.lon_deg).abs() <= 0.5e-5 + 2e-7,
            "frame {k} lon"
        );
        assert!((json.alt - want.alt_m).abs() <= 0.009, "frame {k} alt");

        // Velocity within 1 cm/s in every component.
        for (got_c, want_c) in v.iter().zip(truth.velocity_enu_mps) {
            max_vel = max_vel.max((got_c - want_c).abs());
        }
        let (vh, heading, _) = gps::speed_heading(truth.velocity_enu_mps);
        assert!((json.vel_h - vh).abs() <= 0.01, "frame {k} vel_h");
        assert!(
            (json.vel_v - truth.velocity_enu_mps[2]).abs() <= 0.01,
            "frame {k} vel_v"
        );
        assert!((json.heading - heading).abs() <= 0.1, "frame {k} heading");

        // PTU appears when its fragments have arrived (cycle starts at fragment 0).
        assert_eq!(json.temp.is_some(), k >= 6, "frame {k} temp");
        assert_eq!(json.pressure.is_some(), k >= 42, "frame {k} pressure");
        assert_eq!(json.humidity.is_some(), k >= 46, "frame {k} humidity");
        if k >= 46 {
            let t_c = truth.temperature_k - 273.15;
            let rh = profile_humidity_pct(&params.ptu.humidity_profile, truth.position_enu_m[2]);
            let p_hpa = truth.pressure_pa / 100.0;
            max_t = max_t.max((json.temp.unwrap() - t_c).abs());
            max_rh = max_rh.max((json.humidity.unwrap() - rh).abs());
            max_p = max_p.max((json.pressure.unwrap() - p_hpa).abs());
            assert_eq!(json.subtype, "RS41-SGP");
            assert_eq!(json.tx_frequency, Some(402_500));
        }

        // The encoder's telemetry is what the frame says.
        let tm = &frame.telemetry;
        assert_eq!(tm.lat_deg, got.lat_deg);
        assert_eq!(tm.vel_up_mps, v[2]);
        if let Some(t) = d.ptu.temperature_c {
            assert_eq!(tm.temperature_c, t);
        }
    }
    let cal = decoder.calibration(&frames[0].1.telemetry.serial).unwrap();
    assert!(
        cal.complete_and_valid(),
        "the array arrived whole with a valid CRC"
    );
    println!(
        "{} frames: max |Δlat|,|Δlon| {max_pos_deg:.2e}°, |Δalt| {max_alt:.4} m, |Δv| {max_vel:.4} m/s; \
         after calibration: |ΔT| {max_t:.3} °C, |ΔRH| {max_rh:.3} %, |Δp| {max_p:.3} hPa",
        frames.len()
    );
    assert!(max_vel <= 0.01);
    assert!(max_t <= 0.1 && max_rh <= 1.0 && max_p <= 0.1);
}

#[test]
fn text_and_bit_forms_decode_to_the_same_json() {
    let (_, frames) = flight(60);
    let raw: String = frames
        .iter()
        .map(|(_, f)| formats::rawhex_line(&f.bytes) + "\n")
        .collect();
    let xor: String = frames
        .iter()
        .map(|(_, f)| formats::xorhex_line(&f.bytes) + "\n")
        .collect();
    let bits: Vec<u8> = frames
        .iter()
        .flat_map(|(_, f)| formats::frame_bits(&f.bytes, formats::PREAMBLE_BITS))
        .collect();
    let a = formats::decode_to_json(raw.as_bytes(), InputFormat::Rawhex).unwrap();
    let b = formats::decode_to_json(xor.as_bytes(), InputFormat::Xorhex).unwrap();
    let c = formats::decode_to_json(&bits, InputFormat::Bits).unwrap();
    assert_eq!(a.len(), 60);
    assert_eq!(a, b);
    assert_eq!(a, c);
}

/// Flips `n` distinct bytes of codeword `c` (frame offsets 8.. that belong to it).
fn corrupt(frame: &mut [u8], c: usize, n: usize, rng: &mut ChaCha8Rng) {
    let mut positions: Vec<usize> = (56 + c..frame.len())
        .step_by(2)
        .chain((0..24).map(|j| 8 + 24 * c + j))
        .collect();
    for k in 0..n {
        let pick = rng.random_range(k..positions.len());
        positions.swap(k, pick);
        frame[positions[k]] ^= rng.random_range(1..=255u8);
    }
}

#[test]
fn up_to_twelve_bad_bytes_per_codeword_decode_and_more_are_rejected() {
    let (_, frames) = flight(60);
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut clean_dec = Rs41Decoder::new();
    let mut bad_dec = Rs41Decoder::new();
    let mut rejected = 0;
    for (k, (_, f)) in frames.iter().enumerate() {
        let clean = clean_dec.decode(&f.bytes).unwrap();
        let (n0, n1) = (k % 13, 12 - k % 13);
        let mut bad = f.bytes.clone();
        corrupt(&mut bad, 0, n0, &mut rng);
        corrupt(&mut bad, 1, n1, &mut rng);
        let got = bad_dec.decode(&bad).unwrap();
        assert_eq!(got.rs_corrected, [n0, n1], "frame {k}");
        assert_eq!(got.bytes, f.bytes);
        assert_eq!(got.json, clean.json);

        let mut worse = f.bytes.clone();
        corrupt(&mut worse, k % 2, 13 + k % 20, &mut rng);
        match Rs41Decoder::new().decode(&worse) {
            Err(DecodeError::ReedSolomon(
                RsError::TooManyErrors { .. } | RsError::CorrectionOutsideFrame { .. },
            )) => rejected += 1,
            other => panic!("frame {k}: 13+ errors not rejected: {other:?}"),
        }
    }
    println!(
        "corrected 0..=12 bytes per codeword in 60 frames; rejected {rejected} of 60 with 13..32"
    );
    let e = Rs41Decoder::new().decode(&[0u8; 100]).unwrap_err();
    assert_eq!(e.to_string(), "frame of 100 bytes: expected 320 or 518");
}
