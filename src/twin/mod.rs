//! The twin: the flight, the RS41 sonde and the acceleration flag advanced together in
//! simulation time. Pure: the node paces it, `simulate` runs it flat out, and both get the
//! same outputs bit for bit.
//!
//! Order of work in [`Twin::advance_to`]: emit every output due up to the flight's current
//! time (acceleration samples, state samples, frames, merged by time; samples before frames
//! at equal times so a frame sees its whole second), then take one flight step, until the
//! target time or the flight's end (landing plus the transmission after it). Outputs are evaluated from the last slab's solution polynomials, so
//! they land on their own instants whatever the step size.

/// How close to a requested time the flight counts as there, s (far below any step).
pub const TIME_TOLERANCE_S: f64 = 1e-6;

pub mod output;
pub mod summary;

pub use output::{BodySample, Event, FrameSample, Output, StateSample};

use crate::downlink::accel_flag::{AccelFlagConfig, AccelFlagError, AccelFlagger, AccelSample};
use crate::downlink::encoder::{EncodeError, Rs41Encoder, SondeTruth};
use crate::downlink::gps::Geodetic;
use crate::downlink::params::{DownlinkParams, ParamsError};
use crate::flagging::truth::{FrameTruthTracker, TruthLimits};
use crate::flight::{BodyState, Flight, FlightError, FlightParams, Landing, Snapshot, StepOutcome};
use crate::msg::{WindField, WindFieldError};
use crate::physics::gust::{GustError, Gusts};
use crate::physics::wind::{Wind, WindError, WindTable};

/// How often the twin samples its outputs (the `outputs:` section of a launch config).
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputRates {
    /// Ground-truth state samples per second of simulation time (default: `10.0`).
    pub state_rate_hz: f64,
    /// Acceleration samples per second for the frame peak and the limit flag
    /// (default: `50.0`).
    pub accel_sample_rate_hz: f64,
}

impl Default for OutputRates {
    fn default() -> Self {
        Self {
            state_rate_hz: 10.0,
            accel_sample_rate_hz: 50.0,
        }
    }
}

/// Everything a twin is built from.
#[derive(Debug, Clone)]
pub struct TwinSetup {
    /// Flight physics and numerics.
    pub flight: FlightParams,
    /// The simulated RS41.
    pub downlink: DownlinkParams,
    /// The acceleration limit.
    pub accel_flag: AccelFlagConfig,
    /// Output rates.
    pub rates: OutputRates,
    /// Launch site (WGS84, ellipsoidal height).
    pub site: Geodetic,
    /// Launch time, ns since the Unix epoch (UTC).
    pub launch_utc_ns: i64,
    /// The one seed of the run.
    pub seed: u64,
    /// The ground stations that listen (`link`; none by default).
    pub link: crate::link::LinkParams,
}

