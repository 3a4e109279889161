//! Integration tests: one binary, one module per concern.

mod cli_frames;
mod downlink_roundtrip;
mod downlink_udp;
mod downlink_vectors;
mod flagging_bench;
mod flight_validation;
mod fsk;
mod interop_dds;
mod interop_hashes;
mod interop_peers;
mod interop_zenoh;
mod launch_configs;
mod msg_schema;
mod node_run;
mod physics_models;
mod record_files;
mod record_replay;
mod reproduce;
mod solver_order;
mod solver_tables;
mod twin_downlink;
