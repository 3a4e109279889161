//! Log lines of the middleware crates that are not problems, dropped by their exact text so
//! that everything else those crates say (their real warnings and errors) stays visible.
//!
//! Each entry is a crate's log target and the start of one message it logs at ERROR on every
//! normal shutdown (rustdds 0.15, ros2-client 0.12):
//! - rustdds `leave_multicast_group`: leaving a multicast group on a socket closing anyway;
//! - ros2-client `Cannot notify spin task to stop`: the spinner already stopped;
//! - rustdds `Cannot remove Reader`: the participant is already gone at drop.

use tracing::field::{Field, Visit};
use tracing::{Event, Subscriber};
use tracing_subscriber::layer::{Context, Layer};

/// (target prefix, message prefix) of each known harmless line.
pub const KNOWN_NOISE: &[(&str, &str)] = &[
    ("rustdds", "leave_multicast_group"),
    ("ros2_client", "Cannot notify spin task to stop"),
    ("rustdds", "Cannot remove Reader"),
];

/// Whether a line of `target` saying `message` is known noise.
pub fn is_known_noise(target: &str, message: &str) -> bool {
    KNOWN_NOISE
        .iter()
        .any(|(t, m)| target.starts_with(t) && message.starts_with(m))
}

/// A layer that disables the [`KNOWN_NOISE`] events for every other layer.
pub struct DropKnownNoise;

impl<S: Subscriber> Layer<S> for DropKnownNoise {
    fn event_enabled(&self, event: &Event<'_>, _ctx: Context<'_, S>) -> bool {
        // rustdds logs through the `log` crate: such events arrive with the target `log` and
        // the crate's own target in their `log.target` field.
        let target = event.metadata().target();
        let from_log = target == "log";
        if !from_log && !KNOWN_NOISE.iter().any(|(t, _)| target.starts_with(t)) {
            return true;
        }
        let mut text = MessageText::default();
        event.record(&mut text);
        let target = if from_log {
            text.log_target.as_str()
        } else {
            target
        };
        !is_known_noise(target, &text.message)
    }
}

#[derive(Default)]
struct MessageText {
    message: String,
    log_target: String,
}

impl Visit for MessageText {
    fn record_str(&mut self, field: &Field, value: &str) {
        match field.name() {
            "message" => self.message = value.to_owned(),
            "log.target" => self.log_target = value.to_owned(),
            _ => {}
        }
    }

    fn record_debug(&mut self, field: &Field, value: &dyn std::fmt::Debug) {
        match field.name() {
            "message" => self.message = format!("{value:?}"),
            "log.target" => self.log_target = format!("{value:?}"),
            _ => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_the_exact_lines_are_noise() {
        assert!(is_known_noise(
            "rustdds::network::udp_listener",
            "leave_multicast_group: Os { code: 19 }"
        ));
        assert!(is_known_noise(
            "ros2_client::node",
            "Cannot notify spin task to stop: Disconnected"
        ));
        assert!(!is_known_noise(
            "rustdds::dds::participant",
            "Cannot bind socket"
        ));
        assert!(!is_known_noise("sondetwin", "leave_multicast_group"));
    }
}
