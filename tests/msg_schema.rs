//! Message schemas: the Rust structs against `msg/`, type hashes against published values,
//! CDR round trips.

use serde_reflection::{ContainerFormat, Format, Registry as Traced, Tracer, TracerConfig};
use sondetwin::msg::definition::{Arity, BaseType, Primitive};
use sondetwin::msg::{
    FlightEvent, FlightState, FrameFlag, FrameTruth, LandingEllipse, LandingPrediction, Registry,
    RosMessage, Rs41Frame, StationLink, Telemetry, WindField, builtin_interfaces, geometry_msgs,
    rosgraph_msgs, sensor_msgs, std_msgs, tf2_msgs, visualization_msgs,
};

/// RIHS01 values published for ROS 2 Jazzy (from `shared/reference/ros2-zenoh-mcap.md`).
const PUBLISHED_HASHES: &[(&str, &str)] = &[
    (
        "sensor_msgs/msg/NavSatFix",
        "RIHS01_62223ab3fe210a15976021da7afddc9e200dc9ec75231c1b6a557fc598a65404",
    ),
    (
        "sensor_msgs/msg/NavSatStatus",
        "RIHS01_d1ed3befa628e09571bd273b888ba1c1fd187c9a5e0006b385d7e5e9095a3204",
    ),
    (
        "sensor_msgs/msg/Imu",
        "RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b",
    ),
    (
        "sensor_msgs/msg/FluidPressure",
        "RIHS01_22dfb2b145a0bd5a31a1ac3882a1b32148b51d9b2f3bab250290d66f3595bc32",
    ),
    (
        "sensor_msgs/msg/Temperature",
        "RIHS01_72514a14126ab9f8a9abec974c78e5610a367b59db5da355ff1fb982d5bad4b8",
    ),
    (
        "sensor_msgs/msg/RelativeHumidity",
        "RIHS01_8687c99b4fb393cb2e545e407b5ea7fd0b5d8960bcd849a0f86c544740138839",
    ),
    (
        "std_msgs/msg/Header",
        "RIHS01_f49fb3ae2cf070f793645ff749683ac6b06203e41c891e17701b1cb597ce6a01",
    ),
    (
        "builtin_interfaces/msg/Time",
        "RIHS01_b106235e25a4c5ed35098aa0a61a3ee9c9b18d197f398b0e4206cea9acf9c197",
    ),
    (
        "rosgraph_msgs/msg/Clock",
        "RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564",
    ),
];

#[test]
fn standard_type_hashes_match_published_values() {
    let registry = Registry::project();
    for (name, published) in PUBLISHED_HASHES {
        assert_eq!(
            registry.type_hash(name).as_deref(),
            Some(*published),
            "{name}"
        );
    }
    assert_eq!(sensor_msgs::NavSatFix::type_hash(), PUBLISHED_HASHES[0].1);
}

/// The upstream texts (with their comments and bare same-package names) hash to the published
/// values too: a check of the parser on text it was not written against.
#[test]
fn upstream_msg_texts_hash_to_published_values() {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/reference/ros2-msg");
    let Ok(packages) = std::fs::read_dir(root) else {
        println!("SKIP upstream_msg_texts_hash_to_published_values: {root} is absent");
        return;
    };
    let mut files = Vec::new();
    for pkg in packages.flatten() {
        let pkg_name = pkg.file_name().to_string_lossy().into_owned();
        for f in std::fs::read_dir(pkg.path().join("msg")).unwrap().flatten() {
            let file = f.file_name().to_string_lossy().into_owned();
            let ty = file.trim_end_matches(".msg");
            let text = std::fs::read_to_string(f.path()).unwrap();
            files.push((format!("{pkg_name}/msg/{ty}"), text));
        }
    }
    let registry = Registry::new(files.iter().map(|(n, t)| (n.as_str(), t.as_str()))).unwrap();
    let mut checked = 0;
    let extra = [
        (
            "geometry_msgs/msg/Vector3Stamped",
            "RIHS01_d4829622288cbb443886e7ea94ea5671a3b1be6bab4ad04224432a65f7d7887a",
        ),
        (
            "geometry_msgs/msg/TwistStamped",
            "RIHS01_5f0fcd4f81d5d06ad9b4c4c63e3ea51b82d6ae4d0558f1d475229b1121db6f64",
        ),
    ];
    for (name, published) in PUBLISHED_HASHES.iter().chain(extra.iter()) {
        if registry.definition(name).is_some() {
            assert_eq!(
                registry.type_hash(name).as_deref(),
                Some(*published),
                "{name}"
            );
            checked += 1;
        }
    }
    assert!(checked >= 9, "only {checked} upstream types found");
}

