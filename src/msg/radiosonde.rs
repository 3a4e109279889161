//! `radiosonde_msgs`: the node's own messages, mirroring `msg/radiosonde_msgs/msg/*.msg`.

use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::builtin_interfaces::Time;
use super::geometry_msgs::{Point, Pose, Vector3};
use super::ros_message;
use super::std_msgs::Header;

/// `radiosonde_msgs/msg/Telemetry`: one transmitted RS41 frame's content.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Telemetry {
    pub header: Header,
    pub frame_number: u32,
    pub serial: String,
    pub gps_time: Time,
    pub latitude_deg: f64,
    pub longitude_deg: f64,
    pub altitude_m: f64,
    pub velocity_east_mps: f64,
    pub velocity_north_mps: f64,
    pub velocity_up_mps: f64,
    pub pressure_hpa: f64,
    pub temperature_c: f64,
    pub humidity_percent: f64,
    pub battery_v: f64,
    pub satellites: u8,
    pub frame_peak_acceleration_mps2: f64,
    pub acceleration_limit_exceeded: bool,
    pub link: Vec<StationLink>,
}

/// `radiosonde_msgs/msg/StationLink`: one ground station's link to the sonde.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct StationLink {
    pub station: String,
    pub distance_m: f64,
    pub elevation_deg: f64,
    pub horizon_m: f64,
    pub in_view: bool,
    pub path_loss_db: f64,
    pub received_power_dbm: f64,
    pub noise_dbm: f64,
    pub snr_db: f64,
    pub reception: u8,
    pub byte_errors: u32,
}

impl StationLink {
    pub const RECEPTION_NONE: u8 = 0;
    pub const RECEPTION_NOT_IN_VIEW: u8 = 1;
    pub const RECEPTION_CLEAN: u8 = 2;
    pub const RECEPTION_REPAIRED: u8 = 3;
    pub const RECEPTION_LOST: u8 = 4;
}

/// `radiosonde_msgs/msg/LandingEllipse`: a confidence ellipse of predicted landing points.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct LandingEllipse {
    pub probability: f64,
    pub semi_major_m: f64,
    pub semi_minor_m: f64,
    pub major_axis_bearing_deg: f64,
    pub half_extent_lat_deg: f64,
    pub half_extent_lon_deg: f64,
}

/// `radiosonde_msgs/msg/LandingPrediction`: burst and landing as an ensemble predicts them.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct LandingPrediction {
    pub header: Header,
    pub start_time_s: f64,
    pub members: u32,
    pub landed: u32,
    pub burst_ahead: bool,
    pub burst_altitude_mean_m: f64,
    pub burst_altitude_sd_m: f64,
    pub burst_time_mean_s: f64,
    pub landing_time_mean_s: f64,
    pub landing_time_sd_s: f64,
    pub landing_latitude_deg: f64,
    pub landing_longitude_deg: f64,
    pub landing_east_m: f64,
    pub landing_north_m: f64,
    pub landing_sd_east_m: f64,
    pub landing_sd_north_m: f64,
    pub landing_correlation: f64,
    pub ellipse_50: LandingEllipse,
    pub ellipse_95: LandingEllipse,
}

/// `radiosonde_msgs/msg/Rs41Frame`: the downlink frame bytes.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Rs41Frame {
    pub header: Header,
    pub frame_number: u32,
    pub data: Vec<u8>,
    pub extended: bool,
}

/// `radiosonde_msgs/msg/FlightState`: ground truth of the flight.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct FlightState {
    pub header: Header,
    pub ball_pose: Pose,
    pub ball_velocity_mps: Vector3,
    pub ball_acceleration_mps2: Vector3,
    pub radio_pose: Pose,
    pub radio_velocity_mps: Vector3,
    pub radio_acceleration_mps2: Vector3,
    pub radio_specific_force_mps2: Vector3,
    pub string_node_positions_m: Vec<Point>,
    pub string_tensions_n: Vec<f64>,
    pub string_length_m: f64,
    pub balloon_diameter_m: f64,
    pub air_density_kgpm3: f64,
    pub wind_at_ball_mps: Vector3,
    pub link: Vec<StationLink>,
}

