//! The long-running node: a thin tokio layer that paces the flight, feeds it wind from the
//! transports, and hands its outputs to the transports and the recorder.

pub mod fleet;
pub mod lateness;
pub mod log_limit;
pub mod messages;
pub mod pacing;
pub mod prediction;
pub mod run;
pub mod scene;
pub mod status;
pub mod topics;
