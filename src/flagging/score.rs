//! Scores a flagger's per-frame flags against the twin's per-frame truth: confusion counts,
//! precision, recall, F1, and per exceedance event whether and how soon it was flagged.
//!
//! How imperfect input is treated (each case is counted and reported, never silently):
//! - **Lost frames** (truth frames the flags never name): excluded from the confusion counts
//!   by default, since a flagger cannot judge a frame it never received; with
//!   [`MissingPolicy::AsUnflagged`] they count as "not flagged".
//! - **Duplicates** (a frame named more than once): the first row in file order counts; the
//!   others are counted, and those that disagree with the first are counted again.
//! - **Out of order** rows: scored by frame, so order does not matter; rows whose frame is lower
//!   than the one before are counted.
//! - **Unknown frames** (rows naming no truth frame): ignored and counted.
//! - Rows keyed by **time** are matched to the truth frame whose stamp is nearest, within half a
//!   frame period; rows farther than that from every frame are unknown.
//!
//! An exceedance event is a maximal run of consecutive truth frames above the limit. It is
//! detected when a flag falls on one of its frames or within `latency_window_frames` after its
//! last one; the latency is the first such flagged frame minus the event's first frame.

use std::collections::BTreeMap;

use serde::Serialize;

/// One truth frame of one quantity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TruthFrame {
    /// RS41 frame number.
    pub frame: u32,
    /// The frame's stamp, ns since the Unix epoch (UTC).
    pub stamp_ns: i64,
    /// Whether the quantity went above its limit during the frame's window.
    pub exceeded: bool,
    /// Peak magnitude in the window, m/s².
    pub peak_mps2: f64,
    /// Time above the limit in the window, s.
    pub time_above_s: f64,
}

/// What a flag row names.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FlagKey {
    /// An RS41 frame number.
    Frame(u32),
    /// A time, ns since the Unix epoch (UTC).
    TimeNs(i64),
}

/// One row of a flagger's output.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlagRow {
    /// The frame it is about.
    pub key: FlagKey,
    /// Whether the flagger distrusts the frame.
    pub flag: bool,
}

/// How truth frames without a flag are counted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum MissingPolicy {
    /// Left out of the confusion counts (the default).
    #[default]
    Exclude,
    /// Counted as not flagged.
    AsUnflagged,
}

/// Options of the scorer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScoreOptions {
    /// Lost frames.
    pub missing: MissingPolicy,
    /// Frames after an event's end in which a flag still counts as detecting it.
    pub latency_window_frames: u32,
    /// Frame period, ns (time-keyed rows match within half of it).
    pub frame_period_ns: i64,
}

impl Default for ScoreOptions {
    fn default() -> Self {
        Self {
            missing: MissingPolicy::Exclude,
            latency_window_frames: 3,
            frame_period_ns: 1_000_000_000,
        }
    }
}

/// One exceedance event and how the flagger did on it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct EventScore {
    /// First frame above the limit.
    pub first_frame: u32,
    /// Last frame above the limit.
    pub last_frame: u32,
    /// Its largest peak, m/s².
    pub peak_mps2: f64,
    /// Total time above the limit, s.
    pub time_above_s: f64,
    /// Whether a flag fell on it (or within the latency window after it).
    pub detected: bool,
    /// First flagged frame minus the first frame, when detected.
    pub latency_frames: Option<u32>,
}

