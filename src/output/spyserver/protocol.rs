//! The Airspy SpyServer wire protocol, version 2.0 (build 1700), as the public command-line
//! client's `spyserver_protocol.h` lays it out: pure encoding and decoding, no I/O.
//!
//! Everything is little-endian `u32`s. The client sends commands (an 8-byte header: type and
//! body length, then at most [`MAX_COMMAND_BODY`] bytes): `HELLO` (protocol version, then the
//! client's name), `SET_SETTING` (setting type, then its value), `GET_SETTING`, `PING`. The
//! server sends messages (a 20-byte header: protocol id, message type, stream type, sequence
//! number, body length, then at most [`MAX_MESSAGE_BODY`] bytes): device info and client sync
//! after `HELLO`, then IQ and FFT blocks while streaming is enabled.

use thiserror::Error;

use super::iq::Iq;

/// Protocol version: major 2, minor 0, build 1700. Clients compare major and minor.
pub const PROTOCOL_VERSION: u32 = (2 << 24) | 1700;
/// Largest command body a client may send.
pub const MAX_COMMAND_BODY: usize = 256;
/// Largest message body the server may send (clients reject larger ones).
pub const MAX_MESSAGE_BODY: usize = 1 << 20;
/// Bytes of a command header.
pub const COMMAND_HEADER_LEN: usize = 8;
/// Bytes of a message header.
pub const MESSAGE_HEADER_LEN: usize = 20;
/// Fewest FFT display pixels.
pub const MIN_DISPLAY_PIXELS: u32 = 100;
/// Most FFT display pixels.
pub const MAX_DISPLAY_PIXELS: u32 = 1 << 15;
/// Narrowest FFT dB range.
pub const MIN_FFT_DB_RANGE: u32 = 10;
/// Widest FFT dB range.
pub const MAX_FFT_DB_RANGE: u32 = 150;
/// Largest FFT dB offset, either sign.
pub const MAX_FFT_DB_OFFSET: i32 = 100;

/// Command types.
pub mod command {
    /// Protocol version and client name.
    pub const HELLO: u32 = 0;
    /// Ask for a setting's value.
    pub const GET_SETTING: u32 = 1;
    /// Change a setting.
    pub const SET_SETTING: u32 = 2;
    /// Keep-alive; answered with a pong.
    pub const PING: u32 = 3;
}

/// Setting types.
pub mod setting {
    /// Which streams (a [`super::stream`] bit set).
    pub const STREAMING_MODE: u32 = 0;
    /// Start (1) or stop (0) streaming.
    pub const STREAMING_ENABLED: u32 = 1;
    /// Gain index.
    pub const GAIN: u32 = 2;
    /// IQ sample format (a [`super::format`]).
    pub const IQ_FORMAT: u32 = 100;
    /// IQ centre frequency, Hz.
    pub const IQ_FREQUENCY: u32 = 101;
    /// IQ decimation stage: rate = maximum / 2^stage.
    pub const IQ_DECIMATION: u32 = 102;
    /// IQ digital gain.
    pub const IQ_DIGITAL_GAIN: u32 = 103;
    /// FFT format (a [`super::format`]).
    pub const FFT_FORMAT: u32 = 200;
    /// FFT centre frequency, Hz.
    pub const FFT_FREQUENCY: u32 = 201;
    /// FFT decimation stage.
    pub const FFT_DECIMATION: u32 = 202;
    /// dB added to the spectrum before it is scaled to a byte (a signed value).
    pub const FFT_DB_OFFSET: u32 = 203;
    /// dB the byte range spans.
    pub const FFT_DB_RANGE: u32 = 204;
    /// Pixels of one FFT line.
    pub const FFT_DISPLAY_PIXELS: u32 = 205;
}

/// Stream types (bits of the streaming mode).
pub mod stream {
    /// Device info, client sync, pong.
    pub const STATUS: u32 = 0;
    /// IQ samples.
    pub const IQ: u32 = 1;
    /// Demodulated audio (not served).
    pub const AF: u32 = 2;
    /// Spectrum lines.
    pub const FFT: u32 = 4;
}

