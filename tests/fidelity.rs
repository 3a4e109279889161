//! Fidelity against the three shared real flights: the statistics reproduce the flights
//! README's figures, and the default flight's own decoded frames meet the fluctuation
//! bands against their median; the fluctuation models fly bit for bit.

use std::path::PathBuf;

use sondetwin::fidelity::log::read_log;
use sondetwin::fidelity::stats::{FlightStats, flight_stats, median};
use sondetwin::fidelity::target::fidelity;
use sondetwin::fidelity::twin::fly_decoded;
use sondetwin::flight::{Flight, FlightParams};

/// The shared flights: `../shared/reference/flights` beside the clone (as CI has it), or the
/// directory named by `SONDETWIN_REFERENCE_DIR` (a worktree elsewhere).
fn flights() -> Option<Vec<PathBuf>> {
    let dir = std::env::var_os("SONDETWIN_REFERENCE_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/reference"))
        .join("flights");
    let mut logs: Vec<PathBuf> = std::fs::read_dir(&dir)
        .ok()?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.to_string_lossy().ends_with(".log.gz"))
        .collect();
    logs.sort();
    if logs.is_empty() {
        println!("SKIPPED: no shared flight logs at {}", dir.display());
        return None;
    }
    Some(logs)
}

fn shared_stats() -> Option<Vec<FlightStats>> {
    let logs = flights()?;
    Some(
        logs.iter()
            .map(|p| flight_stats(&read_log(p).unwrap()))
            .collect(),
    )
}

#[test]
fn shared_flights_reproduce_the_readme_band_figures() {
    let Some(all) = shared_stats() else { return };
    assert_eq!(all.len(), 3);
    // README: band, mean ascent, vertical std (median over the flights covering the band).
    let readme = [
        (2000.0, 5.6, 0.8),
        (5000.0, 5.6, 1.2),
        (10_000.0, 6.2, 1.6),
        (15_000.0, 6.2, 1.4),
    ];
    for (i, (lo, ascent, vstd)) in readme.into_iter().enumerate() {
        let col = |f: fn(&sondetwin::fidelity::stats::BandStats) -> Option<f64>| {
            median(
                &all.iter()
                    .filter_map(|s| f(&s.bands[i]))
                    .collect::<Vec<_>>(),
            )
            .unwrap()
        };
        let (a, v, e) = (
            col(|b| b.mean_ascent_mps),
            col(|b| b.vertical_std_mps),
            col(|b| b.east_std_mps),
        );
        println!(
            "{:.0}-{:.0} km: ascent {a:.2} (README {ascent}), vertical std {v:.2} (README {vstd}), east std {e:.2}",
            lo / 1e3,
            all[0].bands[i].hi_m / 1e3
        );
        assert!((a - ascent).abs() < 0.15, "ascent {a} vs {ascent}");
        assert!((v - vstd).abs() < 0.1, "vertical std {v} vs {vstd}");
    }
    let bursts: Vec<f64> = all.iter().map(|s| s.burst_altitude_m).collect();
    println!("highest altitudes {bursts:?}");
    for (b, readme) in bursts.iter().zip([32_963.0, 19_196.0, 33_154.0]) {
        assert!((b - readme).abs() < 1.0, "{b} vs {readme}");
    }
    // "about half" of the vertical power at 2.5–10 s, 1.8–2.4 m/s east between 8 and 16 km.
    for s in &all {
        let share = s.vertical_share_2_5_to_10_s.unwrap();
        println!("share of vertical power at 2.5-10 s: {share:.2}");
        assert!((0.4..0.7).contains(&share), "{share}");
    }
    // Descents logged on the first two: 5–14 m/s at sea level.
    for s in &all[..2] {
        for b in s.bands.iter().filter(|b| b.descent_frames > 100) {
            let d = b.descent_sea_level_mps.unwrap();
            println!(
                "descent {:.0}-{:.0} km: {d:.1} m/s at sea level",
                b.lo_m / 1e3,
                b.hi_m / 1e3
            );
            assert!((5.0..14.5).contains(&d), "{d}");
        }
    }
}

