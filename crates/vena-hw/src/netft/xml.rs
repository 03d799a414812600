//! The calibration page `GET /netftapi2.xml`: a small, tolerant element extractor.
//!
//! The page is a flat list of elements under `<netft>` (`<cfgcpf>1000000</cfgcpf>` …). Only four
//! are read here, so instead of a full XML parser the extractor finds the first element of each
//! name (ASCII case-insensitive, attributes allowed, not fooled by a longer name sharing the
//! prefix), takes its text up to the closing tag, trims it and resolves the five predefined
//! entities and numeric character references. It never panics and never allocates more than the
//! input's size.

use super::calibration::clip;
use super::{Calibration, CalibrationError, ForceUnit, TorqueUnit};

/// Element holding counts per force unit.
const COUNTS_PER_FORCE: &str = "cfgcpf";
/// Element holding counts per torque unit.
const COUNTS_PER_TORQUE: &str = "cfgcpt";
/// Element holding the force unit string.
const FORCE_UNIT: &str = "scfgfu";
/// Element holding the torque unit string.
const TORQUE_UNIT: &str = "scfgtu";

/// What is wrong with a calibration page.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NetFtXmlError {
    /// The element is absent (or never closed).
    #[error("netftapi2.xml: element <{element}> is missing")]
    Missing {
        /// Element name.
        element: &'static str,
    },
    /// The element's text is not a number.
    #[error("netftapi2.xml: element <{element}> holds {text:?}, not a number")]
    NotANumber {
        /// Element name.
        element: &'static str,
        /// Text found (at most 64 characters).
        text: String,
    },
    /// The element's value is unusable.
    #[error("netftapi2.xml: element <{element}>: {reason}")]
    Invalid {
        /// Element name.
        element: &'static str,
        /// Why.
        reason: CalibrationError,
    },
}

impl Calibration {
    /// Reads the active calibration from the text of `netftapi2.xml`.
    ///
    /// Counts per unit must be finite and positive and the units known, else the error names the
    /// element at fault.
    pub fn from_netft_xml(xml: &str) -> Result<Calibration, NetFtXmlError> {
        let number = |element: &'static str| -> Result<f64, NetFtXmlError> {
            let text = element_text(xml, element).ok_or(NetFtXmlError::Missing { element })?;
            let value: f64 = text.parse().map_err(|_| NetFtXmlError::NotANumber {
                element,
                text: clip(&text),
            })?;
            if value.is_finite() && value > 0.0 {
                Ok(value)
            } else {
                let quantity = if element == COUNTS_PER_FORCE {
                    "force"
                } else {
                    "torque"
                };
                Err(NetFtXmlError::Invalid {
                    element,
                    reason: CalibrationError::CountsPerUnit { quantity, value },
                })
            }
        };
        let counts_per_force = number(COUNTS_PER_FORCE)?;
        let counts_per_torque = number(COUNTS_PER_TORQUE)?;
        let unit_text = |element: &'static str| {
            element_text(xml, element).ok_or(NetFtXmlError::Missing { element })
        };
        let invalid = |element: &'static str| {
            move |reason: CalibrationError| NetFtXmlError::Invalid { element, reason }
        };
        let force_unit = ForceUnit::parse(&unit_text(FORCE_UNIT)?).map_err(invalid(FORCE_UNIT))?;
        let torque_unit =
            TorqueUnit::parse(&unit_text(TORQUE_UNIT)?).map_err(invalid(TORQUE_UNIT))?;
        Ok(Calibration {
            counts_per_force,
            counts_per_torque,
            force_unit,
            torque_unit,
        })
    }

    /// A calibration page holding this calibration, as the simulated sensor serves it.
    pub fn to_netft_xml(&self) -> String {
        format!(
            "<?xml version=\"1.0\"?>\n<netft>\n<prodname>vena simulated Net F/T</prodname>\n\
             <{COUNTS_PER_FORCE}>{}</{COUNTS_PER_FORCE}>\n\
             <{COUNTS_PER_TORQUE}>{}</{COUNTS_PER_TORQUE}>\n\
             <{FORCE_UNIT}>{}</{FORCE_UNIT}>\n\
             <{TORQUE_UNIT}>{}</{TORQUE_UNIT}>\n</netft>\n",
            self.counts_per_force,
            self.counts_per_torque,
            self.force_unit.symbol(),
            self.torque_unit.symbol(),
        )
    }
}

/// The trimmed, unescaped text of the first `<name …>…</name>` element, if there is one.
pub(crate) fn element_text(xml: &str, name: &str) -> Option<String> {
    let lower = xml.to_ascii_lowercase();
    let bytes = lower.as_bytes();
    let open = format!("<{name}");
    let mut from = 0;
    while let Some(found) = lower.get(from..)?.find(&open) {
        let after_name = from + found + open.len();
        from = after_name;
        // `<cfgcpfx>` is another element: the name must end here.
        match bytes.get(after_name) {
            Some(b'>') => {}
            Some(b' ' | b'\t' | b'\r' | b'\n' | b'/') => {}
            _ => continue,
        }
        let tag_end = after_name + lower.get(after_name..)?.find('>')?;
        if bytes.get(tag_end.checked_sub(1)?) == Some(&b'/') {
            // `<name/>`: present, empty.
            return Some(String::new());
        }
        let content_start = tag_end + 1;
        let close = format!("</{name}");
        let content_end = content_start + lower.get(content_start..)?.find(&close)?;
        // ASCII lowercasing keeps byte offsets, so the original text has the same boundaries.
        let raw = xml.get(content_start..content_end)?;
        return Some(unescape(raw.trim()));
    }
    None
}

/// Resolves `&lt; &gt; &amp; &quot; &apos;` and `&#NN;` / `&#xNN;`; anything else is kept as is.
fn unescape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(amp) = rest.find('&') {
        out.push_str(&rest[..amp]);
        rest = &rest[amp..];
        let resolved = rest.find(';').filter(|&semi| semi <= 10).and_then(|semi| {
            let entity = &rest[1..semi];
            let c = match entity {
                "lt" => Some('<'),
                "gt" => Some('>'),
                "amp" => Some('&'),
                "quot" => Some('"'),
                "apos" => Some('\''),
                _ => entity
                    .strip_prefix("#x")
                    .or_else(|| entity.strip_prefix("#X"))
                    .map(|hex| u32::from_str_radix(hex, 16))
                    .or_else(|| entity.strip_prefix('#').map(str::parse::<u32>))
                    .and_then(Result::ok)
                    .and_then(char::from_u32),
            };
            c.map(|c| (c, semi))
        });
        match resolved {
            Some((c, semi)) => {
                out.push(c);
                rest = &rest[semi + 1..];
            }
            None => {
                out.push('&');
                rest = &rest[1..];
            }
        }
    }
    out.push_str(rest);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn element_text_cases() {
        assert_eq!(element_text("<a>1</a>", "a").as_deref(), Some("1"));
        assert_eq!(
            element_text("<ab>2</ab><a>1</a>", "a").as_deref(),
            Some("1")
        );
        assert_eq!(
            element_text("<A x=\"y\"> 3 </A>", "a").as_deref(),
            Some("3")
        );
        assert_eq!(element_text("<a/>", "a").as_deref(), Some(""));
        assert_eq!(element_text("<a>1", "a"), None);
        assert_eq!(element_text("<a", "a"), None);
        assert_eq!(
            element_text("<a>&lt;&#65;&#x42;&bogus;&</a>", "a").as_deref(),
            Some("<AB&bogus;&")
        );
        assert_eq!(element_text("é<a>é</a>", "a").as_deref(), Some("é"));
    }
}
