//! vena-ros2 over DDS on loopback, a scripted publisher playing the robot. Every wait is
//! bounded in count and time.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod clock;
mod confirmation;
mod msg;
mod screen;
mod sockets;
