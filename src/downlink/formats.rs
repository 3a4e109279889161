//! Text and bit-stream forms of RS41 frames for `sondetwin frames` and `sondetwin decode`:
//! `rawhex` (descrambled frame per line), `xorhex` (on-air bytes per line), `bits` (one on-air
//! bit per byte, least significant bit of each byte first), the `wav` hook, and raw IQ read as
//! a stream ([`decode_iq_stream`]).

use std::str::FromStr;

use thiserror::Error;

use super::decoder::{DecodeError, DecodedFrame, Rs41Decoder};
use super::layout::{self, FrameKind};
use super::scramble;

/// Alternating bits sent before each frame's header in the `bits` form.
pub const PREAMBLE_BITS: usize = 320;
/// Bits per frame slot on air: one frame per second at 4800 bit/s.
pub const BITS_PER_SECOND: usize = 4800;
/// Header bits that may be wrong when syncing on the bit stream.
pub const MAX_SYNC_BIT_ERRORS: u32 = 4;

/// Input forms `sondetwin decode` reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InputFormat {
    /// One descrambled frame per line, hex.
    Rawhex,
    /// One on-air (scrambled) frame per line, hex.
    Xorhex,
    /// On-air bits, one per byte (values 0/1 or ASCII '0'/'1'; other bytes ignored).
    Bits,
    /// 48 kHz FM-discriminator audio of the 2-FSK signal.
    Wav,
}

impl FromStr for InputFormat {
    type Err = InputError;
    fn from_str(s: &str) -> Result<Self, InputError> {
        Ok(match s {
            "rawhex" => InputFormat::Rawhex,
            "xorhex" => InputFormat::Xorhex,
            "bits" => InputFormat::Bits,
            "wav" => InputFormat::Wav,
            other => return Err(InputError::UnknownFormat(other.to_string())),
        })
    }
}

/// Why an input could not be read at all (single bad frames are reported per frame instead).
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum InputError {
    /// Not one of rawhex, xorhex, bits, wav.
    #[error("unknown format {0:?}: expected rawhex, xorhex, bits or wav")]
    UnknownFormat(String),
    /// A line is not hex.
    #[error("line {line}: {reason}")]
    Hex { line: usize, reason: String },
    /// The WAV demodulator is not linked into this build.
    /// The demodulator failed.
    #[error("wav: {0}")]
    Wav(String),
    /// Raw IQ could not be read, or its parameters are out of range.
    #[error("iq: {0}")]
    Iq(String),
}

/// Lower-case hex of bytes.
pub fn to_hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// Bytes of a hex string (whitespace not allowed inside).
pub fn from_hex(s: &str) -> Result<Vec<u8>, String> {
    if s.len() % 2 != 0 {
        return Err(format!("odd number of hex digits ({})", s.len()));
    }
    // By bytes, not by `str` slices: a multi-byte character would put a slice boundary
    // inside it (and panic); every non-hex byte is an error naming its offset.
    s.as_bytes()
        .chunks(2)
        .enumerate()
        .map(|(i, pair)| {
            let digit = |b: u8| (b as char).to_digit(16);
            match (digit(pair[0]), digit(pair[1])) {
                (Some(hi), Some(lo)) => Ok((hi * 16 + lo) as u8),
                _ => Err(format!("not hex at character {}", 2 * i)),
            }
        })
        .collect()
}

/// One `rawhex` line (no newline) of a descrambled frame.
pub fn rawhex_line(frame: &[u8]) -> String {
    to_hex(frame)
}

/// One `xorhex` line (no newline) of a descrambled frame: its on-air bytes.
pub fn xorhex_line(frame: &[u8]) -> String {
    to_hex(&scramble::scrambled(frame))
}

/// The on-air bits (values 0/1) of a descrambled frame, least significant bit of each byte
/// first, after `preamble_bits` alternating bits.
pub fn frame_bits(frame: &[u8], preamble_bits: usize) -> Vec<u8> {
    let mut bits = Vec::with_capacity(preamble_bits + 8 * frame.len());
    bits.extend((0..preamble_bits).map(|k| (k % 2) as u8));
    for b in scramble::scrambled(frame) {
        bits.extend((0..8).map(|k| (b >> k) & 1));
    }
    bits
}

