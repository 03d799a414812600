//! The one rule for every number vena writes: CSV, JSON, the store and text (issue 26 item 16).
//!
//! [`significant`] writes a number to a given count of significant digits, trailing zeros
//! dropped, in exponent form outside 1e-4..1e6. Records (the store, JSON, CSV) keep
//! [`RECORD_DIGITS`] of them, and a magnitude below [`RESOLUTION`] as 0 ([`echo`],
//! [`record_text`], [`echo_json`]): `0.15000000000000002` is `0.15`, an overshoot of
//! `-1.15e-13` mm is `0`, and the store holds what a run prints. Text for a person keeps fewer
//! (`vena_report::text::num`: 6), through the same function.

use std::io::Write as _;

/// Significant digits a record keeps (the store, JSON, CSV).
pub const RECORD_DIGITS: usize = 12;

/// The smallest magnitude a record keeps; below it a number is 0. In every unit vena records
/// (mm, N, N mm, s, deg, Hz, ohm, %) it is far below any instrument's resolution: it is the
/// noise of a difference of two equal doubles (`-1.15e-13` mm), never a measurement.
pub const RESOLUTION: f64 = 1e-9;

/// `x` to `digits` significant digits (at least 1), trailing zeros dropped, no `-0`; exponent
/// form outside 1e-4..1e6 (`1e308`, not 309 digits); `NaN`, `inf` and `-inf` as Rust writes
/// them.
pub fn significant(x: f64, digits: usize) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    if x == 0.0 {
        return "0".into();
    }
    let precision = digits.max(1) - 1;
    // The exponent after rounding (999.96 to 4 digits is 1.000e3): the decimals follow it.
    let e = format!("{x:.precision$e}");
    let (mantissa, exp) = e.split_once('e').unwrap_or((&e, "0"));
    let exp: i32 = exp.parse().unwrap_or(0);
    let trim = |s: &str| -> String {
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s.to_string()
        }
    };
    if (-4..6).contains(&exp) {
        match usize::try_from(i32::try_from(precision).unwrap_or(i32::MAX) - exp) {
            Ok(decimals) => trim(&format!("{x:.decimals$}")),
            // Fewer digits than the whole part has (842 to 1 digit): the rounded value, 800.
            Err(_) => format!("{}", e.parse::<f64>().unwrap_or(x)),
        }
    } else {
        format!("{}e{exp}", trim(mantissa))
    }
}

/// `x` as a record keeps it: [`RESOLUTION`] snapped to 0, then [`RECORD_DIGITS`] significant
/// digits. Allocates nothing (the recorder calls it for every sample).
pub fn echo(x: f64) -> f64 {
    if !x.is_finite() || x.abs() < RESOLUTION {
        return if x.is_finite() { 0.0 } else { x };
    }
    let mut buf = [0u8; 40];
    let mut cursor = &mut buf[..];
    if write!(cursor, "{x:.prec$e}", prec = RECORD_DIGITS - 1).is_err() {
        return x;
    }
    let left = cursor.len();
    let written = buf.len() - left;
    std::str::from_utf8(&buf[..written])
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(x)
}

/// `x` as a record writes it in text (CSV): [`significant`] of [`echo`]. Reads back as
/// `echo(x)` exactly, so an exported trace imported again is the record.
pub fn record_text(x: f64) -> String {
    significant(echo(x), RECORD_DIGITS)
}

/// Every number of `value` as a record keeps it ([`echo`]); whole numbers stay as they are.
/// The JSON of every output goes through it just before it is written.
pub fn echo_json(value: &mut serde_json::Value) {
    use serde_json::Value;
    match value {
        Value::Number(n) if n.is_f64() => {
            if let Some(x) = n.as_f64().map(echo)
                && let Some(m) = serde_json::Number::from_f64(x)
            {
                *n = m;
            }
        }
        Value::Array(items) => items.iter_mut().for_each(echo_json),
        Value::Object(map) => map.values_mut().for_each(echo_json),
        _ => {}
    }
}

