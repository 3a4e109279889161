//! Twin outputs → ROS 2 messages, one function per topic.
//!
//! Every stamp is *simulation* time as UTC: the launch time plus the simulated seconds, so
//! `/clock`, header stamps and MCAP log times share one timebase in every pacing mode.

use crate::link::{LinkBudget, Outcome, Reception, StationFrame};
use crate::msg::builtin_interfaces::Time;
use crate::msg::geometry_msgs::{Point, Pose, Quaternion, Vector3};
use crate::msg::rosgraph_msgs::Clock;
use crate::msg::sensor_msgs::{
    FluidPressure, Imu, NavSatFix, NavSatStatus, RelativeHumidity, Temperature,
};
use crate::msg::std_msgs::Header;
use crate::msg::{
    FlightEvent, FlightState, FrameTruth, LandingEllipse, LandingPrediction, Rs41Frame,
    StationLink, Telemetry,
};
use crate::twin::{BodySample, Event, FrameSample, StateSample};

/// The frame id of everything expressed in the launch frame (x east, y north, z up).
pub const LAUNCH_FRAME: &str = "launch";
/// The frame id of the radio body.
pub const RADIO_FRAME: &str = "radio";

/// Simulation time `t_s` of a flight launched at `launch_utc_ns`, as a ROS time.
pub fn stamp(launch_utc_ns: i64, t_s: f64) -> Time {
    Time::from_nanos(sim_utc_ns(launch_utc_ns, t_s))
}

/// Simulation time as UTC nanoseconds (rounded to whole ns so repeated runs agree).
pub fn sim_utc_ns(launch_utc_ns: i64, t_s: f64) -> i64 {
    launch_utc_ns + (t_s * 1e9).round() as i64
}

fn header(stamp: Time, frame_id: &str) -> Header {
    Header {
        stamp,
        frame_id: frame_id.to_owned(),
    }
}

fn v3(v: [f64; 3]) -> Vector3 {
    Vector3 {
        x: v[0],
        y: v[1],
        z: v[2],
    }
}

fn pose(b: &BodySample) -> Pose {
    let [x, y, z, w] = b.orientation_xyzw;
    Pose {
        position: Point {
            x: b.position_m[0],
            y: b.position_m[1],
            z: b.position_m[2],
        },
        orientation: Quaternion { x, y, z, w },
    }
}

/// `/clock`.
pub fn clock(stamp: Time) -> Clock {
    Clock { clock: stamp }
}

/// `state`: the ground truth.
pub fn flight_state(s: &StateSample, stamp: Time) -> FlightState {
    FlightState {
        header: header(stamp, LAUNCH_FRAME),
        ball_pose: pose(&s.ball),
        ball_velocity_mps: v3(s.ball.velocity_mps),
        ball_acceleration_mps2: v3(s.ball.acceleration_mps2),
        radio_pose: pose(&s.radio),
        radio_velocity_mps: v3(s.radio.velocity_mps),
        radio_acceleration_mps2: v3(s.radio.acceleration_mps2),
        radio_specific_force_mps2: v3(s.radio_specific_force_mps2),
        string_node_positions_m: s
            .string_nodes_m
            .iter()
            .map(|p| Point {
                x: p[0],
                y: p[1],
                z: p[2],
            })
            .collect(),
        string_tensions_n: s.string_tensions_n.clone(),
        string_length_m: s.string_length_m,
        balloon_diameter_m: s.balloon_diameter_m,
        air_density_kgpm3: s.air_density_kgpm3,
        wind_at_ball_mps: v3(s.wind_at_ball_mps),
        link: s
            .link
            .iter()
            .map(|b| station_link(&b.station, &b.budget, StationLink::RECEPTION_NONE, 0))
            .collect(),
    }
}

/// One station's `StationLink`.
fn station_link(station: &str, b: &LinkBudget, reception: u8, byte_errors: usize) -> StationLink {
    StationLink {
        station: station.to_owned(),
        distance_m: b.distance_m,
        elevation_deg: b.elevation_deg,
        horizon_m: b.horizon_m,
        in_view: b.in_view,
        path_loss_db: b.path_loss_db,
        received_power_dbm: b.received_dbm,
        noise_dbm: b.noise_dbm,
        snr_db: b.snr_db,
        reception,
        byte_errors: u32::try_from(byte_errors).unwrap_or(u32::MAX),
    }
}

