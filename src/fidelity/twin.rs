//! The twin as a ground station would log it: fly a twin, decode every frame it sends, and
//! keep what the station's CSV log would hold.

use super::Sample;
use crate::downlink::decoder::Rs41Decoder;
use crate::twin::{Output, Twin, TwinError};

/// What the station received from a flown twin.
#[derive(Debug, Clone, Default)]
pub struct DecodedTrack {
    /// One row per decoded frame with a position, in time order (time from launch).
    pub samples: Vec<Sample>,
    /// Frames sent.
    pub frames_sent: u64,
    /// Frames that did not decode to a printed position.
    pub frames_lost: u64,
    /// Burst altitude of the ball above the launch point, m, if it burst.
    pub burst_altitude_m: Option<f64>,
}

/// Flies `twin` to the end of its flight (landing and the transmission after it; with
/// `ascent_only`, to the burst) or to `horizon_s` of simulated time, decoding each frame as it
/// is sent; `each_chunk` sees the simulated time after every 10 s (for progress).
pub fn fly_decoded(
    twin: &mut Twin,
    horizon_s: Option<f64>,
    ascent_only: bool,
    mut each_chunk: impl FnMut(f64),
) -> Result<DecodedTrack, TwinError> {
    let horizon = horizon_s.unwrap_or(f64::INFINITY);
    let mut decoder = Rs41Decoder::new();
    let mut track = DecodedTrack::default();
    let mut out = Vec::new();
    let mut t = 0.0_f64;
    loop {
        t = (t + 10.0).min(horizon);
        out.clear();
        twin.advance_to(t, &mut out)?;
        for o in &out {
            if let Output::Event {
                event: crate::twin::Event::Burst { altitude_m, .. },
                ..
            } = o
            {
                track.burst_altitude_m = Some(*altitude_m);
            }
            if let Output::Frame(f) = o {
                track.frames_sent += 1;
                let json = decoder.decode(&f.frame.bytes).ok().and_then(|d| d.json);
                let Some(j) = json else {
                    track.frames_lost += 1;
                    continue;
                };
                let heading = j.heading.to_radians();
                track.samples.push(Sample {
                    t_s: f.t_s,
                    lat_deg: j.lat,
                    lon_deg: j.lon,
                    alt_m: j.alt,
                    vel_v_mps: j.vel_v,
                    vel_e_mps: j.vel_h * heading.sin(),
                    vel_n_mps: j.vel_h * heading.cos(),
                });
            }
        }
        each_chunk(twin.time_s());
        if twin.ended().is_some() || (ascent_only && track.burst_altitude_m.is_some()) {
            break;
        }
        if t >= horizon {
            break;
        }
    }
    Ok(track)
}