/// `radiosonde_msgs/msg/FlightEvent`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct FlightEvent {
    pub header: Header,
    pub kind: u8,
    pub peak_acceleration_mps2: f64,
    pub detail: String,
}

impl FlightEvent {
    pub const LAUNCH: u8 = 0;
    pub const STRING_DEPLOYED: u8 = 1;
    pub const ACCEL_LIMIT_EXCEEDED: u8 = 2;
    pub const ACCEL_LIMIT_CLEARED: u8 = 3;
    pub const BURST: u8 = 4;
    pub const WIND_REJECTED: u8 = 5;
    pub const SHUTDOWN: u8 = 6;
    pub const PARACHUTE_OPEN: u8 = 7;
    pub const LANDED: u8 = 8;
    pub const LINE_BREAK: u8 = 9;
}

/// `radiosonde_msgs/msg/FrameTruth`: one frame's acceleration truth, for scoring flaggers.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct FrameTruth {
    pub header: Header,
    pub frame_number: u32,
    pub window_start_s: f64,
    pub window_end_s: f64,
    pub samples: u32,
    pub specific_force_limit_mps2: f64,
    pub specific_force_peak_mps2: f64,
    pub specific_force_peak_time_s: f64,
    pub specific_force_exceeded: bool,
    pub specific_force_time_above_s: f64,
    pub kinematic_limit_mps2: f64,
    pub kinematic_peak_mps2: f64,
    pub kinematic_peak_time_s: f64,
    pub kinematic_exceeded: bool,
    pub kinematic_time_above_s: f64,
}

/// `radiosonde_msgs/msg/FrameFlag`: a flagger's verdict on one frame.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct FrameFlag {
    pub header: Header,
    pub frame_number: u32,
    pub flagged: bool,
}

/// `radiosonde_msgs/msg/WindField`: a vertical profile of the wind.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct WindField {
    pub header: Header,
    pub altitude_m: Vec<f64>,
    pub u_mps: Vec<f64>,
    pub v_mps: Vec<f64>,
    pub w_mps: Vec<f64>,
    pub gust_intensity_mps: f64,
}

/// Why a [`WindField`] is refused; the rules are those documented in `WindField.msg`.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum WindFieldError {
    #[error("wind field has no levels")]
    Empty,
    #[error("wind field: {field} has {len} values, altitude_m has {levels}")]
    LengthMismatch {
        field: &'static str,
        len: usize,
        levels: usize,
    },
    #[error("wind field: {field}[{index}] = {value} is not finite")]
    NotFinite {
        field: &'static str,
        index: usize,
        value: f64,
    },
    #[error("wind field: altitude_m[{index}] = {value} m is not above the level below ({below} m)")]
    NotIncreasing {
        index: usize,
        value: f64,
        below: f64,
    },
    #[error("wind field: {field}[{index}] = {value} m/s exceeds the bound of {bound_mps} m/s")]
    TooFast {
        field: &'static str,
        index: usize,
        value: f64,
        bound_mps: f64,
    },
    #[error("wind field: gust_intensity_mps = {value} is infinite")]
    GustInfinite { value: f64 },
    #[error("wind field: gust_intensity_mps = {value} m/s exceeds the bound of {bound_mps} m/s")]
    GustTooStrong { value: f64, bound_mps: f64 },
    #[error("wind field: {levels} levels exceeds the bound of {bound} levels")]
    TooManyLevels { levels: usize, bound: usize },
    #[error("wind field: altitude_m[{index}] = {value} m is outside [{min_m}, {max_m}] m")]
    AltitudeOutOfRange {
        index: usize,
        value: f64,
        min_m: f64,
        max_m: f64,
    },
}