/// Walks a traced serde format and the parsed `.msg` side by side.
fn compare(
    traced: &Traced,
    format: &Format,
    base: &BaseType,
    arity: Arity,
    path: &str,
) -> Result<(), String> {
    let element = match (arity, format) {
        (Arity::Single, f) => f,
        (Arity::Array(n), Format::TupleArray { content, size }) if *size as u64 == n => content,
        (Arity::Sequence | Arity::BoundedSequence(_), Format::Seq(content)) => content,
        (a, f) => return Err(format!("{path}: .msg says {a:?}, struct has {f:?}")),
    };
    match (base, element) {
        (BaseType::Nested(name), Format::TypeName(rust)) => {
            compare_struct(traced, rust, name, path)
        }
        (BaseType::Primitive(p), f) => {
            let ok = matches!(
                (p, f),
                (Primitive::Bool, Format::Bool)
                    | (
                        Primitive::Byte | Primitive::Uint8 | Primitive::Char,
                        Format::U8
                    )
                    | (Primitive::Int8, Format::I8)
                    | (Primitive::Int16, Format::I16)
                    | (Primitive::Uint16, Format::U16)
                    | (Primitive::Int32, Format::I32)
                    | (Primitive::Uint32, Format::U32)
                    | (Primitive::Int64, Format::I64)
                    | (Primitive::Uint64, Format::U64)
                    | (Primitive::Float32, Format::F32)
                    | (Primitive::Float64, Format::F64)
                    | (Primitive::String(_), Format::Str)
            );
            if ok {
                Ok(())
            } else {
                Err(format!("{path}: .msg says {p:?}, struct has {f:?}"))
            }
        }
        (b, f) => Err(format!("{path}: .msg says {b:?}, struct has {f:?}")),
    }
}

fn compare_struct(traced: &Traced, rust: &str, msg_type: &str, path: &str) -> Result<(), String> {
    let def = Registry::project()
        .definition(msg_type)
        .ok_or_else(|| format!("{path}: no .msg for {msg_type}"))?;
    let Some(ContainerFormat::Struct(fields)) = traced.get(rust) else {
        return Err(format!("{path}: {rust} is not a struct with named fields"));
    };
    let names: Vec<&str> = fields.iter().map(|f| f.name.as_str()).collect();
    let expected: Vec<&str> = def.fields.iter().map(|f| f.name.as_str()).collect();
    if names != expected {
        return Err(format!(
            "{path}: {rust} fields {names:?}, {msg_type} fields {expected:?}"
        ));
    }
    for (field, spec) in fields.iter().zip(&def.fields) {
        compare(
            traced,
            &field.value,
            &spec.base,
            spec.arity,
            &format!("{path}.{}", field.name),
        )?;
    }
    Ok(())
}

fn check_against_msg<T: RosMessage>() -> Result<(), String> {
    check_struct_against::<T>(T::TYPE_NAME)
}

fn check_struct_against<'de, T: serde::Deserialize<'de>>(msg_type: &str) -> Result<(), String> {
    let mut tracer = Tracer::new(TracerConfig::default());
    let (format, _) = tracer.trace_simple_type::<T>().map_err(|e| e.to_string())?;
    let traced = tracer.registry().map_err(|e| e.to_string())?;
    let Format::TypeName(rust) = format else {
        return Err(format!("{msg_type}: not a named struct"));
    };
    compare_struct(&traced, &rust, msg_type, msg_type)
}

