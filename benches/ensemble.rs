//! `sondetwin predict` from launch (issue 13: 100 members of the default flight in under 60 s
//! on two cores): `launch-config/default.yaml`'s ensemble as `predict` flies it (the
//! ensemble scatter, members without the fluctuation models at 1 s slabs and at most 4
//! elements a line), wall and cpu time, the time per member, and the prediction it made.
//!
//! `cargo bench --bench ensemble`; `-- --runs N --threads N --line-elements N` change the
//! ensemble (`--line-elements 20` flies the config's own lines, the cost before they were
//! coarsened).

use std::time::Instant;

use sondetwin::downlink::gps::Geodetic;
use sondetwin::flight::scatter::ScatterParams;
use sondetwin::predict::{self, EnsembleOptions};

#[path = "common/cpu.rs"]
mod cpu;
use cpu::cpu_time_s;

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| a != "--bench")
        .collect();
    let flag = |name: &str, default: usize| -> usize {
        args.iter().position(|a| a == name).map_or(default, |i| {
            args.get(i + 1)
                .and_then(|v| v.parse().ok())
                .unwrap_or_else(|| panic!("{name} N: N must be a whole number"))
        })
    };
    let defaults = EnsembleOptions::default();
    let opts = EnsembleOptions {
        runs: flag("--runs", 100),
        threads: flag("--threads", 2),
        smooth_line_elements: flag("--line-elements", defaults.smooth_line_elements),
        scatter: ScatterParams::ENSEMBLE,
        ..defaults
    };
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("launch-config/default.yaml");
    let loaded = sondetwin::config::load(&path, &[]).expect("launch-config/default.yaml");
    let c = &loaded.config;
    let (start, cpu0) = (Instant::now(), cpu_time_s());
    let members =
        predict::run_ensemble(&c.flight, c.seed, None, &opts, &|_| {}).expect("the ensemble flies");
    let wall = start.elapsed().as_secs_f64();
    let cpu = cpu0.zip(cpu_time_s()).map(|(a, b)| b - a);
    let site = Geodetic {
        lat_deg: c.launch.latitude_deg,
        lon_deg: c.launch.longitude_deg,
        alt_m: c.launch.altitude_m,
    };
    let p = predict::summarize(&members, site);
    println!(
        "predict default.yaml from launch: {} members on {} threads, at most {} elements a line: wall {wall:.2} s{}, {:.2} s of one core per member",
        opts.runs,
        opts.threads,
        opts.smooth_line_elements,
        cpu.map_or_else(String::new, |c| format!(" (cpu {c:.2} s)")),
        cpu.unwrap_or(wall * opts.threads as f64) / opts.runs as f64,
    );
    let burst = p.burst_altitude_m.expect("the members burst");
    let l = p.landing.expect("the members land");
    println!(
        "  landed {} of {}; burst mean {:.0} m, sd {:.0} m; landing mean ({:.0}, {:.0}) m, sd {:.0} m east, {:.0} m north, correlation {:+.2}; 95 % ellipse {:.0} x {:.0} m",
        p.landed,
        p.runs,
        burst.mean,
        burst.sd,
        l.mean_east_m,
        l.mean_north_m,
        l.sd_east_m,
        l.sd_north_m,
        l.correlation,
        l.ellipse_95.semi_major_m,
        l.ellipse_95.semi_minor_m,
    );
}
