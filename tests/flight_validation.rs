//! Flight model checks: exact Jacobian, validation case B, unrolling balances, the default
//! flight, the paper's take-off, determinism and the Euler-parameter normalisation.

use sondetwin::flight::{BallModel, Flight, FlightParams, StepOutcome};
use sondetwin::physics::atmosphere::Atmosphere;
use sondetwin::solver::{Kinematics, Linearization, SecondOrderSystem};

fn norm_error(s: &sondetwin::flight::Snapshot) -> f64 {
    let n = |e: [f64; 4]| (e.iter().map(|x| x * x).sum::<f64>() - 1.0).abs();
    n(s.ball.orientation).max(n(s.radio.orientation))
}

#[test]
fn linearize_matches_central_differences_of_the_residual() {
    let mut p = FlightParams::paper_takeoff();
    p.string.elements = 6;
    p.balloon.attachment_offset_m = 0.7;
    p.balloon.aero_offset_m = 0.2;
    p.balloon.kappa = 0.8;
    p.radio.aero_offset_m = -0.03;
    let mut f = Flight::new(p, 3).unwrap();
    for _ in 0..30 {
        f.step().unwrap();
    }
    let sys = f.system();
    let n = sys.dim();
    let (q, v, a) = (
        f.solver().positions().to_vec(),
        f.solver().velocities().to_vec(),
        f.solver().accelerations().to_vec(),
    );
    // Perturb into a generic state (tilted bodies, moving nodes).
    let mut state = [q, v, a];
    for (k, arr) in state.iter_mut().enumerate() {
        for (i, x) in arr.iter_mut().enumerate() {
            *x += 0.01 * (((i * 7 + k * 3) % 11) as f64 - 5.0) / 5.0;
        }
    }
    let t = f.time_s();
    let mut r = vec![0.0; n];
    let mut d = Linearization::zeros(n, sys.coupling_width());
    sys.linearize(
        t,
        Kinematics {
            q: &state[0],
            v: &state[1],
            a: &state[2],
        },
        &mut r,
        &mut d,
    )
    .unwrap();
    let mut worst = 0.0f64;
    for kind in 0..3 {
        for j in 0..n {
            let h = 1e-6;
            let mut sp = state.clone();
            sp[kind][j] += h;
            let mut rp = vec![0.0; n];
            sys.residual(
                t,
                Kinematics {
                    q: &sp[0],
                    v: &sp[1],
                    a: &sp[2],
                },
                &mut rp,
            )
            .unwrap();
            sp[kind][j] -= 2.0 * h;
            let mut rm = vec![0.0; n];
            sys.residual(
                t,
                Kinematics {
                    q: &sp[0],
                    v: &sp[1],
                    a: &sp[2],
                },
                &mut rm,
            )
            .unwrap();
            let m = [&d.k, &d.c, &d.m][kind];
            for i in 0..n {
                let fd = (rp[i] - rm[i]) / (2.0 * h);
                let ex = m.get(i, j);
                let err = (fd - ex).abs() / (1.0 + ex.abs());
                assert!(
                    err < 1e-4,
                    "d r[{}] / d {}[{}]: exact {ex}, fd {fd}",
                    sys.coordinate_name(i),
                    ["q", "v", "a"][kind],
                    sys.coordinate_name(j)
                );
                worst = worst.max(err);
            }
        }
    }
    println!("worst relative Jacobian error {worst:.2e}");
}

#[test]
fn case_b_terminal_ascent_rate() {
    let mut f = Flight::new(FlightParams::validation_case_b(), 0).unwrap();
    let mut sum = 0.0;
    let mut count = 0;
    while f.time_s() < 120.0 {
        f.step().unwrap();
        if f.time_s() > 60.0 {
            sum += f.snapshot().ball.velocity_mps[2];
            count += 1;
        }
    }
    let w = sum / count as f64;
    println!(
        "case B ascent {w:.5} m/s (closed form 4.624), stats {:?}",
        f.stats()
    );
    assert!((w / 4.624 - 1.0).abs() < 2e-3, "{w}");
}