macro_rules! all_messages {
    ($f:ident) => {
        [
            (
                builtin_interfaces::Time::TYPE_NAME,
                $f::<builtin_interfaces::Time>(),
            ),
            (std_msgs::Header::TYPE_NAME, $f::<std_msgs::Header>()),
            (
                geometry_msgs::Point::TYPE_NAME,
                $f::<geometry_msgs::Point>(),
            ),
            (
                geometry_msgs::Vector3::TYPE_NAME,
                $f::<geometry_msgs::Vector3>(),
            ),
            (
                geometry_msgs::Quaternion::TYPE_NAME,
                $f::<geometry_msgs::Quaternion>(),
            ),
            (geometry_msgs::Pose::TYPE_NAME, $f::<geometry_msgs::Pose>()),
            (
                rosgraph_msgs::Clock::TYPE_NAME,
                $f::<rosgraph_msgs::Clock>(),
            ),
            (
                sensor_msgs::NavSatStatus::TYPE_NAME,
                $f::<sensor_msgs::NavSatStatus>(),
            ),
            (
                sensor_msgs::NavSatFix::TYPE_NAME,
                $f::<sensor_msgs::NavSatFix>(),
            ),
            (sensor_msgs::Imu::TYPE_NAME, $f::<sensor_msgs::Imu>()),
            (
                sensor_msgs::FluidPressure::TYPE_NAME,
                $f::<sensor_msgs::FluidPressure>(),
            ),
            (
                sensor_msgs::Temperature::TYPE_NAME,
                $f::<sensor_msgs::Temperature>(),
            ),
            (
                sensor_msgs::RelativeHumidity::TYPE_NAME,
                $f::<sensor_msgs::RelativeHumidity>(),
            ),
            (Telemetry::TYPE_NAME, $f::<Telemetry>()),
            (Rs41Frame::TYPE_NAME, $f::<Rs41Frame>()),
            (FlightState::TYPE_NAME, $f::<FlightState>()),
            (FlightEvent::TYPE_NAME, $f::<FlightEvent>()),
            (WindField::TYPE_NAME, $f::<WindField>()),
            (
                builtin_interfaces::Duration::TYPE_NAME,
                $f::<builtin_interfaces::Duration>(),
            ),
            (std_msgs::ColorRGBA::TYPE_NAME, $f::<std_msgs::ColorRGBA>()),
            (
                geometry_msgs::Transform::TYPE_NAME,
                $f::<geometry_msgs::Transform>(),
            ),
            (
                geometry_msgs::TransformStamped::TYPE_NAME,
                $f::<geometry_msgs::TransformStamped>(),
            ),
            (
                sensor_msgs::CompressedImage::TYPE_NAME,
                $f::<sensor_msgs::CompressedImage>(),
            ),
            (tf2_msgs::TFMessage::TYPE_NAME, $f::<tf2_msgs::TFMessage>()),
            (
                visualization_msgs::UVCoordinate::TYPE_NAME,
                $f::<visualization_msgs::UVCoordinate>(),
            ),
            (
                visualization_msgs::MeshFile::TYPE_NAME,
                $f::<visualization_msgs::MeshFile>(),
            ),
            (
                visualization_msgs::Marker::TYPE_NAME,
                $f::<visualization_msgs::Marker>(),
            ),
            (
                visualization_msgs::MarkerArray::TYPE_NAME,
                $f::<visualization_msgs::MarkerArray>(),
            ),
            (FrameTruth::TYPE_NAME, $f::<FrameTruth>()),
            (FrameFlag::TYPE_NAME, $f::<FrameFlag>()),
            (StationLink::TYPE_NAME, $f::<StationLink>()),
            (LandingEllipse::TYPE_NAME, $f::<LandingEllipse>()),
            (LandingPrediction::TYPE_NAME, $f::<LandingPrediction>()),
        ]
    };
}

#[test]
fn every_struct_mirrors_its_msg_file() {
    let results = all_messages!(check_against_msg);
    let failures: Vec<_> = results
        .iter()
        .filter_map(|(_, r)| r.as_ref().err())
        .collect();
    assert!(failures.is_empty(), "{failures:#?}");
    let mut covered: Vec<&str> = results.iter().map(|(n, _)| *n).collect();
    covered.sort_unstable();
    let all: Vec<&str> = Registry::project().type_names().collect();
    assert_eq!(covered, all, "every .msg in msg/ has a Rust struct");
}

#[test]
fn the_struct_check_catches_swapped_renamed_and_retyped_fields() {
    #[derive(serde::Deserialize)]
    #[allow(dead_code)]
    struct Swapped {
        nanosec: u32,
        sec: i32,
    }
    #[derive(serde::Deserialize)]
    #[allow(dead_code)]
    struct Retyped {
        sec: i32,
        nanosec: u64,
    }
    #[derive(serde::Deserialize)]
    #[allow(dead_code)]
    struct ShortArray {
        header: std_msgs::Header,
        status: sensor_msgs::NavSatStatus,
        latitude: f64,
        longitude: f64,
        altitude: f64,
        position_covariance: [f64; 8],
        position_covariance_type: u8,
    }
    assert!(check_struct_against::<Swapped>("builtin_interfaces/msg/Time").is_err());
    assert!(check_struct_against::<Retyped>("builtin_interfaces/msg/Time").is_err());
    let err = check_struct_against::<ShortArray>("sensor_msgs/msg/NavSatFix").unwrap_err();
    assert!(err.contains("position_covariance"), "{err}");
}

