//! RS41 audio: frames → 2-FSK discriminator audio → WAV → demodulator → the same bytes.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sondetwin::downlink::fsk::{
    EXTENDED_FRAME_LEN, FskParams, ONAIR_HEADER, STANDARD_FRAME_LEN, demodulate, demodulate_at,
    modulate, read_wav, wav_bytes,
};

/// A random on-air frame with the header and a frame-type byte that matches its length
/// (descrambled 0x0F or 0xF0, scrambled with the mask byte 0x78 at offset 0x38).
fn random_frame(rng: &mut ChaCha8Rng, len: usize) -> Vec<u8> {
    let mut f: Vec<u8> = (0..len).map(|_| rng.random::<u8>()).collect();
    f[..8].copy_from_slice(&ONAIR_HEADER);
    f[0x38] = if len == EXTENDED_FRAME_LEN {
        0xF0 ^ 0x78
    } else {
        0x0F ^ 0x78
    };
    f
}

fn frames(seed: u64, n: usize) -> Vec<Vec<u8>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|i| {
            let len = if i % 3 == 2 {
                EXTENDED_FRAME_LEN
            } else {
                STANDARD_FRAME_LEN
            };
            random_frame(&mut rng, len)
        })
        .collect()
}

fn bit_errors(a: &[u8], b: &[u8]) -> u32 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x ^ y).count_ones())
        .sum::<u32>()
        + 8 * a.len().abs_diff(b.len()) as u32
}

#[test]
fn clean_audio_through_wav_decodes_to_the_same_bytes() {
    let sent = frames(1, 6);
    let params = FskParams::default();
    let audio = modulate(&sent, &params, 0).unwrap();
    assert_eq!(audio.len(), 6 * 48_000);
    let wav = wav_bytes(&audio, params.sample_rate_hz).unwrap();
    let (read, rate) = read_wav(wav.as_slice()).unwrap();
    assert_eq!(rate, 48_000);
    let got = demodulate(&read, rate);
    assert_eq!(got.len(), sent.len(), "frames found");
    for (g, s) in got.iter().zip(&sent) {
        assert!(!g.inverted);
        assert_eq!(g.header_bit_errors, 0);
        assert_eq!(bit_errors(&g.bytes, s), 0);
    }
    // Bursts start on the second: header's first bit centre after 320 preamble bits.
    let expected = 320.0 * 10.0 + 5.0;
    assert!(
        (got[1].start_sample - 48_000.0 - expected).abs() < 0.5,
        "{}",
        got[1].start_sample
    );
}

#[test]
fn inverted_audio_decodes_and_says_so() {
    let sent = frames(2, 3);
    let audio: Vec<i16> = modulate(&sent, &FskParams::default(), 0)
        .unwrap()
        .into_iter()
        .map(|s| s.saturating_neg())
        .collect();
    let got = demodulate(&audio, 48_000);
    assert_eq!(got.len(), 3);
    for (g, s) in got.iter().zip(&sent) {
        assert!(g.inverted);
        assert_eq!(bit_errors(&g.bytes, s), 0);
    }
}

#[test]
fn frames_without_preamble_decode() {
    let sent = frames(3, 3);
    let params = FskParams {
        preamble_bits: 0,
        ..FskParams::default()
    };
    let got = demodulate(&modulate(&sent, &params, 0).unwrap(), 48_000);
    assert_eq!(got.len(), sent.len());
    for (g, s) in got.iter().zip(&sent) {
        assert_eq!(bit_errors(&g.bytes, s), 0);
    }
}

#[test]
fn a_transmitter_clock_off_by_200_ppm_is_tracked() {
    let sent = frames(4, 6);
    let params = FskParams {
        baud: 4800.0 * (1.0 + 2e-4),
        ..FskParams::default()
    };
    let audio = modulate(&sent, &params, 0).unwrap();
    // Over a 518-byte frame the clock slips 0.8 bit: without tracking the end would be lost.
    let got = demodulate_at(&audio, 48_000, 4800.0);
    assert_eq!(got.len(), sent.len());
    for (g, s) in got.iter().zip(&sent) {
        assert_eq!(bit_errors(&g.bytes, s), 0);
    }
}