#[test]
fn case_b_pendulum_period_with_ball_held() {
    let mut p = FlightParams::validation_case_b();
    p.balloon.held_fixed = true;
    p.aerodynamics = false;
    let mut f = Flight::new(p, 0).unwrap();
    let mut crossings = Vec::new();
    let mut prev = f.snapshot().radio.position_m[0];
    let mut prev_t = 0.0;
    while f.time_s() < 70.0 {
        f.step().unwrap();
        let x = f.snapshot().radio.position_m[0];
        if prev > 0.0 && x <= 0.0 {
            crossings.push(prev_t + (f.time_s() - prev_t) * prev / (prev - x));
        }
        prev = x;
        prev_t = f.time_s();
    }
    let period = (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64;
    println!(
        "swing period {period:.4} s (Bessel 10.942 s at this amplitude, 10.935 s small), {crossings:?}"
    );
    assert!((period / 10.935 - 1.0).abs() < 2e-3, "{period}");
}

/// MoorDyn (the pinned peer) flies the same case B, its input written from these parameters:
/// both reach the closed-form ascent rate, and their trajectories agree to the models'
/// differences (string drag lumped from element midpoints or taken at the nodes, bodies with
/// attitude or points), far inside the 30 m train's swing.
#[test]
fn case_b_flies_as_moordyn_flies_it() {
    use crate::moordyn_peer::{DT_S, fly_moordyn, fly_twin};
    let Some(py) = crate::interop_peers::python("case_b_flies_as_moordyn_flies_it") else {
        return;
    };
    let p = FlightParams::validation_case_b();
    let md = fly_moordyn(&py, &p, DT_S, 120.0, 1.0, 1).unwrap_or_else(|e| panic!("{e}"));
    let (twin, wall_s, _) = fly_twin(&p, 120.0, 1.0);
    let (w_md, w_twin) = (
        md.trajectory.mean_ascent_mps(60.0),
        twin.mean_ascent_mps(60.0),
    );
    let (radio, ball) = twin.max_distance_m(&md.trajectory);
    println!(
        "MoorDyn {}: ascent {w_md:.5} m/s ({:.3} s); twin {w_twin:.5} m/s ({wall_s:.3} s); trajectories at most {radio:.4} m (radio) and {ball:.4} m (balloon) apart over 120 s",
        md.version,
        md.init_s + md.run_s
    );
    for w in [w_md, w_twin] {
        assert!((w / 4.624 - 1.0).abs() < 2e-3, "{w}");
    }
    // The radio swings ±3 m about the balloon; both codes put it within centimetres.
    assert!(radio < 0.05 && ball < 0.05, "{radio} {ball}");
    // And the swing itself is there in both: released 3 m east, the radio is over a metre
    // west of the launch point within its first half period (damped by the air).
    let west = |t: &crate::moordyn_peer::Trajectory| {
        (t.t_s.iter().zip(&t.radio_m))
            .filter(|(t, _)| **t <= 8.0)
            .map(|(_, r)| r[0])
            .fold(f64::INFINITY, f64::min)
    };
    assert!(west(&md.trajectory) < -1.0 && west(&twin) < -1.0);
}

fn vacuum_payout() -> FlightParams {
    let mut p = FlightParams::validation_case_b();
    p.atmosphere = Atmosphere::Constant {
        temperature_k: 288.15,
        pressure_pa: 0.0,
        density_kgpm3: 0.0,
        viscosity_pas: 0.0,
        gravity_mps2: 0.0,
    };
    p.aerodynamics = false;
    p.string.initial_length_m = 3.0;
    p.string.full_length_m = 30.0;
    p.string.payout_speed_mps = 1.5;
    p.initial.radio_offset_m = [1.0, 0.5];
    p.balloon.model = BallModel::Fixed {
        diameter_m: 1.25,
        mass_kg: 0.05,
    };
    p
}

#[test]
fn unrolling_follows_a_of_t_and_balances_mass_and_momentum() {
    let p = vacuum_payout();
    let (rho, l_full) = (p.string.mass_per_length_kgpm, p.string.full_length_m);
    let mut f = Flight::new(p.clone(), 0).unwrap();
    let n = p.string.elements as f64;
    // Total momentum with the lumped masses of the model at string length a.
    let momentum = |f: &Flight, a: f64| {
        let m_r = p.radio.mass_kg + rho * a / (2.0 * n);
        let m_node = rho * a / n;
        let m_b = 0.05 + rho * l_full - rho * a + rho * a / (2.0 * n);
        let total_mass = m_r + m_node * (n - 1.0) + m_b;
        assert!((total_mass - (p.radio.mass_kg + 0.05 + rho * l_full)).abs() < 1e-15);
        let v = f.solver().velocities();
        let dim = f.system().dim();
        let mut mom = [0.0; 3];
        for c in 0..3 {
            mom[c] = m_r * v[c] + m_b * v[dim - 7 + c];
            for k in 0..(n as usize - 1) {
                mom[c] += m_node * v[7 + 3 * k + c];
            }
        }
        mom
    };
    // The taut start sets the ball moving away at the payout speed: nonzero but constant.
    let p0 = momentum(&f, p.string.initial_length_m);
    let mut deployed_at = None;
    let mut max_dp = 0.0f64;
    while f.time_s() < 25.0 {
        if let StepOutcome::StringDeployed { time_s } = f.step().unwrap() {
            deployed_at = Some(time_s);
        }
        let s = f.snapshot();
        let a_expected = (3.0 + 1.5 * s.time_s).min(l_full);
        assert!((s.string_length_m - a_expected).abs() < 1e-12);
        let mom = momentum(&f, s.string_length_m);
        max_dp = (0..3).fold(max_dp, |m, c| m.max((mom[c] - p0[c]).abs()));
    }
    println!(
        "vacuum payout: initial momentum {p0:.4?} kg·m/s, max change {max_dp:.3e}, deployed at \
         {deployed_at:?}"
    );
    assert!(
        p0.iter().any(|x| x.abs() > 1e-3),
        "the taut start gives momentum"
    );
    assert_eq!(deployed_at, Some(18.0));
    // Conservation is exact in the discrete equations; what is left is the Newton tolerance
    // (a few 1e-9 kg·m/s on a momentum of 0.1).
    assert!(max_dp < 1e-8, "{max_dp}");
}

/// Altitude bin of the ascent-rate check, m: long enough that the pendulum swing (15 s at
/// about 5 m/s, 75 m of climb) averages out, short enough to resolve the drag transition.
const ASCENT_BIN_M: f64 = 500.0;

/// One altitude bin of a simulated ascent.
#[derive(Debug, Clone, Copy)]
struct AscentBin {
    /// Lower edge, m.
    z0_m: f64,
    /// The radio's mean vertical speed across the bin: bin height over the time between its
    /// first crossings of the two edges (linear interpolation inside the step), m/s.
    mean_mps: f64,
    /// The quasi-steady terminal speed of the closed form at the bin centre, m/s.
    terminal_mps: f64,
    /// The ball's Reynolds number at the bin centre at the simulated speed.
    reynolds: f64,
}

/// Closed-form quasi-steady ascent rate at altitude z on the drag branch of the speed `w_mps`:
/// (ρV − m)g = ½ρ(C_D(Re(w))·A + C_D·A_r)·w_qs², with the balloon's volume from the library
/// (the gas at ambient T and at ambient p plus the film's superpressure).
/// Returns (w_qs, Re(w)).
fn terminal_ascent_rate(p: &FlightParams, z: f64, w_mps: f64) -> (f64, f64) {
    use sondetwin::physics::balloon::Balloon;
    use sondetwin::physics::drag::reynolds;
    let BallModel::Gas(bp) = p.balloon.model else {
        panic!("a gas balloon")
    };
    let string_mass = p.string.mass_per_length_kgpm * p.string.full_length_m;
    let chute = p.parachute.map_or(0.0, |c| c.mass_kg);
    let payload = p.radio.mass_kg + string_mass + p.balloon.unwinder_mass_kg + chute;
    let b = Balloon::fill(&bp, payload, &p.atmosphere.air(0.0)).unwrap();
    let air = p.atmosphere.air(z);
    let g: f64 = p.atmosphere.gravity(z);
    let v: f64 = b.volume_m3(&air);
    let d = (6.0 * v / std::f64::consts::PI).cbrt();
    let area = std::f64::consts::PI / 4.0 * d * d;
    let lift = (air.density_kgpm3 * (v + p.radio.volume_m3) - b.total_mass_kg() - payload) * g;
    let re = reynolds(air.density_kgpm3, w_mps, d, air.viscosity_pas);
    let cda = p.balloon.drag.cd(re) * area + p.radio.drag_area_m2;
    ((2.0 * lift / (air.density_kgpm3 * cda)).sqrt(), re)
}

/// How long after the string is fully paid out the snap of the stopping unwinder may still
/// shorten slabs, s.
const SNAP_S: f64 = 10.0;

/// Runs a flight to burst; returns the burst (altitude, time), the ascent bins, the worst
/// | |ε|² − 1 |, the smallest slab length used from [`SNAP_S`] after the payout on, and the
/// solver stats.
fn fly_to_burst(p: &FlightParams, seed: u64) -> ToBurst {
    let mut f = Flight::new(p.clone(), seed).unwrap();
    let mut worst_norm = 0.0f64;
    let mut min_dt = f64::INFINITY;
    let mut deployed = false;
    let mut deploy_time = f64::INFINITY;
    let mut short = (0u64, 0.0f64); // slabs shorter than Δt during the payout, their total time
    let mut short_after = Vec::new(); // (t, slab, ball z) of the first short slabs after it
    let mut crossings = Vec::new(); // first time the radio passes each bin edge
    let mut prev = (0.0, f.snapshot().radio.position_m[2]);
    let burst = loop {
        let out = f.step().unwrap();
        let s = f.snapshot();
        let slab = f.solver().last_slab().unwrap().duration();
        if !deployed && slab < p.solver.dt_s * (1.0 - 1e-9) {
            short.0 += 1;
            short.1 += slab;
        }
        if deployed && slab < p.solver.dt_s * (1.0 - 1e-9) && short_after.len() < 8 {
            short_after.push((s.time_s, slab, s.ball.position_m[2]));
        }
        // The burst's own step may be shortened to end at the burst instant.
        let bursting = matches!(out, StepOutcome::Burst { .. });
        if s.time_s > deploy_time + SNAP_S && !bursting {
            min_dt = min_dt.min(slab);
        }
        if let StepOutcome::StringDeployed { time_s } = out {
            deployed = true;
            deploy_time = time_s;
        }
        worst_norm = worst_norm.max(norm_error(&s));
        let z = s.radio.position_m[2];
        loop {
            let edge = crossings.len() as f64 * ASCENT_BIN_M;
            if z < edge {
                break;
            }
            let frac = if z > prev.1 {
                (edge - prev.1) / (z - prev.1)
            } else {
                1.0
            };
            crossings.push(prev.0 + frac.clamp(0.0, 1.0) * (s.time_s - prev.0));
        }
        prev = (s.time_s, z);
        if let StepOutcome::Burst { altitude_m, time_s } = out {
            break (altitude_m, time_s);
        }
        assert!(f.time_s() < 4.0 * 3600.0, "no burst after 4 h");
    };
    let bins = crossings
        .windows(2)
        .enumerate()
        .skip(1) // the first bin starts at the ground edge 0 m, the radio at 1.5 m
        .map(|(k, w)| {
            let z0 = k as f64 * ASCENT_BIN_M;
            let mean = ASCENT_BIN_M / (w[1] - w[0]);
            let (terminal, reynolds) = terminal_ascent_rate(p, z0 + 0.5 * ASCENT_BIN_M, mean);
            AscentBin {
                z0_m: z0,
                mean_mps: mean,
                terminal_mps: terminal,
                reynolds,
            }
        })
        .collect();
    println!(
        "payout: {} slabs shorter than Δt covering {:.2} s; after it (t, slab, ball z): \
         {short_after:.4?}",
        short.0, short.1,
    );
    (burst, bins, worst_norm, min_dt, f.stats())
}

/// What [`fly_to_burst`] returns.
type ToBurst = (
    (f64, f64),
    Vec<AscentBin>,
    f64,
    f64,
    sondetwin::solver::SolverStats,
);

/// The default flight to burst (seed 1), flown once for the tests that read it: a minute of
/// the suite's time each.
fn default_flight_to_burst() -> &'static ToBurst {
    static FLOWN: std::sync::OnceLock<ToBurst> = std::sync::OnceLock::new();
    FLOWN.get_or_init(|| fly_to_burst(&FlightParams::default(), 1))
}