/// Sample formats.
pub mod format {
    /// Offset-binary bytes, 128 = 0.
    pub const UINT8: u32 = 1;
    /// Signed 16-bit.
    pub const INT16: u32 = 2;
    /// Signed 24-bit (not served).
    pub const INT24: u32 = 3;
    /// 32-bit float.
    pub const FLOAT: u32 = 4;
    /// Packed 4-bit FFT (not served).
    pub const DINT4: u32 = 5;
}

/// Message types.
pub mod message {
    /// The simulated device.
    pub const DEVICE_INFO: u32 = 0;
    /// The client's tuning and the ranges it may tune in.
    pub const CLIENT_SYNC: u32 = 1;
    /// Answer to a ping.
    pub const PONG: u32 = 2;
    /// Answer to a get-setting (not served).
    pub const READ_SETTING: u32 = 3;
    /// IQ as offset-binary bytes.
    pub const UINT8_IQ: u32 = 100;
    /// IQ as signed 16-bit.
    pub const INT16_IQ: u32 = 101;
    /// IQ as signed 24-bit.
    pub const INT24_IQ: u32 = 102;
    /// IQ as 32-bit float.
    pub const FLOAT_IQ: u32 = 103;
    /// FFT as packed 4-bit.
    pub const DINT4_FFT: u32 = 300;
    /// FFT as one byte per pixel.
    pub const UINT8_FFT: u32 = 301;
}

/// Device types of the device info.
pub mod device {
    /// No device.
    pub const INVALID: u32 = 0;
    /// Airspy R2 / Mini.
    pub const AIRSPY_ONE: u32 = 1;
    /// Airspy HF+.
    pub const AIRSPY_HF: u32 = 2;
    /// RTL-SDR.
    pub const RTLSDR: u32 = 3;
}

/// A command that does not follow the protocol.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum ProtocolError {
    /// A command announced a body over the protocol's limit.
    #[error("command {kind} announces a {len}-byte body, over the protocol's {MAX_COMMAND_BODY}")]
    CommandTooLong { kind: u32, len: u32 },
    /// A body is shorter than its command needs.
    #[error("command {kind} has a {len}-byte body; it needs at least {needed}")]
    ShortBody {
        kind: u32,
        len: usize,
        needed: usize,
    },
    /// The client speaks another protocol version.
    #[error(
        "the client speaks protocol {}.{} (build {}); this server speaks 2.0",
        version >> 24,
        (version >> 16) & 0xFF,
        version & 0xFFFF
    )]
    Version { version: u32 },
}

/// A command header: type and body length.
pub fn decode_command_header(
    bytes: [u8; COMMAND_HEADER_LEN],
) -> Result<(u32, usize), ProtocolError> {
    let kind = u32_at(&bytes, 0);
    let len = u32_at(&bytes, 4);
    if len as usize > MAX_COMMAND_BODY {
        return Err(ProtocolError::CommandTooLong { kind, len });
    }
    Ok((kind, len as usize))
}

/// A command from a client.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Command {
    /// The first command: the client's protocol version and name.
    Hello {
        /// Protocol version.
        version: u32,
        /// The client's name (lossy UTF-8).
        name: String,
    },
    /// Change a setting: its type and value (the first `u32` after the type; clients send one).
    SetSetting {
        /// A [`setting`] constant.
        setting: u32,
        /// The value.
        value: u32,
    },
    /// Ask for a setting (answered by nothing: no client in use needs it).
    GetSetting {
        /// A [`setting`] constant.
        setting: u32,
    },
    /// Keep-alive.
    Ping,
    /// A command type this protocol version does not define.
    Unknown {
        /// Its type.
        kind: u32,
    },
}

