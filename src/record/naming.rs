//! Names of the node's recordings: unique per node and run, and created exclusively so that
//! two nodes never write one file.

use std::fs::File;
use std::io;
use std::path::{Path, PathBuf};

/// How many suffixes (`-2`, `-3`, …) are tried before giving up on a taken name.
pub const MAX_SUFFIX: u32 = 999;

/// `<dir>/<namespace>-<serial>-<YYYYmmddTHHMMSS.mmmZ>.mcap`: the namespace (its `/` as `_`,
/// the root as `root`) tells nodes apart, the time to the millisecond tells runs apart.
pub fn default_name(dir: &Path, namespace: &str, serial: &str, start_utc_ns: i64) -> PathBuf {
    let ns = namespace.trim_matches('/').replace('/', "_");
    let ns = if ns.is_empty() { "root".to_owned() } else { ns };
    let time = chrono::DateTime::from_timestamp_nanos(start_utc_ns).format("%Y%m%dT%H%M%S%.3fZ");
    dir.join(format!("{ns}-{serial}-{time}.mcap"))
}

/// Creates `path` only if no file has that name; a taken name becomes `stem-2.ext`,
/// `stem-3.ext`, … Returns the file and the name it got.
pub fn create_exclusive(path: &Path) -> io::Result<(File, PathBuf)> {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let ext = path.extension().map(|e| e.to_string_lossy().into_owned());
    for n in 1..=MAX_SUFFIX {
        let candidate = if n == 1 {
            path.to_owned()
        } else {
            let name = match &ext {
                Some(ext) => format!("{stem}-{n}.{ext}"),
                None => format!("{stem}-{n}"),
            };
            path.with_file_name(name)
        };
        match File::options()
            .write(true)
            .read(true)
            .create_new(true)
            .open(&candidate)
        {
            Ok(file) => return Ok((file, candidate)),
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(e),
        }
    }
    Err(io::Error::new(
        io::ErrorKind::AlreadyExists,
        format!(
            "{} and {MAX_SUFFIX} suffixed names are taken",
            path.display()
        ),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_carry_namespace_serial_and_milliseconds() {
        let p = default_name(
            Path::new("runs"),
            "/fleet/a",
            "S1",
            1_781_000_000_123_456_789,
        );
        assert_eq!(
            p,
            Path::new("runs/fleet_a-S1-20260609T101320.123Z.mcap"),
            "{}",
            p.display()
        );
        let root = default_name(Path::new("r"), "/", "S1", 0);
        assert_eq!(root, Path::new("r/root-S1-19700101T000000.000Z.mcap"));
    }

    #[test]
    fn a_taken_name_gets_a_suffix_and_is_never_overwritten() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.mcap");
        std::fs::write(&path, b"first").unwrap();
        let (_f, second) = create_exclusive(&path).unwrap();
        assert_eq!(second, dir.path().join("a-2.mcap"));
        let (_f, third) = create_exclusive(&path).unwrap();
        assert_eq!(third, dir.path().join("a-3.mcap"));
        assert_eq!(std::fs::read(&path).unwrap(), b"first");
    }
}
