//! Where vena's DDS talks: loopback only by default (no multicast: the loopback interface has
//! none; discovery by unicast to 127.0.0.1's well-known ports, RustDDS's same-host loopback),
//! or one named interface for a lab's network (`--dds-interface NAME`). Either way every socket
//! of the participant is bound to that one address (vena's patch of RustDDS,
//! `vendor/rustdds/VENA-PATCH.md`): a datagram sent to any other address of the host, from
//! any network, is never received.

use std::net::Ipv4Addr;

use rustdds::{DomainParticipant, DomainParticipantBuilder};

use crate::Ros2Error;

/// The network vena's participant uses.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub enum DdsNetwork {
    /// 127.0.0.1 only: every test, and the default.
    #[default]
    Loopback,
    /// The IPv4 address of this interface (by name, `eth0`; the first if it has several).
    Interface(String),
}

impl DdsNetwork {
    /// The one local address the participant binds every socket to, advertises and sends
    /// from.
    ///
    /// # Errors
    /// [`Ros2Error::Interface`]: no interface of that name with an IPv4 address.
    pub fn address(&self) -> Result<Ipv4Addr, Ros2Error> {
        match self {
            DdsNetwork::Loopback => Ok(Ipv4Addr::LOCALHOST),
            DdsNetwork::Interface(name) => netdev::get_interfaces()
                .into_iter()
                .filter(|i| &i.name == name)
                .flat_map(|i| i.ipv4.into_iter().map(|n| n.addr()))
                .next()
                .ok_or_else(|| Ros2Error::Interface(name.clone())),
        }
    }
}

/// A participant in ROS 2's default domain (or `domain`) on `network` only: every UDP socket
/// bound to [`DdsNetwork::address`] (on loopback, no multicast socket at all; on an interface,
/// the two multicast listeners bound to the group 239.255.0.1 and joined on that interface
/// only).
///
/// # Errors
/// [`Ros2Error`]: the interface is unknown, or DDS could not start (its ports are taken).
pub fn participant(domain: u16, network: &DdsNetwork) -> Result<DomainParticipant, Ros2Error> {
    DomainParticipantBuilder::new(domain)
        .bind_address(network.address()?)
        .same_host_loopback(true)
        .build()
        .map_err(|e| Ros2Error::Dds(format!("starting the DDS participant: {e}")))
}

/// Checks that every UDP socket of this process is on `network`'s address: none on 0.0.0.0,
/// none elsewhere (Linux; elsewhere it cannot tell, and passes). For a command whose only
/// sockets are its participant's, once the participant is up.
///
/// # Errors
/// [`Ros2Error::Dds`]: a socket elsewhere, named with its address, or `/proc` unreadable.
pub fn check_sockets(network: &DdsNetwork) -> Result<(), Ros2Error> {
    if !cfg!(target_os = "linux") {
        return Ok(());
    }
    let address = std::net::IpAddr::V4(network.address()?);
    let elsewhere = crate::sockets::unexpected_sockets(None, address)
        .map_err(|e| Ros2Error::Dds(format!("listing this process's UDP sockets: {e}")))?;
    match elsewhere.first() {
        None => Ok(()),
        Some(s) => Err(Ros2Error::Dds(format!(
            "a UDP socket on {s}, not on {address} only ({} such): DDS would receive from \
             networks it was not given (is vendor/rustdds's bind-address patch in the build?)",
            elsewhere.len()
        ))),
    }
}