#[test]
fn default_flight_ascends_at_4_to_9_mps_bursts_at_25_to_35_km_and_stays_normalised() {
    let (burst, bins, worst_norm, min_dt, stats) = default_flight_to_burst();
    let (burst, worst_norm, min_dt) = (*burst, *worst_norm, *min_dt);
    println!(
        "default flight: burst at {:.0} m after {:.0} s; max | |ε|²−1 | {worst_norm:.2e}; \
         smallest slab from 10 s after the payout {min_dt} s; {stats:?}",
        burst.0, burst.1
    );
    println!("500-m bins (lower edge km: radio mean / closed-form terminal m/s, ball Re):");
    for b in bins.iter() {
        println!(
            "  {:5.1}: {:.2} / {:.2}  Re {:.2e}",
            b.z0_m / 1e3,
            b.mean_mps,
            b.terminal_mps,
            b.reynolds
        );
    }
    assert!(burst.0 > 25_000.0 && burst.0 < 35_000.0, "{burst:?}");
    assert!(worst_norm < 1e-9, "{worst_norm}");
    assert!(stats.rejected_slabs < 1000, "{stats:?}");
    assert!(
        min_dt > 0.1 - 1e-9,
        "a slab after the payout's snap was shortened to {min_dt} s"
    );
    // The simulated climb is the physics of the model: with the smooth drag law (issue 9)
    // every bin's mean is the closed-form terminal rate, the drag transition included.
    for b in bins.iter() {
        assert!((b.mean_mps / b.terminal_mps - 1.0).abs() < 0.03, "{b:?}");
    }
    // The band; `default_flight_ascent_rate_stays_within_4_to_9_mps_up_to_burst` checks it
    // alone.
    for b in bins.iter() {
        assert!(b.mean_mps > 4.0 && b.mean_mps < 9.0, "{b:?}");
    }
}

