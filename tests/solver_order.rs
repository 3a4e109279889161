//! Observed order at the time nodes, exactness, the pendulum period and step control of the
//! TDG slab solver on reference problems with known solutions.

use sondetwin::solver::analysis::{DampedOscillator, FreeTop, Pendulum, observed_order};
use sondetwin::solver::{
    Kinematics, Linearization, SecondOrderSystem, SolverError, SystemError, TdgOptions, TdgSolver,
};

fn opts(p: usize, dt: f64) -> TdgOptions {
    TdgOptions {
        degree: p,
        dt_s: dt,
        min_dt_s: dt * 1e-3,
        newton_atol: 1e-14,
        newton_rtol: 1e-15,
        ..TdgOptions::default()
    }
}

/// Nodal error of the (damped) oscillator after `t_end`, in (u, u̇).
pub fn oscillator_error(sys: DampedOscillator, o: TdgOptions, t_end: f64) -> f64 {
    let (u0, v0) = (1.0, 0.3);
    let mut s = TdgSolver::new(&sys, 0.0, &[u0], &[v0], o.clone()).unwrap();
    while s.time() < t_end - 1e-9 {
        s.step_until(&sys, t_end).unwrap();
    }
    let (u, v) = sys.exact(u0, v0, s.time());
    (s.positions()[0] - u)
        .abs()
        .max((s.velocities()[0] - v).abs())
}

/// The top's reference by classical RK4 on (ε, ω_body) with a tiny step.
pub fn top_reference(top: &FreeTop, e0: [f64; 4], w0: [f64; 3], t_end: f64) -> [f64; 4] {
    let i = top.inertia;
    let f = |e: &[f64; 4], w: &[f64; 3]| {
        let de = FreeTop::euler_rate(e, w);
        let iw = [i[0] * w[0], i[1] * w[1], i[2] * w[2]];
        let dw = [
            -(w[1] * iw[2] - w[2] * iw[1]) / i[0],
            -(w[2] * iw[0] - w[0] * iw[2]) / i[1],
            -(w[0] * iw[1] - w[1] * iw[0]) / i[2],
        ];
        (de, dw)
    };
    let n = 200_000;
    let h = t_end / n as f64;
    let (mut e, mut w) = (e0, w0);
    let add = |e: &[f64; 4], w: &[f64; 3], de: &[f64; 4], dw: &[f64; 3], s: f64| {
        let mut e2 = *e;
        let mut w2 = *w;
        for k in 0..4 {
            e2[k] += s * de[k];
        }
        for k in 0..3 {
            w2[k] += s * dw[k];
        }
        (e2, w2)
    };
    for _ in 0..n {
        let (k1e, k1w) = f(&e, &w);
        let (e2, w2) = add(&e, &w, &k1e, &k1w, 0.5 * h);
        let (k2e, k2w) = f(&e2, &w2);
        let (e3, w3) = add(&e, &w, &k2e, &k2w, 0.5 * h);
        let (k3e, k3w) = f(&e3, &w3);
        let (e4, w4) = add(&e, &w, &k3e, &k3w, h);
        let (k4e, k4w) = f(&e4, &w4);
        for k in 0..4 {
            e[k] += h / 6.0 * (k1e[k] + 2.0 * k2e[k] + 2.0 * k3e[k] + k4e[k]);
        }
        for k in 0..3 {
            w[k] += h / 6.0 * (k1w[k] + 2.0 * k2w[k] + 2.0 * k3w[k] + k4w[k]);
        }
    }
    e
}

pub const TOP_E0: [f64; 4] = [0.0, 0.0, 0.0, 1.0];
pub const TOP_W0: [f64; 3] = [0.6, 0.9, 0.3];

/// The reference end orientation of the order tests' top (inertia 1, 2, 3) from
/// (`TOP_E0`, `TOP_W0`) after `t_end`.
pub fn standard_top_reference(t_end: f64) -> [f64; 4] {
    let top = FreeTop {
        inertia: [1.0, 2.0, 3.0],
        tau_s: 0.0,
        project: false,
    };
    top_reference(&top, TOP_E0, TOP_W0, t_end)
}

/// The free top's two step sizes for degree p: half of [`order_steps`].
pub fn top_steps(p: usize) -> (f64, f64) {
    let (h1, h2) = order_steps(p);
    (h1 / 2.0, h2 / 2.0)
}

/// Nodal error in ε of the free top after `t_end`.
pub fn top_error(o: TdgOptions, t_end: f64, reference: &[f64; 4]) -> f64 {
    top_error_alpha(o, t_end, reference, 0.1)
}

/// As [`top_error`] with the normalisation's τ = α·Δt.
pub fn top_error_alpha(o: TdgOptions, t_end: f64, reference: &[f64; 4], alpha: f64) -> f64 {
    let tau = alpha * o.dt_s;
    top_error_with(o, t_end, reference, tau, false)
}

