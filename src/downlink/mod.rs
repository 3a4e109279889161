//! Pure RS41 downlink: frame layout, whitening, block CRCs, Reed–Solomon, the frame encoder
//! with its GPS and PTU sensor models, and the stateful decoder ground stations would run.
//!
//! Data flow: [`encoder::SondeTruth`] (flight and atmosphere state at the frame's instant) →
//! [`encoder::Rs41Encoder::encode`] → [`encoder::EncodedFrame`] (descrambled bytes and the
//! [`encoder::Telemetry`] they carry) → `on_air()` bytes, or [`formats`] lines and bits →
//! [`decoder::Rs41Decoder`] → [`decoder::DecoderJson`], the object ground stations read.
//!
//! - [`scramble`], [`crc16`], [`reed_solomon`], [`layout`]: the bit-exact frame format.
//! - [`calibration`]: the 51-fragment calibration array and the counts ↔ PTU conversions.
//! - [`gps`]: WGS84 and GPS time, and the simulated receiver; [`ptu`]: the PTU sensors.
//! - [`params`]: the `downlink` section of a launch config.
//! - [`fsk`]: discriminator audio and its demodulator; [`iq`]: complex baseband as an SDR
//!   delivers it, and its streaming demodulator.
//!
//! No I/O, no clock, no OS randomness: noise comes from a seeded `ChaCha8Rng` the encoder owns.

pub mod accel_flag;
pub mod calibration;
pub mod crc16;
pub mod decoder;
pub mod encoder;
pub mod formats;
pub mod fsk;
pub mod gps;
pub mod iq;
pub mod layout;
pub mod params;
pub mod ptu;
pub mod reed_solomon;
pub mod scramble;