/// `value` as JSON, its numbers as a record keeps them ([`echo_json`]).
pub fn echoed(value: &impl serde::Serialize) -> Result<serde_json::Value, serde_json::Error> {
    let mut v = serde_json::to_value(value)?;
    echo_json(&mut v);
    Ok(v)
}

/// `value` as the store's JSON text, its numbers as a record keeps them.
pub(crate) fn record_json(value: &impl serde::Serialize) -> String {
    echoed(value).map(|v| v.to_string()).unwrap_or_default()
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests: a panic is a failure
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The significant digits of a number's text: its digits from the first non-zero one, up
    /// to the exponent.
    fn digits_of(text: &str) -> usize {
        let mantissa = text.split('e').next().unwrap_or(text);
        let d: String = mantissa.chars().filter(char::is_ascii_digit).collect();
        let d = d.trim_start_matches('0');
        // Trailing zeros of a whole number ("1000") are not significant here.
        if mantissa.contains('.') {
            d.len()
        } else {
            d.trim_end_matches('0').len().max(1)
        }
    }

    #[test]
    fn the_noise_of_the_issue_is_gone() {
        assert_eq!(record_text(0.15000000000000002), "0.15");
        assert_eq!(record_text(0.39999999999999997), "0.4");
        assert_eq!(echo(0.39999999999999997), 0.4);
        assert_eq!(record_text(-1.1535911115245767e-13), "0");
        assert_eq!(record_text(-0.000000000000000001734723475976807), "0");
        assert_eq!(record_text(1e308), "1e308");
        assert_eq!(significant(1e308, 6), "1e308");
        assert_eq!(record_text(-0.0), "0");
        assert_eq!(significant(999.96, 4), "1000");
        assert_eq!(significant(999_999.7, 6), "1e6");
        assert_eq!(record_text(0.00012), "0.00012");
        assert_eq!(record_text(0.000012), "1.2e-5");
        assert_eq!(record_text(f64::NAN), "NaN");
        let mut v =
            serde_json::json!({ "a": [0.6880000000000001, 3], "b": { "c": 64.70588235294117 } });
        echo_json(&mut v);
        assert_eq!(v.to_string(), r#"{"a":[0.688,3],"b":{"c":64.7058823529}}"#);
    }

    proptest! {
        #[test]
        fn a_number_reads_back_within_its_digits(
            mantissa in -10.0f64..10.0,
            exp in -12i32..20,
            digits in 1usize..=15,
        ) {
            let x = mantissa * 10f64.powi(exp);
            let text = significant(x, digits);
            let back: f64 = text.parse().unwrap();
            // Within half a unit of the last digit kept (and the double's own rounding).
            let tol = x.abs() * 0.5 * 10f64.powi(1 - i32::try_from(digits).unwrap()) * (1.0 + 1e-9)
                + f64::MIN_POSITIVE;
            prop_assert!((back - x).abs() <= tol, "{x} -> {text}");
            prop_assert!(digits_of(&text) <= digits, "{x} -> {text}: more than {digits} digits");
            // Exponent form only outside 1e-4..1e6, and never a long run of zeros.
            prop_assert_eq!(text.contains('e'), !(back == 0.0 || (1e-4..1e6).contains(&back.abs())), "{} -> {}", x, text);
            prop_assert!(text != "-0");
        }

        #[test]
        fn a_record_is_stable_and_has_no_exponent_noise(x in proptest::num::f64::NORMAL | proptest::num::f64::ZERO) {
            let once = echo(x);
            // Written again, a record is the same number: an export imported is the record.
            prop_assert_eq!(echo(once), once);
            let text = record_text(x);
            prop_assert_eq!(text.parse::<f64>().unwrap(), once);
            prop_assert!(digits_of(&text) <= RECORD_DIGITS, "{x} -> {text}");
            // No number of a record is below the resolution but 0.
            prop_assert!(once == 0.0 || once.abs() >= RESOLUTION, "{x} -> {once}");
        }
    }
}
