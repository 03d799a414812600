//! Every UDP socket of a participant, with its readers and writers, is bound to the chosen
//! address: none on 0.0.0.0, none on IPv6, no multicast socket on loopback.

use std::net::IpAddr;
use std::time::Duration;

use vena_control::StopSignal;
use vena_ros2::sockets::{udp_sockets, unexpected_sockets};
use vena_ros2::{DdsNetwork, NodeConfig, Ros2Devices, participant};

fn all_on(network: &DdsNetwork, domain: u16) {
    let node = participant(domain, network).unwrap();
    let config = NodeConfig {
        domain,
        network: network.clone(),
        ..NodeConfig::default()
    };
    let _devices = Ros2Devices::open(&node, &config, StopSignal::new()).unwrap();
    let robot = participant(domain, network).unwrap();
    // Let discovery run: a socket opened late must show too.
    std::thread::sleep(Duration::from_millis(500));
    let address = IpAddr::V4(network.address().unwrap());
    let sockets = udp_sockets(None).unwrap();
    // Two participants: each a discovery and a user-traffic listener and a sender.
    assert!(sockets.len() >= 6, "{sockets:?}");
    let elsewhere = unexpected_sockets(None, address).unwrap();
    assert!(
        elsewhere.is_empty(),
        "sockets not on {address}: {elsewhere:?} (all: {sockets:?})"
    );
    drop(robot);
}

#[test]
fn every_dds_socket_is_on_loopback_by_default() {
    all_on(&DdsNetwork::Loopback, 47);
}

#[test]
fn every_dds_socket_is_on_the_named_interfaces_address() {
    // The only interface a test may use: loopback's own, by name.
    all_on(&DdsNetwork::Interface("lo".into()), 48);
}
