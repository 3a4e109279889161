//! A recording read back as a reader would: every message of a topic, decoded, in log-time
//! order. Shared by the tests and `benches/prediction.rs`.

use std::path::Path;

use sondetwin::msg::RosMessage;

/// Every message of `topic` in the MCAP file at `path`, decoded, in log-time order.
pub fn recorded<M: RosMessage>(path: &Path, topic: &str) -> Vec<M> {
    let bytes = std::fs::read(path).unwrap();
    let mut v: Vec<(u64, M)> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == topic)
        .map(|m| (m.log_time, M::from_cdr(&m.data).unwrap()))
        .collect();
    v.sort_by_key(|(t, _)| *t);
    v.into_iter().map(|(_, m)| m).collect()
}
