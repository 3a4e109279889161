//! Fidelity against real flights: a ground station's telemetry log, the statistics that hold
//! a flight's motion (ascent, fluctuation, spectrum, descent, burst), the twin's decoded
//! frames as a station would log them, and the wind a log's drift implies.
//!
//! # Layout
//! - [`log`]: the CSV log reader (plain or gzip).
//! - [`stats`]: pure statistics per altitude band.
//! - [`twin`]: fly a twin and decode its frames into the same rows.
//! - [`drift`]: the wind table a log's horizontal motion implies, and track distances.
//! - [`target`]: the twin against the median of real flights, with the tolerances.
//! - [`plot`]: the comparison figure.

pub mod drift;
pub mod log;
pub mod plot;
pub mod stats;
pub mod target;
pub mod twin;

use serde::Serialize;

/// One logged (or decoded) frame: what the statistics need.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Sample {
    /// Time from the first row (log) or from launch (twin), s.
    pub t_s: f64,
    /// Latitude, degrees.
    pub lat_deg: f64,
    /// Longitude, degrees.
    pub lon_deg: f64,
    /// GNSS altitude, m.
    pub alt_m: f64,
    /// Vertical velocity, up positive, m/s.
    pub vel_v_mps: f64,
    /// East velocity, m/s.
    pub vel_e_mps: f64,
    /// North velocity, m/s.
    pub vel_n_mps: f64,
}
