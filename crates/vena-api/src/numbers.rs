//! How a user's numbers come back: in error messages exactly as given, in reports as the user
//! meant them.

/// A user's number in an error message, exactly as given (its shortest form that reads back the
/// same), in exponent form outside 1e-4..1e6: `--pitch 1e308` echoes `1e308`, not 309 digits;
/// `90.0000001` stays `90.0000001`, since that is why it is refused.
pub fn exact(x: f64) -> String {
    let a = x.abs();
    if x == 0.0 || !x.is_finite() || (1e-4..1e6).contains(&a) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// An echoed configuration value for JSON (the records' rule, 12 significant digits).
pub use vena_store::echo;