/// A frame's `StationLink`: its figures and what the station's receiver made of it.
fn frame_station_link(f: &StationFrame) -> StationLink {
    let reception = match f.outcome() {
        Outcome::NotInView => StationLink::RECEPTION_NOT_IN_VIEW,
        Outcome::Clean => StationLink::RECEPTION_CLEAN,
        Outcome::Repaired => StationLink::RECEPTION_REPAIRED,
        Outcome::Undecodable => StationLink::RECEPTION_LOST,
    };
    let errors = match &f.reception {
        Reception::Heard { byte_errors, .. } => *byte_errors,
        Reception::NotInView => 0,
    };
    station_link(&f.station, &f.budget, reception, errors)
}

/// `imu` after REP-145: in the radio's body frame ([`RADIO_FRAME`]), with the body's
/// orientation in the launch frame; angular velocity and specific force (what an accelerometer
/// reads) are rotated from the launch frame into the body. Covariances are all provided (zero),
/// so none starts with the −1 of "not provided".
pub fn imu(s: &StateSample, stamp: Time) -> Imu {
    let [x, y, z, w] = s.radio.orientation_xyzw;
    Imu {
        header: header(stamp, RADIO_FRAME),
        orientation: Quaternion { x, y, z, w },
        orientation_covariance: [0.0; 9],
        angular_velocity: v3(to_body(
            s.radio.orientation_xyzw,
            s.radio.angular_velocity_radps,
        )),
        angular_velocity_covariance: [0.0; 9],
        linear_acceleration: v3(to_body(
            s.radio.orientation_xyzw,
            s.radio_specific_force_mps2,
        )),
        linear_acceleration_covariance: [0.0; 9],
    }
}

/// A launch-frame vector in the frame of a body whose orientation (body to launch frame) is
/// `xyzw`.
pub fn to_body(xyzw: [f64; 4], v: [f64; 3]) -> [f64; 3] {
    let [x, y, z, w] = xyzw;
    let q = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
    let b = q.inverse_transform_vector(&nalgebra::Vector3::from(v));
    [b.x, b.y, b.z]
}

/// `telemetry`: what the frame carries.
pub fn telemetry(f: &FrameSample, stamp: Time) -> Telemetry {
    let t = &f.frame.telemetry;
    Telemetry {
        header: header(stamp, &t.serial),
        frame_number: u32::from(t.frame),
        serial: t.serial.clone(),
        gps_time: Time::from_nanos(t.utc_ns),
        latitude_deg: t.lat_deg,
        longitude_deg: t.lon_deg,
        altitude_m: t.alt_m,
        velocity_east_mps: t.vel_east_mps,
        velocity_north_mps: t.vel_north_mps,
        velocity_up_mps: t.vel_up_mps,
        pressure_hpa: t.pressure_pa.map_or(f64::NAN, |p| p / 100.0),
        temperature_c: t.temperature_c,
        humidity_percent: t.humidity_pct,
        battery_v: t.battery_v,
        satellites: t.satellites,
        frame_peak_acceleration_mps2: t.peak_accel_mps2.unwrap_or(f64::NAN),
        acceleration_limit_exceeded: t.accel_limit_exceeded.unwrap_or(false),
        link: f.link.iter().map(frame_station_link).collect(),
    }
}

/// `fix`: the GPS solution the frame carries.
pub fn nav_sat_fix(f: &FrameSample, stamp: Time) -> NavSatFix {
    let t = &f.frame.telemetry;
    let usable = t.satellites >= 4;
    // The frame carries pDOP, not a covariance; an approximate diagonal from a 3 m
    // horizontal / 5 m vertical user range error is what ground software expects.
    NavSatFix {
        header: header(stamp, RADIO_FRAME),
        status: NavSatStatus {
            status: if usable {
                NavSatStatus::STATUS_FIX
            } else {
                NavSatStatus::STATUS_NO_FIX
            },
            service: NavSatStatus::SERVICE_GPS,
        },
        latitude: t.lat_deg,
        longitude: t.lon_deg,
        altitude: t.alt_m,
        position_covariance: [9.0, 0.0, 0.0, 0.0, 9.0, 0.0, 0.0, 0.0, 25.0],
        position_covariance_type: 2,
    }
}

/// `pressure` (Pa), none for a sonde without a pressure sensor.
pub fn pressure(f: &FrameSample, stamp: Time) -> Option<FluidPressure> {
    f.frame.telemetry.pressure_pa.map(|p| FluidPressure {
        header: header(stamp, RADIO_FRAME),
        fluid_pressure: p,
        variance: 0.0,
    })
}

/// `temperature` (°C).
pub fn temperature(f: &FrameSample, stamp: Time) -> Temperature {
    Temperature {
        header: header(stamp, RADIO_FRAME),
        temperature: f.frame.telemetry.temperature_c,
        variance: 0.0,
    }
}

