//! The feed axis as a URL: `las:///dev/ttyUSB0?baud=921600&id=1&counts_per_mm=125&stroke_mm=16&
//! speed_raw_per_mm_s=1000`. Every parameter is optional; the defaults are those of
//! [`LasAxisConfig::default`] (the simulated actuator's, the best published guess for a LASF16).

use super::{LasAxisConfig, device_url};

/// What is wrong with a feed URL.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LasUrlError {
    /// Not `las:///dev/DEVICE[?…]`.
    #[error(
        "{url}: {reason}; expected las:///dev/DEVICE[?baud=B&id=N&counts_per_mm=X&stroke_mm=X&speed_raw_per_mm_s=X]"
    )]
    Form {
        /// The URL given.
        url: String,
        /// What is wrong with its form.
        reason: String,
    },
    /// A parameter this driver does not know.
    #[error(
        "{url}: unknown parameter {name:?} (known: baud, id, counts_per_mm, stroke_mm, \
         speed_raw_per_mm_s)"
    )]
    Unknown {
        /// The URL given.
        url: String,
        /// The parameter's name.
        name: String,
    },
    /// A parameter's value does not parse or is out of range.
    #[error("{url}: {name}={value} {expected}")]
    Value {
        /// The URL given.
        url: String,
        /// The parameter's name.
        name: String,
        /// Its value.
        value: String,
        /// What it must be.
        expected: &'static str,
    },
}

/// Parses a feed URL into the serial device's path and the driver's configuration (with the
/// `url` crate; the path and the query's values are percent-decoded).
pub fn parse_las_url(url: &str) -> Result<(String, LasAxisConfig), LasUrlError> {
    let form = |reason: String| LasUrlError::Form {
        url: url.into(),
        reason,
    };
    let parsed = device_url::parse(url, "las").map_err(form)?;
    if let Some(host) = parsed.host_str().filter(|host| !host.is_empty()) {
        return Err(form(format!(
            "the device is a path after three slashes, not a host ({host})"
        )));
    }
    let path = device_url::decode(parsed.path());
    if !path.starts_with('/') || path.len() < 2 {
        return Err(form("no device path".into()));
    }
    let mut config = LasAxisConfig::default();
    for (name, value) in device_url::query_pairs(&parsed) {
        let (name, value) = (name.as_ref(), value.as_ref());
        let bad = |expected: &'static str| LasUrlError::Value {
            url: url.into(),
            name: name.into(),
            value: value.into(),
            expected,
        };
        let positive = |expected| {
            value
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite() && *v > 0.0)
                .ok_or_else(|| bad(expected))
        };
        match name {
            "baud" => {
                config.baud = value
                    .parse::<u32>()
                    .ok()
                    .filter(|b| *b > 0)
                    .ok_or_else(|| bad("must be a positive integer (bit/s)"))?;
            }
            "id" => {
                config.las.id = value
                    .parse::<u8>()
                    .ok()
                    .filter(|id| *id != 0xFF)
                    .ok_or_else(|| bad("must be 0..254 (255 is broadcast)"))?;
            }
            "counts_per_mm" => config.las.counts_per_mm = positive("must be positive")?,
            "stroke_mm" => config.las.stroke_mm = positive("must be positive (mm)")?,
            "speed_raw_per_mm_s" => config.las.speed_raw_per_mm_s = positive("must be positive")?,
            _ => {
                return Err(LasUrlError::Unknown {
                    url: url.into(),
                    name: name.into(),
                });
            }
        }
    }
    if let Err(e) = config.las.validate() {
        return Err(LasUrlError::Value {
            url: url.into(),
            name: "counts_per_mm, stroke_mm".into(),
            value: format!(
                "{} counts/mm over {} mm",
                config.las.counts_per_mm, config.las.stroke_mm
            ),
            expected: if matches!(e, crate::las::LasConfigError::Scale { .. }) {
                "must fit the 16-bit position (at most 32767 counts over the stroke)"
            } else {
                "are invalid"
            },
        });
    }
    Ok((path.to_string(), config))
}