/// Decodes a command body of type `kind`.
pub fn decode_command(kind: u32, body: &[u8]) -> Result<Command, ProtocolError> {
    let need = |needed: usize| {
        if body.len() < needed {
            Err(ProtocolError::ShortBody {
                kind,
                len: body.len(),
                needed,
            })
        } else {
            Ok(())
        }
    };
    Ok(match kind {
        command::HELLO => {
            need(4)?;
            let version = u32_at(body, 0);
            if version >> 16 != PROTOCOL_VERSION >> 16 {
                return Err(ProtocolError::Version { version });
            }
            Command::Hello {
                version,
                name: String::from_utf8_lossy(&body[4..]).into_owned(),
            }
        }
        command::SET_SETTING => {
            need(8)?;
            Command::SetSetting {
                setting: u32_at(body, 0),
                value: u32_at(body, 4),
            }
        }
        command::GET_SETTING => {
            need(4)?;
            Command::GetSetting {
                setting: u32_at(body, 0),
            }
        }
        command::PING => Command::Ping,
        kind => Command::Unknown { kind },
    })
}

/// A whole command as a client sends it (for test clients and the unit tests).
pub fn encode_command(command: &Command) -> Vec<u8> {
    let (kind, body) = match command {
        Command::Hello { version, name } => {
            let mut b = version.to_le_bytes().to_vec();
            b.extend_from_slice(name.as_bytes());
            (command::HELLO, b)
        }
        Command::SetSetting { setting, value } => {
            let mut b = setting.to_le_bytes().to_vec();
            b.extend_from_slice(&value.to_le_bytes());
            (command::SET_SETTING, b)
        }
        Command::GetSetting { setting } => (command::GET_SETTING, setting.to_le_bytes().to_vec()),
        Command::Ping => (command::PING, Vec::new()),
        Command::Unknown { kind } => (*kind, Vec::new()),
    };
    let mut out = kind.to_le_bytes().to_vec();
    out.extend_from_slice(&(body.len() as u32).to_le_bytes());
    out.extend_from_slice(&body);
    out
}

/// A message header.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MessageHeader {
    /// [`PROTOCOL_VERSION`].
    pub protocol_id: u32,
    /// A [`message`] constant.
    pub message_type: u32,
    /// A [`stream`] constant.
    pub stream_type: u32,
    /// Counts the stream's messages; a gap tells the client blocks were lost.
    pub sequence: u32,
    /// Bytes after the header.
    pub body_len: u32,
}

impl MessageHeader {
    /// Decodes a header.
    pub fn decode(bytes: &[u8; MESSAGE_HEADER_LEN]) -> MessageHeader {
        MessageHeader {
            protocol_id: u32_at(bytes, 0),
            // The upper half is reserved for flags; clients mask it off.
            message_type: u32_at(bytes, 4) & 0xFFFF,
            stream_type: u32_at(bytes, 8),
            sequence: u32_at(bytes, 12),
            body_len: u32_at(bytes, 16),
        }
    }
}

/// A whole message: header and `body`. Bodies over [`MAX_MESSAGE_BODY`] are a bug of the
/// caller (the server splits IQ into smaller blocks).
pub fn encode_message(message_type: u32, stream_type: u32, sequence: u32, body: &[u8]) -> Vec<u8> {
    debug_assert!(body.len() <= MAX_MESSAGE_BODY, "{} bytes", body.len());
    let mut out = Vec::with_capacity(MESSAGE_HEADER_LEN + body.len());
    for v in [
        PROTOCOL_VERSION,
        message_type,
        stream_type,
        sequence,
        body.len() as u32,
    ] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out.extend_from_slice(body);
    out
}

