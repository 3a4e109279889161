//! Bit-exactness against real RS41 frames: parity and CRC regeneration, and decoding to what
//! the reference decoder printed for them.

use std::path::PathBuf;

use sondetwin::downlink::decoder::{DecoderJson, Rs41Decoder};
use sondetwin::downlink::{layout, reed_solomon};

fn vectors_dir() -> Option<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/reference/testvectors");
    if dir.is_dir() {
        Some(dir)
    } else {
        println!("SKIPPED: test vectors not found at {}", dir.display());
        None
    }
}

fn hex(s: &str) -> Vec<u8> {
    (0..s.len() / 2)
        .map(|i| u8::from_str_radix(&s[2 * i..2 * i + 2], 16).unwrap())
        .collect()
}

fn frames(name: &str) -> Option<Vec<Vec<u8>>> {
    let dir = vectors_dir()?;
    let text = std::fs::read_to_string(dir.join(name)).unwrap();
    Some(text.split_whitespace().map(hex).collect())
}

fn decoded(name: &str) -> Option<Vec<serde_json::Value>> {
    let dir = vectors_dir()?;
    let text = std::fs::read_to_string(dir.join(name)).unwrap();
    Some(
        text.lines()
            .filter(|l| !l.trim().is_empty())
            .map(|l| serde_json::from_str(l).unwrap())
            .collect(),
    )
}

const SETS: [&str; 2] = ["rs41-real-2015-L1830070", "rs41-real-sg"];

#[test]
fn parity_and_crcs_regenerate_every_real_frame_exactly() {
    let mut n = 0;
    for set in SETS {
        let Some(frames) = frames(&format!("{set}.rawhex")) else {
            return;
        };
        for (k, real) in frames.iter().enumerate() {
            let mut rebuilt = real.clone();
            rebuilt[8..56].fill(0);
            layout::rewrite_block_crcs(&mut rebuilt);
            reed_solomon::write_parity(&mut rebuilt).unwrap();
            assert_eq!(&rebuilt, real, "{set} frame {k}");
            // And the CRCs really are recomputed: zero them and regenerate.
            let mut no_crc = real.clone();
            for b in layout::blocks(real) {
                let end = b.at + 2 + b.data.len();
                no_crc[end] = 0;
                no_crc[end + 1] = 0;
            }
            assert_ne!(&no_crc, real);
            layout::rewrite_block_crcs(&mut no_crc);
            assert_eq!(&no_crc, real, "{set} frame {k} CRCs");
            n += 1;
        }
    }
    println!("regenerated parity and CRCs of {n} real frames");
    assert_eq!(n, 61);
}

/// The decimals the reference decoder prints for each numeric field.
fn decimals(key: &str) -> Option<i32> {
    Some(match key {
        "lat" | "lon" | "alt" | "vel_h" | "heading" | "vel_v" => 5,
        "batt" | "pressure" => 2,
        "temp" | "humidity" => 1,
        _ => return None,
    })
}

#[test]
fn real_frames_decode_to_the_reference_decoder_output() {
    let mut compared = 0;
    let mut exact = 0;
    let mut off_by_last_digit = Vec::new();
    for set in SETS {
        let (Some(frames), Some(expected)) = (
            frames(&format!("{set}.rawhex")),
            decoded(&format!("{set}.decoded.jsonl")),
        ) else {
            return;
        };
        assert_eq!(frames.len(), expected.len());
        let mut decoder = Rs41Decoder::new();
        for want in &expected {
            // The JSON struct knows every field the reference decoder prints.
            serde_json::from_value::<DecoderJson>(want.clone()).unwrap();
        }
        for (frame, want) in frames.iter().zip(&expected) {
            let got = decoder.decode(frame).unwrap();
            assert_eq!(got.rs_corrected, [0, 0]);
            assert!(got.crc_failed.is_empty());
            let got = serde_json::to_value(got.json.expect("json")).unwrap();
            let (got, want) = (got.as_object().unwrap(), want.as_object().unwrap());
            // The reference decoder built for a station stamps `version` and, tuned to a
            // frequency, `freq`; this one always stamps `version` and `dev`.
            assert_eq!(
                got["version"],
                sondetwin::downlink::decoder::DECODER_VERSION
            );
            assert_eq!(got["dev"], true);
            assert_eq!(
                got.get("freq"),
                got.get("tx_frequency"),
                "freq is the sonde's own"
            );
            let mut got_keys: Vec<_> = got
                .keys()
                .filter(|k| !["version", "dev", "freq"].contains(&k.as_str()))
                .collect();
            let mut want_keys: Vec<_> = want.keys().collect();
            got_keys.sort();
            want_keys.sort();
            assert_eq!(got_keys, want_keys, "frame {}", want["frame"]);
            for (key, w) in want {
                let g = &got[key];
                compared += 1;
                match decimals(key) {
                    Some(d) => {
                        let (g, w) = (g.as_f64().unwrap(), w.as_f64().unwrap());
                        let ulp = 10f64.powi(-d);
                        if (g - w).abs() < 1e-9 {
                            exact += 1;
                        } else {
                            off_by_last_digit.push(format!("{} {key}: {g} vs {w}", want["frame"]));
                        }
                        // Same printed value: both are rounded to `d` decimals.
                        assert!(
                            (g - w).abs() < ulp * 0.5,
                            "frame {} {key}: got {g}, reference {w}",
                            want["frame"]
                        );
                    }
                    None => {
                        assert_eq!(g, w, "frame {} {key}", want["frame"]);
                        exact += 1;
                    }
                }
            }
        }
    }
    println!(
        "compared {compared} field values: {exact} exact, {} one unit off in the last printed digit: {:?}",
        off_by_last_digit.len(),
        off_by_last_digit
    );
}

#[test]
fn real_frames_with_twelve_bad_bytes_per_codeword_still_decode_exactly() {
    let Some(frames) = frames("rs41-real-2015-L1830070.rawhex") else {
        return;
    };
    let mut clean = Rs41Decoder::new();
    let mut noisy = Rs41Decoder::new();
    for (k, real) in frames.iter().enumerate() {
        let mut bad = real.clone();
        // Twelve bytes of each codeword, spread over blocks and parity, changed by k-dependent
        // amounts (codeword c owns offsets 56 + 2i + c and parity 8 + 24c ..).
        for j in 0..12 {
            for c in 0..2 {
                let at = if j == 0 {
                    8 + 24 * c + k % 24
                } else {
                    56 + c + 2 * (11 * j + k % 7)
                };
                bad[at] ^= (1 + j + 3 * c + k) as u8 | 1;
            }
        }
        let want = clean.decode(real).unwrap();
        let got = noisy.decode(&bad).unwrap();
        assert_eq!(got.rs_corrected, [12, 12], "frame {k}");
        assert_eq!(&got.bytes, real);
        assert_eq!(got.json, want.json);
    }
}