/// Issue 9's fidelity target: `launch-config/default.yaml`'s own decoded frames against the
/// median of the three shared flights, every 5 km band from 2 to 30 km (mean ascent ±12 %,
/// vertical std ×0.7–1.4, east std ×0.6–1.6) and the share of vertical power at 2.5–10 s
/// between 8 and 16 km (0.35–0.70). It flies the default flight once, to the burst (the bands
/// are of the ascent).
///
/// It flies the gusty ascent in about 110-160 s of cpu (test profile). Last run, twin/median
/// per band 2-5 … 25-30 km: mean ascent 1.05, 1.07, 0.92, 0.97, 1.05, 1.06; vertical std
/// 1.11, 0.91, 0.85, 0.91, 0.79, 1.00; east std 0.82, 0.86, 1.15, 1.07, 0.86, 1.17; share 0.39.
/// The 25-30 km climb (1.20 of the flights' before) came within the band when the latex was
/// taken at 1 MPa, the stiff end of natural rubber (cold film aloft): its superpressure is a
/// share of the air's pressure that grows as the pressure falls.
#[test]
fn default_flight_meets_the_fluctuation_bands_of_the_shared_flights() {
    let Some(all) = shared_stats() else { return };
    let config = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("launch-config/default.yaml");
    let loaded = sondetwin::config::load(&config, &[]).unwrap();
    // The launch time only moves the GPS clock; fixed so the run is the same every day.
    let mut twin = sondetwin::cli::simulate::build_twin(&loaded, 1.8e9).unwrap();
    let track = fly_decoded(&mut twin, None, true, |_| {}).unwrap();
    assert_eq!(track.frames_lost, 0, "every frame decodes");
    let stats = flight_stats(&track.samples);
    let verdict = fidelity(&stats, &all);
    let mut failed = Vec::new();
    for b in &verdict.bands {
        let band = format!("{:.0}-{:.0} km", b.lo_m / 1e3, b.hi_m / 1e3);
        let show = |c: &sondetwin::fidelity::target::Check| {
            format!(
                "{:.2}/{:.2} = {:.2} {}",
                c.twin.unwrap_or(f64::NAN),
                c.median.unwrap_or(f64::NAN),
                c.ratio.unwrap_or(f64::NAN),
                match c.pass {
                    Some(true) => "ok",
                    Some(false) => "OUT",
                    None => "-",
                }
            )
        };
        println!(
            "{band}: ascent {}; vertical std {}; east std {}",
            show(&b.mean_ascent),
            show(&b.vertical_std),
            show(&b.east_std)
        );
        for (name, c) in [
            ("mean ascent", &b.mean_ascent),
            ("vertical std", &b.vertical_std),
            ("east std", &b.east_std),
        ] {
            if c.pass != Some(true) {
                failed.push(format!("{band} {name}"));
            }
        }
    }
    let share = verdict.vertical_share.twin.unwrap();
    println!(
        "share of vertical power at 2.5-10 s between 8 and 16 km: {share:.2} (flights' median {:.2})",
        verdict.vertical_share.median.unwrap()
    );
    if verdict.vertical_share.pass != Some(true) {
        failed.push("vertical share".into());
    }
    assert!(failed.is_empty(), "outside the bands: {failed:?}");
}

#[test]
fn fluctuation_models_fly_bit_for_bit_and_move_the_flight() {
    let mut p = FlightParams::default();
    p.wind.gusts.enabled = true;
    p.wind.vertical.enabled = true;
    p.balloon.wake.enabled = true;
    let fly = |p: &FlightParams| {
        let mut f = Flight::new(p.clone(), 7).unwrap();
        while f.time_s() < 40.0 {
            f.step().unwrap();
        }
        f.solver().positions().to_vec()
    };
    let (a, b) = (fly(&p), fly(&p));
    assert_eq!(
        a.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
        b.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
        "same seed, same bits"
    );
    let mut off = p.clone();
    off.wind.vertical.enabled = false;
    off.balloon.wake.enabled = false;
    let c = fly(&off);
    let moved = a
        .iter()
        .zip(&c)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    println!(
        "largest coordinate change from the vertical air motion and the wake after 40 s: {moved:.3}"
    );
    assert!(moved > 0.01, "the models change the flight");
}