/// As [`top_error`] with τ given (∞: the differentiated constraint only) and the
/// end-of-slab projection on or off.
pub fn top_error_with(
    o: TdgOptions,
    t_end: f64,
    reference: &[f64; 4],
    tau_s: f64,
    project: bool,
) -> f64 {
    let top = FreeTop {
        inertia: [1.0, 2.0, 3.0],
        tau_s,
        project,
    };
    let v0 = FreeTop::euler_rate(&TOP_E0, &TOP_W0);
    let mut s = TdgSolver::new(&top, 0.0, &TOP_E0, &v0, o.clone()).unwrap();
    while s.time() < t_end - 1e-9 {
        s.step_until(&top, t_end).unwrap();
    }
    (0..4)
        .map(|k| (s.positions()[k] - reference[k]).abs())
        .fold(0.0, f64::max)
}

/// Step sizes per degree that keep both errors above round-off and inside the asymptotic range.
pub fn order_steps(p: usize) -> (f64, f64) {
    match p {
        1 => (0.1, 0.05),
        2 => (0.4, 0.2),
        3 => (0.8, 0.4),
        _ => (1.0, 0.5),
    }
}

#[test]
fn oscillator_nodal_order_is_2p() {
    let sys = DampedOscillator {
        omega: 1.0,
        zeta: 0.0,
    };
    for p in 1..=4 {
        let (h1, h2) = order_steps(p);
        let e1 = oscillator_error(sys, opts(p, h1), 8.0);
        let e2 = oscillator_error(sys, opts(p, h2), 8.0);
        let order = observed_order(e1, e2);
        println!("oscillator p={p}: e({h1})={e1:.3e} e({h2})={e2:.3e} order {order:.2}");
        assert!(
            (order - 2.0 * p as f64).abs() < 0.35,
            "p={p}: order {order}"
        );
    }
}

#[test]
fn damped_oscillator_nodal_order_is_2p_and_p_without_velocity_jump() {
    let sys = DampedOscillator {
        omega: 1.0,
        zeta: 0.1,
    };
    for p in 1..=4 {
        let (h1, h2) = order_steps(p);
        let order = observed_order(
            oscillator_error(sys, opts(p, h1), 8.0),
            oscillator_error(sys, opts(p, h2), 8.0),
        );
        let without = |h| TdgOptions {
            velocity_jump_term: false,
            ..opts(p, h)
        };
        let order_without = observed_order(
            oscillator_error(sys, without(h1 / 2.0), 8.0),
            oscillator_error(sys, without(h2 / 2.0), 8.0),
        );
        println!("damped p={p}: order {order:.2}, without (C − Ṁ) jump {order_without:.2}");
        assert!(
            (order - 2.0 * p as f64).abs() < 0.35,
            "p={p}: order {order}"
        );
        assert!(
            (order_without - p as f64).abs() < 0.35,
            "p={p}: order without {order_without}"
        );
    }
}

#[test]
fn free_asymmetric_top_nodal_order_is_2p() {
    let t_end = 4.0;
    let reference = standard_top_reference(t_end);
    for p in 1..=4 {
        let (h1, h2) = top_steps(p);
        let e1 = top_error(opts(p, h1), t_end, &reference);
        let e2 = top_error(opts(p, h2), t_end, &reference);
        let order = observed_order(e1, e2);
        let without = |h| TdgOptions {
            velocity_jump_term: false,
            ..opts(p, h)
        };
        let order_without = observed_order(
            top_error(without(h1), t_end, &reference),
            top_error(without(h2), t_end, &reference),
        );
        println!(
            "top p={p}: e={e1:.3e},{e2:.3e} order {order:.2}, without jump {order_without:.2}"
        );
        // p = 3, 4 reach only about 4: the normalisation row limits them (src/solver/numerics.md).
        let expected = (2.0 * p as f64).min(4.0);
        assert!(order > expected - 0.5, "p={p}: order {order}");
        assert!(
            order_without < 2.0 * p as f64 - 0.5,
            "p={p}: without {order_without}"
        );
    }
}

/// A free particle under a constant force: m q̈ = F.
struct ConstantForce {
    mass: f64,
    force: f64,
}

impl SecondOrderSystem for ConstantForce {
    fn dim(&self) -> usize {
        1
    }
    fn coupling_width(&self) -> usize {
        0
    }
    fn coordinate_name(&self, _i: usize) -> String {
        "x".into()
    }
    fn residual(&self, _t: f64, x: Kinematics<'_>, r: &mut [f64]) -> Result<(), SystemError> {
        r[0] = self.mass * x.a[0] - self.force;
        Ok(())
    }
    fn linearize(
        &self,
        t: f64,
        x: Kinematics<'_>,
        r: &mut [f64],
        d: &mut Linearization,
    ) -> Result<(), SystemError> {
        self.residual(t, x, r)?;
        d.m.add(0, 0, self.mass);
        Ok(())
    }
}

