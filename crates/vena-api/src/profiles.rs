//! The built-in profiles (`vena profiles`, `vena.profiles`).

use vena_sim::Profile;

/// A built-in profile: its name and its one-line description.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct ProfileInfo {
    /// The name `--profile` takes.
    pub name: &'static str,
    /// What it models.
    pub description: String,
}

/// The built-in profiles, in order.
pub fn profiles() -> Vec<ProfileInfo> {
    vena_sim::profile::BUILTIN
        .iter()
        .map(|(name, text)| ProfileInfo {
            name,
            description: Profile::parse(text, name)
                .map(|p| p.description)
                .unwrap_or_default(),
        })
        .collect()
}
