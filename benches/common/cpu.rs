//! CPU time of the bench process, for benches that run on a shared machine.

/// CPU time of this process (user + system, every thread), s, from /proc (Linux); None
/// elsewhere. The machine is shared, so wall time alone overstates the cost when other work
/// is running.
pub fn cpu_time_s() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the parenthesised command name; utime and stime are fields 14 and 15.
    let rest = stat.rsplit_once(')')?.1;
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}