impl WindField {
    /// `MAX_HORIZONTAL_SPEED_MPS` of the `.msg`: bound on |u| and |v| (and on the horizontal speed).
    pub const MAX_HORIZONTAL_SPEED_MPS: f64 = 150.0;
    /// `MAX_VERTICAL_SPEED_MPS` of the `.msg`: bound on |w|.
    pub const MAX_VERTICAL_SPEED_MPS: f64 = 30.0;
    /// Bound on `gust_intensity_mps` (RMS gust speed): the strongest turbulence a sonde meets
    /// in a thunderstorm is a few m/s RMS; beyond this the gust field only slows the solver
    /// (100 m/s took the node from 5× to 1.5× real time) or breaks it (1e6 m/s).
    pub const MAX_GUST_INTENSITY_MPS: f64 = 15.0;
    /// Bound on the number of levels: weather-model soundings have one to two hundred; the
    /// interpolation's cost and the recording's size grow with it.
    pub const MAX_LEVELS: usize = 2048;
    /// Bound on the CDR bytes of one message (checked before decoding): four arrays of
    /// [`Self::MAX_LEVELS`] doubles, a header and slack.
    pub const MAX_MESSAGE_BYTES: usize = 4 * 8 * Self::MAX_LEVELS + 4096;
    /// Lowest altitude a level may have, m (the Dead Sea shore is at −430 m).
    pub const MIN_ALTITUDE_M: f64 = -1000.0;
    /// Highest altitude a level may have, m (latex balloons burst below 50 km).
    pub const MAX_ALTITUDE_M: f64 = 100_000.0;

    /// Checks the rules of `WindField.msg`.
    pub fn validate(&self) -> Result<(), WindFieldError> {
        let levels = self.altitude_m.len();
        if levels == 0 {
            return Err(WindFieldError::Empty);
        }
        if levels > Self::MAX_LEVELS {
            return Err(WindFieldError::TooManyLevels {
                levels,
                bound: Self::MAX_LEVELS,
            });
        }
        let columns: [(&'static str, &[f64]); 3] = [
            ("u_mps", &self.u_mps),
            ("v_mps", &self.v_mps),
            ("w_mps", &self.w_mps),
        ];
        for (field, values) in columns {
            let optional = field == "w_mps" && values.is_empty();
            if values.len() != levels && !optional {
                return Err(WindFieldError::LengthMismatch {
                    field,
                    len: values.len(),
                    levels,
                });
            }
        }
        for (field, values) in
            std::iter::once(("altitude_m", self.altitude_m.as_slice())).chain(columns)
        {
            if let Some((index, &value)) = values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
                return Err(WindFieldError::NotFinite {
                    field,
                    index,
                    value,
                });
            }
        }
        if let Some((index, &value)) = self
            .altitude_m
            .iter()
            .enumerate()
            .find(|(_, a)| !(Self::MIN_ALTITUDE_M..=Self::MAX_ALTITUDE_M).contains(*a))
        {
            return Err(WindFieldError::AltitudeOutOfRange {
                index,
                value,
                min_m: Self::MIN_ALTITUDE_M,
                max_m: Self::MAX_ALTITUDE_M,
            });
        }
        for (index, pair) in self.altitude_m.windows(2).enumerate() {
            if pair[1] <= pair[0] {
                return Err(WindFieldError::NotIncreasing {
                    index: index + 1,
                    value: pair[1],
                    below: pair[0],
                });
            }
        }
        for index in 0..levels {
            let (u, v) = (self.u_mps[index], self.v_mps[index]);
            for (field, value) in [("u_mps", u), ("v_mps", v), ("|u,v|", u.hypot(v))] {
                if value.abs() > Self::MAX_HORIZONTAL_SPEED_MPS {
                    return Err(WindFieldError::TooFast {
                        field,
                        index,
                        value,
                        bound_mps: Self::MAX_HORIZONTAL_SPEED_MPS,
                    });
                }
            }
            if let Some(&w) = self.w_mps.get(index)
                && w.abs() > Self::MAX_VERTICAL_SPEED_MPS
            {
                return Err(WindFieldError::TooFast {
                    field: "w_mps",
                    index,
                    value: w,
                    bound_mps: Self::MAX_VERTICAL_SPEED_MPS,
                });
            }
        }
        if self.gust_intensity_mps.is_infinite() {
            return Err(WindFieldError::GustInfinite {
                value: self.gust_intensity_mps,
            });
        }
        if self.gust_intensity_mps > Self::MAX_GUST_INTENSITY_MPS {
            return Err(WindFieldError::GustTooStrong {
                value: self.gust_intensity_mps,
                bound_mps: Self::MAX_GUST_INTENSITY_MPS,
            });
        }
        Ok(())
    }

