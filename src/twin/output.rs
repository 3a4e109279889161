//! What the twin produces: ground-truth state samples, RS41 frames with their telemetry, and
//! flight events, each stamped with simulation time.

use crate::downlink::encoder::{EncodedFrame, SondeTruth};
use crate::flagging::truth::FrameTruth;

/// Pose and motion of one rigid body in the launch frame (x east, y north, z up, m).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct BodySample {
    /// Mass-centre position, m.
    pub position_m: [f64; 3],
    /// Orientation as a unit quaternion (x, y, z, w), body to launch frame.
    pub orientation_xyzw: [f64; 4],
    /// Velocity, m/s.
    pub velocity_mps: [f64; 3],
    /// Acceleration, m/s².
    pub acceleration_mps2: [f64; 3],
    /// Angular velocity in the launch frame, rad/s.
    pub angular_velocity_radps: [f64; 3],
}

/// The whole system at one instant: the ground truth.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StateSample {
    /// Simulation time, s.
    pub t_s: f64,
    /// The balloon.
    pub ball: BodySample,
    /// The radio.
    pub radio: BodySample,
    /// What an accelerometer on the radio reads (acceleration minus gravity), m/s².
    pub radio_specific_force_mps2: [f64; 3],
    /// String node positions from the ball end to the radio end, m.
    pub string_nodes_m: Vec<[f64; 3]>,
    /// Tension of each string element, ball end first, N.
    pub string_tensions_n: Vec<f64>,
    /// Deployed string length, m.
    pub string_length_m: f64,
    /// Balloon diameter, m.
    pub balloon_diameter_m: f64,
    /// Air density at the ball, kg/m³.
    pub air_density_kgpm3: f64,
    /// Wind at the ball, m/s.
    pub wind_at_ball_mps: [f64; 3],
    /// Each ground station's link figures now (`link.stations`; empty without).
    pub link: Vec<crate::link::StationBudget>,
}

/// One RS41 frame and the truth it was made from.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameSample {
    /// Simulation time the frame is stamped with, s.
    pub t_s: f64,
    /// The frame bytes and the telemetry they carry (with the frame's peak acceleration and
    /// acceleration-limit flag filled in).
    pub frame: EncodedFrame,
    /// The truth at the frame's instant.
    pub truth: SondeTruth,
    /// The radio's acceleration over the frame's window (the second before its stamp), for
    /// scoring flaggers; published on its own topic, never in the downlink.
    pub accel_truth: FrameTruth,
    /// What each ground station made of the frame (`link.stations`; empty without).
    pub link: Vec<crate::link::StationFrame>,
}

/// Something that happened during the flight.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// The flight started.
    Launch,
    /// The string reached its full length.
    StringDeployed {
        /// Length, m.
        length_m: f64,
    },
    /// The radio's acceleration went above the limit.
    AccelLimitExceeded {
        /// The limit, m/s².
        limit_mps2: f64,
    },
    /// The radio's acceleration came back under the limit.
    AccelLimitCleared {
        /// When the exceedance started, s.
        start_s: f64,
        /// Peak magnitude during the exceedance, m/s².
        peak_mps2: f64,
    },
    /// The balloon burst.
    Burst {
        /// Altitude of the ball above the launch point, m.
        altitude_m: f64,
        /// Balloon diameter at burst, m.
        diameter_m: f64,
    },
    /// The parachute is fully open.
    ParachuteOpen {
        /// Altitude of the top body above the launch point, m.
        altitude_m: f64,
    },
    /// The line broke (`flight.failure`): the radio and the line below fall free.
    LineBreak {
        /// The element that broke, from the radio's end.
        element: usize,
        /// Altitude of the radio above the launch point, m.
        altitude_m: f64,
    },
    /// The radio touched the ground.
    Landed {
        /// The radio's position (east, north, up from the launch point), m.
        position_m: [f64; 3],
        /// Its speed at touchdown, m/s.
        touchdown_speed_mps: f64,
    },
    /// A wind field was rejected; the flight goes on with the last good one.
    WindRejected {
        /// Why.
        reason: String,
    },
    /// The node is shutting down.
    Shutdown {
        /// Why (`SIGINT`, `duration reached`, …).
        reason: String,
    },
}

/// One output of the twin, in simulation-time order.
#[derive(Debug, Clone, PartialEq)]
pub enum Output {
    /// Ground-truth state at the state rate.
    State(Box<StateSample>),
    /// One frame per second of simulation time.
    Frame(Box<FrameSample>),
    /// An event at simulation time `t_s`.
    Event {
        /// Simulation time, s.
        t_s: f64,
        /// What happened.
        event: Event,
    },
}

impl Output {
    /// Simulation time of the output, s.
    pub fn t_s(&self) -> f64 {
        match self {
            Output::State(s) => s.t_s,
            Output::Frame(f) => f.t_s,
            Output::Event { t_s, .. } => *t_s,
        }
    }
}