/// Issue 2's must-show was 4–7 m/s in every 500 m bin up to burst, with the latex film's
/// superpressure (src/physics/balloon.rs) slowing the stratospheric climb. Issue 9 made the
/// default fill the launch crews' (1.12 kg nozzle lift for 0.25 kg, the anchors' table, in
/// place of 0.65 kg): the climb is now 6.1–6.5 m/s to 16 km and speeds up to 8.5 m/s at
/// 31 km, so the band is 4–9 m/s until the fidelity calibration of issue 9 settles the fill.
///
/// Issue 9's must-show on the same flight (the default has no fluctuation models): the mean
/// ascent rate changes by less than 0.4 m/s between consecutive 1 km bands up to 25 km (the
/// former linear drag law dipped by 1.1 m/s at its transition).
#[test]
fn default_flight_ascent_rate_stays_within_4_to_9_mps_up_to_burst() {
    let (_, bins, ..) = default_flight_to_burst();
    // 1 km bands from pairs of 500 m bins (1 km over the sum of the two crossing times); the
    // first 500 m bin is skipped by `fly_to_burst`, so the bands start at 500 m.
    let bands: Vec<(f64, f64)> = bins
        .chunks_exact(2)
        .map(|p| {
            let mean = 2.0 / (1.0 / p[0].mean_mps + 1.0 / p[1].mean_mps);
            (p[0].z0_m, mean)
        })
        .filter(|(z0, _)| z0 + 1000.0 <= 25_000.0)
        .collect();
    println!("1 km bands up to 25 km (lower edge km: mean ascent m/s):");
    for (z0, m) in &bands {
        println!("  {:5.1}: {m:.2}", z0 / 1e3);
    }
    for w in bands.windows(2) {
        let change = (w[1].1 - w[0].1).abs();
        assert!(change < 0.4, "{:?} -> {:?}: {change:.2} m/s", w[0], w[1]);
    }
    for b in bins.iter() {
        assert!(b.mean_mps > 4.0 && b.mean_mps < 9.0, "{b:?}");
    }
}

