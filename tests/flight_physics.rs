//! Issue 9's physics corrections: accelerations from the equations of motion (convergence in
//! Δt) and the air's acceleration on bodies and string.

use sondetwin::flight::{BallModel, Flight, FlightParams, TrainPart};
use sondetwin::physics::atmosphere::Atmosphere;
use sondetwin::physics::drag::DragLaw;
use sondetwin::physics::gust::{GustWave, Gusts};
use sondetwin::physics::wind::Wind;
use sondetwin::solver::SecondOrderSystem;

/// The `flight:` section of a shipped launch config and its seed, through the config layer.
pub fn shipped(name: &str) -> (FlightParams, u64) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("launch-config")
        .join(name);
    let c = sondetwin::config::load(&path, &[])
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .config;
    (c.flight, c.seed)
}

/// Peak |specific force| of the radio over [t0, t1], sampled at 200 Hz on the same instants
/// whatever the step, from a flight that is stepped from `f`'s state on.
fn peak_specific_force(mut f: Flight, t0: f64, t1: f64) -> (f64, f64) {
    let rate = 200.0;
    let mut k = (t0 * rate).ceil() as u64;
    let mut peak = (0.0f64, 0.0);
    while f.time_s() < t1 {
        f.step().unwrap();
        while (k as f64) / rate <= f.time_s().min(t1) {
            let t = k as f64 / rate;
            let sf = f.radio_at(t).specific_force_mps2;
            let m = (sf[0] * sf[0] + sf[1] * sf[1] + sf[2] * sf[2]).sqrt();
            if m > peak.0 {
                peak = (m, t);
            }
            k += 1;
        }
    }
    peak
}

/// Issue 9: the radio's peak specific force over the first 120 s of default.yaml agrees
/// within 3 % at Δt = 0.1, 0.05 and 0.025 s (it was 27.6, 35.8 and 33.5 m/s² when taken from
/// the slab polynomials' second derivative). Flown with the gusts default.yaml had when the
/// issue measured it (σ 0.3 m/s, isotropic) and without the later fluctuation models: with
/// the calibrated turbulence the 120 s peak moves between distinct gust events as the step
/// changes (34.3, 35.6, 28.9 m/s²), which is a different question from the convergence of
/// the accelerations themselves.
#[test]
fn radio_peak_specific_force_converges_with_the_step_over_the_first_120_s() {
    let (mut p, seed) = shipped("default.yaml");
    p.wind.gusts.sigma_mps = 0.3;
    p.wind.gusts.vertical_ratio = 1.0;
    p.wind.vertical.enabled = false;
    p.balloon.wake.enabled = false;
    let mut peaks = Vec::new();
    for dt in [0.1, 0.05, 0.025] {
        let mut q = p.clone();
        q.solver.dt_s = dt;
        let f = Flight::new(q, seed).unwrap();
        let (peak, at) = peak_specific_force(f, 0.0, 120.0);
        println!("Δt = {dt} s: peak specific force {peak:.3} m/s² at {at:.3} s");
        peaks.push(peak);
    }
    let (lo, hi) = peaks
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(l, h), &x| (l.min(x), h.max(x)));
    println!("spread {:.2} %", (hi / lo - 1.0) * 100.0);
    assert!(hi / lo - 1.0 < 0.03, "{peaks:?}");
}

