//! Recording to MCAP (ROS 2 profile), and reading recordings back for replay and inspection.

pub mod inspect;
pub mod naming;
pub mod reader;
pub mod replay;
pub mod writer;

pub use reader::{Recording, recorded_winds};
pub use writer::{ChannelSpec, RecordHandle, RecordSummary, Recorder, RecorderOptions};
