//! The physics models against the reference values of `physics-anchors.md`.

use sondetwin::physics::atmosphere::Atmosphere;
use sondetwin::physics::balloon::{
    Balloon, BalloonParams, Fill, FilmModel, FilmParams, LiftingGas,
};
use sondetwin::physics::drag::{DragLaw, cylinder_normal_cd};
use sondetwin::physics::gust::{GustParams, Gusts};
use sondetwin::physics::wind::{Wind, WindConfig, WindError, WindKind, WindTable};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// A printed reference value and the unit of its last digit.
type Printed = (f64, f64);

/// `value` agrees with `printed` to the digits printed: within half a unit of the last digit.
fn assert_printed(what: &str, value: f64, printed: f64, last_digit: f64) {
    assert!(
        (value - printed).abs() <= 0.5 * last_digit,
        "{what}: {value} does not round to {printed} (±{})",
        0.5 * last_digit
    );
}

#[test]
fn standard_atmosphere_matches_the_check_table() {
    let atm = Atmosphere::Standard1976;
    // (z m, (T K, unit of its last printed digit), (p Pa, unit), (ρ kg/m³, unit), μ Pa·s)
    let rows: [(f64, Printed, Printed, Printed, Option<Printed>); 4] = [
        (
            0.0,
            (288.15, 0.01),
            (101_325.0, 1.0),
            (1.2250, 1e-4),
            Some((1.789e-5, 1e-8)),
        ),
        (
            11_000.0,
            (216.77, 0.01),
            (22_700.0, 1.0),
            (0.3648, 1e-4),
            None,
        ),
        (
            20_000.0,
            (216.65, 0.01),
            (5529.0, 1.0),
            (0.08891, 1e-5),
            None,
        ),
        (
            30_000.0,
            (226.51, 0.01),
            (1197.0, 1.0),
            (0.01841, 1e-5),
            Some((1.475e-5, 1e-8)),
        ),
    ];
    for (z, t, p, rho, mu) in rows {
        let air = atm.air(z);
        println!("z = {z} m: {air:?}");
        assert_printed(&format!("T({z})"), air.temperature_k, t.0, t.1);
        assert_printed(&format!("p({z})"), air.pressure_pa, p.0, p.1);
        assert_printed(&format!("ρ({z})"), air.density_kgpm3, rho.0, rho.1);
        if let Some((m, dm)) = mu {
            assert_printed(&format!("μ({z})"), air.viscosity_pas, m, dm);
        }
    }
    assert_printed("g(0)", atm.gravity(0.0), 9.80665, 1e-5);
    // g falls as (r0/(r0+z))²: 0.94 % less at 30 km.
    assert_printed("g(30 km)", atm.gravity(30_000.0), 9.7147, 1e-4);
}

#[test]
fn constant_atmosphere_is_constant() {
    let atm = Atmosphere::validation_case_b();
    for z in [0.0, 1000.0, 30_000.0] {
        assert_eq!(atm.air(z).density_kgpm3, 1.225);
        assert_eq!(atm.gravity(z), 9.81);
    }
}

#[test]
fn drag_laws_at_reference_reynolds_numbers() {
    // Morrison (2013) as printed in the anchors, to the digits printed there.
    assert_printed("sphere 1e5", DragLaw::Sphere.cd(1e5), 0.425, 0.001);
    assert_printed("sphere 4e5", DragLaw::Sphere.cd(4e5), 0.087, 0.001);
    assert_printed("sphere 1e6", DragLaw::Sphere.cd(1e6), 0.141, 0.001);
    // Stokes regime: 24/Re dominates.
    let cd = DragLaw::Sphere.cd(0.01_f64);
    assert!((cd / 2400.0 - 1.0).abs() < 0.01, "sphere at Re 0.01: {cd}");
    // Balloon law (issue 9): plateaus, and the geometric midpoint of the smooth fall between
    // Re 1.74e5 and 6.96e5, where C_D is the geometric mean of the levels.
    assert_eq!(DragLaw::Balloon.cd(1e5), 0.425);
    assert_eq!(DragLaw::Balloon.cd(1.7e5), 0.425);
    let mid = DragLaw::Balloon.cd(3.48e5_f64);
    assert!((mid - (0.425f64 * 0.225).sqrt()).abs() < 1e-12, "{mid}");
    assert_eq!(DragLaw::Balloon.cd(7e5), 0.225);
    assert_eq!(DragLaw::Balloon.cd(1e6), 0.225);
    assert_eq!(DragLaw::Constant { cd: 0.27 }.cd(123.0), 0.27);
    assert_printed("cylinder 300", cylinder_normal_cd(300.0), 1.22, 0.01);
    assert!(cylinder_normal_cd(0.0_f64).is_finite());
}