/// The device the server announces.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DeviceInfo {
    /// A [`device`] constant.
    pub device_type: u32,
    /// Serial number.
    pub serial: u32,
    /// Sample rate at decimation stage 0, Hz.
    pub maximum_sample_rate: u32,
    /// Usable bandwidth at stage 0, Hz.
    pub maximum_bandwidth: u32,
    /// Decimation stages: stage s gives maximum / 2^s, s < this count.
    pub decimation_stage_count: u32,
    /// Gain stages.
    pub gain_stage_count: u32,
    /// Largest gain index.
    pub maximum_gain_index: u32,
    /// Lowest tunable frequency, Hz.
    pub minimum_frequency: u32,
    /// Highest tunable frequency, Hz.
    pub maximum_frequency: u32,
    /// ADC bits.
    pub resolution: u32,
    /// Smallest IQ decimation stage a client may ask for.
    pub minimum_iq_decimation: u32,
    /// IQ format every client gets (0: the client chooses).
    pub forced_iq_format: u32,
}

impl DeviceInfo {
    /// The message body: twelve `u32`s in field order.
    pub fn encode(&self) -> Vec<u8> {
        le_words(&[
            self.device_type,
            self.serial,
            self.maximum_sample_rate,
            self.maximum_bandwidth,
            self.decimation_stage_count,
            self.gain_stage_count,
            self.maximum_gain_index,
            self.minimum_frequency,
            self.maximum_frequency,
            self.resolution,
            self.minimum_iq_decimation,
            self.forced_iq_format,
        ])
    }

    /// Decodes a body (`None` if it is shorter than 48 bytes).
    pub fn decode(body: &[u8]) -> Option<DeviceInfo> {
        let w = words::<12>(body)?;
        Some(DeviceInfo {
            device_type: w[0],
            serial: w[1],
            maximum_sample_rate: w[2],
            maximum_bandwidth: w[3],
            decimation_stage_count: w[4],
            gain_stage_count: w[5],
            maximum_gain_index: w[6],
            minimum_frequency: w[7],
            maximum_frequency: w[8],
            resolution: w[9],
            minimum_iq_decimation: w[10],
            forced_iq_format: w[11],
        })
    }
}

/// A client's tuning as the server holds it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ClientSync {
    /// 1: the client may tune and set the gain.
    pub can_control: u32,
    /// Gain index.
    pub gain: u32,
    /// Centre of the device, Hz.
    pub device_center_frequency: u32,
    /// Centre of the client's IQ, Hz.
    pub iq_center_frequency: u32,
    /// Centre of the client's FFT, Hz.
    pub fft_center_frequency: u32,
    /// Lowest IQ centre allowed, Hz.
    pub minimum_iq_center_frequency: u32,
    /// Highest IQ centre allowed, Hz.
    pub maximum_iq_center_frequency: u32,
    /// Lowest FFT centre allowed, Hz.
    pub minimum_fft_center_frequency: u32,
    /// Highest FFT centre allowed, Hz.
    pub maximum_fft_center_frequency: u32,
}

impl ClientSync {
    /// The message body: nine `u32`s in field order.
    pub fn encode(&self) -> Vec<u8> {
        le_words(&[
            self.can_control,
            self.gain,
            self.device_center_frequency,
            self.iq_center_frequency,
            self.fft_center_frequency,
            self.minimum_iq_center_frequency,
            self.maximum_iq_center_frequency,
            self.minimum_fft_center_frequency,
            self.maximum_fft_center_frequency,
        ])
    }

    /// Decodes a body (`None` if it is shorter than 36 bytes).
    pub fn decode(body: &[u8]) -> Option<ClientSync> {
        let w = words::<9>(body)?;
        Some(ClientSync {
            can_control: w[0],
            gain: w[1],
            device_center_frequency: w[2],
            iq_center_frequency: w[3],
            fft_center_frequency: w[4],
            minimum_iq_center_frequency: w[5],
            maximum_iq_center_frequency: w[6],
            minimum_fft_center_frequency: w[7],
            maximum_fft_center_frequency: w[8],
        })
    }
}

/// The IQ message type of a format, `None` for formats not served (24-bit).
pub fn iq_message_type(iq_format: u32) -> Option<u32> {
    match iq_format {
        format::UINT8 => Some(message::UINT8_IQ),
        format::INT16 => Some(message::INT16_IQ),
        format::FLOAT => Some(message::FLOAT_IQ),
        _ => None,
    }
}

