//! An Airspy SpyServer in the node: a ground station's own radio chain (the public `ss_iq` and
//! `ss_power` clients, SDR software) connects on loopback, tunes a simulated receiver and gets
//! live IQ of the band around the flying sonde(s), with the link's SNR, and the spectrum lines
//! scanners look for peaks in.
//!
//! - [`protocol`]: the wire format, pure.
//! - [`band`]: frames → a client's IQ and spectrum, pure.
//! - [`server`]: the TCP server, one task per client.
//!
//! IQ follows simulated time: one frame period of flight is one period of samples at the
//! client's rate, sent when the node publishes the frame. At speed 1 that is the stream's
//! nominal rate; at speed N it arrives N times faster, which a client reading a pipe (as
//! `ss_iq` does) simply reads faster, and a client that paces itself by the wall clock falls
//! behind and loses its oldest blocks.

pub mod band;
pub mod protocol;
pub mod server;

/// The IQ modulator each sonde's signal comes from.
pub use crate::downlink::iq;

pub use band::AirFrame;
pub use server::{SpyFeed, SpyServer, SpyServerError, SpyServerOptions};