/// Worst | |ε|² − 1 | of ball and radio over `seconds` of the paper's take-off (payout, wind
/// (15), gusts), with or without the end-of-slab projection.
fn takeoff_normalisation(projection: bool, seconds: f64) -> f64 {
    let mut p = FlightParams::paper_takeoff();
    p.euler_projection = projection;
    let mut f = Flight::new(p, 5).unwrap();
    let mut worst = 0.0f64;
    while f.time_s() < seconds {
        f.step().unwrap();
        worst = worst.max(norm_error(&f.snapshot()));
    }
    worst
}

#[test]
fn euler_parameters_stay_normalised_through_a_flight() {
    let with = takeoff_normalisation(true, 120.0);
    let without = takeoff_normalisation(false, 120.0);
    println!(
        "take-off 120 s: max | |ε|²−1 | {with:.2e} with the projection, {without:.2e} with the \
         paper's τ² row alone"
    );
    assert!(with < 1e-9, "{with}");
    // The paper's row alone bounds the error but not to 1e-9: if it did, the projection
    // would be superfluous and this test should say so.
    assert!(without > 1e-9 && without < 1e-3, "{without}");
}

fn run_takeoff(seed: u64, seconds: f64) -> Vec<u64> {
    let mut f = Flight::new(FlightParams::paper_takeoff(), seed).unwrap();
    let mut bits = Vec::new();
    while f.time_s() < seconds {
        f.step().unwrap();
        let s = f.snapshot();
        bits.extend(
            s.radio
                .position_m
                .iter()
                .chain(&s.radio.velocity_mps)
                .map(|x| x.to_bits()),
        );
    }
    bits
}