/// The result for one quantity.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Score {
    /// Truth frames.
    pub truth_frames: usize,
    /// Truth frames above the limit.
    pub truth_exceeded: usize,
    /// Rows read from the flags.
    pub flag_rows: usize,
    /// Truth frames with a flag row (after dropping duplicates).
    pub matched: usize,
    /// Flagged and above the limit.
    pub true_positives: usize,
    /// Flagged, not above the limit.
    pub false_positives: usize,
    /// Not flagged, not above the limit.
    pub true_negatives: usize,
    /// Not flagged, above the limit.
    pub false_negatives: usize,
    /// TP / (TP + FP); none without a positive flag.
    pub precision: Option<f64>,
    /// TP / (TP + FN); none without an exceeded frame.
    pub recall: Option<f64>,
    /// Harmonic mean of the two; none where either is none or both are 0.
    pub f1: Option<f64>,
    /// How lost frames were counted.
    pub missing_policy: MissingPolicy,
    /// Truth frames no row names.
    pub missing: usize,
    /// Rows naming a frame already named.
    pub duplicates: usize,
    /// Of those, rows whose flag differs from the first.
    pub conflicting_duplicates: usize,
    /// Rows whose frame is lower than the previous row's.
    pub out_of_order: usize,
    /// Rows naming no truth frame.
    pub unknown: usize,
    /// Every exceedance event.
    pub events: Vec<EventScore>,
    /// Events detected.
    pub events_detected: usize,
    /// Mean latency of the detected events, frames.
    pub mean_latency_frames: Option<f64>,
}

/// Maps time-keyed rows to frames: the truth frame with the nearest stamp within half a period.
fn frame_at_time(by_time: &[(i64, u32)], t_ns: i64, period: i64) -> Option<u32> {
    let i = by_time.partition_point(|(s, _)| *s < t_ns);
    [i.checked_sub(1), Some(i)]
        .into_iter()
        .flatten()
        .filter_map(|j| by_time.get(j))
        .map(|(s, f)| ((s - t_ns).abs(), *f))
        .filter(|(d, _)| 2 * d <= period)
        .min()
        .map(|(_, f)| f)
}

fn ratio(n: usize, d: usize) -> Option<f64> {
    (d > 0).then(|| n as f64 / d as f64)
}

/// Flag rows matched to truth frames: the verdict per frame and how the rows were treated.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Resolved {
    /// The counted verdict (the first row) per truth frame.
    pub flags: BTreeMap<u32, bool>,
    /// Rows naming a frame already named.
    pub duplicates: usize,
    /// Of those, rows whose flag differs from the first.
    pub conflicting_duplicates: usize,
    /// Rows whose frame is lower than the previous row's.
    pub out_of_order: usize,
    /// Rows naming no truth frame.
    pub unknown: usize,
}

/// Matches `flags` to the frames of `truth` (see the module doc for the rules).
pub fn resolve(truth: &[TruthFrame], flags: &[FlagRow], frame_period_ns: i64) -> Resolved {
    let mut by_time: Vec<(i64, u32)> = truth.iter().map(|t| (t.stamp_ns, t.frame)).collect();
    by_time.sort_unstable();
    let known: std::collections::BTreeSet<u32> = truth.iter().map(|t| t.frame).collect();
    let mut r = Resolved::default();
    let mut previous: Option<u32> = None;
    for row in flags {
        let frame = match row.key {
            FlagKey::Frame(f) => Some(f),
            FlagKey::TimeNs(t) => frame_at_time(&by_time, t, frame_period_ns),
        };
        let Some(frame) = frame.filter(|f| known.contains(f)) else {
            r.unknown += 1;
            continue;
        };
        if previous.is_some_and(|p| frame < p) {
            r.out_of_order += 1;
        }
        previous = Some(frame);
        match r.flags.get(&frame) {
            Some(&f) => {
                r.duplicates += 1;
                if f != row.flag {
                    r.conflicting_duplicates += 1;
                }
            }
            None => {
                r.flags.insert(frame, row.flag);
            }
        }
    }
    r
}