/// Issue 9: the radio's peak specific force over burst ± 30 s agrees within 3 % at Δt = 0.1,
/// 0.05 and 0.025 s (measured 55.35, 55.35 and 55.27 m/s², spread 0.13 %, all at 956.77 s).
/// It did not before the line had its material damping (90.3, 64.6 and 62.0 m/s²): the burst
/// instant and state agreed between the steps, but the snatch on the string gone slack rang
/// along the undamped line and states agreeing to 1e-7 parted within 2 s. The default train
/// in calm air (no fluctuation models: their forcing is not the question here), with a 1.7 m
/// burst diameter so that it bursts at about 4 km, sixteen minutes after launch, instead of
/// 33 km: the burst, the falling radio's snatch on the string and the parachute's opening are
/// the same events.
#[test]
fn radio_peak_specific_force_over_burst_plus_minus_30_s_converges_with_the_step() {
    let mut p = FlightParams::default();
    if let BallModel::Gas(b) = &mut p.balloon.model {
        b.burst_diameter_m = Some(1.7);
    }
    let mut peaks = Vec::new();
    for dt in [0.1, 0.05, 0.025] {
        let mut q = p.clone();
        q.solver.dt_s = dt;
        let mut f = Flight::new(q, 1).unwrap();
        let rate = 200.0;
        let mut k = 0u64;
        let mut samples = Vec::new();
        let mut burst = None;
        while burst.is_none_or(|b| f.time_s() < b + 30.0) {
            if let sondetwin::flight::StepOutcome::Burst { time_s, .. } = f.step().unwrap() {
                burst = Some(time_s);
            }
            assert!(f.time_s() < 3600.0, "no burst");
            while (k as f64) / rate <= f.time_s() {
                let t = k as f64 / rate;
                if t > 200.0 {
                    let sf = f.radio_at(t).specific_force_mps2;
                    samples.push((t, (sf[0] * sf[0] + sf[1] * sf[1] + sf[2] * sf[2]).sqrt()));
                }
                k += 1;
            }
        }
        let b = burst.unwrap();
        let (peak, at) = samples
            .iter()
            .filter(|(t, _)| (t - b).abs() <= 30.0)
            .fold((0.0f64, 0.0), |m, &(t, a)| if a > m.0 { (a, t) } else { m });
        println!("Δt = {dt} s: burst at {b:.2} s, peak specific force {peak:.3} m/s² at {at:.3} s");
        peaks.push(peak);
    }
    let (lo, hi) = peaks
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(l, h), &x| (l.min(x), h.max(x)));
    println!("spread {:.2} %", (hi / lo - 1.0) * 100.0);
    assert!(hi / lo - 1.0 < 0.03, "{peaks:?}");
}

/// A train of parts each with the same ratio r of air inertia to own inertia, in still air
/// but for a uniform horizontal wind U·sin(Ωt) and no weight: every part's velocity follows
/// r·U·sin(Ωt) from rest (no relative velocity, so no drag), r = 1 when neutrally buoyant.
fn oscillating_wind_train(mass_over_displaced: f64) -> (FlightParams, f64) {
    let rho = 1.225;
    let c = 0.5; // the ball's added-mass coefficient
    let ratio = (1.0 + c) / (mass_over_displaced + c);
    let mut p = FlightParams::validation_case_b();
    p.atmosphere = Atmosphere::Constant {
        temperature_k: 288.15,
        pressure_pa: 101_325.0,
        density_kgpm3: rho,
        viscosity_pas: 1.789e-5,
        gravity_mps2: 1e-9,
    };
    let d: f64 = 1.25;
    let v = std::f64::consts::PI / 6.0 * d.powi(3);
    p.balloon.model = BallModel::Fixed {
        diameter_m: d,
        mass_kg: mass_over_displaced * rho * v,
    };
    p.balloon.added_mass_coefficient = c;
    let heavy = mass_over_displaced != 1.0;
    if heavy {
        // Drag would pull the heavy parts towards the air; the closed form is drag-free.
        p.balloon.drag = DragLaw::Constant { cd: 0.0 };
        p.radio.drag_area_m2 = 0.0;
        p.string.normal_cd = Some(0.0);
    }
    p.string.full_length_m = 10.0;
    p.string.initial_length_m = 10.0;
    p.string.elements = 4;
    p.string.skin_friction_k = 0.0;
    // Per length: displaced air and added mass ρπD²/4 each, so r = 2ρA/(m' + ρA).
    let a = rho * std::f64::consts::PI * p.string.diameter_m.powi(2) / 4.0;
    p.string.mass_per_length_kgpm = a * (2.0 / ratio - 1.0);
    // The radio: volume V_r, added mass c·ρ·V_r, mass so that it has the same ratio.
    let vr = 1e-3;
    p.radio.volume_m3 = vr;
    p.radio.added_mass_kg = c * rho * vr;
    p.radio.mass_kg = mass_over_displaced * rho * vr;
    p.initial.radio_offset_m = [0.0, 0.0];
    (p, ratio)
}

