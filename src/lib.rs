//! sondetwin: a digital twin of a weather-balloon radiosonde.
//!
//! # Layout
//! Data flows one way: wind in → flight step → telemetry model → transports and recorder.
//!
//! - [`physics`]: pure models of the air, drag, wind and gusts, and the balloon's gas.
//! - [`solver`]: pure time-discontinuous Galerkin slab solver (Freund & Reivinen eq. 11–14),
//!   Newton with an exact Jacobian, banded linear solve, step control, amplification analysis.
//! - [`flight`]: the assembled ball–string–radio system and its step with a typed outcome.
//! - [`predict`]: landing prediction, a seeded Monte Carlo ensemble of whole flights.
//! - [`downlink`]: pure RS41 frame encoder/decoder with its GPS and PTU sensor models.
//! - [`link`]: pure radio link to ground stations: geometry, horizon, path loss, SNR, errors.
//! - [`flagging`]: per-frame acceleration truth, the flagger scorer and the baseline flagger.
//! - [`output`]: UDP senders of decoder JSON and PAYLOAD_SUMMARY for ground stations.
//! - [`msg`]: pure ROS 2 message mirrors of `msg/`, CDR, REP-2016 type hashes, MCAP schemas.
//! - [`transport`]: DDS (ros2-client) and Zenoh (rmw_zenoh format) behind one publishing trait.
//! - [`fidelity`]: real flights' telemetry logs, band statistics, the twin held against them.
//! - [`config`]: launch configs (ROS 2 parameter-file YAML) → validated configuration.

pub mod cli;
pub mod config;
pub mod downlink;
pub mod fidelity;
pub mod flagging;
pub mod flight;
pub mod link;
pub mod msg;
pub mod node;
pub mod output;
pub mod physics;
pub mod plot;
pub mod predict;
pub mod record;
pub mod solver;
pub mod transport;
pub mod twin;
