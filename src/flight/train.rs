//! The train as a list of parts, top to bottom (`flight.train`): balloon, an optional
//! parachute packed under it, lines, passive payloads between lines, and the radio last.
//!
//! The list is resolved into the flight's fixed blocks: the balloon, the parachute, the line
//! under the balloon (`FlightParams::string`, the only one an unwinder may pay out) and, for
//! each further payload, the payload and the line below it (`FlightParams::payloads`). In the
//! model a payload is a lumped point mass with drag at the joint of its two lines, so it adds
//! three coordinates to the chain and the band stays as narrow as a single string's.

use serde::Deserialize;

use super::descent::ParachuteParams;
use super::params::{BallParams, FlightParams, RadioParams, StringParams};

/// A passive payload hanging between two lines (an ozonesonde, say): a point mass with drag,
/// buoyancy and added mass at its centre; it has no orientation and sends nothing.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PayloadParams {
    /// Mass, kg (default: `0.45`, an ECC ozonesonde with its pump, cell and batteries in its
    /// polystyrene box).
    pub mass_kg: f64,
    /// Drag area C_D·A, m² (default: `0.04`, a 0.2 m box at C_D ≈ 1).
    pub drag_area_m2: f64,
    /// Volume for buoyancy, m³ (default: `0.008`).
    pub volume_m3: f64,
    /// Added mass, kg (default: `0.0`).
    pub added_mass_kg: f64,
}

impl Default for PayloadParams {
    fn default() -> Self {
        Self {
            mass_kg: 0.45,
            drag_area_m2: 0.04,
            volume_m3: 0.008,
            added_mass_kg: 0.0,
        }
    }
}

/// A payload and the line it carries below it (towards the radio).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PayloadSegment {
    /// The payload at the line's top end.
    pub payload: PayloadParams,
    /// The line from the payload down to the next part.
    pub line: StringParams,
}

/// The unwinder a line is paid out from (it hangs under the balloon).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct UnwinderPart {
    /// Length out at launch, m (default: `3.0`).
    pub initial_length_m: f64,
    /// Payout speed, m/s (default: `1.0`).
    pub payout_speed_mps: f64,
    /// Mass of the unwinder without its line, kg (default: `0.03`).
    pub mass_kg: f64,
}

impl Default for UnwinderPart {
    fn default() -> Self {
        let s = StringParams::default();
        Self {
            initial_length_m: s.initial_length_m,
            payout_speed_mps: s.payout_speed_mps,
            mass_kg: BallParams::default().unwinder_mass_kg,
        }
    }
}

/// A line of the train (the paper's string).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LinePart {
    /// Length when fully out, m (default: `50.0`).
    pub length_m: f64,
    /// Number of linear elements (default: `20`).
    pub elements: usize,
    /// Diameter D, m (default: `1.2e-3`).
    pub diameter_m: f64,
    /// Mass per length, kg/m (default: `5e-4`).
    pub mass_per_length_kgpm: f64,
    /// Axial stiffness EA, N (default: `3900.0`).
    pub axial_stiffness_n: f64,
    /// Boundary-layer parameter k of the skin friction (default: `1.0`).
    pub skin_friction_k: f64,
    /// Normal drag coefficient; none means the cylinder law by Reynolds number (default: none).
    pub normal_cd: Option<f64>,
    /// Stiffness-proportional axial damping β of the line's material, s (default: `1e-3`; 0:
    /// the paper's elastic string).
    pub axial_damping_s: f64,
    /// The unwinder it is paid out from (default: none, fully out at launch; only the line
    /// right under the balloon can have one).
    pub unwinder: Option<UnwinderPart>,
}

impl Default for LinePart {
    fn default() -> Self {
        let s = StringParams::default();
        Self {
            length_m: s.full_length_m,
            elements: s.elements,
            diameter_m: s.diameter_m,
            mass_per_length_kgpm: s.mass_per_length_kgpm,
            axial_stiffness_n: s.axial_stiffness_n,
            skin_friction_k: s.skin_friction_k,
            normal_cd: s.normal_cd,
            axial_damping_s: s.axial_damping_s,
            unwinder: None,
        }
    }
}