/// Scrambled frames still carry stretches that are mostly one tone; the demodulator's DC
/// estimate must not follow them. Bytes 31-39 of these frames are the on-air bytes of such a
/// stretch met in a 10 min default flight (72 bits at 80 % ones), or their complement (mostly
/// the lower tone), placed at four points of the frame; bits of the majority tone next to the
/// other there were misread at any SNR with the 64-bit DC window of before.
#[test]
fn long_stretches_of_one_tone_decode_exactly() {
    let stretch = [0xBE, 0xBF, 0xFB, 0x6F, 0xBD, 0xBE, 0x5F, 0xFC, 0xF9];
    let mut sent = frames(11, 4);
    for (k, f) in sent.iter_mut().enumerate() {
        for at in [31, 100, 180, 260] {
            for (i, &b) in stretch.iter().enumerate() {
                f[at + i] = if k % 2 == 0 { b } else { !b };
            }
        }
    }
    let params = FskParams {
        noise_rms: 0.05,
        ..FskParams::default()
    };
    let got = demodulate(&modulate(&sent, &params, 5).unwrap(), 48_000);
    assert_eq!(got.len(), sent.len());
    for (k, (g, s)) in got.iter().zip(&sent).enumerate() {
        assert_eq!(bit_errors(&g.bytes, s), 0, "frame {k}");
    }
}

#[test]
fn moderate_noise_decodes_exactly() {
    // Tone level 0.5 of full scale, noise rms 0.15: per-sample SNR 10.5 dB, Eb/N0 = 5·(A/σ)²
    // = 55.6 (17.4 dB). The Gaussian filter (BT 0.5) leaves an isolated bit 0.58 of the full
    // integrated level, so the worst-case decision SNR is 0.58·√(2Eb/N0) = 6.1: ~5e-10 per bit.
    let sent = frames(5, 9);
    let params = FskParams {
        noise_rms: 0.15,
        ..FskParams::default()
    };
    let audio = modulate(&sent, &params, 77).unwrap();
    let wav = wav_bytes(&audio, 48_000).unwrap();
    let (read, rate) = read_wav(wav.as_slice()).unwrap();
    let got = demodulate(&read, rate);
    assert_eq!(got.len(), sent.len(), "frames found at 10.5 dB");
    for (g, s) in got.iter().zip(&sent) {
        assert_eq!(bit_errors(&g.bytes, s), 0);
    }
}

#[test]
fn noise_sweep_reports_bit_error_rates() {
    // Prints the figures; checks that frames are found and exact at low noise, and that fewer
    // frames are found as the noise grows.
    let sent = frames(6, 12);
    let mut previous_found = sent.len();
    for noise in [0.1, 0.15, 0.25, 0.35, 0.5, 0.7] {
        let params = FskParams {
            noise_rms: noise,
            ..FskParams::default()
        };
        let got = demodulate(&modulate(&sent, &params, 9).unwrap(), 48_000);
        // Match found frames to sent ones by start time (one per second).
        let (mut errors, mut bits, mut found) = (0, 0, 0);
        for g in &got {
            if let Some(s) = sent.get((g.start_sample / 48_000.0).floor() as usize) {
                found += 1;
                bits += 8 * s.len();
                errors += bit_errors(&g.bytes, s);
            }
        }
        let snr_db = 20.0 * (0.5f64 / noise).log10();
        let ebn0_db = 10.0 * (5.0 * (0.5f64 / noise).powi(2)).log10();
        println!(
            "noise rms {noise}: SNR {snr_db:.1} dB, Eb/N0 {ebn0_db:.1} dB: {found}/{} frames found, {errors} bit errors in their {bits} bits (BER {:.1e})",
            sent.len(),
            errors as f64 / bits.max(1) as f64
        );
        if noise <= 0.35 {
            assert_eq!(found, sent.len(), "lost frames at noise {noise}");
        }
        if noise <= 0.15 {
            assert_eq!(errors, 0);
        }
        assert!(
            found <= previous_found + 1,
            "more frames found with more noise"
        );
        previous_found = found;
    }
}

