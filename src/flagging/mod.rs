//! Acceleration-limit flagging as a test bench: the per-frame truth a flagger is scored
//! against ([`truth`]), the scorer ([`score`]), the flags files it reads ([`flags_file`]), and a
//! baseline flagger that sees only what a ground station sees ([`baseline`]).

pub mod baseline;
pub mod figure;
pub mod flags_file;
pub mod recorded;
pub mod scenario;
pub mod score;
pub mod truth;
