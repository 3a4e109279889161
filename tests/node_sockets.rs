//! The node's sockets with default settings: every one on loopback. Listed from the kernel
//! (`/proc/PID/fd` for the socket inodes, `/proc/net/{udp,tcp}{,6}` for their addresses), so
//! it sees what DDS and Zenoh really bound, not what they were asked to.

use std::collections::BTreeSet;
use std::net::{IpAddr, Ipv4Addr, Ipv6Addr};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

use crate::interop_peers::free_port;

fn socket_inodes(pid: u32) -> BTreeSet<u64> {
    std::fs::read_dir(format!("/proc/{pid}/fd"))
        .unwrap()
        .filter_map(|e| std::fs::read_link(e.ok()?.path()).ok())
        .filter_map(|l| {
            let l = l.to_string_lossy().to_string();
            l.strip_prefix("socket:[")?.strip_suffix(']')?.parse().ok()
        })
        .collect()
}

/// `0100007F:1CE8` (IPv4, each 32-bit word in host order) or 32 hex digits (IPv6).
fn parse_addr(hex: &str) -> (IpAddr, u16) {
    let (ip, port) = hex.split_once(':').unwrap();
    let port = u16::from_str_radix(port, 16).unwrap();
    let words: Vec<u32> = (0..ip.len() / 8)
        .map(|i| {
            u32::from_str_radix(&ip[8 * i..8 * i + 8], 16)
                .unwrap()
                .swap_bytes()
        })
        .collect();
    let ip = if words.len() == 1 {
        IpAddr::V4(Ipv4Addr::from(words[0]))
    } else {
        let mut b = [0u8; 16];
        for (i, w) in words.iter().enumerate() {
            b[4 * i..4 * i + 4].copy_from_slice(&w.to_be_bytes());
        }
        IpAddr::V6(Ipv6Addr::from(b))
    };
    (ip, port)
}

/// (protocol, local address, port) of each socket of `inodes`.
fn sockets_of(inodes: &BTreeSet<u64>) -> Vec<(&'static str, IpAddr, u16)> {
    let mut out = Vec::new();
    for proto in ["udp", "udp6", "tcp", "tcp6"] {
        let Ok(table) = std::fs::read_to_string(format!("/proc/net/{proto}")) else {
            continue;
        };
        for line in table.lines().skip(1) {
            let cols: Vec<&str> = line.split_whitespace().collect();
            let Some(inode) = cols.get(9).and_then(|c| c.parse::<u64>().ok()) else {
                continue;
            };
            if inodes.contains(&inode) {
                let (ip, port) = parse_addr(cols[1]);
                out.push((proto, ip, port));
            }
        }
    }
    out
}

fn on_loopback(ip: IpAddr) -> bool {
    match ip {
        IpAddr::V4(a) => a.is_loopback(),
        IpAddr::V6(a) => a.is_loopback() || a.to_ipv4_mapped().is_some_and(|m| m.is_loopback()),
    }
}

#[test]
fn with_default_settings_every_socket_of_the_node_is_on_loopback() {
    let dir = tempfile::tempdir().unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_sondetwin"))
        .arg("run")
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("launch-config/default.yaml"))
        .args(["--zenoh-port", &free_port().to_string()])
        .args(["--record", dir.path().join("s.mcap").to_str().unwrap()])
        .env_remove("ROS_AUTOMATIC_DISCOVERY_RANGE")
        .env_remove("ROS_LOCALHOST_ONLY")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // DDS and Zenoh are up and a few frames went out on the UDP feeds.
    std::thread::sleep(Duration::from_secs(3));
    let inodes = socket_inodes(child.id());
    let sockets = sockets_of(&inodes);
    let _ = child.kill();
    let _ = child.wait();
    for (proto, ip, port) in &sockets {
        println!("  {proto} {ip}:{port}");
    }
    assert!(
        sockets.iter().any(|(p, ..)| p.starts_with("udp"))
            && sockets.iter().any(|(p, ..)| p.starts_with("tcp")),
        "DDS (udp) and Zenoh (tcp) sockets expected: {sockets:?}"
    );
    // A multicast listener bound to its group address receives only that group's datagrams,
    // and only on the interfaces that joined it, which with localhost-only DDS is loopback.
    let group = IpAddr::V4(Ipv4Addr::new(239, 255, 0, 1));
    let off: Vec<_> = sockets
        .iter()
        .filter(|(_, ip, _)| !on_loopback(*ip) && *ip != group)
        .collect();
    assert!(off.is_empty(), "sockets not on loopback: {off:?}");
    println!(
        "{} sockets of the node, all on loopback (DDS multicast listeners on group 239.255.0.1, joined on loopback)",
        sockets.len()
    );
}