/// Bytes of one IQ sample (I and Q) in a served format.
pub fn iq_sample_bytes(iq_format: u32) -> usize {
    match iq_format {
        format::UINT8 => 2,
        format::FLOAT => 8,
        _ => 4,
    }
}

/// IQ samples (full scale 1.0; beyond it they clip) as the body of an IQ message of
/// `iq_format`: interleaved I, Q, in [`super::iq`]'s byte forms (unsigned bytes with zero at
/// 127.5 as `rtl_sdr` writes them, signed 16-bit little-endian) or 32-bit floats. Unserved
/// formats give 16-bit.
pub fn encode_iq(iq_format: u32, samples: &[Iq], out: &mut Vec<u8>) {
    match iq_format {
        format::UINT8 => super::iq::iq_to_u8(samples, out),
        format::FLOAT => {
            out.reserve(8 * samples.len());
            for s in samples {
                out.extend_from_slice(&s.re.to_le_bytes());
                out.extend_from_slice(&s.im.to_le_bytes());
            }
        }
        _ => super::iq::iq_to_s16le(samples, out),
    }
}

/// The samples of an IQ message body (the inverse of [`encode_iq`], full scale 1.0).
pub fn decode_iq(message_type: u32, body: &[u8]) -> Vec<Iq> {
    let mut out = Vec::new();
    match message_type {
        message::UINT8_IQ => {
            super::iq::iq_from_u8(body, &mut out);
        }
        message::INT16_IQ => {
            super::iq::iq_from_s16le(body, &mut out);
        }
        message::FLOAT_IQ => out.extend(body.chunks_exact(8).map(|c| {
            Iq::new(
                f32::from_le_bytes([c[0], c[1], c[2], c[3]]),
                f32::from_le_bytes([c[4], c[5], c[6], c[7]]),
            )
        })),
        _ => {}
    }
    out
}

fn u32_at(bytes: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]])
}

fn le_words(words: &[u32]) -> Vec<u8> {
    words.iter().flat_map(|w| w.to_le_bytes()).collect()
}