#[test]
fn paper_wind_follows_polynomial_15_and_holds_above_z1() {
    let w = Wind::paper();
    let v0 = w.mean_velocity(0.0);
    assert_eq!((v0[0], v0[1]), (-2.8, 1.4));
    let v = w.mean_velocity(500.0_f64);
    // z' = 0.5: −2.8 + 0.5 + 5.55 − 3.325 and 1.4 − 4.05 + 4.15 + 0.175.
    assert!(
        (v[0] - (-0.075)).abs() < 1e-12 && (v[1] - 1.675).abs() < 1e-12,
        "{v:?}"
    );
    let top = w.mean_velocity(1000.0_f64);
    assert!((top[0] + 6.2).abs() < 1e-12 && (top[1] - 11.3).abs() < 1e-12);
    assert_eq!(w.mean_velocity(5000.0), top);
}

#[test]
fn default_profile_has_a_boundary_layer_and_a_jet() {
    let w = Wind::profile(Default::default());
    let ground = w.mean_velocity(0.0_f64);
    assert!(
        ground[0].abs() < 0.1 && ground[1].abs() < 0.1,
        "near calm at the ground: {ground:?}"
    );
    let bl = w.mean_velocity(10.0);
    assert!(bl[0] > 1.0 && bl[0] < 5.0, "log layer at 10 m: {bl:?}");
    let jet = w.mean_velocity(11_000.0);
    assert!(jet[0] >= 30.0 && jet[0] <= 40.0, "westerly jet: {jet:?}");
    let strat = w.mean_velocity(25_000.0);
    assert!(strat[0] < 10.0, "weak above the jet: {strat:?}");
}

#[test]
fn table_profile_parses_interpolates_and_holds() {
    let csv =
        "# sounding\naltitude_m, u_mps, v_mps, w_mps\n0, 1, 2, 0\n\n1000, 3, -2, 0.5\n2000,5,0\n";
    let w = Wind::table_from_csv(csv).unwrap();
    assert_eq!(w.mean_velocity(-10.0), [1.0, 2.0, 0.0]);
    assert_eq!(w.mean_velocity(500.0), [2.0, 0.0, 0.25]);
    assert_eq!(w.mean_velocity(1500.0), [4.0, -1.0, 0.25]);
    assert_eq!(w.mean_velocity(9000.0), [5.0, 0.0, 0.0]);
}

#[test]
fn table_errors_name_the_line_and_the_problem() {
    let e = WindTable::from_csv("0,1,2\n100,x,2\n").unwrap_err();
    assert_eq!(
        e,
        WindError::NotANumber {
            line: 2,
            field: 2,
            name: "u_mps",
            text: "x".into()
        }
    );
    assert!(e.to_string().contains("line 2"), "{e}");
    let e = WindTable::from_csv("0,1,2\n100,1\n").unwrap_err();
    assert_eq!(e, WindError::FieldCount { line: 2, found: 2 });
    let e = WindTable::from_csv("0,1,2\n0,1,2\n").unwrap_err();
    assert!(matches!(e, WindError::NotIncreasing { row: 1, .. }), "{e}");
    assert_eq!(
        WindTable::from_csv("# nothing\n").unwrap_err(),
        WindError::Empty
    );
    let e = WindTable::new(vec![0.0, 1.0], vec![0.0, f64::NAN], vec![0.0, 0.0], None).unwrap_err();
    assert_eq!(e.to_string(), "wind table row 1: u_mps = NaN is not finite");
    let e = WindTable::new(vec![0.0, 1.0], vec![0.0], vec![0.0, 0.0], None).unwrap_err();
    assert!(matches!(
        e,
        WindError::LengthMismatch {
            column: "u_mps",
            len: 1,
            ..
        }
    ));
}