/// Least-squares amplitude and phase of `a·sin(Ωt) + b·cos(Ωt)` through the samples.
fn amplitude_phase(samples: &[(f64, f64)], omega: f64) -> (f64, f64) {
    let (mut ss, mut sc, mut cc, mut ys, mut yc) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for &(t, y) in samples {
        let (s, c) = (omega * t).sin_cos();
        ss += s * s;
        sc += s * c;
        cc += c * c;
        ys += y * s;
        yc += y * c;
    }
    let det = ss * cc - sc * sc;
    let a = (ys * cc - yc * sc) / det;
    let b = (yc * ss - ys * sc) / det;
    (a.hypot(b), b.atan2(a))
}

/// Issue 9: with the air's acceleration in the inertial forces, (ρV + Δm)·Du/Dt − Δm·ẍ, a
/// neutrally buoyant sphere with added mass in a uniform wind oscillating in time moves with
/// the air (amplitude ratio 1, phase 0), and a heavier one at the closed-form ratio
/// (ρV + Δm)/(m + Δm), in phase; both within 1 %. Without the Du/Dt part the drag-free heavy
/// sphere would not move at all, and the neutral one would lag behind the wind by its drag.
#[test]
fn sphere_with_added_mass_follows_a_uniform_oscillating_wind_in_closed_form() {
    let (u, omega) = (2.0, 2.0 * std::f64::consts::PI / 20.0);
    let wind = Wind::calm().with_gusts(Gusts::from_waves(&[GustWave {
        wave_vector_radpm: [0.0; 3],
        angular_frequency_radps: omega,
        phase_rad: std::f64::consts::FRAC_PI_2, // cos(π/2 − Ωt) = sin(Ωt): calm at t = 0
        amplitude_mps: [u, 0.0, 0.0],
    }]));
    for mass_over_displaced in [1.0, 3.0] {
        let (p, ratio) = oscillating_wind_train(mass_over_displaced);
        let mut f = Flight::new(p, 1).unwrap();
        f.set_wind(wind.clone(), 0.0);
        let (mut ball, mut radio) = (Vec::new(), Vec::new());
        while f.time_s() < 60.0 {
            f.step().unwrap();
            let s = f.snapshot();
            ball.push((s.time_s, s.ball.velocity_mps[0]));
            radio.push((s.time_s, s.radio.velocity_mps[0]));
        }
        for (name, samples) in [("ball", &ball), ("radio", &radio)] {
            let (amp, phase) = amplitude_phase(samples, omega);
            println!(
                "m/(ρV) = {mass_over_displaced}: {name} amplitude {:.5} (closed form {ratio:.5}), \
                 phase {phase:+.5} rad",
                amp / u
            );
            assert!((amp / u / ratio - 1.0).abs() < 0.01, "{name}: {amp}");
            assert!(phase.abs() < 0.01, "{name}: phase {phase}");
        }
    }
}

