//! Validation case B as MoorDyn (the pinned Python peer `moordyn`) flies it: its input file
//! written from the twin's own case-B parameters, the run, and the twin's trajectory sampled
//! the same way. Shared by `flight_validation` and `benches/moordyn.rs`.

use std::path::Path;
use std::process::Command;
use std::time::Instant;

use sondetwin::flight::{BallModel, Flight, FlightParams};
use sondetwin::physics::atmosphere::Atmosphere;
use sondetwin::physics::drag::DragLaw;
use sondetwin::solver::SolverStats;

/// MoorDyn's time scheme and step for case B. Its default (RK2 at the step its CFL factor 0.5
/// gives, 1.7 ms) diverges within the first second: RK2 amplifies undamped modes by
/// 1 + (ωΔt)⁴/8 a step, and the string's highest axial mode (3.7e3 rad/s) has no damping
/// (case B has none). RK4 is stable to ωΔt ≈ 2.8 (0.75 ms); 0.6 ms keeps a margin.
pub const TIME_SCHEME: &str = "RK4";
pub const DT_S: f64 = 6e-4;

/// Depth of the "water" (air of case B's density) and of the start: MoorDyn applies buoyancy
/// only below its surface, z = 0, and 120 s of ascent at 4.6 m/s stays far below it.
const START_DEPTH_M: f64 = 1000.0;

/// One trajectory: every `sample_s`, the radio's and the balloon's position and the balloon's
/// velocity, in the twin's frame (z up from the launch point).
#[derive(Debug, Clone)]
pub struct Trajectory {
    pub t_s: Vec<f64>,
    pub radio_m: Vec<[f64; 3]>,
    pub ball_m: Vec<[f64; 3]>,
    pub ball_velocity_mps: Vec<[f64; 3]>,
}

impl Trajectory {
    /// Mean vertical velocity of the balloon over the samples after `from_s`.
    pub fn mean_ascent_mps(&self, from_s: f64) -> f64 {
        let w: Vec<f64> = self
            .t_s
            .iter()
            .zip(&self.ball_velocity_mps)
            .filter(|(t, _)| **t > from_s)
            .map(|(_, v)| v[2])
            .collect();
        w.iter().sum::<f64>() / w.len() as f64
    }

    /// Largest distance between the two trajectories' radios and balloons, m.
    pub fn max_distance_m(&self, other: &Trajectory) -> (f64, f64) {
        assert_eq!(self.t_s.len(), other.t_s.len(), "different samples");
        let dist =
            |a: &[f64; 3], b: &[f64; 3]| (0..3).map(|k| (a[k] - b[k]).powi(2)).sum::<f64>().sqrt();
        let radio = (self.radio_m.iter().zip(&other.radio_m))
            .map(|(a, b)| dist(a, b))
            .fold(0.0, f64::max);
        let ball = (self.ball_m.iter().zip(&other.ball_m))
            .map(|(a, b)| dist(a, b))
            .fold(0.0, f64::max);
        (radio, ball)
    }
}

/// A MoorDyn run: its trajectory and the best wall times of `repeat` runs.
#[derive(Debug, Clone)]
pub struct MoordynRun {
    pub version: String,
    /// Creating and initialising the system, s.
    pub init_s: f64,
    /// The integration, s.
    pub run_s: f64,
    pub trajectory: Trajectory,
}

