//! The vena insertion simulator: a needle fed through layered tissue with a vessel in it
//! (the force law of `vena-model`), a force-sensor model, and the profiles that describe the
//! paper's set-ups and their subject variability. Fitting a profile to Table 2 is vena-fit's.

pub mod impedance;
pub mod insertion;
pub mod limits;
pub mod plant;
pub mod profile;
pub mod scenario;
pub mod sensor;
pub mod summary;
pub mod table2;
pub mod variability;

pub use insertion::{
    FeedProfile, GroundTruth, Insertion, InsertionConfig, LumenEntry, RolledAway, TraceSample,
    ground_truth, simulate,
};
pub use plant::{Plant, PlantOutput, Stage};
pub use profile::{InsertionOverrides, Profile, ProfileError, Setup};
pub use scenario::Scenario;
pub use sensor::{Sensor, SensorModel};
pub use summary::{
    EntryMetrics, InsertionSummary, SimOutcome, entry_metrics, sampled_entry_metrics,
};
pub use variability::{Dist, Subject, Variability};