#[test]
fn p1_is_exact_at_the_nodes_for_a_constant_force() {
    let sys = ConstantForce {
        mass: 2.0,
        force: -3.0,
    };
    let (x0, v0) = (1.5, 4.0);
    let mut s = TdgSolver::new(&sys, 0.0, &[x0], &[v0], opts(1, 0.7)).unwrap();
    for _ in 0..10 {
        s.step(&sys).unwrap();
        let t = s.time();
        let g = sys.force / sys.mass;
        let x = x0 + v0 * t + 0.5 * g * t * t;
        assert!(
            (s.positions()[0] - x).abs() < 1e-11 * x.abs().max(1.0),
            "x at t={t}"
        );
        assert!(
            (s.velocities()[0] - (v0 + g * t)).abs() < 1e-11,
            "v at t={t}"
        );
    }
}

#[test]
fn pendulum_period_matches_elliptic_integral() {
    // Large amplitude (2 rad): the period is 1.35 times the harmonic one.
    let sys = Pendulum {
        g_over_l: 9.81 / 30.0,
    };
    let theta0 = 2.0;
    let exact = sys.exact_period(theta0);
    for p in [2, 3] {
        let o = opts(p, 0.1);
        let mut s = TdgSolver::new(&sys, 0.0, &[theta0], &[0.0], o).unwrap();
        // Period from the downward zero crossings of θ̇ (θ at a maximum), located inside the
        // slab polynomial by bisection.
        let mut crossings = Vec::new();
        let mut prev_v = 0.0;
        while s.time() < 3.2 * exact {
            s.step(&sys).unwrap();
            let v = s.velocities()[0];
            if s.time() > 1.0 && prev_v > 0.0 && v <= 0.0 {
                let slab = s.last_slab().unwrap();
                let (mut lo, mut hi) = (slab.start_time(), slab.end_time());
                for _ in 0..60 {
                    let mid = 0.5 * (lo + hi);
                    if slab.coordinate(0, mid)[1] > 0.0 {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                crossings.push(0.5 * (lo + hi));
            }
            prev_v = v;
        }
        assert!(crossings.len() >= 2, "found {crossings:?}");
        let period = (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64;
        let rel = period / exact - 1.0;
        println!("pendulum p={p}: period {period:.6} s, exact {exact:.6} s, rel. error {rel:.2e}");
        assert!(rel.abs() < if p == 2 { 1e-4 } else { 1e-6 }, "p={p}: {rel}");
    }
}

#[test]
fn statistics_count_the_work() {
    let sys = Pendulum { g_over_l: 1.0 };
    let mut s = TdgSolver::new(&sys, 0.0, &[1.0], &[0.0], TdgOptions::default()).unwrap();
    for _ in 0..50 {
        s.step(&sys).unwrap();
    }
    let st = s.stats();
    assert_eq!(st.steps, 50);
    assert_eq!(st.rejected_slabs, 0);
    assert!(
        st.newton_iterations >= 50 && st.newton_iterations <= 4 * 50,
        "{st:?}"
    );
    // With Jacobian reuse, far fewer Jacobians than iterations.
    assert!(st.jacobian_evaluations < st.newton_iterations / 2, "{st:?}");
    assert!((s.time() - 5.0).abs() < 1e-12);
}

/// A system that cannot be evaluated beyond a time: the solver must shrink and then fail with
/// the time, the slab and the coordinate's name.
struct Wall;

impl SecondOrderSystem for Wall {
    fn dim(&self) -> usize {
        1
    }
    fn coupling_width(&self) -> usize {
        0
    }
    fn coordinate_name(&self, _i: usize) -> String {
        "probe.x".into()
    }
    fn residual(&self, t: f64, x: Kinematics<'_>, r: &mut [f64]) -> Result<(), SystemError> {
        r[0] = x.a[0] + if t > 0.35 { f64::NAN } else { 0.0 };
        Ok(())
    }
    fn linearize(
        &self,
        t: f64,
        x: Kinematics<'_>,
        r: &mut [f64],
        d: &mut Linearization,
    ) -> Result<(), SystemError> {
        self.residual(t, x, r)?;
        d.m.add(0, 0, 1.0);
        Ok(())
    }
}

#[test]
fn failure_shrinks_then_reports_time_slab_and_coordinate() {
    let mut s = TdgSolver::new(&Wall, 0.0, &[0.0], &[1.0], TdgOptions::default()).unwrap();
    let mut last = Ok(0.0);
    for _ in 0..100 {
        last = s.step(&Wall);
        if last.is_err() {
            break;
        }
    }
    match last {
        Err(SolverError::StepTooSmall {
            time_s,
            slab,
            worst_coordinate,
            ..
        }) => {
            assert!(time_s > 0.3 && time_s <= 0.3501, "{time_s}");
            assert!(slab >= 3);
            assert_eq!(worst_coordinate, "probe.x");
        }
        other => panic!("expected StepTooSmall, got {other:?}"),
    }
    assert!(s.stats().rejected_slabs > 5);
}

#[test]
fn invalid_options_name_the_field() {
    let o = TdgOptions {
        degree: 5,
        ..TdgOptions::default()
    };
    let e = TdgSolver::new(&Wall, 0.0, &[0.0], &[0.0], o).unwrap_err();
    assert!(e.to_string().contains("degree = 5"), "{e}");
}

/// A lightly damped oscillator (ω = 2, ζ = 0.05) from (1, 0), flown `steps` slabs of 0.05 s
/// at degree `p`.
fn stepped_oscillator(p: usize, steps: usize) -> (DampedOscillator, TdgSolver) {
    let sys = DampedOscillator {
        omega: 2.0,
        zeta: 0.05,
    };
    let mut s = TdgSolver::new(&sys, 0.0, &[1.0], &[0.0], opts(p, 0.05)).unwrap();
    for _ in 0..steps {
        s.step(&sys).unwrap();
    }
    (sys, s)
}

#[test]
fn last_slab_polynomial_interpolates_between_nodes() {
    let (sys, s) = stepped_oscillator(3, 20);
    let slab = s.last_slab().unwrap();
    let tm = 0.5 * (slab.start_time() + slab.end_time());
    let [q, v, a] = slab.coordinate(0, tm);
    let (u, du) = sys.exact(1.0, 0.0, tm);
    assert!(
        (q - u).abs() < 1e-7 && (v - du).abs() < 2e-5,
        "{q} {u} {v} {du}"
    );
    let acc = -2.0 * sys.zeta * sys.omega * du - sys.omega * sys.omega * u;
    assert!((a - acc).abs() < 1e-3, "{a} {acc}");
    // Taylor coefficient 0 is the start value.
    assert!(
        (slab.taylor_coefficient(0, 0) - slab.coordinate(0, slab.start_time())[0]).abs() < 1e-15
    );
}

#[test]
fn free_top_order_by_constraint_formulation() {
    // The paper's row makes |ε|² − 1 a stiff mode of frequency √2/τ = √2/(αΔt): Ω = √2/α is
    // the same on every grid, so the mode never becomes resolved and limits the nodal order
    // (order reduction as for stiff problems). Without the algebraic part the row is the
    // exact second derivative of the constraint, an ordinary smooth row, and the projection
    // removes its drift at every node without touching the order.
    let t_end = 4.0;
    let reference = standard_top_reference(t_end);
    for p in 1..=4 {
        let (h1, h2) = top_steps(p);
        let order_of = |alpha: f64, project: bool| {
            let e = |h: f64| top_error_with(opts(p, h), t_end, &reference, alpha * h, project);
            observed_order(e(h1), e(h2))
        };
        let paper = order_of(0.1, false);
        let paper_projected = order_of(0.1, true);
        let differentiated = order_of(f64::INFINITY, false);
        let projected = order_of(f64::INFINITY, true);
        println!(
            "top p={p}: paper row (α=0.1) {paper:.2}, with projection {paper_projected:.2}; \
             differentiated row {differentiated:.2}, with projection {projected:.2}"
        );
        assert!(projected > 2.0 * p as f64 - 0.5, "p={p}: {projected}");
    }
}

/// The nominal slab can change between slabs (an ensemble member flying on from a copy of a
/// flight with longer slabs): the slab grows to a longer one as after a rejection, is cut
/// at once to a shorter one, stays accurate, and a nonsensical one is refused by name.
#[test]
fn the_nominal_slab_changes_between_slabs() {
    let (sys, mut s) = stepped_oscillator(2, 5);
    let e = s.set_nominal_dt(-1.0).unwrap_err().to_string();
    assert!(e.contains("dt_s"), "{e}");
    s.set_nominal_dt(0.2).unwrap();
    let lengths: Vec<f64> = (0..20).map(|_| s.step(&sys).unwrap()).collect();
    assert_eq!(*lengths.last().unwrap(), 0.2, "{lengths:?}");
    s.set_nominal_dt(0.01).unwrap();
    assert_eq!(s.step(&sys).unwrap(), 0.01);
    let (u, du) = sys.exact(1.0, 0.0, s.time());
    assert!(
        (s.positions()[0] - u).abs() < 1e-3 && (s.velocities()[0] - du).abs() < 1e-3,
        "{} {u} {} {du}",
        s.positions()[0],
        s.velocities()[0]
    );
}
