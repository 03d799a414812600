//! What vena's front-ends call: the `vena` CLI and the Python bindings (`python/`) check their
//! inputs here, run the same library operations and build the same reports, so the same inputs
//! give the same numbers, and bad input the same message, in both.
//!
//! - [`simulate`]: one open-loop insertion and its `vena simulate --json` report;
//! - [`detect`]: a named detector on a trace, as `vena detect`;
//! - [`evaluate`]: detectors on a simulated cohort, as `vena evaluate`;
//! - [`run`]: the one request of a closed-loop trial (`vena run`, `cohort`, `ros2`, the
//!   console), checked once against the rig's configuration;
//! - [`profiles`]: the built-in profiles;
//! - [`store`]: the trial database, opened to read;
//! - [`input`]: the range checks of the inputs, and which errors are the user's input;
//! - [`numbers`]: how numbers are echoed in reports and messages.

pub mod detect;
pub mod evaluate;
pub mod input;
pub mod numbers;
pub mod profiles;
pub mod run;
pub mod simulate;
pub mod store;

pub use input::{ApiError, InputError, is_bad_input, message};