/// MoorDyn v2's input file for `p` (case B or a variant of it): point 1 the radio, point 2
/// the balloon, both free, joined by line 1, at the twin's start positions, time step `dt_s`.
pub fn input_file(p: &FlightParams, dt_s: f64) -> String {
    let BallModel::Fixed {
        diameter_m,
        mass_kg,
    } = p.balloon.model
    else {
        panic!("case B has a balloon of fixed size")
    };
    let DragLaw::Constant { cd } = p.balloon.drag else {
        panic!("case B has a constant drag coefficient")
    };
    let Atmosphere::Constant {
        density_kgpm3,
        gravity_mps2,
        ..
    } = p.atmosphere
    else {
        panic!("case B has a constant atmosphere")
    };
    let s = &p.string;
    assert_eq!(
        s.initial_length_m, s.full_length_m,
        "no unrolling in MoorDyn"
    );
    let start = Flight::new(p.clone(), 0).unwrap().snapshot();
    let (r, b) = (start.radio.position_m, start.ball.position_m);
    let volume = std::f64::consts::PI / 6.0 * diameter_m.powi(3);
    let area = std::f64::consts::PI / 4.0 * diameter_m.powi(2);
    let z = |z: f64| z - START_DEPTH_M;
    format!(
        "--------------------- MoorDyn Input File ------------------------------------
sondetwin validation case B
---------------------- LINE TYPES -----------------------------------
TypeName  Diam  Mass/m  EA  BA/-zeta  EI  Cd  Ca  CdAx  CaAx
(name)  (m)  (kg/m)  (N)  (N-s/-)  (N-m^2)  (-)  (-)  (-)  (-)
string  {dia}  {mpl}  {ea}  0  0  {cdn}  1.0  0.0  0.0
---------------------- POINTS ---------------------------------------
ID  Attachment  X  Y  Z  Mass  Volume  CdA  Ca
(#)  (word/ID)  (m)  (m)  (m)  (kg)  (m^3)  (m^2)  (-)
1  Free  {rx}  {ry}  {rz}  {rm}  {rv}  {rcda}  0.0
2  Free  {bx}  {by}  {bz}  {mass_kg}  {volume}  {bcda}  {ca}
---------------------- LINES ----------------------------------------
ID  LineType  AttachA  AttachB  UnstrLen  NumSegs  LineOutputs
(#)  (name)  (ID)  (ID)  (m)  (-)  (-)
1  string  1  2  {len}  {n}  -
---------------------- OPTIONS -----------------------------------------
0  writeLog
1  disableOutput
1  disableOutTime
{TIME_SCHEME}  tScheme
{dt_s}  dtM
{gravity_mps2}  g
{density_kgpm3}  rho
{depth}  WtrDpth
------------------------- need this line -------------------------------------
",
        dia = s.diameter_m,
        mpl = s.mass_per_length_kgpm,
        ea = s.axial_stiffness_n,
        cdn = s.normal_cd.expect("case B sets the string's normal C_D"),
        rx = r[0],
        ry = r[1],
        rz = z(r[2]),
        rm = p.radio.mass_kg,
        rv = p.radio.volume_m3,
        rcda = p.radio.drag_area_m2,
        bx = b[0],
        by = b[1],
        bz = z(b[2]),
        bcda = cd * area,
        ca = p.balloon.added_mass_coefficient,
        len = s.full_length_m,
        n = s.elements,
        depth = 10.0 * START_DEPTH_M,
    )
}

/// Flies `p` in MoorDyn for `duration_s`, sampled every `sample_s`, the best of `repeat`. A
/// MoorDyn failure (its integration diverging at too long a step, say) is an error with
/// MoorDyn's own last words.
pub fn fly_moordyn(
    python: &Path,
    p: &FlightParams,
    dt_s: f64,
    duration_s: f64,
    sample_s: f64,
    repeat: usize,
) -> Result<MoordynRun, String> {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("case-b.txt");
    let out = dir.path().join("case-b.json");
    std::fs::write(&input, input_file(p, dt_s)).unwrap();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/moordyn_case_b.py");
    let run = Command::new(python)
        .arg(script)
        .arg(&input)
        .arg(&out)
        .args(["--duration", &duration_s.to_string()])
        .args(["--sample", &sample_s.to_string()])
        .args(["--repeat", &repeat.to_string()])
        .output()
        .expect("run moordyn_case_b.py");
    if !run.status.success() {
        let last = |b: &[u8]| {
            let text = String::from_utf8_lossy(b);
            let lines: Vec<&str> = text.lines().collect();
            lines[lines.len().saturating_sub(3)..].join("\n")
        };
        return Err(format!(
            "moordyn_case_b.py at dtM {dt_s} s failed:\n{}\n{}",
            last(&run.stdout),
            last(&run.stderr)
        ));
    }
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    let mut t = Trajectory {
        t_s: Vec::new(),
        radio_m: Vec::new(),
        ball_m: Vec::new(),
        ball_velocity_mps: Vec::new(),
    };
    for row in json["samples"].as_array().unwrap() {
        let v: Vec<f64> = row
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        t.t_s.push(v[0]);
        t.radio_m.push([v[1], v[2], v[3] + START_DEPTH_M]);
        t.ball_m.push([v[4], v[5], v[6] + START_DEPTH_M]);
        t.ball_velocity_mps.push([v[7], v[8], v[9]]);
    }
    Ok(MoordynRun {
        version: json["moordyn_version"].as_str().unwrap_or("?").to_owned(),
        init_s: json["init_s"].as_f64().unwrap(),
        run_s: json["run_s"].as_f64().unwrap(),
        trajectory: t,
    })
}

/// The twin's trajectory of `p`, sampled as MoorDyn's, the wall time of the flight (building
/// it and stepping to `duration_s`, sampling included) and the solver's work.
pub fn fly_twin(
    p: &FlightParams,
    duration_s: f64,
    sample_s: f64,
) -> (Trajectory, f64, SolverStats) {
    let started = Instant::now();
    let mut f = Flight::new(p.clone(), 0).unwrap();
    let mut t = Trajectory {
        t_s: Vec::new(),
        radio_m: Vec::new(),
        ball_m: Vec::new(),
        ball_velocity_mps: Vec::new(),
    };
    let samples = (duration_s / sample_s).round() as usize;
    for k in 1..=samples {
        let ts = k as f64 * sample_s;
        while f.time_s() < ts - 1e-9 {
            f.step().unwrap();
        }
        let s = f.snapshot_at(ts);
        t.t_s.push(ts);
        t.radio_m.push(s.radio.position_m);
        t.ball_m.push(s.ball.position_m);
        t.ball_velocity_mps.push(s.ball.velocity_mps);
    }
    (t, started.elapsed().as_secs_f64(), f.stats())
}