fn header(t: f64) -> std_msgs::Header {
    std_msgs::Header {
        stamp: builtin_interfaces::Time::from_secs_f64(t),
        frame_id: "S1234567".into(),
    }
}

fn round_trip<T: RosMessage + PartialEq + std::fmt::Debug>(value: T) {
    let bytes = value.to_cdr();
    assert_eq!(&bytes[..4], &[0, 1, 0, 0], "{}", T::TYPE_NAME);
    assert_eq!(T::from_cdr(&bytes).unwrap(), value, "{}", T::TYPE_NAME);
}

#[test]
fn cdr_round_trips_every_project_message() {
    let v = |x: f64| geometry_msgs::Vector3 {
        x,
        y: -x,
        z: 2.0 * x,
    };
    round_trip(Telemetry {
        header: header(12.25),
        frame_number: 4711,
        serial: "S1234567".into(),
        gps_time: builtin_interfaces::Time {
            sec: 1_700_000_000,
            nanosec: 5,
        },
        latitude_deg: 60.19,
        longitude_deg: 24.95,
        altitude_m: 1234.5,
        velocity_east_mps: 3.0,
        velocity_north_mps: -1.5,
        velocity_up_mps: 5.2,
        pressure_hpa: 870.1,
        temperature_c: -3.25,
        humidity_percent: 71.0,
        battery_v: 2.9,
        satellites: 11,
        frame_peak_acceleration_mps2: 14.5,
        acceleration_limit_exceeded: true,
        link: vec![
            StationLink {
                station: "near".into(),
                distance_m: 9876.5,
                elevation_deg: 12.25,
                horizon_m: 210_000.0,
                in_view: true,
                path_loss_db: 104.5,
                received_power_dbm: -86.5,
                noise_dbm: -128.0,
                snr_db: 41.5,
                reception: StationLink::RECEPTION_REPAIRED,
                byte_errors: 3,
            },
            StationLink {
                station: "far".into(),
                in_view: false,
                snr_db: f64::NEG_INFINITY,
                reception: StationLink::RECEPTION_NOT_IN_VIEW,
                ..StationLink::default()
            },
        ],
    });
    round_trip(Rs41Frame {
        header: header(1.0),
        frame_number: 7,
        data: (0..=255u8).cycle().take(320).collect(),
        extended: false,
    });
    round_trip(FlightState {
        header: header(3.5),
        ball_pose: geometry_msgs::Pose::default(),
        ball_velocity_mps: v(1.0),
        ball_acceleration_mps2: v(0.1),
        radio_pose: geometry_msgs::Pose {
            position: geometry_msgs::Point {
                x: 1.0,
                y: 2.0,
                z: -30.0,
            },
            orientation: geometry_msgs::Quaternion {
                x: 0.0,
                y: 0.0,
                z: 0.38,
                w: 0.92,
            },
        },
        radio_velocity_mps: v(2.0),
        radio_acceleration_mps2: v(0.2),
        radio_specific_force_mps2: v(9.8),
        string_node_positions_m: vec![
            geometry_msgs::Point {
                x: 0.5,
                y: 0.25,
                z: -10.0
            };
            3
        ],
        string_tensions_n: vec![3.0, 2.5, 2.0],
        string_length_m: 30.0,
        balloon_diameter_m: 1.6,
        air_density_kgpm3: 1.2,
        wind_at_ball_mps: v(5.0),
        link: vec![StationLink {
            station: "home".into(),
            distance_m: 1500.0,
            in_view: true,
            snr_db: 60.0,
            reception: StationLink::RECEPTION_NONE,
            ..StationLink::default()
        }],
    });
    round_trip(FlightEvent {
        header: header(99.0),
        kind: FlightEvent::BURST,
        peak_acceleration_mps2: 42.0,
        detail: "burst at 31200 m".into(),
    });
    round_trip(FrameTruth {
        header: header(12.0),
        frame_number: 4012,
        window_start_s: 11.0,
        window_end_s: 12.0,
        samples: 50,
        specific_force_limit_mps2: 19.6,
        specific_force_peak_mps2: 21.5,
        specific_force_peak_time_s: 11.42,
        specific_force_exceeded: true,
        specific_force_time_above_s: 0.08,
        kinematic_limit_mps2: 9.8,
        kinematic_peak_mps2: 12.1,
        kinematic_peak_time_s: 11.42,
        kinematic_exceeded: true,
        kinematic_time_above_s: 0.06,
    });
    round_trip(FrameFlag {
        header: header(12.0),
        frame_number: 4012,
        flagged: true,
    });
    let ellipse = |p: f64| LandingEllipse {
        probability: p,
        semi_major_m: 9000.0 * p,
        semi_minor_m: 4000.0 * p,
        major_axis_bearing_deg: 71.5,
        half_extent_lat_deg: 0.05,
        half_extent_lon_deg: 0.11,
    };
    round_trip(LandingPrediction {
        header: header(5400.0),
        start_time_s: 5400.0,
        members: 8,
        landed: 7,
        burst_ahead: true,
        burst_altitude_mean_m: 34_300.0,
        burst_altitude_sd_m: 170.0,
        burst_time_mean_s: 5390.0,
        landing_time_mean_s: 7400.0,
        landing_time_sd_s: 12.0,
        landing_latitude_deg: 60.94,
        landing_longitude_deg: 25.21,
        landing_east_m: 93_100.0,
        landing_north_m: 14_700.0,
        landing_sd_east_m: 1400.0,
        landing_sd_north_m: 900.0,
        landing_correlation: -0.2,
        ellipse_50: ellipse(0.5),
        ellipse_95: ellipse(0.95),
    });
    round_trip(WindField {
        header: header(0.0),
        altitude_m: vec![0.0, 1000.0],
        u_mps: vec![1.0, 2.0],
        v_mps: vec![3.0, 4.0],
        w_mps: vec![],
        gust_intensity_mps: 0.5,
    });
    round_trip(sensor_msgs::NavSatFix {
        header: header(1.0),
        status: sensor_msgs::NavSatStatus {
            status: 0,
            service: 1,
        },
        latitude: 1.0,
        longitude: 2.0,
        altitude: 3.0,
        position_covariance: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 4.0],
        position_covariance_type: sensor_msgs::NavSatFix::COVARIANCE_TYPE_DIAGONAL_KNOWN,
    });
    round_trip(sensor_msgs::Imu {
        header: header(1.0),
        linear_acceleration: v(9.81),
        ..Default::default()
    });
    round_trip(rosgraph_msgs::Clock {
        clock: builtin_interfaces::Time { sec: 3, nanosec: 4 },
    });
}

