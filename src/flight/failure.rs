//! A failure of the train: the line breaking at a configured time (`flight.failure`).
//!
//! From the break on, one string element carries no force at all (no tension, no drag, no
//! added mass of the air): the radio and the line below it fall free, the balloon and the line
//! above it rise freed. The element's two ends keep their lumped masses, so each piece stays a
//! chain of bodies and nodes with inertia and the equations stay regular. The break is pure
//! and deterministic: an instant of simulation time the slabs end on, never a random draw. The
//! unwinder, if still paying out, goes on lengthening the rest length of both pieces (a break
//! is meant to be configured after the string's deployment).

use serde::Deserialize;

use super::FlightError;

/// The failure to fly (`flight.failure`; by default none).
#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FailureParams {
    /// When the line breaks, s of simulation time (default: `null`, never).
    pub line_break_at_s: Option<f64>,
    /// The element that breaks, counted from the radio's end: 0 is the element at the radio,
    /// N − 1 the one at the balloon (default: `null`, the middle element N/2).
    pub line_break_element: Option<usize>,
}

impl FailureParams {
    /// Checks the break against a string of `elements` elements.
    pub fn validate(&self, elements: usize) -> Result<(), FlightError> {
        if let Some(t) = self.line_break_at_s {
            if !(t.is_finite() && t >= 0.0) {
                return Err(FlightError::InvalidParameter {
                    key: "failure.line_break_at_s",
                    value: t,
                    requirement: "must be finite and >= 0 (or null: no break)",
                });
            }
        }
        if let Some(e) = self.line_break_element {
            if e >= elements {
                return Err(FlightError::InvalidParameter {
                    key: "failure.line_break_element",
                    value: e as f64,
                    requirement: "must be below the number of line elements (every line of the train, counted from the radio)",
                });
            }
        }
        Ok(())
    }

    /// The element that breaks on a string of `elements` elements.
    pub fn element(&self, elements: usize) -> usize {
        self.line_break_element.unwrap_or(elements / 2)
    }
}

/// A line that has broken.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineBreak {
    /// When, s.
    pub time_s: f64,
    /// The element that carries nothing, from the radio's end.
    pub element: usize,
}

/// Whether string element `element` still carries force.
pub fn carries_force(broken: Option<LineBreak>, element: usize) -> bool {
    broken.is_none_or(|b| b.element != element)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_middle_element_breaks_unless_one_is_named() {
        let p = FailureParams {
            line_break_at_s: Some(10.0),
            line_break_element: None,
        };
        assert_eq!(p.element(10), 5);
        assert!(p.validate(10).is_ok());
        let named = FailureParams {
            line_break_element: Some(0),
            ..p
        };
        assert_eq!(named.element(10), 0);
        let b = Some(LineBreak {
            time_s: 10.0,
            element: 5,
        });
        assert!(!carries_force(b, 5) && carries_force(b, 4) && carries_force(None, 5));
    }

    #[test]
    fn a_bad_break_names_its_key() {
        let late = FailureParams {
            line_break_at_s: Some(f64::NAN),
            line_break_element: None,
        };
        assert!(
            late.validate(10)
                .unwrap_err()
                .to_string()
                .contains("line_break_at_s")
        );
        let outside = FailureParams {
            line_break_at_s: Some(1.0),
            line_break_element: Some(10),
        };
        let err = outside.validate(10).unwrap_err().to_string();
        assert!(err.contains("failure.line_break_element = 10"), "{err}");
    }
}