fn words<const N: usize>(body: &[u8]) -> Option<[u32; N]> {
    if body.len() < 4 * N {
        return None;
    }
    let mut w = [0; N];
    for (i, slot) in w.iter_mut().enumerate() {
        *slot = u32_at(body, 4 * i);
    }
    Some(w)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_protocol_id_is_2_0_build_1700() {
        assert_eq!(PROTOCOL_VERSION, 0x0200_06A4);
    }

    #[test]
    fn a_hello_round_trips_and_another_version_is_refused() {
        let hello = Command::Hello {
            version: PROTOCOL_VERSION,
            name: "gr-osmosdr".into(),
        };
        let bytes = encode_command(&hello);
        assert_eq!(&bytes[..8], &[0, 0, 0, 0, 14, 0, 0, 0]);
        let (kind, len) = decode_command_header(bytes[..8].try_into().unwrap()).unwrap();
        assert_eq!(decode_command(kind, &bytes[8..8 + len]).unwrap(), hello);
        let old = (3u32 << 24).to_le_bytes();
        assert_eq!(
            decode_command(command::HELLO, &old),
            Err(ProtocolError::Version { version: 3 << 24 })
        );
    }

    #[test]
    fn a_set_setting_is_type_then_value() {
        let bytes = encode_command(&Command::SetSetting {
            setting: setting::IQ_FREQUENCY,
            value: 402_500_000,
        });
        assert_eq!(
            bytes,
            [
                &2u32.to_le_bytes()[..],
                &8u32.to_le_bytes(),
                &101u32.to_le_bytes(),
                &402_500_000u32.to_le_bytes()
            ]
            .concat()
        );
        assert_eq!(
            decode_command(command::SET_SETTING, &bytes[8..]).unwrap(),
            Command::SetSetting {
                setting: 101,
                value: 402_500_000
            }
        );
        assert!(matches!(
            decode_command(command::SET_SETTING, &bytes[8..12]),
            Err(ProtocolError::ShortBody { needed: 8, .. })
        ));
    }

    #[test]
    fn an_oversized_command_is_refused_before_its_body_is_read() {
        let mut h = [0u8; 8];
        h[4..].copy_from_slice(&257u32.to_le_bytes());
        assert!(matches!(
            decode_command_header(h),
            Err(ProtocolError::CommandTooLong { len: 257, .. })
        ));
    }

    #[test]
    fn a_message_header_is_five_words_and_the_type_masks_its_flags() {
        let m = encode_message(message::INT16_IQ, stream::IQ, 7, &[1, 2, 3, 4]);
        assert_eq!(m.len(), 24);
        let mut h = MessageHeader::decode(m[..20].try_into().unwrap());
        assert_eq!(
            h,
            MessageHeader {
                protocol_id: PROTOCOL_VERSION,
                message_type: 101,
                stream_type: 1,
                sequence: 7,
                body_len: 4
            }
        );
        let mut flagged = m.clone();
        flagged[6] = 0x01;
        h = MessageHeader::decode(flagged[..20].try_into().unwrap());
        assert_eq!(h.message_type, 101);
    }

    #[test]
    fn device_info_and_client_sync_are_48_and_36_bytes_in_field_order() {
        let d = DeviceInfo {
            device_type: 1,
            serial: 2,
            maximum_sample_rate: 3,
            maximum_bandwidth: 4,
            decimation_stage_count: 5,
            gain_stage_count: 6,
            maximum_gain_index: 7,
            minimum_frequency: 8,
            maximum_frequency: 9,
            resolution: 10,
            minimum_iq_decimation: 11,
            forced_iq_format: 12,
        };
        let b = d.encode();
        assert_eq!(b.len(), 48);
        assert_eq!(u32_at(&b, 8), 3);
        assert_eq!(u32_at(&b, 44), 12);
        assert_eq!(DeviceInfo::decode(&b), Some(d));
        let s = ClientSync {
            can_control: 1,
            gain: 2,
            device_center_frequency: 3,
            iq_center_frequency: 4,
            fft_center_frequency: 5,
            minimum_iq_center_frequency: 6,
            maximum_iq_center_frequency: 7,
            minimum_fft_center_frequency: 8,
            maximum_fft_center_frequency: 9,
        };
        let b = s.encode();
        assert_eq!(b.len(), 36);
        assert_eq!(u32_at(&b, 12), 4);
        assert_eq!(ClientSync::decode(&b), Some(s));
        assert_eq!(ClientSync::decode(&b[..35]), None);
    }

    #[test]
    fn iq_round_trips_in_every_served_format_within_its_quantisation() {
        let samples = [Iq::new(0.5, -0.25), Iq::new(-1.0, 1.0), Iq::new(0.0, 0.001)];
        for (fmt, tol) in [
            (format::UINT8, 1.0 / 127.0),
            (format::INT16, 1e-4),
            (format::FLOAT, 0.0),
        ] {
            let mut body = Vec::new();
            encode_iq(fmt, &samples, &mut body);
            assert_eq!(body.len(), samples.len() * iq_sample_bytes(fmt));
            let back = decode_iq(iq_message_type(fmt).unwrap(), &body);
            for (a, b) in samples.iter().zip(&back) {
                assert!((a - b).norm() <= tol * 1.5, "format {fmt}: {a} → {b}");
            }
        }
        let mut body = Vec::new();
        encode_iq(format::INT16, &[Iq::new(2.0, -2.0)], &mut body);
        assert_eq!(
            body,
            [0xFF, 0x7F, 0x00, 0x80],
            "clipped to the 16-bit range"
        );
        assert_eq!(iq_message_type(format::INT24), None);
    }
}
