//! The ranges of the numeric flags, checked once at the edge before anything runs (each
//! quantity's range is `vena_sim::limits`'s, the one a profile is checked against), and the
//! parsing of sweep ranges: `A:B:STEP`, `A,B,C` or a single value.

use vena_sim::limits::Limit;

use crate::error::{BadInput, bad};
use crate::output::{echo, exact};

/// Checks a flag's value, if given, against its range; the error names the flag
/// (`vena_api::input::check`, the one the Python bindings use).
pub fn check(flag: &str, value: Option<f64>, limit: &Limit) -> Result<(), anyhow::Error> {
    Ok(vena_api::input::check(flag, value, limit)?)
}

/// Largest number of values one range may expand to.
pub const MAX_VALUES: usize = 100_000;

/// Expands a range flag `flag` with text `text` into its values.
pub fn parse(flag: &str, text: &str) -> Result<Vec<f64>, anyhow::Error> {
    let num = |s: &str| -> Result<f64, anyhow::Error> {
        let v: f64 = s.trim().parse().map_err(|_| {
            bad(format!(
                "--{flag}: '{}' is not a number (expected A:B:STEP, A,B,C or one value)",
                s.trim()
            ))
        })?;
        if v.is_finite() {
            Ok(v)
        } else {
            Err(bad(format!("--{flag}: '{}' is not finite", s.trim())))
        }
    };
    let parts: Vec<&str> = text.split(':').collect();
    match parts.as_slice() {
        [a, b, step] => {
            let (a, b, step) = (num(a)?, num(b)?, num(step)?);
            if !(step > 0.0) {
                return Err(bad(format!(
                    "--{flag}: step must be > 0, got {}",
                    exact(step)
                )));
            }
            if b < a {
                return Err(bad(format!(
                    "--{flag}: end {} is below start {}",
                    exact(b),
                    exact(a)
                )));
            }
            let n = ((b - a) / step + 1e-9).floor() as usize + 1;
            if n > MAX_VALUES {
                return Err(
                    BadInput(format!("--{flag}: {n} values is more than {MAX_VALUES}")).into(),
                );
            }
            // The values the user means: 0:0.3:0.1 ends at 0.3, not 0.30000000000000004.
            Ok((0..n).map(|i| echo(a + step * i as f64)).collect())
        }
        [single] => single.split(',').map(num).collect(),
        _ => Err(bad(format!(
            "--{flag}: '{text}' is not A:B:STEP, A,B,C or one value"
        ))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges() {
        assert_eq!(parse("pitch", "10:30:10").unwrap(), vec![10.0, 20.0, 30.0]);
        assert_eq!(parse("pitch", "10:30:0.5").unwrap().len(), 41);
        assert_eq!(parse("speed", "5,10").unwrap(), vec![5.0, 10.0]);
        assert_eq!(parse("roll", "45").unwrap(), vec![45.0]);
        assert!(parse("pitch", "10:5:1").is_err());
        assert!(parse("pitch", "1:2:0").is_err());
        assert!(parse("pitch", "a").is_err());
        assert!(parse("pitch", "1:2").is_err());
        assert!(parse("pitch", "0:1e9:1").is_err());
    }
}
