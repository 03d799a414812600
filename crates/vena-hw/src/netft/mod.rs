//! ATI Net F/T: Raw Data Transfer (RDT) over UDP port 49152, and the calibration page.
//!
//! The host sends an 8-byte [`RdtRequest`]; the sensor answers with datagrams of one or more
//! 36-byte [`RdtRecord`]s (several back to back in buffered streaming). All fields are big-endian.
//! The six axes come as raw counts; [`Calibration`] (read from `GET /netftapi2.xml`) turns them
//! into newtons and newton-metres. [`SequenceTracker`] classifies each record's `rdt_sequence` so
//! the driver can count what UDP lost, duplicated or reordered.

mod calibration;
mod rdt;
mod sequence;
mod status;
mod xml;

pub use calibration::{Calibration, CalibrationError, ForceUnit, TorqueUnit, WrenchScale};
pub use rdt::{
    RDT_PORT, RDT_RECORD_LEN, RDT_REQUEST_HEADER, RDT_REQUEST_LEN, RdtCommand, RdtError, RdtRecord,
    RdtRecords, RdtRequest, decode_datagram, encode_datagram,
};
pub use sequence::{SequenceClass, SequenceCounters, SequenceTracker};
pub use status::{CountLimits, Saturation, StatusBit, StatusWord};
pub use xml::NetFtXmlError;