/// The layout CDR prescribes: little endian after `00 01 00 00`, 4-byte string length with
/// its NUL, alignment of 8-byte values relative to the end of the encapsulation header.
#[test]
fn cdr_layout_follows_the_spec() {
    let fix = sensor_msgs::FluidPressure {
        header: std_msgs::Header {
            stamp: builtin_interfaces::Time { sec: 1, nanosec: 2 },
            frame_id: "ab".into(),
        },
        fluid_pressure: 1.5,
        variance: 0.0,
    };
    let mut expected = vec![
        0, 1, 0, 0, 1, 0, 0, 0, 2, 0, 0, 0, 3, 0, 0, 0, b'a', b'b', 0,
    ];
    expected.push(0); // pad: body offset 15 → 16
    expected.extend(1.5f64.to_le_bytes());
    expected.extend(0.0f64.to_le_bytes());
    assert_eq!(fix.to_cdr(), expected);
}

#[test]
fn undecodable_bytes_are_rejected_with_a_reason() {
    let good = WindField {
        altitude_m: vec![0.0, 1.0],
        u_mps: vec![0.0, 0.0],
        v_mps: vec![0.0, 0.0],
        ..Default::default()
    }
    .to_cdr();
    let truncated = WindField::from_cdr(&good[..good.len() - 9]).unwrap_err();
    assert!(
        truncated
            .to_string()
            .contains("radiosonde_msgs/msg/WindField"),
        "{truncated}"
    );
    assert!(WindField::from_cdr(&[0, 1]).is_err());
    let mut bad_header = good.clone();
    bad_header[1] = 7;
    assert!(WindField::from_cdr(&bad_header).is_err());
    let mut trailing = good.clone();
    trailing.extend([0; 8]);
    assert!(WindField::from_cdr(&trailing).is_err());
    // A sequence length far beyond the buffer.
    let mut huge = good;
    huge[20..24].copy_from_slice(&u32::MAX.to_le_bytes());
    assert!(WindField::from_cdr(&huge).is_err());
}

#[test]
fn big_endian_cdr_decodes() {
    let mut bytes = vec![0, 0, 0, 0];
    bytes.extend(7i32.to_be_bytes());
    bytes.extend(9u32.to_be_bytes());
    assert_eq!(
        builtin_interfaces::Time::from_cdr(&bytes).unwrap(),
        builtin_interfaces::Time { sec: 7, nanosec: 9 }
    );
}