/// A shipped train as it is built (radio, lines, payloads, top body with unwinder and
/// parachute), in vacuum without gravity, the balloon replaced by a sphere of the filled
/// balloon's mass (a gas balloon needs air), set moving by its unwinder: the ball leaves at the
/// payout speed and the top line snaps taut when it is fully out.
fn train_in_vacuum(name: &str) -> FlightParams {
    use sondetwin::physics::balloon::Balloon;
    let (mut p, _) = shipped(name);
    let chute = p.parachute.map_or(0.0, |c| c.mass_kg);
    let ball_mass = match p.balloon.model {
        BallModel::Gas(bp) => {
            let payload = p.hanging_mass_kg() + p.balloon.unwinder_mass_kg + chute;
            Balloon::fill(&bp, payload, &p.atmosphere.air(0.0))
                .unwrap()
                .total_mass_kg()
        }
        BallModel::Fixed { mass_kg, .. } => mass_kg,
    };
    p.balloon.model = BallModel::Fixed {
        diameter_m: 1.4,
        mass_kg: ball_mass,
    };
    p.atmosphere = Atmosphere::Constant {
        temperature_k: 288.15,
        pressure_pa: 0.0,
        density_kgpm3: 0.0,
        viscosity_pas: 0.0,
        gravity_mps2: 0.0,
    };
    p.aerodynamics = false;
    p.wind.gusts.enabled = false;
    p.initial.radio_offset_m = [1.0, 0.5];
    if p.string.initial_length_m >= p.string.full_length_m || p.string.payout_speed_mps == 0.0 {
        p.string.initial_length_m = 0.5 * p.string.full_length_m;
        p.string.payout_speed_mps = 1.0;
    }
    p
}

/// Strain energy of one element of the C¹ tension-only law, J.
fn element_energy(strain: f64, rest_m: f64, ea: f64) -> f64 {
    let d = sondetwin::flight::model::STRING_STRAIN_SMOOTHING;
    if strain <= 0.0 {
        0.0
    } else if strain < d {
        ea * rest_m * strain.powi(3) / (6.0 * d)
    } else {
        ea * rest_m * (d * d / 6.0 + (strain * strain - d * d) / 2.0 - d / 2.0 * (strain - d))
    }
}

