//! The force sensor as a URL: `netft://HOST:PORT`, optionally with the calibration given by the
//! user instead of read from the web server, and with how the sensor is mounted:
//! `netft://192.168.1.1:49152?counts_per_force=1000000&counts_per_torque=1000&force_unit=N&torque_unit=N-mm&axial=-z`.

use super::{Mounting, device_url};
use crate::netft::{Calibration, CalibrationError, ForceUnit, TorqueUnit};

/// What is wrong with a sensor URL.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NetFtUrlError {
    /// Not `netft://HOST:PORT[?…]`.
    #[error(
        "{url}: {reason}; expected netft://HOST:PORT[?counts_per_force=X&counts_per_torque=X&force_unit=U&torque_unit=U&axial=+z|-z]"
    )]
    Form {
        /// The URL given.
        url: String,
        /// What is wrong with its form.
        reason: String,
    },
    /// A parameter this driver does not know.
    #[error(
        "{url}: unknown parameter {name:?} (known: counts_per_force, counts_per_torque, \
         force_unit, torque_unit, axial)"
    )]
    Unknown {
        /// The URL given.
        url: String,
        /// The parameter's name.
        name: String,
    },
    /// Units without counts, or counts of one kind only.
    #[error("{url}: give both counts_per_force and counts_per_torque (units default to N, N-m)")]
    Incomplete {
        /// The URL given.
        url: String,
    },
    /// `axial` is not one of the mountings.
    #[error("{url}: axial={value} must be +z or -z (the sensor axis along the needle)")]
    Mounting {
        /// The URL given.
        url: String,
        /// The value given.
        value: String,
    },
    /// The calibration given is invalid (counts not positive, a unit not known).
    #[error("{url}: {detail}")]
    Calibration {
        /// The URL given.
        url: String,
        /// What is wrong.
        detail: String,
    },
}

/// A sensor URL, parsed.
#[derive(Debug, Clone, PartialEq)]
pub struct NetFtUrl {
    /// `HOST:PORT` of the RDT server.
    pub addr: String,
    /// The calibration the URL gives, if any.
    pub calibration: Option<Calibration>,
    /// How the sensor is mounted (default: `+z` along the needle, pushing on it positive).
    pub mounting: Mounting,
}

/// Parses a sensor URL (with the `url` crate; the query's values are percent-decoded).
pub fn parse_netft_url(url: &str) -> Result<NetFtUrl, NetFtUrlError> {
    let form = |reason: String| NetFtUrlError::Form {
        url: url.into(),
        reason,
    };
    let parsed = device_url::parse(url, "netft").map_err(form)?;
    let host = match parsed.host_str() {
        Some(host) if !host.is_empty() => host,
        _ => return Err(form("no host".into())),
    };
    if !matches!(parsed.path(), "" | "/") {
        return Err(form(format!(
            "a path ({}) has no place here",
            parsed.path()
        )));
    }
    // Without a port the address stays incomplete, and is refused where it is resolved.
    let addr = match parsed.port() {
        Some(port) => format!("{host}:{port}"),
        None => host.to_owned(),
    };
    let (mut cpf, mut cpt, mut force_unit, mut torque_unit) = (None, None, None, None);
    let mut mounting = Mounting::default();
    for (name, value) in device_url::query_pairs(&parsed) {
        let (name, value) = (name.as_ref(), value.as_ref());
        let calibration = |e: CalibrationError| NetFtUrlError::Calibration {
            url: url.into(),
            detail: e.to_string(),
        };
        let number = || {
            value
                .parse::<f64>()
                .map_err(|_| NetFtUrlError::Calibration {
                    url: url.into(),
                    detail: format!("{name}={value} is not a number"),
                })
        };
        match name {
            "counts_per_force" => cpf = Some(number()?),
            "counts_per_torque" => cpt = Some(number()?),
            "force_unit" => force_unit = Some(ForceUnit::parse(value).map_err(calibration)?),
            "torque_unit" => torque_unit = Some(TorqueUnit::parse(value).map_err(calibration)?),
            "axial" => {
                mounting = Mounting::from_axis(value).ok_or_else(|| NetFtUrlError::Mounting {
                    url: url.into(),
                    value: value.into(),
                })?;
            }
            _ => {
                return Err(NetFtUrlError::Unknown {
                    url: url.into(),
                    name: name.into(),
                });
            }
        }
    }
    let calibration = match (cpf, cpt) {
        (None, None) if force_unit.is_none() && torque_unit.is_none() => None,
        (Some(counts_per_force), Some(counts_per_torque)) => {
            let calibration = Calibration {
                counts_per_force,
                counts_per_torque,
                force_unit: force_unit.unwrap_or(ForceUnit::Newton),
                torque_unit: torque_unit.unwrap_or(TorqueUnit::NewtonMetre),
            };
            calibration
                .scale()
                .map_err(|e| NetFtUrlError::Calibration {
                    url: url.into(),
                    detail: e.to_string(),
                })?;
            Some(calibration)
        }
        _ => return Err(NetFtUrlError::Incomplete { url: url.into() }),
    };
    Ok(NetFtUrl {
        addr,
        calibration,
        mounting,
    })
}