    /// The gust intensity to apply, or `None` to keep the current gusts (negative or NaN).
    pub fn gust_intensity(&self) -> Option<f64> {
        (self.gust_intensity_mps >= 0.0).then_some(self.gust_intensity_mps)
    }
}

ros_message!(Telemetry, "radiosonde_msgs/msg/Telemetry");
ros_message!(Rs41Frame, "radiosonde_msgs/msg/Rs41Frame");
ros_message!(FlightState, "radiosonde_msgs/msg/FlightState");
ros_message!(FlightEvent, "radiosonde_msgs/msg/FlightEvent");
ros_message!(WindField, "radiosonde_msgs/msg/WindField");
ros_message!(FrameTruth, "radiosonde_msgs/msg/FrameTruth");
ros_message!(FrameFlag, "radiosonde_msgs/msg/FrameFlag");
ros_message!(StationLink, "radiosonde_msgs/msg/StationLink");
ros_message!(LandingEllipse, "radiosonde_msgs/msg/LandingEllipse");
ros_message!(LandingPrediction, "radiosonde_msgs/msg/LandingPrediction");

#[cfg(test)]
mod tests {
    use super::*;

    fn good() -> WindField {
        WindField {
            altitude_m: vec![0.0, 1000.0, 5000.0],
            u_mps: vec![1.0, 5.0, 20.0],
            v_mps: vec![0.0, -2.0, 3.0],
            w_mps: vec![],
            gust_intensity_mps: f64::NAN,
            ..WindField::default()
        }
    }

    #[test]
    fn wind_field_rules() {
        assert_eq!(good().validate(), Ok(()));
        assert_eq!(good().gust_intensity(), None);
        let mut w = good();
        w.altitude_m[2] = 1000.0;
        assert!(matches!(
            w.validate(),
            Err(WindFieldError::NotIncreasing { index: 2, .. })
        ));
        let mut w = good();
        w.v_mps[1] = f64::INFINITY;
        assert!(matches!(
            w.validate(),
            Err(WindFieldError::NotFinite {
                field: "v_mps",
                index: 1,
                ..
            })
        ));
        let mut w = good();
        w.u_mps[0] = 151.0;
        assert!(matches!(
            w.validate(),
            Err(WindFieldError::TooFast { field: "u_mps", .. })
        ));
        let mut w = good();
        w.u_mps[0] = 110.0;
        w.v_mps[0] = 110.0;
        assert!(matches!(
            w.validate(),
            Err(WindFieldError::TooFast { field: "|u,v|", .. })
        ));
        let mut w = good();
        w.w_mps = vec![0.0, 31.0, 0.0];
        assert!(matches!(
            w.validate(),
            Err(WindFieldError::TooFast { field: "w_mps", .. })
        ));
        let mut w = good();
        w.w_mps = vec![0.0];
        assert!(matches!(
            w.validate(),
            Err(WindFieldError::LengthMismatch { field: "w_mps", .. })
        ));
        assert_eq!(WindField::default().validate(), Err(WindFieldError::Empty));
    }

    #[test]
    fn gust_1e6_and_gust_100_are_refused() {
        for g in [1e6, 100.0, 15.01] {
            let mut w = good();
            w.gust_intensity_mps = g;
            assert!(
                matches!(w.validate(), Err(WindFieldError::GustTooStrong { .. })),
                "{g}"
            );
        }
        let mut w = good();
        w.gust_intensity_mps = WindField::MAX_GUST_INTENSITY_MPS;
        assert_eq!(w.validate(), Ok(()));
    }

    #[test]
    fn a_million_levels_are_refused_before_they_are_scanned() {
        let n = 1_000_000;
        let w = WindField {
            altitude_m: (0..n).map(f64::from).collect(),
            u_mps: vec![0.0; n as usize],
            v_mps: vec![0.0; n as usize],
            ..good()
        };
        assert!(matches!(
            w.validate(),
            Err(WindFieldError::TooManyLevels {
                levels: 1_000_000,
                ..
            })
        ));
        let mut w = good();
        w.altitude_m[2] = 1e300;
        assert!(matches!(
            w.validate(),
            Err(WindFieldError::AltitudeOutOfRange { index: 2, .. })
        ));
    }
}
