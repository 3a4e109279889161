//! Outputs that leave the process: UDP feeds for ground-station and chase-map software, and
//! a SpyServer for a station's radio chain. Only loopback by default; nothing here uploads
//! anywhere.

pub mod spyserver;
pub mod udp;