#[test]
fn same_seed_is_identical_bit_for_bit_and_another_seed_changes_the_gusts() {
    let a = run_takeoff(11, 20.0);
    let b = run_takeoff(11, 20.0);
    let c = run_takeoff(12, 20.0);
    assert_eq!(a, b);
    assert_ne!(a, c);
}

/// (t, radio horizontal position, radio horizontal velocity, mean wind (15) at the radio).
type RadioSampleRow = (f64, [f64; 2], [f64; 2], [f64; 2]);

/// What the take-off test looks at, sampled at every slab end over 120 s.
struct TakeoffRun {
    radio: Vec<RadioSampleRow>,
    /// Horizontal velocity of the radio relative to the ball, m/s.
    relative_velocity: Vec<[f64; 2]>,
    deployed: bool,
}

fn run_paper_takeoff(p: FlightParams, seed: u64) -> TakeoffRun {
    let mut f = Flight::new(p, seed).unwrap();
    let mut run = TakeoffRun {
        radio: Vec::new(),
        relative_velocity: Vec::new(),
        deployed: false,
    };
    while f.time_s() < 120.0 {
        if let StepOutcome::StringDeployed { .. } = f.step().unwrap() {
            run.deployed = true;
        }
        let s = f.snapshot();
        let (r, b) = (&s.radio, &s.ball);
        let w = f.wind().mean_velocity(r.position_m[2]);
        run.radio.push((
            s.time_s,
            [r.position_m[0], r.position_m[1]],
            [r.velocity_mps[0], r.velocity_mps[1]],
            [w[0], w[1]],
        ));
        run.relative_velocity.push([
            r.velocity_mps[0] - b.velocity_mps[0],
            r.velocity_mps[1] - b.velocity_mps[1],
        ]);
    }
    run
}

/// Mean radio velocity and mean wind (15) at the radio over [t0, t1), m/s.
fn window_means(run: &TakeoffRun, t0: f64, t1: f64) -> ([f64; 2], [f64; 2]) {
    let sel: Vec<_> = run.radio.iter().filter(|r| r.0 >= t0 && r.0 < t1).collect();
    let n = sel.len() as f64;
    let mean = |f: &dyn Fn(&RadioSampleRow) -> [f64; 2]| {
        let s = sel.iter().fold([0.0, 0.0], |a, r| {
            let v = f(r);
            [a[0] + v[0], a[1] + v[1]]
        });
        [s[0] / n, s[1] / n]
    };
    (mean(&|r| r.2), mean(&|r| r.3))
}

fn angle_deg(a: [f64; 2], b: [f64; 2]) -> f64 {
    let d = (a[1].atan2(a[0]) - b[1].atan2(b[0])).to_degrees();
    (d + 540.0).rem_euclid(360.0) - 180.0
}

