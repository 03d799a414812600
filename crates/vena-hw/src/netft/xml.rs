//! The calibration page `GET /netftapi2.xml`, read with `roxmltree`.
//!
//! The page is a flat list of elements under `<netft>` (`<cfgcpf>1000000</cfgcpf>` …). It must
//! be well-formed XML (every page the device and the public clients serve is); only four
//! elements are read. Each is the first element of its name anywhere in the document, compared
//! ASCII case-insensitively on the local name (attributes are allowed and ignored); its text is
//! trimmed, with entities and character references resolved by the parser. No DTD is accepted,
//! so no entity can expand. Any bytes give a calibration or a typed error, never a panic.

use roxmltree::Document;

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
    /// The page is not well-formed XML (an element never closed, a stray `&`, no root …).
    #[error("netftapi2.xml is not well-formed XML: {detail}")]
    Malformed {
        /// Line of the fault, from 1.
        line: u32,
        /// Column of the fault, from 1.
        column: u32,
        /// What the parser found there (it states the position too).
        detail: String,
    },
    /// The element is absent.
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
    /// The page must be well-formed XML; counts per unit must be finite and positive and the
    /// units known, else the error names the element at fault.
    pub fn from_netft_xml(xml: &str) -> Result<Calibration, NetFtXmlError> {
        let doc = Document::parse(xml).map_err(|e| {
            let at = e.pos();
            NetFtXmlError::Malformed {
                line: at.row,
                column: at.col,
                detail: e.to_string(),
            }
        })?;
        let text = |element: &'static str| {
            element_text(&doc, element).ok_or(NetFtXmlError::Missing { element })
        };
        let number = |element: &'static str, quantity: &'static str| {
            let text = text(element)?;
            let value: f64 = text.parse().map_err(|_| NetFtXmlError::NotANumber {
                element,
                text: clip(&text),
            })?;
            if value.is_finite() && value > 0.0 {
                Ok(value)
            } else {
                Err(NetFtXmlError::Invalid {
                    element,
                    reason: CalibrationError::CountsPerUnit { quantity, value },
                })
            }
        };
        let invalid = |element: &'static str| {
            move |reason: CalibrationError| NetFtXmlError::Invalid { element, reason }
        };
        Ok(Calibration {
            counts_per_force: number(COUNTS_PER_FORCE, "force")?,
            counts_per_torque: number(COUNTS_PER_TORQUE, "torque")?,
            force_unit: ForceUnit::parse(&text(FORCE_UNIT)?).map_err(invalid(FORCE_UNIT))?,
            torque_unit: TorqueUnit::parse(&text(TORQUE_UNIT)?).map_err(invalid(TORQUE_UNIT))?,
        })
    }

    /// A calibration page holding this calibration, as the simulated sensor serves it.
    pub fn to_netft_xml(&self) -> String {
        // Counts print as Rust floats (they read back exactly); unit symbols need no escaping.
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

/// The trimmed text of the first element named `name` (ASCII case-insensitive), if there is one:
/// its text children joined (a comment inside does not cut it short).
fn element_text(doc: &Document<'_>, name: &str) -> Option<String> {
    let element = doc
        .descendants()
        .find(|node| node.is_element() && node.tag_name().name().eq_ignore_ascii_case(name))?;
    let text: String = element
        .children()
        .filter_map(|child| child.is_text().then(|| child.text()).flatten())
        .collect();
    Some(text.trim().to_owned())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn text(xml: &str, name: &str) -> Option<String> {
        element_text(&Document::parse(xml).ok()?, name)
    }

    #[test]
    fn element_text_cases() {
        assert_eq!(text("<a>1</a>", "a").as_deref(), Some("1"));
        // A longer name sharing the prefix is another element.
        assert_eq!(text("<r><ab>2</ab><a>1</a></r>", "a").as_deref(), Some("1"));
        assert_eq!(text("<r><A x=\"y\"> 3 </A></r>", "a").as_deref(), Some("3"));
        assert_eq!(text("<r><a/></r>", "a").as_deref(), Some(""));
        assert_eq!(text("<r><b>1</b></r>", "a"), None);
        // The first of several; nested anywhere.
        assert_eq!(
            text("<r><x><a>1</a></x><a>2</a></r>", "a").as_deref(),
            Some("1")
        );
        assert_eq!(
            text("<a>&lt;&#65;&#x42;&amp;&quot;&apos;&gt;</a>", "a").as_deref(),
            Some("<AB&\"'>")
        );
        assert_eq!(
            text("<a> N<!-- comment -->-m </a>", "a").as_deref(),
            Some("N-m")
        );
        assert_eq!(text("<a><![CDATA[lbf]]></a>", "a").as_deref(), Some("lbf"));
        assert_eq!(text("<r>é<a>é</a></r>", "a").as_deref(), Some("é"));
        // Namespaced: the local name counts.
        assert_eq!(
            text("<r xmlns:n=\"urn:x\"><n:a>4</n:a></r>", "a").as_deref(),
            Some("4")
        );
    }
}