/// `humidity` (0..1, as `sensor_msgs/RelativeHumidity` defines it).
pub fn humidity(f: &FrameSample, stamp: Time) -> RelativeHumidity {
    RelativeHumidity {
        header: header(stamp, RADIO_FRAME),
        relative_humidity: f.frame.telemetry.humidity_pct / 100.0,
        variance: 0.0,
    }
}

/// `downlink`: the frame bytes (descrambled, as decoders see them after de-whitening).
pub fn rs41_frame(f: &FrameSample, stamp: Time) -> Rs41Frame {
    Rs41Frame {
        header: header(stamp, &f.frame.telemetry.serial),
        frame_number: u32::from(f.frame.telemetry.frame),
        extended: f.frame.bytes.len() > 320,
        data: f.frame.bytes.clone(),
    }
}

/// `frame_truth`: the radio's acceleration over the frame's window, for scoring flaggers.
pub fn frame_truth(f: &FrameSample, stamp: Time) -> FrameTruth {
    let a = &f.accel_truth;
    FrameTruth {
        header: header(stamp, &f.frame.telemetry.serial),
        frame_number: u32::from(f.frame.telemetry.frame),
        window_start_s: a.start_s,
        window_end_s: a.end_s,
        samples: u32::try_from(a.samples).unwrap_or(u32::MAX),
        specific_force_limit_mps2: a.limits.specific_force_mps2,
        specific_force_peak_mps2: a.specific_force.peak_mps2,
        specific_force_peak_time_s: a.specific_force.peak_t_s,
        specific_force_exceeded: a.specific_force.exceeded,
        specific_force_time_above_s: a.specific_force.time_above_s,
        kinematic_limit_mps2: a.limits.kinematic_mps2,
        kinematic_peak_mps2: a.kinematic.peak_mps2,
        kinematic_peak_time_s: a.kinematic.peak_t_s,
        kinematic_exceeded: a.kinematic.exceeded,
        kinematic_time_above_s: a.kinematic.time_above_s,
    }
}

/// `events`.
pub fn flight_event(event: &Event, stamp: Time) -> FlightEvent {
    let (kind, peak, detail) = match event {
        Event::Launch => (FlightEvent::LAUNCH, f64::NAN, "launch".to_owned()),
        Event::StringDeployed { length_m } => (
            FlightEvent::STRING_DEPLOYED,
            f64::NAN,
            format!("string deployed to {length_m:.2} m"),
        ),
        Event::AccelLimitExceeded { limit_mps2 } => (
            FlightEvent::ACCEL_LIMIT_EXCEEDED,
            f64::NAN,
            format!("acceleration above the limit of {limit_mps2:.2} m/s²"),
        ),
        Event::AccelLimitCleared { start_s, peak_mps2 } => (
            FlightEvent::ACCEL_LIMIT_CLEARED,
            *peak_mps2,
            format!(
                "acceleration back under the limit; exceedance from t = {start_s:.3} s, peak {peak_mps2:.2} m/s²"
            ),
        ),
        Event::Burst {
            altitude_m,
            diameter_m,
        } => (
            FlightEvent::BURST,
            f64::NAN,
            format!("burst at {altitude_m:.0} m, diameter {diameter_m:.2} m"),
        ),
        Event::ParachuteOpen { altitude_m } => (
            FlightEvent::PARACHUTE_OPEN,
            f64::NAN,
            format!("parachute open at {altitude_m:.0} m"),
        ),
        Event::LineBreak {
            element,
            altitude_m,
        } => (
            FlightEvent::LINE_BREAK,
            f64::NAN,
            format!("line broke at element {element} from the radio, radio at {altitude_m:.0} m"),
        ),
        Event::Landed {
            position_m: [x, y, z],
            touchdown_speed_mps,
        } => (
            FlightEvent::LANDED,
            f64::NAN,
            format!(
                "landed at ({x:.0}, {y:.0}, {z:.0}) m from the launch point, touchdown speed \
                 {touchdown_speed_mps:.2} m/s"
            ),
        ),
        Event::WindRejected { reason } => (FlightEvent::WIND_REJECTED, f64::NAN, reason.clone()),
        Event::Shutdown { reason } => (FlightEvent::SHUTDOWN, f64::NAN, reason.clone()),
    };
    FlightEvent {
        header: header(stamp, LAUNCH_FRAME),
        kind,
        peak_acceleration_mps2: peak,
        detail,
    }
}

