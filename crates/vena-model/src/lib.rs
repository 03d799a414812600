//! The biomechanical model of venipuncture of He et al. (paper section 2.1, Eq. 1-16),
//! generalised to a stack of tissue layers with a vessel tube in it.
//!
//! Everything inside is SI (m, s, N, Pa, rad). The pieces:
//! - [`material`]: Table 1's hyperelastic laws and their small-strain constants;
//! - [`needle`]: gauge, radius, bevel, length;
//! - [`force`]: the force law itself: elastic stage (Eq. 8), rupture, cutting (Eq. 12),
//!   friction (Eq. 13-15);
//! - [`tissue`]: the per-tissue parameters of that law and the layered stack;
//! - [`vessel`]: the vessel tube, its tether and the bevel-roll effect;
//! - [`path`]: where the needle line meets each surface, and which medium the tip is in.

pub mod force;
pub mod material;
pub mod needle;
pub mod path;
pub mod tissue;
pub mod vessel;

pub use force::{Friction, elastic_coefficient, elastic_force};
pub use material::{ElasticConstants, Material, StretchRange};
pub use needle::Needle;
pub use path::{Medium, NeedlePose, Path, Segment, Surface};
pub use tissue::{Cutting, Layer, RUPTURE_REFERENCE_SPEED, Rupture, TissueMechanics, TissueStack};
pub use vessel::{BevelRollEffect, Vessel};

/// What can be wrong with a model's parameters.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    /// A value outside its physical range.
    #[error("{field} = {} is out of range (allowed: {allowed})", compact(*value))]
    Invalid {
        /// The parameter, as a user would name it.
        field: String,
        /// The offending value (in the unit of `allowed`).
        value: f64,
        /// The allowed range, with its unit.
        allowed: String,
    },
    /// A hyperelastic law whose uniaxial tangent stiffness is not positive in the checked range.
    #[error(
        "material is not Drucker-stable at stretch {stretch:.3} (its uniaxial tangent stiffness \
         is not positive; required: stable over stretches {min}..{max})"
    )]
    DruckerUnstable {
        /// First stretch found unstable.
        stretch: f64,
        /// Lower end of the checked range.
        min: f64,
        /// Upper end of the checked range.
        max: f64,
    },
    /// A geometric inconsistency (a vessel outside the tissue, a needle too short ...).
    #[error("{0}")]
    Geometry(String),
}

/// A value for an error message, as given (its shortest form that reads back the same), in
/// exponent form outside 1e-4..1e6: 1e308 reads `1e308`, not 309 digits.
fn compact(x: f64) -> String {
    let a = x.abs();
    if x == 0.0 || !x.is_finite() || (1e-4..1e6).contains(&a) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

impl ModelError {
    /// An out-of-range value.
    pub fn invalid(field: impl Into<String>, value: f64, allowed: impl Into<String>) -> Self {
        Self::Invalid {
            field: field.into(),
            value,
            allowed: allowed.into(),
        }
    }

    /// The same error with its field name prefixed by `context` (e.g. the layer's name).
    pub fn within(self, context: &str) -> Self {
        match self {
            Self::Invalid {
                field,
                value,
                allowed,
            } => Self::Invalid {
                field: format!("{context}.{field}"),
                value,
                allowed,
            },
            Self::DruckerUnstable { .. } => Self::Geometry(format!("{context}: {self}")),
            Self::Geometry(msg) => Self::Geometry(format!("{context}: {msg}")),
        }
    }
}

/// Checks `value` lies in `[lo, hi]`, for a parameter in SI.
pub(crate) fn check_range(
    field: &str,
    value: f64,
    lo: f64,
    hi: f64,
    allowed: &str,
) -> Result<(), ModelError> {
    if value.is_finite() && value >= lo && value <= hi {
        Ok(())
    } else {
        Err(ModelError::invalid(field, value, allowed))
    }
}