impl LinePart {
    fn string(&self) -> StringParams {
        let (initial, speed) = match self.unwinder {
            Some(u) => (u.initial_length_m, u.payout_speed_mps),
            None => (self.length_m, 0.0),
        };
        StringParams {
            full_length_m: self.length_m,
            initial_length_m: initial,
            payout_speed_mps: speed,
            elements: self.elements,
            diameter_m: self.diameter_m,
            mass_per_length_kgpm: self.mass_per_length_kgpm,
            axial_stiffness_n: self.axial_stiffness_n,
            skin_friction_k: self.skin_friction_k,
            normal_cd: self.normal_cd,
            axial_damping_s: self.axial_damping_s,
        }
    }
}

/// One part of `flight.train`, written as a one-key map (`- line: {length_m: 30}`).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum TrainPart {
    /// The balloon (first).
    Balloon(BallParams),
    /// A parachute packed under the balloon (second, if any).
    Parachute(ParachuteParams),
    /// A line.
    Line(LinePart),
    /// A passive payload between two lines.
    Payload(PayloadParams),
    /// The radio (last).
    Radio(RadioParams),
}

impl TrainPart {
    fn name(&self) -> &'static str {
        match self {
            Self::Balloon(_) => "balloon",
            Self::Parachute(_) => "parachute",
            Self::Line(_) => "line",
            Self::Payload(_) => "payload",
            Self::Radio(_) => "radio",
        }
    }
}

/// Why a train list cannot be flown.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{key}: {reason}")]
pub struct TrainError {
    /// Where, e.g. `flight.train[3]`.
    pub key: String,
    /// What is wrong, and what would be right.
    pub reason: String,
}

/// The train of the single-line keys, for the migration message.
const MIGRATION: &str = "flight.train replaces flight.balloon, flight.parachute, flight.string \
     and flight.radio: move them into the list (`- balloon: {…}`, `- parachute: {…}`, \
     `- line: {length_m, elements, …, unwinder: {initial_length_m, payout_speed_mps, mass_kg}}`, \
     `- radio: {…}`; balloon.unwinder_mass_kg becomes the line's unwinder.mass_kg)";

impl FlightParams {
    /// Resolves `train` (if given) into the balloon, parachute, top line, radio and the
    /// payload segments, and empties it; a train given together with the single-line keys is
    /// refused with the migration. Idempotent.
    pub fn resolve_train(&mut self) -> Result<(), TrainError> {
        let Some(parts) = self.train.take() else {
            return Ok(());
        };
        let defaults = FlightParams::default();
        if self.balloon != defaults.balloon
            || self.string != defaults.string
            || self.radio != defaults.radio
            || self.parachute != defaults.parachute
            || !self.payloads.is_empty()
        {
            return Err(TrainError {
                key: "flight.train".into(),
                reason: MIGRATION.into(),
            });
        }
        let at = |i: usize| format!("flight.train[{i}]");
        let fail = |i: usize, reason: String| TrainError { key: at(i), reason };
        let expected = "the train reads top to bottom: balloon, an optional parachute, then \
                        lines with payloads between them, the radio last";
        let mut it = parts.iter().enumerate().peekable();
        let Some((_, TrainPart::Balloon(ball))) = it.next() else {
            return Err(fail(0, format!("must be the balloon ({expected})")));
        };
        let mut ball = *ball;
        let mut parachute = None;
        if let Some((_, TrainPart::Parachute(c))) = it.peek() {
            parachute = Some(*c);
            it.next();
        }
        // Lines and payloads alternate, starting and ending with a line; then the radio.
        let mut lines: Vec<(usize, LinePart)> = Vec::new();
        let mut payloads: Vec<PayloadParams> = Vec::new();
        let mut radio = None;
        for (i, part) in it {
            if radio.is_some() {
                return Err(fail(
                    i,
                    format!("{} after the radio ({expected})", part.name()),
                ));
            }
            let want_line = lines.len() == payloads.len();
            match (part, want_line) {
                (TrainPart::Line(l), true) => lines.push((i, *l)),
                (TrainPart::Payload(p), false) => payloads.push(*p),
                (TrainPart::Radio(r), false) => radio = Some((i, *r)),
                (TrainPart::Parachute(_), _) => {
                    return Err(fail(
                        i,
                        "a parachute is flown packed right under the balloon (the second part); \
                         one further down the train is not modelled"
                            .into(),
                    ));
                }
                (p, true) => {
                    return Err(fail(
                        i,
                        format!("{} where a line must join ({expected})", p.name()),
                    ));
                }
                (p, false) => {
                    return Err(fail(
                        i,
                        format!(
                            "{} right below a line: expected a payload or the radio ({expected})",
                            p.name()
                        ),
                    ));
                }
            }
        }
        let Some((_, radio)) = radio else {
            return Err(TrainError {
                key: "flight.train".into(),
                reason: format!("has no radio at its end ({expected})"),
            });
        };
        let (_, top) = lines[0];
        for &(i, l) in &lines[1..] {
            if l.unwinder.is_some() {
                return Err(fail(
                    i,
                    "only the line right under the balloon can be paid out from an unwinder".into(),
                ));
            }
        }
        ball.unwinder_mass_kg = top.unwinder.map_or(0.0, |u| u.mass_kg);
        self.balloon = ball;
        self.parachute = parachute;
        self.string = top.string();
        self.radio = radio;
        self.payloads = payloads
            .iter()
            .zip(&lines[1..])
            .map(|(p, (_, l))| PayloadSegment {
                payload: *p,
                line: l.string(),
            })
            .collect();
        Ok(())
    }

