//! Where vena's DDS talks: loopback only by default (no multicast: the loopback interface has
//! none; discovery by unicast to 127.0.0.1's well-known ports, RustDDS's same-host loopback),
//! or one named interface for a lab's network (`--dds-interface NAME`).

use std::net::IpAddr;

use rustdds::{DomainParticipant, DomainParticipantBuilder};

use crate::Ros2Error;

/// The network vena's participant uses.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub enum DdsNetwork {
    /// 127.0.0.1 only: every test, and the default.
    #[default]
    Loopback,
    /// The addresses of this interface (by name, `eth0`), and loopback for this host's peers.
    Interface(String),
}

impl DdsNetwork {
    /// The local addresses the participant may use: advertise, join multicast on, send from.
    ///
    /// # Errors
    /// [`Ros2Error::Interface`]: no interface of that name with an IPv4 address.
    pub fn addresses(&self) -> Result<Vec<IpAddr>, Ros2Error> {
        let loopback = IpAddr::from([127, 0, 0, 1]);
        match self {
            DdsNetwork::Loopback => Ok(vec![loopback]),
            DdsNetwork::Interface(name) => {
                let mut found: Vec<IpAddr> = netdev::get_interfaces()
                    .into_iter()
                    .filter(|i| &i.name == name)
                    .flat_map(|i| i.ipv4.into_iter().map(|n| IpAddr::V4(n.addr())))
                    .collect();
                if found.is_empty() {
                    return Err(Ros2Error::Interface(name.clone()));
                }
                if !found.contains(&loopback) {
                    found.push(loopback);
                }
                Ok(found)
            }
        }
    }
}

/// A participant in ROS 2's default domain (or `domain`) on `network` only.
///
/// # Errors
/// [`Ros2Error`]: the interface is unknown, or DDS could not start (its ports are taken).
pub fn participant(domain: u16, network: &DdsNetwork) -> Result<DomainParticipant, Ros2Error> {
    DomainParticipantBuilder::new(domain)
        .with_only_networks(network.addresses()?)
        .same_host_loopback(true)
        .build()
        .map_err(|e| Ros2Error::Dds(format!("starting the DDS participant: {e}")))
}