/// How the `bits` form writes each bit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BitEncoding {
    /// One byte per bit, 0x00 or 0x01 (the default).
    #[default]
    Bytes,
    /// One ASCII character per bit, `0` or `1`.
    Ascii,
}

/// One second of air time of a frame in the `bits` form: [`PREAMBLE_BITS`] alternating bits,
/// the frame's on-air bits (LSB of each byte first), then alternating bits (the idle carrier
/// as a discriminator slices it) up to [`BITS_PER_SECOND`], so consecutive headers are 4800
/// bits apart as on air.
pub fn frame_second_bits(frame: &[u8], encoding: BitEncoding) -> Vec<u8> {
    let mut bits = frame_bits(frame, PREAMBLE_BITS);
    let used = bits.len();
    bits.extend((used..BITS_PER_SECOND.max(used)).map(|k| (k % 2) as u8));
    if encoding == BitEncoding::Ascii {
        bits.iter_mut().for_each(|b| *b += b'0');
    }
    bits
}

/// Lowest WAV sample rate the demodulator takes: two samples per 4800-baud symbol.
pub const MIN_WAV_RATE_HZ: u32 = 9600;

/// WAV bytes (FM-discriminator audio) → the on-air frames the FSK demodulator finds in it. A
/// file cut short is decoded up to the cut, with a warning that says so; a sample rate below
/// [`MIN_WAV_RATE_HZ`] is an error that names it.
pub fn wav_to_on_air_frames(wav: &[u8]) -> Result<Vec<Vec<u8>>, InputError> {
    let (samples, rate, cut) = super::fsk::read_wav_partial(std::io::Cursor::new(wav))
        .map_err(|e| InputError::Wav(e.to_string()))?;
    if rate < MIN_WAV_RATE_HZ {
        return Err(InputError::Wav(format!(
            "sample rate {rate} Hz is too low: the 4800-baud demodulator needs at least {MIN_WAV_RATE_HZ} Hz (48000 Hz as `frames --format wav` writes)"
        )));
    }
    if let Some(e) = cut {
        tracing::warn!(
            "wav: the file is cut short or damaged after {:.2} s of audio ({e}); decoding what is there",
            samples.len() as f64 / f64::from(rate)
        );
    }
    Ok(super::fsk::demodulate(&samples, rate)
        .into_iter()
        .map(|f| f.bytes)
        .collect())
}

/// Normalises a bit stream: bytes 0/1 are bits; otherwise ASCII '0'/'1' are, and every other
/// byte (whitespace, newlines) is skipped.
fn normalise_bits(input: &[u8]) -> Vec<u8> {
    if input.iter().all(|&b| b <= 1) {
        input.to_vec()
    } else {
        input
            .iter()
            .filter_map(|&b| match b {
                b'0' => Some(0),
                b'1' => Some(1),
                _ => None,
            })
            .collect()
    }
}

fn byte_at(bits: &[u8], bit: usize) -> u8 {
    (0..8).fold(0u8, |acc, k| acc | (bits[bit + k] << k))
}

/// Finds frames in an on-air bit stream by their header and returns their on-air bytes. The
/// frame length comes from the frame-type byte (nearest of the two types, so one damaged bit
/// does not lose the frame).
pub fn on_air_frames_from_bits(input: &[u8]) -> Vec<Vec<u8>> {
    let bits = normalise_bits(input);
    let header = u64::from_le_bytes(
        scramble::scrambled(&layout::HEADER)
            .try_into()
            .expect("8-byte header"),
    );
    let mut frames = Vec::new();
    let mut reg = 0u64;
    let mut i = 0;
    let mut filled = 0;
    while i < bits.len() {
        reg = (reg >> 1) | (u64::from(bits[i]) << 63);
        filled += 1;
        i += 1;
        if filled < 64 || (reg ^ header).count_ones() > MAX_SYNC_BIT_ERRORS {
            continue;
        }
        let start = i - 64;
        let type_at = start + 8 * layout::FRAME_TYPE_AT;
        if type_at + 8 > bits.len() {
            break;
        }
        let type_byte = byte_at(&bits, type_at) ^ scramble::MASK[layout::FRAME_TYPE_AT];
        let kind = FrameKind::nearest(type_byte);
        let len = kind.frame_len();
        if start + 8 * len > bits.len() {
            break;
        }
        frames.push((0..len).map(|k| byte_at(&bits, start + 8 * k)).collect());
        i = start + 8 * len;
        filled = 0;
        reg = 0;
    }
    frames
}

