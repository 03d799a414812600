//! The closed sets of names a trial record holds: what produced a trial, how it ended, what
//! happened during it. Each is stored as the same text it always was; reading back a name this
//! vena does not know is an error, never a silently accepted string.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// A text that names no member of a set (a flag's value, say).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown {what} '{value}' (allowed: {allowed})")]
pub struct ParseNameError {
    /// The set (`trial kind`, `outcome`, `event kind`).
    pub what: &'static str,
    /// The text given.
    pub value: String,
    /// The allowed names, comma-separated.
    pub allowed: String,
}

impl ParseNameError {
    /// Whether the user's input is at fault: always, the text was given to be parsed.
    pub fn is_bad_input(&self) -> bool {
        true
    }
}

/// A closed set of names, stored as text.
pub trait Named: Copy + 'static {
    /// What the set is, in messages.
    const WHAT: &'static str;
    /// Every member, in order.
    const ALL: &'static [Self];
    /// The stored text.
    fn as_str(self) -> &'static str;

    /// The allowed names, comma-separated.
    fn allowed() -> String {
        let names: Vec<&str> = Self::ALL.iter().map(|n| n.as_str()).collect();
        names.join(", ")
    }

    /// The member stored as `text`.
    fn from_name(text: &str) -> Result<Self, ParseNameError> {
        Self::ALL
            .iter()
            .copied()
            .find(|n| n.as_str() == text)
            .ok_or_else(|| ParseNameError {
                what: Self::WHAT,
                value: text.to_string(),
                allowed: Self::allowed(),
            })
    }
}

/// Defines a [`Named`] enum with `as_str`, `FromStr`, `Display`, `Serialize` and `Deserialize`
/// as its text.
macro_rules! named {
    (
        $(#[$meta:meta])*
        pub enum $name:ident ($what:literal) {
            $( $(#[$vmeta:meta])* $variant:ident => $text:literal, )+
        }
    ) => {
        $(#[$meta])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
        pub enum $name {
            $( $(#[$vmeta])* $variant, )+
        }

        impl $name {
            /// Every member, in order.
            pub const ALL: &'static [Self] = &[$(Self::$variant),+];

            /// The text it is stored and printed as.
            pub fn as_str(self) -> &'static str {
                match self {
                    $( Self::$variant => $text, )+
                }
            }
        }

        impl Named for $name {
            const WHAT: &'static str = $what;
            const ALL: &'static [Self] = $name::ALL;
            fn as_str(self) -> &'static str {
                $name::as_str(self)
            }
        }

        impl FromStr for $name {
            type Err = ParseNameError;
            fn from_str(s: &str) -> Result<Self, Self::Err> {
                <Self as Named>::from_name(s)
            }
        }

        impl fmt::Display for $name {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.pad(self.as_str())
            }
        }

        impl Serialize for $name {
            fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
                serializer.serialize_str(self.as_str())
            }
        }

        impl<'de> Deserialize<'de> for $name {
            fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
                let text = String::deserialize(deserializer)?;
                <Self as Named>::from_name(&text).map_err(serde::de::Error::custom)
            }
        }
    };
}

named! {
    /// What produced a trial.
    pub enum TrialKind ("trial kind") {
        /// `vena run` (on the simulated rig or on the devices).
        Run => "run",
        /// One attempt of one subject of `vena cohort`.
        Cohort => "cohort",
        /// An external trace imported with `vena trials import`.
        Import => "import",
    }
}

named! {
    /// How a trial ended (the closed loop's outcomes, as `vena-control` names them).
    pub enum TrialOutcome ("outcome") {
        /// The tip is at rest in the lumen.
        Success => "success",
        /// Stopped short of the lumen.
        FalseStop => "false_stop",
        /// The far wall was punctured.
        BackWall => "back_wall",
        /// The vein was not on the path, or it rolled away.
        Miss => "miss",
        /// Aborted on the force limit.
        Overforce => "overforce",
        /// Aborted on a sensor or axis fault or an operator stop.
        Fault => "fault",
        /// On the devices: the force saw the entry, the confirmation channel did not confirm
        /// it.
        Unconfirmed => "unconfirmed",
    }
}

named! {
    /// What happened during a trial, at a time.
    pub enum EventKind ("event kind") {
        /// The needle touched the skin.
        Contact => "contact",
        /// The entry detector fired.
        Detection => "detection",
        /// The feed was commanded to stop (with the reason).
        Stop => "stop",
        /// The needle came to rest.
        Rest => "rest",
        /// The supervisor aborted the trial (with the reason).
        Abort => "abort",
        /// The confirmation channel's verdict changed (with the reading).
        Confirmation => "confirmation",
        /// The confirmation rejected the force's event (gated mode).
        Rejection => "rejection",
        /// A redirection began (the feed-forward's).
        Redirection => "redirection",
    }
}