/// Why the twin cannot go on.
#[derive(Debug, thiserror::Error)]
pub enum TwinError {
    /// The flight failed (solver, parameters).
    #[error("flight: {0}")]
    Flight(#[from] FlightError),
    /// The downlink configuration is invalid.
    #[error("downlink: {0}")]
    Downlink(#[from] ParamsError),
    /// A frame could not be encoded.
    #[error("downlink frame: {0}")]
    Encode(#[from] EncodeError),
    /// The acceleration flag failed.
    #[error("acceleration flag: {0}")]
    AccelFlag(#[from] AccelFlagError),
    /// The link configuration is invalid.
    #[error("{0}")]
    Link(#[from] crate::link::LinkError),
    /// The transmission time after landing is negative or not finite.
    #[error("downlink.after_landing_s = {value}: must be finite and >= 0")]
    AfterLanding {
        /// Value.
        value: f64,
    },
    /// An output rate is not positive.
    #[error("outputs.{key} = {value}: must be finite and > 0")]
    Rate {
        /// Key.
        key: &'static str,
        /// Value.
        value: f64,
    },
}

/// Why a wind field was not applied.
#[derive(Debug, thiserror::Error)]
pub enum WindRejection {
    /// It breaks the rules of `WindField.msg`.
    #[error(transparent)]
    Invalid(#[from] WindFieldError),
    /// It could not be turned into a profile.
    #[error("wind field: {0}")]
    Table(#[from] WindError),
    /// Its gust intensity could not be used.
    #[error("wind field gusts: {0}")]
    Gusts(#[from] GustError),
}

/// Why the flight stopped.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Ended {
    /// The radio landed and its transmission after landing (`downlink.after_landing_s`) is
    /// over.
    Landed {
        /// Simulation time the flight ended, s.
        t_s: f64,
        /// The touchdown.
        landing: Landing,
    },
}

/// The flight, the sonde and the flag, advanced together.
#[derive(Debug)]
pub struct Twin {
    flight: Flight,
    encoder: Rs41Encoder,
    flagger: AccelFlagger,
    accel_truth: FrameTruthTracker,
    setup: TwinSetup,
    state_index: u64,
    accel_index: u64,
    frame_index: u64,
    wind_updates: u64,
    ended: Option<Ended>,
    launched: bool,
    end_reported: bool,
    peak_accel_mps2: f64,
    /// The flight's peak acceleration magnitude (of the flagged quantity) and when, m/s², s.
    peak_at: (f64, f64),
    /// Origin (UTC ns) and seconds per simulated second of the frames' clock, when it is not
    /// launch time plus simulation time.
    frame_clock: Option<(i64, f64)>,
    /// The radio link to the configured ground stations, if any.
    link: Option<crate::link::Link>,
}

impl Twin {
    /// Builds the twin at simulation time 0. A `downlink.serial` of `auto` becomes the run's
    /// serial here, from the seed and the launch second.
    pub fn new(mut setup: TwinSetup) -> Result<Self, TwinError> {
        setup.downlink.serial = crate::downlink::params::resolve_serial(
            &setup.downlink.serial,
            setup.seed,
            setup.launch_utc_ns,
        );
        for (key, value) in [
            ("state_rate_hz", setup.rates.state_rate_hz),
            ("accel_sample_rate_hz", setup.rates.accel_sample_rate_hz),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(TwinError::Rate { key, value });
            }
        }
        let after = setup.downlink.after_landing_s;
        if !(after.is_finite() && after >= 0.0) {
            return Err(TwinError::AfterLanding { value: after });
        }
        let flight = Flight::new(setup.flight.clone(), setup.seed)?;
        let encoder = Rs41Encoder::new(setup.downlink.clone(), setup.site, setup.seed)?;
        // Frame k is stamped at t = k s and reports the second before it: [k − 1, k).
        let flag_config = AccelFlagConfig {
            frame_period_s: 1.0,
            frame_epoch_s: -1.0,
            ..setup.accel_flag
        };
        let flagger = AccelFlagger::new(flag_config)?;
        let accel_truth = FrameTruthTracker::new(
            flag_config.frame_period_s,
            flag_config.frame_epoch_s,
            TruthLimits::from_config(&flag_config),
        );
        setup.link.validate()?;
        let link = crate::link::Link::new(
            &setup.link,
            setup.site,
            setup.downlink.tx_frequency_mhz * 1e6,
            setup.seed,
        );
        Ok(Self {
            link,
            flight,
            encoder,
            flagger,
            accel_truth,
            setup,
            state_index: 0,
            accel_index: 0,
            frame_index: 0,
            wind_updates: 0,
            ended: None,
            launched: false,
            end_reported: false,
            peak_accel_mps2: 0.0,
            peak_at: (0.0, 0.0),
            frame_clock: None,
        })
    }

    /// Puts the frames on another clock: frame `t` is stamped `origin_utc_ns + t·ratio`
    /// instead of launch time + `t`. A node paced at `speed` passes its start on the wall
    /// clock and `1/speed`, so each frame carries the moment it is sent (see
    /// [`FrameTime`](crate::downlink::params::FrameTime)).
    pub fn set_frame_clock(&mut self, origin_utc_ns: i64, ratio: f64) {
        if ratio.is_finite() && ratio > 0.0 {
            self.frame_clock = Some((origin_utc_ns, ratio));
        }
    }

    /// Simulation time reached by the flight, s.
    pub fn time_s(&self) -> f64 {
        self.flight.time_s()
    }

    /// The flight (statistics, parameters).
    pub fn flight(&self) -> &Flight {
        &self.flight
    }

    /// Sets the launch time (before the first output), e.g. to a recorded run's exact value.
    pub fn set_launch_utc_ns(&mut self, launch_utc_ns: i64) {
        self.setup.launch_utc_ns = launch_utc_ns;
    }

    /// The setup the twin was built from.
    pub fn setup(&self) -> &TwinSetup {
        &self.setup
    }

    /// Why the flight ended, if it did.
    pub fn ended(&self) -> Option<Ended> {
        self.ended
    }

    /// The largest acceleration magnitude (of the flagged quantity) sampled so far, m/s².
    pub fn peak_accel_mps2(&self) -> f64 {
        self.peak_accel_mps2
    }

    /// When [`Twin::peak_accel_mps2`] was sampled, s.
    pub fn peak_accel_time_s(&self) -> f64 {
        self.peak_at.1
    }

    /// The ground truth now.
    pub fn state_now(&self) -> StateSample {
        self.with_link(state_sample(&self.flight.snapshot(), &self.flight))
    }

    /// The state sample with the stations' link figures at the radio's position.
    fn with_link(&self, mut s: StateSample) -> StateSample {
        if let Some(l) = &self.link {
            s.link = l.budgets(s.radio.position_m);
        }
        s
    }

    /// Applies a wind field from the current simulation time on. Altitudes of the field are
    /// above mean sea level; the flight's are above the launch point (the launch height is
    /// subtracted; the geoid is neglected). A non-negative `gust_intensity_mps` rebuilds the
    /// gusts with that rms (seeded from the run's seed and the update count, so a replay of
    /// the same inputs is identical); otherwise the current gusts stay.
    pub fn apply_wind(&mut self, field: &WindField) -> Result<f64, WindRejection> {
        field.validate()?;
        let z0 = self.setup.site.alt_m;
        let alt: Vec<f64> = field.altitude_m.iter().map(|a| a - z0).collect();
        let w = (!field.w_mps.is_empty()).then(|| field.w_mps.clone());
        let table = WindTable::new(alt, field.u_mps.clone(), field.v_mps.clone(), w)?;
        let mut wind = Wind::table(table);
        self.wind_updates += 1;
        match field.gust_intensity() {
            Some(sigma) => {
                let mut params = self.setup.flight.wind.gusts;
                params.sigma_mps = sigma;
                if sigma > 0.0 {
                    let seed =
                        self.setup.seed ^ self.wind_updates.wrapping_mul(0x9E37_79B9_7F4A_7C15);
                    wind = wind.with_gusts(Gusts::from_seed(&params, seed)?);
                }
            }
            None => {
                if let Some(g) = self.flight.wind().gusts() {
                    wind = wind.with_gusts(g.clone());
                }
            }
        }
        // A profile from outside replaces the mean wind only; the air's own vertical motion stays.
        if let Some(v) = self.flight.wind().vertical() {
            wind = wind.with_vertical(v.clone());
        }
        let t = self.flight.time_s();
        self.flight.set_wind(wind, t);
        Ok(t)
    }

    /// Schedules a physics wind from simulation time `t_s` (used to re-fly recorded inputs).
    pub fn schedule_wind(&mut self, wind: Wind, t_s: f64) {
        self.flight.set_wind(wind, t_s);
    }

    /// Advances until simulation time `t_s` (or the end of the flight: landing plus
    /// `downlink.after_landing_s`), appending outputs in time order; a time within
    /// [`TIME_TOLERANCE_S`] of `t_s` counts as reached.
    pub fn advance_to(&mut self, t_s: f64, out: &mut Vec<Output>) -> Result<(), TwinError> {
        if !self.launched {
            self.launched = true;
            out.push(Output::Event {
                t_s: 0.0,
                event: Event::Launch,
            });
        }
        loop {
            let now = self.flight.time_s();
            if let Some(l) = self.flight.landing() {
                let end = l.time_s + self.setup.downlink.after_landing_s;
                if now >= end && self.ended.is_none() {
                    self.emit_due(end, out)?;
                    self.ended = Some(Ended::Landed {
                        t_s: end,
                        landing: l,
                    });
                }
            }
            if self.ended.is_some() {
                if !self.end_reported {
                    self.end_reported = true;
                    self.finish_flags(out);
                    out.push(Output::State(Box::new(self.state_now())));
                }
                return Ok(());
            }
            self.emit_due(now.min(t_s), out)?;
            // Steps of dt summed in floating point fall short of t_s by rounding (300 steps
            // of 0.1 s reach 29.999999999999996 s); one more step would overshoot by dt.
            if now >= t_s - TIME_TOLERANCE_S {
                return Ok(());
            }
            match self.flight.step()? {
                StepOutcome::Advanced => {}
                StepOutcome::StringDeployed { time_s } => {
                    self.emit_due(time_s, out)?;
                    let length_m = self.flight.snapshot().string_length_m;
                    out.push(Output::Event {
                        t_s: time_s,
                        event: Event::StringDeployed { length_m },
                    });
                }
                StepOutcome::Burst { time_s, altitude_m } => {
                    self.emit_due(time_s, out)?;
                    out.push(Output::Event {
                        t_s: time_s,
                        event: Event::Burst {
                            altitude_m,
                            diameter_m: self.flight.burst_diameter_m().unwrap_or(f64::NAN),
                        },
                    });
                }
                StepOutcome::ParachuteOpen { time_s, altitude_m } => {
                    self.emit_due(time_s, out)?;
                    out.push(Output::Event {
                        t_s: time_s,
                        event: Event::ParachuteOpen { altitude_m },
                    });
                }
                StepOutcome::LineBreak {
                    time_s,
                    element,
                    altitude_m,
                } => {
                    self.emit_due(time_s, out)?;
                    out.push(Output::Event {
                        t_s: time_s,
                        event: Event::LineBreak {
                            element,
                            altitude_m,
                        },
                    });
                }
                StepOutcome::Landed(l) => {
                    self.emit_due(l.time_s, out)?;
                    out.push(Output::Event {
                        t_s: l.time_s,
                        event: Event::Landed {
                            position_m: l.position_m,
                            touchdown_speed_mps: l.touchdown_speed_mps,
                        },
                    });
                }
            }
        }
    }

    /// Closes an open exceedance at the end of a run (reported with its peak so far).
    pub fn finish_flags(&mut self, out: &mut Vec<Output>) {
        self.flagger.finish();
        self.drain_flag_events(out);
    }

    fn drain_flag_events(&mut self, out: &mut Vec<Output>) {
        while let Some(e) = self.flagger.pop_event() {
            out.push(Output::Event {
                t_s: e.end_s,
                event: Event::AccelLimitCleared {
                    start_s: e.start_s,
                    peak_mps2: e.peak_mps2,
                },
            });
        }
    }

    fn next_times(&self) -> [f64; 3] {
        let r = &self.setup.rates;
        [
            self.accel_index as f64 / r.accel_sample_rate_hz,
            self.state_index as f64 / r.state_rate_hz,
            self.frame_index as f64,
        ]
    }

    fn emit_due(&mut self, up_to: f64, out: &mut Vec<Output>) -> Result<(), TwinError> {
        loop {
            let [ta, ts, tf] = self.next_times();
            let t = ta.min(ts).min(tf);
            if t > up_to + 1e-12 {
                return Ok(());
            }
            if ta <= t {
                self.sample_accel(ta, out)?;
            } else if tf <= t {
                self.emit_frame(tf, out)?;
            } else {
                let snapshot = self.flight.snapshot_at(ts);
                let sample = self.with_link(state_sample(&snapshot, &self.flight));
                out.push(Output::State(Box::new(sample)));
                self.state_index += 1;
            }
        }
    }

    fn sample_accel(&mut self, t: f64, out: &mut Vec<Output>) -> Result<(), TwinError> {
        let radio = self.flight.radio_at(t);
        let g = self
            .setup
            .flight
            .atmosphere
            .gravity(radio.body.position_m[2]);
        let sample = AccelSample {
            t_s: t,
            kinematic_mps2: radio.body.acceleration_mps2,
            gravity_mps2: g,
        };
        let was = self.flagger.exceeding();
        self.flagger.push(sample)?;
        self.accel_truth.push(sample);
        let m = sample.magnitude_mps2(self.flagger.config().quantity);
        if m > self.peak_accel_mps2 {
            self.peak_at = (m, t);
        }
        self.peak_accel_mps2 = self.peak_accel_mps2.max(m);
        if self.flagger.exceeding() && !was {
            out.push(Output::Event {
                t_s: t,
                event: Event::AccelLimitExceeded {
                    limit_mps2: self.flagger.limit_mps2(),
                },
            });
        }
        self.drain_flag_events(out);
        self.accel_index += 1;
        Ok(())
    }

    fn emit_frame(&mut self, t: f64, out: &mut Vec<Output>) -> Result<(), TwinError> {
        let radio = self.flight.radio_at(t);
        let p = radio.body.position_m;
        let air = self.setup.flight.atmosphere.air(p[2].max(-500.0));
        // The frame's second [t − 1, t); frame 0 has none before it and reports its instant.
        let g = self.setup.flight.atmosphere.gravity(p[2]);
        let instant = AccelSample {
            t_s: t,
            kinematic_mps2: radio.body.acceleration_mps2,
            gravity_mps2: g,
        };
        let (peak, exceeded) = match self.flagger.pop_frame() {
            Some(f) => (f.peak_mps2, f.exceeded),
            None => {
                let m = instant.magnitude_mps2(self.flagger.config().quantity);
                (m, m > self.flagger.limit_mps2())
            }
        };
        // Both trackers close a window on the same sample, so they pop in step.
        let accel_truth = self
            .accel_truth
            .pop()
            .unwrap_or_else(|| self.accel_truth.instant(self.frame_index as i64, instant));
        let truth = SondeTruth {
            utc_ns: match self.frame_clock {
                Some((origin, ratio)) => crate::node::messages::sim_utc_ns(origin, t * ratio),
                None => crate::node::messages::sim_utc_ns(self.setup.launch_utc_ns, t),
            },
            position_enu_m: p,
            velocity_enu_mps: radio.body.velocity_mps,
            temperature_k: air.temperature_k,
            pressure_pa: air.pressure_pa,
            in_flight: t > 0.0 && self.flight.landing().is_none_or(|l| t < l.time_s),
            descending: self.flight.burst_time_s().is_some_and(|b| t >= b),
            // Off by default (standard decoders then see a standard sonde): with
            // `downlink.extended_frames` and `downlink.xdata` the frame's acceleration peak
            // (m/s², 2 decimals) and flag travel in an XDATA block as `ACC<peak>,<0|1>`.
            xdata: Some(format!("ACC{peak:.2},{}", u8::from(exceeded))),
        };
        let mut frame = self.encoder.encode(&truth)?;
        frame.telemetry.peak_accel_mps2 = Some(peak);
        frame.telemetry.accel_limit_exceeded = Some(exceeded);
        let link = self
            .link
            .as_mut()
            .map(|l| l.receive(&frame.bytes, p))
            .unwrap_or_default();
        out.push(Output::Frame(Box::new(FrameSample {
            t_s: t,
            frame,
            truth,
            accel_truth,
            link,
        })));
        self.frame_index += 1;
        Ok(())
    }
}

fn body_sample(b: &BodyState) -> BodySample {
    // Euler parameters (ε1, ε2, ε3, ε4) with ε4 the scalar part are a quaternion (x, y, z, w).
    BodySample {
        position_m: b.position_m,
        orientation_xyzw: b.orientation,
        velocity_mps: b.velocity_mps,
        acceleration_mps2: b.acceleration_mps2,
        angular_velocity_radps: b.angular_velocity_radps,
    }
}

fn state_sample(s: &Snapshot, flight: &Flight) -> StateSample {
    let g = flight
        .system()
        .params
        .atmosphere
        .gravity(s.radio.position_m[2]);
    let a = s.radio.acceleration_mps2;
    // The flight lists the string from the radio end; the message from the ball end.
    let mut nodes = s.string_nodes_m.clone();
    nodes.reverse();
    let mut tensions = s.tensions_n.clone();
    tensions.reverse();
    StateSample {
        t_s: s.time_s,
        ball: body_sample(&s.ball),
        radio: body_sample(&s.radio),
        radio_specific_force_mps2: [a[0], a[1], a[2] + g],
        string_nodes_m: nodes,
        string_tensions_n: tensions,
        string_length_m: s.string_length_m,
        balloon_diameter_m: s.balloon_diameter_m,
        air_density_kgpm3: s.air_density_kgpm3,
        wind_at_ball_mps: s.wind_at_ball_mps,
        link: Vec::new(),
    }
}
