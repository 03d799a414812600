//! The README's optimiser table ("Calibration", "The optimiser") is the fits' output: each
//! row's objective and evaluations are what the fit gives (issue 21 item 7: no pasted number).
//! The wall and CPU times are the host's and are not checked here.

use vena_fit::calibrate::Fit;

/// The README's optimiser-table row of `profile` fitted by `optimiser` (`nelder-mead`,
/// `cma-es`): its objective and evaluations, as printed.
fn readme_row(profile: &str, optimiser: &str) -> (String, String) {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../README.md");
    let text = std::fs::read_to_string(path).unwrap();
    let row: Vec<String> = text
        .lines()
        .find(|l| l.starts_with(&format!("| {profile} | {optimiser} (")))
        .unwrap_or_else(|| panic!("README.md's optimiser table has no row {profile} {optimiser}"))
        .split('|')
        .map(|c| c.trim().trim_matches('*').to_string())
        .collect();
    (row[3].clone(), row[4].clone())
}

/// `n` with its thousands separated by commas, as the README prints counts.
fn grouped(n: usize) -> String {
    let digits = n.to_string();
    let mut out = String::new();
    for (i, c) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i).is_multiple_of(3) {
            out.push(',');
        }
        out.push(c);
    }
    out
}

/// Asserts the README's row of `profile` and `optimiser` is `fit`'s.
pub fn assert_readme_row(profile: &str, optimiser: &str, fit: &Fit) {
    let (objective, evaluations) = readme_row(profile, optimiser);
    assert_eq!(
        (objective.as_str(), evaluations.as_str()),
        (
            format!("{:.4}", fit.cost).as_str(),
            grouped(fit.evaluations).as_str()
        ),
        "README.md's optimiser table, {profile} by {optimiser}: paste the fit's objective and \
         evaluations (`vena calibrate {profile} --optimiser {optimiser} --json`)"
    );
}

#[test]
fn counts_are_grouped_by_thousands() {
    assert_eq!(grouped(7), "7");
    assert_eq!(grouped(10_255), "10,255");
    assert_eq!(grouped(114_840), "114,840");
    assert_eq!(grouped(1_000_000), "1,000,000");
}