/// Scores `flags` against `truth` (one quantity).
pub fn score(truth: &[TruthFrame], flags: &[FlagRow], options: ScoreOptions) -> Score {
    let known: BTreeMap<u32, &TruthFrame> = truth.iter().map(|t| (t.frame, t)).collect();
    let resolved = resolve(truth, flags, options.frame_period_ns);
    let first = &resolved.flags;

    let (mut tp, mut fp, mut tn, mut fn_, mut missing) = (0, 0, 0, 0, 0);
    for t in known.values() {
        let flag = match (first.get(&t.frame), options.missing) {
            (Some(&f), _) => f,
            (None, MissingPolicy::Exclude) => {
                missing += 1;
                continue;
            }
            (None, MissingPolicy::AsUnflagged) => {
                missing += 1;
                false
            }
        };
        match (flag, t.exceeded) {
            (true, true) => tp += 1,
            (true, false) => fp += 1,
            (false, false) => tn += 1,
            (false, true) => fn_ += 1,
        }
    }

    // Events: runs of consecutive frame numbers above the limit.
    let mut events: Vec<EventScore> = Vec::new();
    let mut last: Option<u32> = None;
    for t in known.values().filter(|t| t.exceeded) {
        match events.last_mut() {
            Some(e) if last.is_some_and(|l| l + 1 == t.frame) => {
                e.last_frame = t.frame;
                e.peak_mps2 = e.peak_mps2.max(t.peak_mps2);
                e.time_above_s += t.time_above_s;
            }
            _ => events.push(EventScore {
                first_frame: t.frame,
                last_frame: t.frame,
                peak_mps2: t.peak_mps2,
                time_above_s: t.time_above_s,
                detected: false,
                latency_frames: None,
            }),
        }
        last = Some(t.frame);
    }
    for e in &mut events {
        let end = e.last_frame.saturating_add(options.latency_window_frames);
        if let Some((&f, _)) = first.range(e.first_frame..=end).find(|(_, flag)| **flag) {
            e.detected = true;
            e.latency_frames = Some(f - e.first_frame);
        }
    }
    let detected: Vec<u32> = events.iter().filter_map(|e| e.latency_frames).collect();
    let precision = ratio(tp, tp + fp);
    let recall = ratio(tp, tp + fn_);
    let f1 = match (precision, recall) {
        (Some(p), Some(r)) if p + r > 0.0 => Some(2.0 * p * r / (p + r)),
        _ => None,
    };
    Score {
        truth_frames: truth.len(),
        truth_exceeded: truth.iter().filter(|t| t.exceeded).count(),
        flag_rows: flags.len(),
        matched: first.len(),
        true_positives: tp,
        false_positives: fp,
        true_negatives: tn,
        false_negatives: fn_,
        precision,
        recall,
        f1,
        missing_policy: options.missing,
        missing,
        duplicates: resolved.duplicates,
        conflicting_duplicates: resolved.conflicting_duplicates,
        out_of_order: resolved.out_of_order,
        unknown: resolved.unknown,
        events_detected: detected.len(),
        mean_latency_frames: (!detected.is_empty())
            .then(|| detected.iter().map(|&l| l as f64).sum::<f64>() / detected.len() as f64),
        events,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 20 frames, 1 s apart; exceeded at 5–7 and 12.
    fn truth() -> Vec<TruthFrame> {
        (0..20)
            .map(|k| TruthFrame {
                frame: 100 + k,
                stamp_ns: 1_700_000_000_000_000_000 + k as i64 * 1_000_000_000,
                exceeded: matches!(k, 5..=7 | 12),
                peak_mps2: if matches!(k, 5..=7 | 12) { 30.0 } else { 10.0 },
                time_above_s: if matches!(k, 5..=7 | 12) { 0.5 } else { 0.0 },
            })
            .collect()
    }

    fn rows(f: impl Fn(&TruthFrame) -> bool) -> Vec<FlagRow> {
        truth()
            .iter()
            .map(|t| FlagRow {
                key: FlagKey::Frame(t.frame),
                flag: f(t),
            })
            .collect()
    }

    #[test]
    fn perfect_flags() {
        let s = score(&truth(), &rows(|t| t.exceeded), ScoreOptions::default());
        assert_eq!(
            (
                s.true_positives,
                s.false_positives,
                s.true_negatives,
                s.false_negatives
            ),
            (4, 0, 16, 0)
        );
        assert_eq!(
            (s.precision, s.recall, s.f1),
            (Some(1.0), Some(1.0), Some(1.0))
        );
        assert_eq!(s.events.len(), 2);
        assert_eq!(s.events_detected, 2);
        assert_eq!(s.mean_latency_frames, Some(0.0));
        assert_eq!(
            (s.events[0].first_frame, s.events[0].last_frame),
            (105, 107)
        );
        assert!((s.events[0].time_above_s - 1.5).abs() < 1e-12);
    }

    #[test]
    fn all_wrong_flags() {
        let s = score(&truth(), &rows(|t| !t.exceeded), ScoreOptions::default());
        assert_eq!(
            (
                s.true_positives,
                s.false_positives,
                s.true_negatives,
                s.false_negatives
            ),
            (0, 16, 0, 4)
        );
        assert_eq!((s.precision, s.recall, s.f1), (Some(0.0), Some(0.0), None));
        // Frame 108 (after the first event) and 13 (after the second) are flagged: both
        // events are "detected" late, within the window, at latency 3 and 1.
        assert_eq!(
            s.events
                .iter()
                .map(|e| e.latency_frames)
                .collect::<Vec<_>>(),
            [Some(3), Some(1)]
        );
    }

    #[test]
    fn flags_shifted_by_one_frame() {
        let t = truth();
        let flags: Vec<FlagRow> = t
            .iter()
            .map(|x| FlagRow {
                key: FlagKey::Frame(x.frame + 1),
                flag: x.exceeded,
            })
            .filter(|r| r.key != FlagKey::Frame(120))
            .collect();
        let s = score(&t, &flags, ScoreOptions::default());
        // Flagged: 106, 107, 108, 113. TP 106, 107; FP 108, 113; FN 105, 112.
        assert_eq!(
            (
                s.true_positives,
                s.false_positives,
                s.false_negatives,
                s.true_negatives
            ),
            (2, 2, 2, 13)
        );
        assert_eq!(s.missing, 1); // frame 100 is never named
        assert_eq!(s.precision, Some(0.5));
        assert_eq!(s.recall, Some(0.5));
        assert_eq!(
            s.events
                .iter()
                .map(|e| e.latency_frames)
                .collect::<Vec<_>>(),
            [Some(1), Some(1)]
        );
    }

    #[test]
    fn missing_duplicated_out_of_order_and_unknown_rows() {
        let t = truth();
        let mut flags = rows(|x| x.exceeded);
        flags.retain(|r| !matches!(r.key, FlagKey::Frame(106 | 110 | 111)));
        flags.reverse();
        flags.push(FlagRow {
            key: FlagKey::Frame(105),
            flag: false,
        });
        flags.push(FlagRow {
            key: FlagKey::Frame(105),
            flag: true,
        });
        flags.push(FlagRow {
            key: FlagKey::Frame(999),
            flag: true,
        });
        let s = score(&t, &flags, ScoreOptions::default());
        assert_eq!(s.flag_rows, 20);
        assert_eq!(s.missing, 3);
        assert_eq!(
            (s.duplicates, s.conflicting_duplicates, s.unknown),
            (2, 1, 1)
        );
        // Reversed 17 rows: 16 steps down; the appended 105 after 100 is up, then equal.
        assert_eq!(s.out_of_order, 16);
        assert_eq!(
            (
                s.true_positives,
                s.false_positives,
                s.true_negatives,
                s.false_negatives
            ),
            (3, 0, 14, 0)
        );
        let s = score(
            &t,
            &flags,
            ScoreOptions {
                missing: MissingPolicy::AsUnflagged,
                ..ScoreOptions::default()
            },
        );
        assert_eq!(
            (s.true_positives, s.false_negatives, s.true_negatives),
            (3, 1, 16)
        );
    }

    #[test]
    fn time_keyed_rows_match_the_nearest_frame_within_half_a_period() {
        let t = truth();
        let flags = [
            FlagRow {
                key: FlagKey::TimeNs(t[5].stamp_ns + 400_000_000),
                flag: true,
            },
            FlagRow {
                key: FlagKey::TimeNs(t[12].stamp_ns - 200_000_000),
                flag: true,
            },
            FlagRow {
                key: FlagKey::TimeNs(t[19].stamp_ns + 600_000_000),
                flag: true,
            },
        ];
        let s = score(&t, &flags, ScoreOptions::default());
        assert_eq!((s.matched, s.unknown, s.true_positives), (2, 1, 2));
    }
}