/// Swing measures of the radio against the ball after `t0`: sign changes of the relative
/// horizontal velocity along its principal direction, and its rms, m/s.
fn swing(run: &TakeoffRun, t0: f64) -> (usize, f64) {
    let rel: Vec<[f64; 2]> = run
        .radio
        .iter()
        .zip(&run.relative_velocity)
        .filter(|(r, _)| r.0 >= t0)
        .map(|(_, v)| *v)
        .collect();
    let n = rel.len() as f64;
    let (sxx, sxy, syy) = rel.iter().fold((0.0, 0.0, 0.0), |a, v| {
        (a.0 + v[0] * v[0], a.1 + v[0] * v[1], a.2 + v[1] * v[1])
    });
    let theta = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let along: Vec<f64> = rel
        .iter()
        .map(|v| v[0] * theta.cos() + v[1] * theta.sin())
        .collect();
    let changes = along.windows(2).filter(|w| w[0] * w[1] < 0.0).count();
    (changes, ((sxx + syy) / n).sqrt())
}

#[test]
fn paper_takeoff_drifts_with_wind_15_and_swings() {
    let run = run_paper_takeoff(FlightParams::paper_takeoff(), 5);
    assert!(
        run.deployed,
        "the string did not finish paying out in 120 s"
    );
    // Drift: the radio's mean horizontal velocity follows the mean wind (15) at its height,
    // near the ground (−2.8, 1.4 m/s: towards west-north-west) and later higher up, where
    // (15) has turned towards the north. Windows of 30 s average out the swing.
    let (v_early, w_early) = window_means(&run, 5.0, 35.0);
    let (v_late, w_late) = window_means(&run, 90.0, 120.0);
    let turn = angle_deg(w_late, w_early);
    let last = run.radio.last().unwrap();
    println!(
        "take-off: radio at {:.1?} m after 120 s; radio mean velocity {v_early:.2?} vs wind \
         {w_early:.2?} (5-35 s), {v_late:.2?} vs {w_late:.2?} (90-120 s); wind turns {turn:.0}°",
        last.1
    );
    for (v, w) in [(v_early, w_early), (v_late, w_late)] {
        let (sv, sw) = (v[0].hypot(v[1]), w[0].hypot(w[1]));
        assert!(
            angle_deg(v, w).abs() < 25.0,
            "drift {v:?} against wind {w:?}"
        );
        assert!(
            (sv / sw - 1.0).abs() < 0.35,
            "drift speed {sv} against wind {sw}"
        );
    }
    assert!(
        turn.abs() > 30.0,
        "wind (15) should turn with height: {turn}"
    );
    // The net displacement is the integral of (15) along the climb.
    let mut expected = [0.0, 0.0];
    for w in run.radio.windows(2) {
        let dt = w[1].0 - w[0].0;
        expected[0] += w[1].3[0] * dt;
        expected[1] += w[1].3[1] * dt;
    }
    println!(
        "displacement {:.1?} m, integral of (15) {expected:.1?} m",
        last.1
    );
    assert!(angle_deg(last.1, expected).abs() < 20.0);
    // Swing: after the payout (60 s) the radio oscillates against the ball.
    let (changes, rms) = swing(&run, 60.0);
    println!("swing after 60 s: {changes} sign changes of the relative velocity, rms {rms:.3} m/s");
    assert!(changes >= 6, "{changes} sign changes in 60 s");
    assert!(rms > 0.1, "relative rms {rms}");
}

#[test]
fn calm_takeoff_does_not_drift_or_swing() {
    // The control of the test above: without wind and gusts the same thresholds must fail.
    let mut p = FlightParams::paper_takeoff();
    p.wind.kind = sondetwin::physics::wind::WindKind::Calm;
    p.wind.gusts.enabled = false;
    let run = run_paper_takeoff(p, 5);
    let last = run.radio.last().unwrap();
    let (_, rms) = swing(&run, 60.0);
    println!(
        "calm take-off: radio at {:.3?} m, relative rms {rms:.2e} m/s",
        last.1
    );
    assert!(last.1[0].hypot(last.1[1]) < 1.0);
    assert!(rms < 0.01, "{rms}");
}