#[test]
fn wind_config_builds_and_rejects_unknown_keys() {
    let cfg: WindConfig = serde_json::from_str(
        r#"{"kind": "table", "table_file": "w.csv", "gusts": {"enabled": true, "sigma_mps": 0.8}}"#,
    )
    .unwrap();
    assert_eq!(cfg.kind, WindKind::Table);
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    assert_eq!(
        cfg.build(None, &mut rng).unwrap_err(),
        WindError::MissingTable
    );
    let w = cfg.build(Some("0,1,0\n100,2,0\n"), &mut rng).unwrap();
    assert_eq!(w.gusts().map(Gusts::len), Some(64));
    let bad = serde_json::from_str::<WindConfig>(r#"{"kind": "calm", "gust": {}}"#).unwrap_err();
    assert!(bad.to_string().contains("gust"), "{bad}");
    let calm: WindConfig = serde_json::from_str(r#"{"kind": "calm"}"#).unwrap();
    assert_eq!(
        calm.build(None, &mut rng)
            .unwrap()
            .velocity([0.0, 0.0, 50.0], 3.0),
        [0.0; 3]
    );
}

fn gust_rms(g: &Gusts, point: impl Fn(f64) -> [f64; 3], duration_s: f64, dt_s: f64) -> [f64; 3] {
    let n = (duration_s / dt_s) as usize;
    let mut sum = [0.0; 3];
    let mut sq = [0.0; 3];
    for i in 0..n {
        let t = i as f64 * dt_s;
        let v = g.velocity(point(t), t);
        for k in 0..3 {
            sum[k] += v[k];
            sq[k] += v[k] * v[k];
        }
    }
    [0, 1, 2].map(|k| (sq[k] / n as f64 - (sum[k] / n as f64).powi(2)).sqrt())
}

#[test]
fn gusts_are_reproducible_per_seed_and_differ_between_seeds() {
    let p = GustParams {
        enabled: true,
        ..GustParams::default()
    };
    let (a, b, c) = (
        Gusts::from_seed(&p, 42).unwrap(),
        Gusts::from_seed(&p, 42).unwrap(),
        Gusts::from_seed(&p, 43).unwrap(),
    );
    let x = [3.0, -7.0, 420.0];
    for t in [0.0, 1.5, 77.7] {
        let (va, vb, vc) = (a.velocity(x, t), b.velocity(x, t), c.velocity(x, t));
        assert_eq!(
            va.map(f64::to_bits),
            vb.map(f64::to_bits),
            "same seed, t = {t}"
        );
        assert_ne!(va, vc, "other seed, t = {t}");
    }
}

#[test]
fn gust_rms_matches_sigma() {
    let p = GustParams {
        enabled: true,
        sigma_mps: 0.7,
        ..GustParams::default()
    };
    for seed in [1, 2, 3] {
        let g = Gusts::from_seed(&p, seed).unwrap();
        // At a fixed point the components' frequencies are distinct, so cross terms average out
        // over a window long against the slowest beat.
        let rms = gust_rms(&g, |_| [0.0, 0.0, 500.0], 50_000.0, 0.2);
        println!("seed {seed}: rms at a fixed point {rms:.4?} m/s (σ = 0.7)");
        for (k, r) in rms.iter().enumerate() {
            assert!(
                (r / 0.7 - 1.0).abs() < 0.05,
                "seed {seed}, axis {k}: rms {r}"
            );
        }
        // Seen from a sonde rising at 5 m/s, frequencies shift but the variance stays.
        let rms = gust_rms(&g, |t| [0.0, 0.0, 5.0 * t], 50_000.0, 0.2);
        println!("seed {seed}: rms rising at 5 m/s {rms:.4?} m/s");
        for (k, r) in rms.iter().enumerate() {
            assert!(
                (r / 0.7 - 1.0).abs() < 0.10,
                "rising, seed {seed}, axis {k}: rms {r}"
            );
        }
    }
}

#[test]
fn a_600_g_balloon_with_the_typical_fill_bursts_near_30_km() {
    // Anchors: 600 g balloon, hydrogen, nozzle lift 1120 g, payload 250 g → release diameter
    // 142 cm, burst at 30.8 km (burst diameter 6.02 m). The manufacturers' burst-altitude
    // arithmetic takes the gas at the air's pressure, so it is checked without the film; the
    // film (the default) must burst the same fill higher.
    let atm = Atmosphere::Standard1976;
    let ground = atm.air(0.0_f64);
    let ambient = BalloonParams {
        film: FilmParams {
            model: FilmModel::None,
            ..FilmParams::default()
        },
        ..BalloonParams::default()
    };
    let b = Balloon::fill(&ambient, 0.25, &ground).unwrap();
    assert_eq!(b.burst_diameter_m, 6.02);
    let d0 = b.diameter_m(&ground);
    assert!((d0 - 1.42).abs() < 0.01, "release diameter {d0} m");
    let hi = b.burst_altitude_m(&atm);
    let film = Balloon::fill(&BalloonParams::default(), 0.25, &ground).unwrap();
    let hi_film = film.burst_altitude_m(&atm);
    println!(
        "600 g balloon: release diameter {d0:.4} m, bursts at {hi:.0} m without the film, \
         {hi_film:.0} m with it (release diameter {:.4} m)",
        film.diameter_m(&ground)
    );
    assert!((hi - 30_800.0).abs() < 500.0, "burst altitude {hi} m");
    assert!(hi_film > hi + 500.0 && hi_film < 35_000.0, "{hi_film} m");
    // A helium fill with the same nozzle lift carries the same gross lift V·ρ_air·(1 − M_gas/M_air),
    // so it needs a larger volume, by (1 − M_H2/M_air)/(1 − M_He/M_air), at every altitude.
    let he = Balloon::fill(
        &BalloonParams {
            gas: LiftingGas::Helium,
            fill: Fill::NozzleLiftKg(1.12),
            ..ambient
        },
        0.25,
        &ground,
    )
    .unwrap();
    let air = atm.air(hi);
    let ratio = he.volume_m3(&air) / b.volume_m3(&air);
    let expected = (1.0 - 2.01588 / 28.9644) / (1.0 - 4.002602 / 28.9644);
    assert!(
        (ratio - expected).abs() < 1e-9,
        "helium/hydrogen volume {ratio} vs {expected}"
    );
}

#[test]
fn physics_configs_parse_with_defaults_and_reject_unknown_keys() {
    use sondetwin::physics::balloon::BalloonParams;
    let atm: Atmosphere = serde_json::from_str(r#"{"kind": "standard1976"}"#).unwrap();
    assert_eq!(atm, Atmosphere::Standard1976);
    let atm: Atmosphere = serde_json::from_str(
        r#"{"kind": "constant", "temperature_k": 288.15, "pressure_pa": 101325, "density_kgpm3": 1.225, "viscosity_pas": 1.8e-5, "gravity_mps2": 9.81}"#,
    )
    .unwrap();
    assert_eq!(atm.gravity(0.0_f64), 9.81);
    assert!(
        serde_json::from_str::<Atmosphere>(r#"{"kind": "constant", "temperature_k": 1}"#).is_err()
    );
    let drag: DragLaw = serde_json::from_str(r#"{"law": "constant", "cd": 0.27}"#).unwrap();
    assert_eq!(drag, DragLaw::Constant { cd: 0.27 });
    assert!(serde_json::from_str::<DragLaw>(r#"{"law": "sphere", "cd": 0.27}"#).is_err());
    assert!(serde_json::from_str::<DragLaw>(r#"{"law": "constant"}"#).is_err());
    assert!(serde_json::from_str::<DragLaw>(r#"{"law": "balloon", "cdd": 1}"#).is_err());
    assert_eq!(
        serde_json::from_str::<DragLaw>(r#"{"law": "balloon"}"#).unwrap(),
        DragLaw::Balloon
    );
    let b: BalloonParams = serde_json::from_str(
        r#"{"balloon_mass_kg": 0.8, "gas": "helium", "fill": {"free_lift_kg": 0.5}}"#,
    )
    .unwrap();
    assert_eq!(b.fill, Fill::FreeLiftKg(0.5));
    assert_eq!(b.burst_diameter_m, None);
    assert_eq!(b.film, FilmParams::default());
    let b: BalloonParams = serde_json::from_str(
        r#"{"film": {"model": "mooney_rivlin", "shear_modulus_pa": 2.5e5, "unstretched_diameter_m": 1.2}}"#,
    )
    .unwrap();
    assert_eq!(b.film.unstretched_diameter_m, Some(1.2));
    assert_eq!(b.film.density_kgpm3, 920.0);
    let e = serde_json::from_str::<BalloonParams>(r#"{"film": {"modulus_pa": 1}}"#).unwrap_err();
    assert!(e.to_string().contains("modulus_pa"), "{e}");
    let e = serde_json::from_str::<BalloonParams>(r#"{"balloon_mass_g": 800}"#).unwrap_err();
    assert!(e.to_string().contains("balloon_mass_g"), "{e}");
    let g: GustParams = serde_json::from_str(r#"{"enabled": true}"#).unwrap();
    assert_eq!(g.components, 64);
}
