//! Rate limiting of log lines that outside input can trigger (rejected or dropped wind
//! fields): a flood must not flood the log too, but every occurrence is still counted.

use std::time::{Duration, Instant};

/// Lets through at most `burst` lines per `window` of wall time and counts what it held back,
/// so the next line that passes can say how many were suppressed.
#[derive(Debug, Clone)]
pub struct LogLimiter {
    window: Duration,
    burst: u32,
    window_start: Option<Instant>,
    in_window: u32,
    suppressed: u64,
}

impl LogLimiter {
    /// At most `burst` lines per `window`.
    pub fn new(window: Duration, burst: u32) -> Self {
        Self {
            window,
            burst,
            window_start: None,
            in_window: 0,
            suppressed: 0,
        }
    }

    /// Whether a line may be logged at `now`; `Some(n)` with the number of lines suppressed
    /// since the last one that passed, `None` when this one is to be suppressed too.
    pub fn allow(&mut self, now: Instant) -> Option<u64> {
        let start = *self.window_start.get_or_insert(now);
        if now.saturating_duration_since(start) >= self.window {
            self.window_start = Some(now);
            self.in_window = 0;
        }
        if self.in_window < self.burst {
            self.in_window += 1;
            Some(std::mem::take(&mut self.suppressed))
        } else {
            self.suppressed += 1;
            None
        }
    }

    /// Lines suppressed and not yet reported.
    pub fn pending(&self) -> u64 {
        self.suppressed
    }
}

/// " (N more suppressed)" for a non-zero count, else nothing.
pub fn suppressed_note(n: u64) -> String {
    if n == 0 {
        String::new()
    } else {
        format!(" ({n} similar lines suppressed)")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_flood_passes_a_burst_per_window_and_counts_the_rest() {
        let t0 = Instant::now();
        let mut l = LogLimiter::new(Duration::from_secs(1), 3);
        let passed: Vec<_> = (0..1000)
            .filter_map(|i| l.allow(t0 + Duration::from_micros(i * 100)))
            .collect();
        assert_eq!(passed, vec![0, 0, 0]);
        assert_eq!(l.pending(), 997);
        assert_eq!(l.allow(t0 + Duration::from_secs(2)), Some(997));
        assert_eq!(l.pending(), 0);
    }
}