/// One frame's outcome in an input.
#[derive(Debug, Clone, PartialEq)]
pub struct DecodeOutcome {
    /// Index of the frame in the input (line or sync position order).
    pub index: usize,
    /// The decoded frame, or why it was rejected.
    pub result: Result<DecodedFrame, DecodeError>,
}

/// Decodes every frame of an input in the given form, in order, with one stateful decoder.
pub fn decode_input(
    input: &[u8],
    format: InputFormat,
    decoder: &mut Rs41Decoder,
) -> Result<Vec<DecodeOutcome>, InputError> {
    let lines = |scrambled: bool| -> Result<Vec<Vec<u8>>, InputError> {
        String::from_utf8_lossy(input)
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty())
            .map(|(n, l)| {
                let mut bytes = from_hex(l.trim()).map_err(|reason| InputError::Hex {
                    line: n + 1,
                    reason,
                })?;
                if scrambled {
                    scramble::xor_mask(&mut bytes);
                }
                Ok(bytes)
            })
            .collect()
    };
    let frames = match format {
        InputFormat::Rawhex => lines(false)?,
        InputFormat::Xorhex => lines(true)?,
        InputFormat::Bits => descrambled(on_air_frames_from_bits(input)),
        InputFormat::Wav => descrambled(wav_to_on_air_frames(input)?),
    };
    Ok(frames
        .iter()
        .enumerate()
        .map(|(index, f)| DecodeOutcome {
            index,
            result: decoder.decode(f),
        })
        .collect())
}

/// Bytes of raw IQ read at a time by [`decode_iq_stream`].
const IQ_READ_BYTES: usize = 1 << 20;

/// Raw interleaved IQ from `reader`, read and demodulated a chunk at a time (memory stays
/// bounded whatever the length: 10 min at 2.4 MHz is 2.9 GB as u8); every frame found is
/// descrambled, decoded with `decoder` at once and handed to `each`. Returns the frames found.
/// A partial sample at the end is ignored with a warning.
pub fn decode_iq_stream<R: std::io::Read>(
    mut reader: R,
    sample_type: super::iq::IqSampleType,
    params: &super::iq::IqParams,
    decoder: &mut Rs41Decoder,
    mut each: impl FnMut(DecodeOutcome) -> std::io::Result<()>,
) -> Result<usize, InputError> {
    let mut demod =
        super::iq::IqDemodulator::new(*params).map_err(|e| InputError::Iq(e.to_string()))?;
    let mut buf = vec![0u8; IQ_READ_BYTES];
    let (mut filled, mut read_total, mut index) = (0usize, 0u64, 0usize);
    let mut samples = Vec::new();
    let mut hand_out = |frames: Vec<super::fsk::DemodFrame>, index: &mut usize| {
        for f in frames {
            let mut bytes = f.bytes;
            scramble::xor_mask(&mut bytes);
            let outcome = DecodeOutcome {
                index: *index,
                result: decoder.decode(&bytes),
            };
            *index += 1;
            each(outcome).map_err(|e| InputError::Iq(format!("writing a frame: {e}")))?;
        }
        Ok::<(), InputError>(())
    };
    loop {
        let n = match reader.read(&mut buf[filled..]) {
            Ok(0) => break,
            Ok(n) => n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => {
                return Err(InputError::Iq(format!(
                    "reading after {read_total} bytes: {e}"
                )));
            }
        };
        read_total += n as u64;
        filled += n;
        samples.clear();
        let used = sample_type.decode(&buf[..filled], &mut samples);
        buf.copy_within(used..filled, 0);
        filled -= used;
        hand_out(demod.push(&samples), &mut index)?;
    }
    if filled > 0 {
        tracing::warn!(
            "iq: the input ends inside a sample ({filled} of {} bytes); that part is ignored",
            sample_type.bytes_per_sample()
        );
    }
    hand_out(demod.finish(), &mut index)?;
    Ok(index)
}