    /// Mass of every line of the train, kg.
    pub fn lines_mass_kg(&self) -> f64 {
        let m = |s: &StringParams| s.mass_per_length_kgpm * s.full_length_m;
        m(&self.string) + self.payloads.iter().map(|p| m(&p.line)).sum::<f64>()
    }

    /// Everything the balloon lifts besides itself, the unwinder and the parachute: radio,
    /// payloads and lines, kg.
    pub fn hanging_mass_kg(&self) -> f64 {
        self.radio.mass_kg
            + self.lines_mass_kg()
            + self.payloads.iter().map(|p| p.payload.mass_kg).sum::<f64>()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(yaml: &str) -> Result<FlightParams, TrainError> {
        let mut p: FlightParams = serde_yaml_ng::from_str(yaml).unwrap();
        p.resolve_train().map(|()| p)
    }

    #[test]
    fn the_default_train_written_as_a_list_is_the_default_flight() {
        let p =
            parse("train:\n- balloon: {}\n- parachute: {}\n- line: {unwinder: {}}\n- radio: {}\n")
                .unwrap();
        assert_eq!(p, FlightParams::default());
    }

    #[test]
    fn a_dual_payload_resolves_into_a_segment_per_payload() {
        let p = parse(
            "train:\n- balloon: {}\n- parachute: {}\n- line: {length_m: 30, unwinder: {}}\n\
             - payload: {mass_kg: 0.5}\n- line: {length_m: 10, elements: 5}\n- radio: {}\n",
        )
        .unwrap();
        assert_eq!(p.string.full_length_m, 30.0);
        assert_eq!(p.string.initial_length_m, 3.0);
        assert_eq!(p.payloads.len(), 1);
        assert_eq!(p.payloads[0].payload.mass_kg, 0.5);
        assert_eq!(p.payloads[0].line.elements, 5);
        assert_eq!(p.payloads[0].line.initial_length_m, 10.0);
        assert_eq!(p.payloads[0].line.payout_speed_mps, 0.0);
    }

    #[test]
    fn trains_out_of_order_are_refused_naming_the_part() {
        for (yaml, key, says) in [
            (
                "train:\n- line: {}\n- radio: {}\n",
                "flight.train[0]",
                "balloon",
            ),
            (
                "train:\n- balloon: {}\n- radio: {}\n",
                "flight.train[1]",
                "line",
            ),
            (
                "train:\n- balloon: {}\n- line: {}\n",
                "flight.train",
                "no radio",
            ),
            (
                "train:\n- balloon: {}\n- line: {}\n- parachute: {}\n- line: {}\n- radio: {}\n",
                "flight.train[2]",
                "packed",
            ),
            (
                "train:\n- balloon: {}\n- line: {}\n- payload: {}\n- line: {unwinder: {}}\n\
                 - radio: {}\n",
                "flight.train[3]",
                "unwinder",
            ),
            (
                "train:\n- balloon: {}\n- line: {}\n- radio: {}\n- line: {}\n",
                "flight.train[3]",
                "after the radio",
            ),
            (
                "string: {elements: 10}\ntrain:\n- balloon: {}\n- line: {}\n- radio: {}\n",
                "flight.train",
                "replaces",
            ),
        ] {
            let e = parse(yaml).unwrap_err();
            assert_eq!(e.key, key, "{yaml}: {e}");
            assert!(e.reason.contains(says), "{yaml}: {e}");
        }
    }
}