/// Peak |specific force| of the radio (what its accelerometer reads), in g, in each window of
/// `window_s` over the first `seconds`, sampled four times per slab from the slab polynomials.
pub fn peak_specific_force_g(p: &FlightParams, seed: u64, seconds: f64, window_s: f64) -> Vec<f64> {
    let mut f = Flight::new(p.clone(), seed).unwrap();
    let g0 = 9.80665;
    let mut peaks = vec![0.0f64; (seconds / window_s).ceil() as usize];
    while f.time_s() < seconds {
        let t0 = f.time_s();
        f.step().unwrap();
        let t1 = f.time_s();
        for k in 1..=4 {
            let r = f.radio_at(t0 + (t1 - t0) * k as f64 / 4.0);
            let sf = r.specific_force_mps2;
            let a = (sf[0] * sf[0] + sf[1] * sf[1] + sf[2] * sf[2]).sqrt() / g0;
            let i = ((r.time_s / window_s) as usize).min(peaks.len() - 1);
            peaks[i] = peaks[i].max(a);
        }
    }
    peaks
}

#[test]
fn gusty_launch_exceeds_2_g_in_some_intervals_and_not_in_others() {
    let window = 30.0;
    // Ten windows: the snap and gusty windows on both sides of 2 g (600 s showed nothing more
    // and cost a minute of the suite).
    let peaks = peak_specific_force_g(&FlightParams::gusty_accel(), 7, 300.0, window);
    println!(
        "gusty launch, peak |specific force| per 30 s (g): {:?}",
        peaks
            .iter()
            .map(|a| (a * 100.0).round() / 100.0)
            .collect::<Vec<_>>()
    );
    let above = peaks.iter().filter(|&&a| a > 2.0).count();
    assert!(above >= 1, "never above 2 g");
    assert!(above < peaks.len(), "always above 2 g");
    // Above 2 g is the snap when the unwinder stops (47 s: a 1 m/s velocity step through the
    // elastic 50 m string), in calm air too; after it the gusts keep the radio clearly off the
    // calm 1 g, above 2 g in some windows and below it in others. (Before issue 9 the gusts
    // alone stayed below 2 g after the snap; with the air's acceleration in the inertial
    // forces, (ρV + Δm)·Du/Dt, the balloon, whose added mass exceeds its own, answers the
    // gusts fully and the radio reaches 3.7 g.)
    let calm = peak_specific_force_g(&FlightParams::default(), 7, 120.0, window);
    println!("calm default launch (g): {calm:.2?}");
    let after = |p: &[f64]| p[2..].iter().cloned().fold(0.0f64, f64::max);
    assert!(calm[1] > 2.0, "the unwinder's snap disappeared: {calm:?}");
    assert!(after(&calm) < 1.05, "{calm:?}");
    assert!(after(&peaks) > 1.1, "{peaks:?}");
    assert!(
        peaks[2..].iter().any(|&a| a < 2.0) && peaks[2..].iter().any(|&a| a > 2.0),
        "{peaks:?}"
    );
}

/// The `flight:` block of a launch config, exactly as the config layer hands it over.
#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct FlightBlock {
    #[allow(dead_code)] // only deserialised: the test is whether it parses
    flight: FlightParams,
}

/// The `flight:` section of a shipped launch config, through the config layer.
fn flight_config(name: &str) -> FlightParams {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("launch-config")
        .join(name);
    sondetwin::config::load(&path, &[])
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .config
        .flight
}

#[test]
fn flight_config_yaml_matches_the_named_scenarios() {
    let mut case_b = flight_config("validation/case-b.yaml");
    let expected = FlightParams::validation_case_b();
    // The viscosity is written with 16 digits; compare it, then the rest exactly.
    if let (
        Atmosphere::Constant {
            viscosity_pas: a, ..
        },
        Atmosphere::Constant {
            viscosity_pas: b, ..
        },
    ) = (&case_b.atmosphere, &expected.atmosphere)
    {
        assert!((a / b - 1.0).abs() < 1e-12, "{a} {b}");
    }
    case_b.atmosphere = expected.atmosphere;
    assert_eq!(case_b, expected);
    assert_eq!(
        flight_config("paper-takeoff.yaml"),
        FlightParams::paper_takeoff()
    );
    assert_eq!(
        flight_config("gusty-accel.yaml"),
        FlightParams::gusty_accel()
    );
    // Unknown keys are errors that name the key.
    let err = serde_yaml_ng::from_str::<FlightBlock>("flight: {string: {lenght_m: 3}}")
        .unwrap_err()
        .to_string();
    assert!(err.contains("lenght_m"), "{err}");
}