/// `prediction`: an ensemble's burst and landing, in the launch frame and WGS84. Figures no
/// member reached are NaN.
pub fn landing_prediction(
    r: &crate::node::prediction::PredictionResult,
    stamp: Time,
) -> LandingPrediction {
    let p = &r.prediction;
    let (burst_alt, burst_alt_sd) = mean_sd(p.burst_altitude_m);
    let (burst_t, _) = mean_sd(p.burst_time_s);
    let (land_t, land_t_sd) = mean_sd(p.landing_time_s);
    let ellipse = |e: Option<&crate::predict::Ellipse>, probability: f64| match e {
        Some(e) => LandingEllipse {
            probability: e.probability,
            semi_major_m: e.semi_major_m,
            semi_minor_m: e.semi_minor_m,
            major_axis_bearing_deg: e.major_axis_bearing_deg,
            half_extent_lat_deg: e.half_extent_lat_deg,
            half_extent_lon_deg: e.half_extent_lon_deg,
        },
        None => LandingEllipse {
            probability,
            semi_major_m: f64::NAN,
            semi_minor_m: f64::NAN,
            major_axis_bearing_deg: f64::NAN,
            half_extent_lat_deg: f64::NAN,
            half_extent_lon_deg: f64::NAN,
        },
    };
    let l = p.landing.as_ref();
    let nan_or = |f: fn(&crate::predict::LandingSpread) -> f64| l.map_or(f64::NAN, f);
    LandingPrediction {
        header: header(stamp, LAUNCH_FRAME),
        start_time_s: r.start_time_s,
        members: p.runs as u32,
        landed: p.landed as u32,
        burst_ahead: r.burst_ahead,
        burst_altitude_mean_m: burst_alt,
        burst_altitude_sd_m: burst_alt_sd,
        burst_time_mean_s: burst_t,
        landing_time_mean_s: land_t,
        landing_time_sd_s: land_t_sd,
        landing_latitude_deg: nan_or(|l| l.mean_lat_deg),
        landing_longitude_deg: nan_or(|l| l.mean_lon_deg),
        landing_east_m: nan_or(|l| l.mean_east_m),
        landing_north_m: nan_or(|l| l.mean_north_m),
        landing_sd_east_m: nan_or(|l| l.sd_east_m),
        landing_sd_north_m: nan_or(|l| l.sd_north_m),
        landing_correlation: nan_or(|l| l.correlation),
        ellipse_50: ellipse(l.map(|l| &l.ellipse_50), 0.5),
        ellipse_95: ellipse(l.map(|l| &l.ellipse_95), 0.95),
    }
}

fn mean_sd(s: Option<crate::predict::Spread>) -> (f64, f64) {
    s.map_or((f64::NAN, f64::NAN), |s| (s.mean, s.sd))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stamps_add_simulation_time_to_the_launch_time() {
        let t = stamp(1_780_313_400_000_000_000, 12.25);
        assert_eq!(t.sec, 1_780_313_412);
        assert_eq!(t.nanosec, 250_000_000);
    }

    #[test]
    fn humidity_is_a_fraction_and_pressure_in_pascal() {
        use crate::downlink::encoder::{EncodedFrame, SondeTruth, Telemetry as Tm};
        use crate::downlink::gps::GpsTime;
        let carried = Tm {
            frame: 7,
            serial: "S1234567".into(),
            utc_ns: 0,
            gps_time: GpsTime::from_utc_ns(0),
            lat_deg: 60.0,
            lon_deg: 23.0,
            alt_m: 1000.0,
            vel_east_mps: 1.0,
            vel_north_mps: 2.0,
            vel_up_mps: 5.0,
            temperature_c: -3.0,
            humidity_pct: 55.0,
            pressure_pa: Some(90_000.0),
            battery_v: 2.9,
            satellites: 9,
            in_flight: true,
            descending: false,
            peak_accel_mps2: Some(3.5),
            accel_limit_exceeded: Some(true),
        };
        let f = FrameSample {
            t_s: 7.0,
            frame: EncodedFrame {
                bytes: vec![0; 320],
                telemetry: carried,
            },
            truth: SondeTruth {
                utc_ns: 0,
                position_enu_m: [0.0; 3],
                velocity_enu_mps: [0.0; 3],
                temperature_k: 270.0,
                pressure_pa: 90_000.0,
                in_flight: true,
                descending: false,
                xdata: None,
            },
            accel_truth: Default::default(),
            link: Vec::new(),
        };
        let s = stamp(0, 7.0);
        assert_eq!(humidity(&f, s).relative_humidity, 0.55);
        assert_eq!(pressure(&f, s).unwrap().fluid_pressure, 90_000.0);
        let tm = telemetry(&f, s);
        assert_eq!(tm.pressure_hpa, 900.0);
        assert!(tm.acceleration_limit_exceeded);
        assert_eq!(tm.frame_peak_acceleration_mps2, 3.5);
        assert!(!rs41_frame(&f, s).extended);
    }
}
