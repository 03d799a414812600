//! The UDP sockets a process holds and where each is bound, from Linux's `/proc`: the sockets
//! are the `socket:[INODE]` links in `/proc/PID/fd`, their local addresses the lines of
//! `/proc/net/udp` and `/proc/net/udp6` with that inode. The check that vena's DDS listens
//! only where it talks ([`unexpected_sockets`]), in the tests and at the node's start.

use std::collections::HashSet;
use std::io;
use std::net::{IpAddr, Ipv4Addr, Ipv6Addr, SocketAddr};

/// The local addresses of the UDP sockets (IPv4 and IPv6) that process `pid` holds, or this
/// process (`None`).
///
/// # Errors
/// `/proc` could not be read (not Linux, or the process is gone).
pub fn udp_sockets(pid: Option<u32>) -> io::Result<Vec<SocketAddr>> {
    let fd_dir = match pid {
        Some(p) => format!("/proc/{p}/fd"),
        None => "/proc/self/fd".to_owned(),
    };
    let mut inodes = HashSet::new();
    for entry in std::fs::read_dir(&fd_dir)? {
        // A descriptor closed while listing is not an error.
        let Ok(target) = std::fs::read_link(entry?.path()) else {
            continue;
        };
        let target = target.to_string_lossy();
        if let Some(inode) = target
            .strip_prefix("socket:[")
            .and_then(|s| s.strip_suffix(']'))
            .and_then(|s| s.parse::<u64>().ok())
        {
            inodes.insert(inode);
        }
    }
    let mut found = Vec::new();
    for table in ["/proc/net/udp", "/proc/net/udp6"] {
        // udp6 is absent on a kernel without IPv6.
        let text = match std::fs::read_to_string(table) {
            Ok(t) => t,
            Err(e) if e.kind() == io::ErrorKind::NotFound => continue,
            Err(e) => return Err(e),
        };
        for line in text.lines().skip(1) {
            let row = parse_row(line).ok_or_else(|| {
                io::Error::new(
                    io::ErrorKind::InvalidData,
                    format!("{table}: a line not in the kernel's format: {line:?}"),
                )
            })?;
            if inodes.contains(&row.1) {
                found.push(row.0);
            }
        }
    }
    Ok(found)
}

/// The UDP sockets of process `pid` (or this one) that are not bound to `address`.
///
/// # Errors
/// As [`udp_sockets`].
pub fn unexpected_sockets(pid: Option<u32>, address: IpAddr) -> io::Result<Vec<SocketAddr>> {
    Ok(udp_sockets(pid)?
        .into_iter()
        .filter(|s| s.ip() != address)
        .collect())
}

/// One line of `/proc/net/udp{,6}`: the local address and the inode.
fn parse_row(line: &str) -> Option<(SocketAddr, u64)> {
    let fields: Vec<&str> = line.split_whitespace().collect();
    // sl local_address rem_address st tx_queue:rx_queue tr:tm->when retrnsmt uid timeout inode
    let (local, inode) = (fields.get(1)?, fields.get(9)?);
    let (ip, port) = local.split_once(':')?;
    let port = u16::from_str_radix(port, 16).ok()?;
    // The address is the kernel's in-memory bytes (network order), printed as 32-bit words in
    // the host's order.
    let words: Option<Vec<[u8; 4]>> = (0..ip.len() / 8)
        .map(|i| {
            let w = u32::from_str_radix(ip.get(i * 8..i * 8 + 8)?, 16).ok()?;
            Some(w.to_ne_bytes())
        })
        .collect();
    let bytes: Vec<u8> = words?.concat();
    let ip = match bytes.len() {
        4 => IpAddr::V4(Ipv4Addr::from(<[u8; 4]>::try_from(bytes).ok()?)),
        16 => {
            let v6 = Ipv6Addr::from(<[u8; 16]>::try_from(bytes).ok()?);
            // A v4-mapped address is the IPv4 one.
            v6.to_ipv4_mapped().map_or(IpAddr::V6(v6), IpAddr::V4)
        }
        _ => return None,
    };
    Some((SocketAddr::new(ip, port), inode.parse().ok()?))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_of_the_kernels_tables_parse() {
        // 127.0.0.1:7410 and 0.0.0.0:7400 as a little-endian x86 kernel prints them.
        if cfg!(target_endian = "little") {
            let v4 = "  1: 0100007F:1CF2 00000000:0000 07 00000000:00000000 00:00000000 \
                      00000000     0        0 40123 2 0000000000000000 0";
            assert_eq!(
                parse_row(v4),
                Some(("127.0.0.1:7410".parse().unwrap(), 40123))
            );
            let any = "  7: 00000000:1CE8 00000000:0000 07 00000000:00000000 00:00000000 \
                       00000000     0        0 9 2 0000000000000000 0";
            assert_eq!(parse_row(any), Some(("0.0.0.0:7400".parse().unwrap(), 9)));
            let v6 = "  3: 00000000000000000000000001000000:1CE9 \
                      00000000000000000000000000000000:0000 07 00000000:00000000 00:00000000 \
                      00000000     0        0 777 2 0000000000000000 0";
            assert_eq!(parse_row(v6), Some(("[::1]:7401".parse().unwrap(), 777)));
        }
        assert_eq!(parse_row("garbage"), None);
        assert_eq!(parse_row("  1: 0100007F 00000000:0000 07"), None);
    }

    #[test]
    fn this_process_sockets_are_listed_with_their_address() {
        let s = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
        let addr = s.local_addr().unwrap();
        let all = udp_sockets(None).unwrap();
        assert!(all.contains(&addr), "{addr} not in {all:?}");
        let other = unexpected_sockets(None, IpAddr::from([127, 0, 0, 2])).unwrap();
        assert!(other.contains(&addr), "{other:?}");
    }
}