fn descrambled(mut frames: Vec<Vec<u8>>) -> Vec<Vec<u8>> {
    for f in &mut frames {
        scramble::xor_mask(f);
    }
    frames
}

/// The decoder JSON objects of an input, one per frame a decoder would print, as
/// `sondetwin decode` writes them to stdout.
pub fn decode_to_json(
    input: &[u8],
    format: InputFormat,
) -> Result<Vec<serde_json::Value>, InputError> {
    let mut decoder = Rs41Decoder::new();
    Ok(decode_input(input, format, &mut decoder)?
        .into_iter()
        .filter_map(|o| o.result.ok()?.json)
        .map(|j| serde_json::to_value(j).expect("decoder JSON serialises"))
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(kind: FrameKind) -> Vec<u8> {
        let mut f = vec![0u8; kind.frame_len()];
        f[..8].copy_from_slice(&layout::HEADER);
        f[layout::FRAME_TYPE_AT] = kind.type_byte();
        for (k, b) in f.iter_mut().enumerate().skip(0x39) {
            *b = (k * 13) as u8;
        }
        f
    }

    #[test]
    fn bit_stream_sync_finds_both_frame_kinds() {
        let a = frame(FrameKind::Standard);
        let b = frame(FrameKind::Extended);
        let mut bits = vec![0u8, 1, 1, 0, 1];
        bits.extend(frame_bits(&a, PREAMBLE_BITS));
        bits.extend(frame_bits(&b, PREAMBLE_BITS));
        bits[PREAMBLE_BITS + 5 + 10] ^= 1; // one wrong header bit
        let found = descrambled(on_air_frames_from_bits(&bits));
        assert_eq!(found.len(), 2);
        assert_eq!(found[1], b);
        assert_eq!(found[0][16..], a[16..]);
    }

    #[test]
    fn ascii_bits_are_accepted() {
        let a = frame(FrameKind::Standard);
        let ascii: Vec<u8> = frame_bits(&a, 16)
            .iter()
            .map(|b| b'0' + b)
            .chain(*b"\n")
            .collect();
        assert_eq!(descrambled(on_air_frames_from_bits(&ascii)), vec![a]);
    }

    #[test]
    fn hex_lines_round_trip_and_bad_hex_names_the_line() {
        let a = frame(FrameKind::Standard);
        assert_eq!(from_hex(&rawhex_line(&a)).unwrap(), a);
        let mut x = from_hex(&xorhex_line(&a)).unwrap();
        scramble::xor_mask(&mut x);
        assert_eq!(x, a);
        let mut d = Rs41Decoder::new();
        let e = decode_input(b"\n00zz\n", InputFormat::Rawhex, &mut d).unwrap_err();
        assert_eq!(
            e,
            InputError::Hex {
                line: 2,
                reason: "not hex at character 2".into()
            }
        );
    }

    #[test]
    fn rawhex_of_non_utf8_or_multibyte_text_is_an_error_not_a_panic() {
        let mut d = Rs41Decoder::new();
        for input in [
            &b"\xff\xfe\n"[..],
            "é0\n".as_bytes(),
            "0é\n".as_bytes(),
            "€€\n".as_bytes(),
        ] {
            for format in [InputFormat::Rawhex, InputFormat::Xorhex] {
                let e = decode_input(input, format, &mut d).unwrap_err();
                assert!(matches!(e, InputError::Hex { line: 1, .. }), "{e}");
            }
        }
    }

    #[test]
    fn a_file_that_is_not_wav_is_named_as_such() {
        let mut d = Rs41Decoder::new();
        let e = decode_input(b"RIFF", InputFormat::Wav, &mut d).unwrap_err();
        assert!(matches!(e, InputError::Wav(_)), "{e}");
        assert!(e.to_string().starts_with("wav: "), "{e}");
    }
}