#[test]
fn wav_round_trip_through_hound() {
    let audio: Vec<i16> = (0..1000)
        .map(|i| ((i * 37) % 65_536 - 32_768) as i16)
        .collect();
    let bytes = wav_bytes(&audio, 44_100).unwrap();
    assert_eq!(&bytes[..4], b"RIFF");
    assert_eq!(bytes.len(), 44 + 2 * audio.len());
    let (back, rate) = read_wav(bytes.as_slice()).unwrap();
    assert_eq!(rate, 44_100);
    assert_eq!(back, audio);

    // A float stereo file: the first channel is taken, ±1 maps to full scale.
    let spec = hound::WavSpec {
        channels: 2,
        sample_rate: 48_000,
        bits_per_sample: 32,
        sample_format: hound::SampleFormat::Float,
    };
    let mut cursor = std::io::Cursor::new(Vec::new());
    {
        let mut w = hound::WavWriter::new(&mut cursor, spec).unwrap();
        for v in [0.5f32, -1.0, -0.25, 1.0] {
            w.write_sample(v).unwrap();
        }
        w.finalize().unwrap();
    }
    let (back, _) = read_wav(cursor.into_inner().as_slice()).unwrap();
    assert_eq!(back, vec![16_384, -8_192]);
}

/// The RS41 scrambling mask (`rs41-downlink.md`), repeated every 64 bytes.
const MASK: [u8; 64] = [
    0x96, 0x83, 0x3E, 0x51, 0xB1, 0x49, 0x08, 0x98, 0x32, 0x05, 0x59, 0x0E, 0xF9, 0x44, 0xC6, 0x26,
    0x21, 0x60, 0xC2, 0xEA, 0x79, 0x5D, 0x6D, 0xA1, 0x54, 0x69, 0x47, 0x0C, 0xDC, 0xE8, 0x5C, 0xF1,
    0xF7, 0x76, 0x82, 0x7F, 0x07, 0x99, 0xA2, 0x2C, 0x93, 0x7C, 0x30, 0x63, 0xF5, 0x10, 0x2E, 0x61,
    0xD0, 0xBC, 0xB4, 0xB6, 0x06, 0xAA, 0xF4, 0x23, 0x78, 0x6E, 0x3B, 0xAE, 0xBF, 0x7B, 0x4C, 0xC1,
];

fn xor_mask(frame: &[u8]) -> Vec<u8> {
    frame
        .iter()
        .enumerate()
        .map(|(i, b)| b ^ MASK[i % 64])
        .collect()
}

#[test]
fn real_rs41_frames_survive_the_audio_path() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../shared/reference/testvectors/rs41-real-2015-L1830070.rawhex"
    );
    let Ok(text) = std::fs::read_to_string(path) else {
        println!("skipped: {path} not found (the shared test vectors are not beside the repo)");
        return;
    };
    let real: Vec<Vec<u8>> = text
        .lines()
        .filter(|l| !l.trim().is_empty())
        .take(10)
        .map(|l| {
            let l = l.trim();
            (0..l.len() / 2)
                .map(|i| u8::from_str_radix(&l[2 * i..2 * i + 2], 16).unwrap())
                .collect()
        })
        .collect();
    assert_eq!(real.len(), 10);
    let onair: Vec<Vec<u8>> = real.iter().map(|f| xor_mask(f)).collect();
    // The mask turns the descrambled header into the on-air one the demodulator looks for.
    assert_eq!(&onair[0][..8], &ONAIR_HEADER);
    let params = FskParams {
        noise_rms: 0.15,
        ..FskParams::default()
    };
    let got = demodulate(&modulate(&onair, &params, 3).unwrap(), 48_000);
    assert_eq!(got.len(), real.len());
    for (g, r) in got.iter().zip(&real) {
        assert_eq!(g.bytes.len(), STANDARD_FRAME_LEN);
        assert_eq!(&xor_mask(&g.bytes), r);
    }
}
