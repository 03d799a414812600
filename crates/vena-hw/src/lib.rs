//! The devices on the venipuncture rig: their wire codecs (pure, synchronous, no I/O) and the
//! drivers over them ([`driver`]: UDP, HTTP and a serial line, with every wait bounded).
//!
//! - [`netft`]: the ATI Net F/T force/torque sensor. Raw Data Transfer (RDT) requests and records
//!   over UDP (big-endian), the calibration page `GET /netftapi2.xml`, conversion of counts to SI,
//!   the status word, and a tracker of the RDT sequence number (loss, duplication, reordering).
//! - [`las`]: the Inspire-Robots LAS/LASF micro linear servo actuator on its serial line. Request
//!   frames `55 AA …` and reply frames `AA 55 …`, a byte-stream decoder that resynchronises after
//!   line noise, and the register map that turns "move to 12.5 mm" into a frame.
//! - [`lcr`]: an LCR meter at the needle's tip (the second channel of entry), SCPI lines over
//!   TCP in the Keysight E4980A's command tree: the requests, the reply line decoder and the
//!   measurement parser.
//! - [`grbl`]: a G-code motion controller (Grbl v1.1 / grblHAL) driving the five positioning
//!   stages X Y Z A B on its serial line: the commands, and the parser of its `ok`, `error:n`,
//!   `ALARM:n`, banner and `<…>` status lines.
//!
//! Every decoder takes arbitrary bytes and returns a typed error rather than panicking; every
//! message encodes back to the bytes it was decoded from. What each protocol description says and
//! what is still unknown is written down in `PROTOCOLS.md` beside this crate.
//!
//! ```
//! use vena_hw::netft::{Calibration, RdtCommand, RdtRequest, decode_datagram};
//!
//! let start = RdtRequest { command: RdtCommand::StartRealTime, sample_count: 0 };
//! assert_eq!(start.encode(), [0x12, 0x34, 0x00, 0x02, 0, 0, 0, 0]);
//!
//! let calibration = Calibration::from_netft_xml(
//!     "<netft><cfgcpf>1000000</cfgcpf><cfgcpt>1000</cfgcpt>\
//!      <scfgfu>N</scfgfu><scfgtu>N-mm</scfgtu></netft>",
//! )?;
//! let mut datagram = vec![0, 0, 0, 1, 0, 0, 0, 7, 0, 0, 0, 0];
//! for count in [0_i32, 0, -2_500_000, 0, 0, 500] {
//!     datagram.extend_from_slice(&count.to_be_bytes());
//! }
//! let mut records = decode_datagram(&datagram)?; // decoded as taken: no allocation
//! let record = records.next().ok_or("no record")?;
//! assert_eq!(records.next(), None);
//! let wrench = record.wrench(&calibration)?;
//! assert_eq!(wrench.force, [0.0, 0.0, -2.5]);
//! assert_eq!(wrench.torque, [0.0, 0.0, 0.5e-3]);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod defaults;
pub mod driver;
pub mod grbl;
pub mod las;
pub mod lcr;
pub mod netft;
pub mod readiness;
pub mod serial;
