//! A simulated flight through the RS41 downlink: its frames decode to the simulated state,
//! and the acceleration flags agree with the solver's truth.

use std::path::Path;

use sondetwin::cli::simulate::build_twin;
use sondetwin::config;
use sondetwin::downlink::accel_flag::AccelSample;
use sondetwin::downlink::decoder::Rs41Decoder;
use sondetwin::downlink::gps::{self, Geodetic};
use sondetwin::downlink::ptu::profile_humidity_pct;
use sondetwin::flight::Flight;
use sondetwin::twin::{Event, Output};

fn load(name: &str) -> config::Loaded {
    config::load(
        &Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("launch-config")
            .join(name),
        &[],
    )
    .unwrap()
}

/// 2026-06-01T11:00:00Z, a fixed launch time for reproducible frames.
const LAUNCH_UNIX_S: f64 = 1_780_311_600.0;

#[test]
fn simulated_frames_decode_to_the_simulated_state() {
    let loaded = load("paper-takeoff.yaml");
    let mut twin = build_twin(&loaded, LAUNCH_UNIX_S).unwrap();
    let mut out = Vec::new();
    twin.advance_to(80.0, &mut out).unwrap();
    let site = Geodetic {
        lat_deg: loaded.config.launch.latitude_deg,
        lon_deg: loaded.config.launch.longitude_deg,
        alt_m: loaded.config.launch.altitude_m,
    };
    let params = &loaded.config.downlink;
    let mut decoder = Rs41Decoder::new();
    let (mut frames, mut max_v, mut max_t) = (0, 0f64, 0f64);
    for o in &out {
        let Output::Frame(f) = o else { continue };
        let k = f.frame.telemetry.frame as usize - params.first_frame as usize;
        let d = decoder.decode_on_air(&f.frame.on_air()).unwrap();
        let json = d.json.as_ref().expect("every frame prints");
        let truth = &f.truth;
        let utc_ms = (truth.utc_ns + 500_000).div_euclid(1_000_000);
        assert_eq!(
            json.datetime,
            gps::iso_from_unix_ms(utc_ms + 18_000),
            "frame {k} time"
        );
        let want = gps::local_to_geodetic(site, truth.position_enu_m);
        assert!(
            (json.lat - want.lat_deg).abs() <= 0.5e-5 + 2e-7,
            "frame {k} lat"
        );
        assert!(
            (json.lon - want.lon_deg).abs() <= 0.5e-5 + 2e-7,
            "frame {k} lon"
        );
        assert!((json.alt - want.alt_m).abs() <= 0.009, "frame {k} alt");
        let (_, v) = d.gps_pos.unwrap().geodetic();
        for (got, want) in v.iter().zip(truth.velocity_enu_mps) {
            max_v = max_v.max((got - want).abs());
            assert!(
                (got - want).abs() <= 0.01,
                "frame {k} velocity {got} vs {want}"
            );
        }
        if k >= 46 {
            let rh = profile_humidity_pct(&params.ptu.humidity_profile, truth.position_enu_m[2]);
            let dt = (json.temp.unwrap() - (truth.temperature_k - 273.15)).abs();
            max_t = max_t.max(dt);
            assert!(dt <= 0.1, "frame {k} temperature off by {dt}");
            assert!(
                (json.humidity.unwrap() - rh).abs() <= 1.0,
                "frame {k} humidity"
            );
            assert!(
                (json.pressure.unwrap() - truth.pressure_pa / 100.0).abs() <= 0.1,
                "frame {k} pressure"
            );
        }
        frames += 1;
    }
    assert_eq!(frames, 81, "one frame per simulated second, 0..=80");
    println!(
        "{frames} simulated frames decoded: max |Δv| {max_v:.4} m/s, max |ΔT| {max_t:.3} °C after calibration"
    );
}