/// Total linear momentum and energy (translational and rotational kinetic, the lines'
/// strain) of a flight's train at the end of its last step; the energy split as
/// [translational, rotational, strain].
fn momentum_and_energy(f: &Flight, p: &FlightParams) -> ([f64; 3], [f64; 3]) {
    let s = f.snapshot();
    let sys = f.system();
    let masses = sys.lumped_masses_kg(s.time_s);
    let v = f.solver().velocities();
    let dim = sys.dim();
    let (mut mom, mut energy) = ([0.0; 3], [0.0; 3]);
    // Chain points in coordinate order: radio (7), nodes and payloads (3 each), ball (7).
    let index = |k: usize| match k {
        0 => 0,
        k if k + 1 == masses.len() => dim - 7,
        k => 7 + 3 * (k - 1),
    };
    for (k, m) in masses.iter().enumerate() {
        let i = index(k);
        for c in 0..3 {
            mom[c] += m * v[i + c];
            energy[0] += 0.5 * m * v[i + c] * v[i + c];
        }
    }
    for (b, inertia) in [
        (&s.radio, p.radio.inertia_kgm2),
        (&s.ball, p.balloon.inertia_kgm2),
    ] {
        let w = b.angular_velocity_radps;
        energy[1] += 0.5 * inertia * (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
    }
    for (w, (l0, ea)) in s
        .string_nodes_m
        .windows(2)
        .zip(sys.element_rest_lengths(s.time_s))
    {
        let d = [w[1][0] - w[0][0], w[1][1] - w[0][1], w[1][2] - w[0][2]];
        let l = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        energy[2] += element_energy(l / l0 - 1.0, l0, ea);
    }
    (mom, energy)
}

/// Issue 9: every shipped train, set moving in vacuum without gravity, keeps its total mass
/// and its total linear momentum to round-off (the Newton tolerance), and its energy (kinetic,
/// rotational and the lines' strain energy) from the top line's snap on never rises above its
/// value at the snap beyond [`SNAP_TRUNCATION`] and ends below it.
///
/// The shipped trains (default.yaml, no-parachute.yaml, dual-payload.yaml) have the line's
/// material damping (`axial_damping_s` = 1 ms) and hold it at the shipped `event_step_s` =
/// 10 ms as well as at 1 ms. Measured at 10 ms (highest energy after the snap over its value
/// at the snap): −2.9e-4, −3.2e-4, −3.6e-4; largest gain in one step 4.9e-6 J of 0.43 J. The
/// paper's two scenarios keep the paper's elastic string (paper-takeoff.yaml, case B, whose
/// MoorDyn peer has no line damping either) and hold it only once the snap's axial modes are
/// resolved at 1 ms: at 10 ms paper-takeoff.yaml gains 0.76 J in the one step at 54.8 s in
/// which the stopped unwinder snaps the string taut (printed, not asserted). The cause: the
/// string's axial modes (5.6 ms period for 2.5 m elements) are not resolved, the slack-to-taut
/// transition falls between the slab's three Gauss points, and the slab's displacement-jump
/// term −φ̇(0)·M̄·[[q]], which is not sign-definite, pumps energy into an undamped ring. Not
/// the Euler-parameter normalisation (rotational energy stays below 1e-4 J) nor the lumped
/// masses (total mass holds to 1e-12).
#[test]
fn every_shipped_train_in_vacuum_keeps_its_momentum_and_never_gains_energy_once_the_snap_is_resolved()
 {
    for ((name, damped), resolved) in [
        ("default.yaml", true),
        ("no-parachute.yaml", true),
        ("paper-takeoff.yaml", false),
        ("validation/case-b.yaml", false),
        ("dual-payload.yaml", true),
    ]
    .into_iter()
    .flat_map(|n| [(n, false), (n, true)])
    {
        let name = if resolved {
            format!("{name} (event step 1 ms)")
        } else {
            name.to_owned()
        };
        let name = name.as_str();
        let mut p = train_in_vacuum(name.split(' ').next().unwrap());
        // The flag says what the config holds: every line of the train damped, or none.
        let betas: Vec<f64> = match &p.train {
            Some(parts) => parts
                .iter()
                .filter_map(|part| match part {
                    TrainPart::Line(l) => Some(l.axial_damping_s),
                    _ => None,
                })
                .collect(),
            None => vec![p.string.axial_damping_s],
        };
        assert!(
            betas.iter().all(|&b| (b > 0.0) == damped),
            "{name}: line damping {betas:?}"
        );
        if resolved {
            p.event_step_s = 0.001;
        }
        let mut f = Flight::new(p.clone(), 1).unwrap();
        let mass0: f64 = f.system().lumped_masses_kg(0.0).iter().sum();
        let (p0, _) = momentum_and_energy(&f, &p);
        let (mut max_dp, mut max_gain, mut e_end) = (0.0f64, 0.0f64, 0.0);
        let mut worst = (0.0, [0.0; 3], [0.0; 3]);
        // Energy from the snap on: during the payout the nodes' coordinates are mapped ones
        // (s = s'·a(t)), whose velocities are not the material ones, so the lumped kinetic
        // energy is the train's only once the string is fully out.
        let (mut e0, mut e_prev, mut e_max) = (None, [0.0; 3], 0.0f64);
        // Through the snap when the unwinder stops and 2 s beyond: after that, with nothing to
        // keep it straight in vacuum, the string folds up until elements have no length.
        let t_end =
            (p.string.full_length_m - p.string.initial_length_m) / p.string.payout_speed_mps + 2.0;
        while f.time_s() < t_end {
            let deployed = matches!(
                f.step().unwrap(),
                sondetwin::flight::StepOutcome::StringDeployed { .. }
            );
            let (mom, e) = momentum_and_energy(&f, &p);
            let total: f64 = e.iter().sum();
            max_dp = (0..3).fold(max_dp, |m, c| m.max((mom[c] - p0[c]).abs()));
            if deployed {
                e0 = Some(total);
            } else if e0.is_some() {
                e_max = e_max.max(total);
                let gain = total - e_prev.iter().sum::<f64>();
                if gain > max_gain {
                    max_gain = gain;
                    worst = (f.time_s(), e_prev, e);
                }
            }
            e_prev = e;
            e_end = total;
        }
        let mass: f64 = f.system().lumped_masses_kg(f.time_s()).iter().sum();
        let e0 = e0.expect("the string was deployed");
        let scale = p0.iter().map(|x| x.abs()).fold(1e-3, f64::max);
        println!(
            "{name}: momentum {p0:.4?} kg·m/s, max change {max_dp:.2e}; energy {e0:.4e} → \
             {e_end:.4e} J ({:+.2} %), largest gain in a step {max_gain:.2e} J (at {:.2} s: \
             [translational, rotational, strain] {:.4?} → {:.4?})",
            (e_end / e0 - 1.0) * 100.0,
            worst.0,
            worst.1,
            worst.2
        );
        assert!(
            (mass - mass0).abs() < 1e-12 * mass0,
            "{name}: mass {mass0} → {mass}"
        );
        assert!(
            max_dp < 1e-7 * scale.max(1.0),
            "{name}: momentum moved by {max_dp}"
        );
        println!(
            "{name}: highest energy after the snap {:+.3e} of its value at the snap",
            e_max / e0 - 1.0
        );
        if !resolved && !damped {
            continue;
        }
        assert!(
            e_max <= e0 * (1.0 + SNAP_TRUNCATION),
            "{name}: energy rose to {e_max:.6e} J from {e0:.6e} J at the snap"
        );
        assert!(
            max_gain <= SNAP_TRUNCATION * e0,
            "{name}: energy grew by {max_gain:.3e} J in a step (of {e0:.3e} J)"
        );
        assert!(e_end < e0, "{name}: {e0} → {e_end}");
    }
}

/// Relative energy excess the snap may show: the slab's truncation error of the resolved
/// axial modes at `event_step_s` = 1 ms, not round-off. Measured (highest energy after the
/// snap over its value at the snap): default.yaml and no-parachute.yaml +1.3e-6 and +1.4e-6,
/// paper-takeoff.yaml −1e-10, dual-payload.yaml +5.5e-5, case B (1.5 m elements, 3.4 ms
/// period) +1.4e-3, its largest gain in one step 1.6e-3; per-step gains fall with the slab
/// (default.yaml 2.8e-5, 4.1e-6, 4.9e-7 J at 1, 0.5, 0.25 ms).
const SNAP_TRUNCATION: f64 = 2e-3;

/// Issue 9: the dual payload (balloon–parachute–line–payload–line–radio) flies: the ozonesonde
/// hangs between the two lines, the 5 m line below it carries the radio's weight and drag, the
/// train climbs, and two runs of a seed agree bit for bit.
#[test]
fn dual_payload_hangs_between_its_lines_climbs_and_is_deterministic() {
    let (mut p, seed) = shipped("dual-payload.yaml");
    assert_eq!(p.payloads.len(), 1, "one payload between two lines");
    p.wind.gusts.enabled = false;
    let fly = |until: f64| {
        let mut f = Flight::new(p.clone(), seed).unwrap();
        while f.time_s() < until {
            f.step().unwrap();
        }
        f
    };
    let f = fly(60.0);
    let s = f.snapshot();
    let lower = p.payloads[0].line;
    // The payload's chain point: the radio's line ends there.
    let k = lower.elements;
    let payload = s.string_nodes_m[k];
    let (radio, ball) = (s.radio.position_m, s.ball.position_m);
    let g = 9.80665;
    let lower_tension: f64 = s.tensions_n[..k].iter().sum::<f64>() / k as f64;
    println!(
        "dual payload at 60 s: radio z {:.2} m, payload z {:.2} m, ball z {:.2} m, ball vz \
         {:.2} m/s, lower line tension {lower_tension:.3} N (radio weight {:.3} N)",
        radio[2],
        payload[2],
        ball[2],
        s.ball.velocity_mps[2],
        p.radio.mass_kg * g
    );
    assert!(radio[2] < payload[2] && payload[2] < ball[2]);
    let gap = payload[2] - (radio[2] + p.radio.attachment_offset_m);
    assert!(
        (gap / lower.full_length_m - 1.0).abs() < 0.05,
        "the lower line hangs straight: {gap} m"
    );
    let top_gap = ball[2] - payload[2];
    assert!(
        (top_gap / p.string.full_length_m - 1.0).abs() < 0.05,
        "the top line is paid out and straight: {top_gap} m"
    );
    let w = p.radio.mass_kg * g;
    assert!(
        (0.9 * w..1.6 * w).contains(&lower_tension),
        "lower line {lower_tension} N"
    );
    assert!(s.ball.velocity_mps[2] > 2.0, "climbs");
    let (a, b) = (fly(20.0), fly(20.0));
    let bits = |f: &Flight| {
        (f.solver().positions().iter())
            .chain(f.solver().velocities())
            .map(|x| x.to_bits())
            .collect::<Vec<_>>()
    };
    assert_eq!(bits(&a), bits(&b));
}

/// Issue 9: `sondetwin simulate launch-config/default.yaml --json` reports the whole flight:
/// launch → burst (28–35 km) → parachute open → landing, the peak fall speed after burst
/// (30–80 m/s), the sea-level-scaled descent rate per 5 km band (5–14 m/s), the touchdown
/// speed and the flight's peak acceleration and when. Run twice, the two summaries are
/// identical bit for bit (the wall-time fields aside). Δt = 0.2 s and the gusts off keep the
/// two whole flights cheap (a gusty one costs fifteen times more); the milestones do not
/// depend on them.
#[test]
fn simulate_default_json_reports_the_whole_flight_deterministically() {
    let cfg = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("launch-config/default.yaml");
    let run = || {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_sondetwin"))
            .args([
                "simulate",
                cfg.to_str().unwrap(),
                "--json",
                "--set",
                "flight.solver.dt_s=0.2",
                "--set",
                "flight.wind.gusts.enabled=false",
                "--set",
                "launch.time=2026-06-01T11:30:00Z",
            ])
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let mut v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        for k in ["wall_time_s", "real_time_factor"] {
            v.as_object_mut().unwrap().remove(k);
        }
        v
    };
    let (a, b) = std::thread::scope(|s| {
        let h = s.spawn(run);
        (run(), h.join().unwrap())
    });
    println!("{}", serde_json::to_string_pretty(&a).unwrap());
    assert_eq!(a, b, "two runs differ");
    assert_eq!(a["outcome"], "landed");
    let f = &a["flight"];
    let num = |v: &serde_json::Value| v.as_f64().unwrap_or(f64::NAN);
    let burst = num(&f["burst"]["altitude_m"]);
    assert!((28_000.0..=35_000.0).contains(&burst), "burst at {burst} m");
    let (tb, tp, tl) = (
        num(&f["burst"]["t_s"]),
        num(&f["parachute_open"]["t_s"]),
        num(&f["landing"]["t_s"]),
    );
    assert!(
        tb < tp && tp < tl,
        "burst {tb}, parachute {tp}, landing {tl}"
    );
    let fall = num(&f["peak_fall_speed_mps"]);
    assert!((30.0..=80.0).contains(&fall), "peak fall speed {fall}");
    let bands = f["descent_bands"].as_array().unwrap();
    assert!(bands.len() >= 6, "{bands:?}");
    for band in bands {
        let r = num(&band["sea_level_rate_mps"]);
        assert!((5.0..=14.0).contains(&r), "{band}");
    }
    let touchdown = num(&f["landing"]["touchdown_speed_mps"]);
    assert!(touchdown > 3.0 && touchdown < 15.0, "touchdown {touchdown}");
    assert!(num(&a["peak_radio_accel_mps2"]) > 9.0);
    assert!(num(&a["peak_radio_accel_time_s"]) > 0.0);
}