#[test]
fn acceleration_flags_agree_with_the_solver_truth() {
    let loaded = load("gusty-accel.yaml");
    let duration = 300.0;
    let mut twin = build_twin(&loaded, LAUNCH_UNIX_S).unwrap();
    let mut out = Vec::new();
    twin.advance_to(duration, &mut out).unwrap();
    twin.finish_flags(&mut out);

    // The truth, independently: the same flight, sampled at 50 Hz from its slab polynomials.
    let c = &loaded.config;
    let limit = c.accel_flag.limit_mps2();
    let mut flight = Flight::new(c.flight.clone(), c.seed).unwrap();
    let rate = c.outputs.accel_sample_rate_hz;
    let mut peaks = vec![0f64; duration as usize + 1];
    let mut j = 0u64;
    while (j as f64) / rate < duration {
        let t = j as f64 / rate;
        // The twin samples an instant within 1e-12 s of a slab's end from that slab (as its
        // `emit_due` does): stepping past it would sample the next slab's start, where the
        // gusts' drift rate (set per step) already differs.
        while flight.time_s() < t - 1e-12 {
            flight.step().unwrap();
        }
        let r = flight.radio_at(t);
        let g = c.flight.atmosphere.gravity(r.body.position_m[2]);
        let m = AccelSample {
            t_s: t,
            kinematic_mps2: r.body.acceleration_mps2,
            gravity_mps2: g,
        }
        .magnitude_mps2(c.accel_flag.quantity);
        // Frame k reports the second [k − 1, k).
        let k = t.floor() as usize + 1;
        if k < peaks.len() {
            peaks[k] = peaks[k].max(m);
        }
        j += 1;
    }
    let (mut flagged, mut clear) = (0, 0);
    for o in &out {
        if let Output::Frame(f) = o {
            let k = f.t_s as usize;
            if k == 0 || k >= peaks.len() {
                continue;
            }
            let tm = &f.frame.telemetry;
            let peak = tm.peak_accel_mps2.unwrap();
            assert!(
                (peak - peaks[k]).abs() <= 1e-9 * peaks[k].max(1.0),
                "frame {k}: peak {peak} vs truth {}",
                peaks[k]
            );
            assert_eq!(
                tm.accel_limit_exceeded.unwrap(),
                peaks[k] > limit,
                "frame {k} flag"
            );
            if peaks[k] > limit {
                flagged += 1
            } else {
                clear += 1
            }
        }
    }
    assert!(
        flagged > 0,
        "the gusty launch never exceeds {limit:.1} m/s²: no flag to score against"
    );
    assert!(
        clear > 0,
        "the gusty launch is above the limit all the time"
    );
    // Events: each exceedance has an exceeded and a cleared event, and every flagged second
    // overlaps one of them.
    let exceeded: Vec<f64> = out
        .iter()
        .filter_map(|o| match o {
            Output::Event {
                t_s,
                event: Event::AccelLimitExceeded { .. },
            } => Some(*t_s),
            _ => None,
        })
        .collect();
    let cleared: Vec<(f64, f64, f64)> = out
        .iter()
        .filter_map(|o| match o {
            Output::Event {
                t_s,
                event: Event::AccelLimitCleared { start_s, peak_mps2 },
            } => Some((*start_s, *t_s, *peak_mps2)),
            _ => None,
        })
        .collect();
    assert_eq!(exceeded.len(), cleared.len());
    for (start, end, peak) in &cleared {
        assert!(
            end >= start && *peak > limit,
            "event {start}..{end} peak {peak}"
        );
    }
    for o in &out {
        if let Output::Frame(f) = o {
            if f.frame.telemetry.accel_limit_exceeded == Some(true) && f.t_s >= 1.0 {
                let (a, b) = (f.t_s - 1.0, f.t_s);
                assert!(
                    cleared.iter().any(|(s, e, _)| *s <= b && *e >= a),
                    "flagged frame at {b} s has no event"
                );
            }
        }
    }
    println!(
        "gusty launch: {flagged} flagged and {clear} clear frames in {duration} s, {} exceedance events",
        cleared.len()
    );
}

#[test]
fn extended_frames_carry_the_acceleration_flag_in_xdata_only_when_asked() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("launch-config/gusty-accel.yaml");
    for (extended, want_xdata) in [(false, false), (true, true)] {
        let sets = [
            format!("downlink.extended_frames={extended}"),
            "downlink.xdata=true".to_owned(),
        ];
        let loaded = config::load(&path, &sets).unwrap();
        let mut twin = build_twin(&loaded, LAUNCH_UNIX_S).unwrap();
        let mut out = Vec::new();
        twin.advance_to(60.0, &mut out).unwrap();
        let mut decoder = Rs41Decoder::new();
        for o in &out {
            let Output::Frame(f) = o else { continue };
            let d = decoder.decode_on_air(&f.frame.on_air()).unwrap();
            assert_eq!(f.frame.bytes.len(), if extended { 518 } else { 320 });
            if want_xdata {
                let tm = &f.frame.telemetry;
                let want = format!(
                    "ACC{:.2},{}",
                    tm.peak_accel_mps2.unwrap(),
                    u8::from(tm.accel_limit_exceeded.unwrap())
                );
                assert_eq!(d.xdata, [want]);
            } else {
                assert!(d.xdata.is_empty());
            }
        }
    }
}
