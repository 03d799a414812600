//! The paper's Table 2 (peak force, drop and vessel deformation under roll, pitch and speed) and
//! vena's reproduction of it. The paper's numbers are copied into the project in
//! `reference/paper-results.json` (from the paper's Table 2).

use serde::{Deserialize, Serialize};

use crate::profile::{InsertionOverrides, Profile};
use crate::summary::{EntryMetrics, entry_metrics, sampled_entry_metrics};

/// The paper's published results, as copied into the project.
pub const PAPER_RESULTS_JSON: &str = include_str!("../../../reference/paper-results.json");

/// Which of Table 2's factors a row varies.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Factor {
    /// Bevel roll ("deflection angle of needle"), deg, at pitch 30 deg and 10 mm/s.
    Roll,
    /// Pitch, deg, at roll 0 and 10 mm/s.
    Pitch,
    /// Speed, mm/s, at roll 0 and pitch 30 deg.
    Speed,
}

impl Factor {
    /// Name as in the JSON and CLI.
    pub fn as_str(&self) -> &'static str {
        match self {
            Factor::Roll => "roll",
            Factor::Pitch => "pitch",
            Factor::Speed => "speed",
        }
    }
}

/// One row of Table 2 as published.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PaperRow {
    /// Varied factor.
    pub factor: Factor,
    /// Its value (deg or mm/s).
    pub value: f64,
    /// Peak force, N.
    pub peak_force_n: f64,
    /// Drop on entry, %.
    pub drop_pct: f64,
    /// Vessel deformation, mm (simulation only).
    #[serde(default)]
    pub vessel_deformation_mm: Option<f64>,
}

/// Which columns of Table 2.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Columns {
    /// The Ansys simulation (12 rows).
    Simulation,
    /// The pork-phantom experiments (7 rows, no roll, no deformation).
    InVitro,
}

#[derive(Deserialize)]
struct Rows {
    rows: Vec<PaperRow>,
}

#[derive(Deserialize)]
struct PaperResults {
    table2_simulation: Rows,
    table2_in_vitro: Rows,
}

/// The reference data compiled into vena-sim does not hold Table 2: a build defect.
#[derive(Debug, thiserror::Error)]
pub enum PaperDataError {
    /// The JSON does not parse into the expected shape.
    #[error("reference/paper-results.json does not parse")]
    Parse(#[source] serde_json::Error),
    /// A table has no rows (every fit against it would "succeed").
    #[error("reference/paper-results.json: {0} has no rows")]
    Empty(&'static str),
}

impl PaperDataError {
    /// Whether the user's input is at fault: never, the data is part of the build.
    pub fn is_bad_input(&self) -> bool {
        false
    }
}

/// The rows of `columns` in `text` (the JSON of `reference/paper-results.json`).
pub fn parse_paper_rows(text: &str, columns: Columns) -> Result<Vec<PaperRow>, PaperDataError> {
    let results: PaperResults = serde_json::from_str(text).map_err(PaperDataError::Parse)?;
    let (name, rows) = match columns {
        Columns::Simulation => ("table2_simulation", results.table2_simulation.rows),
        Columns::InVitro => ("table2_in_vitro", results.table2_in_vitro.rows),
    };
    if rows.is_empty() {
        return Err(PaperDataError::Empty(name));
    }
    Ok(rows)
}

/// The published rows of Table 2.
///
/// # Panics
///
/// When the embedded [`PAPER_RESULTS_JSON`] does not hold them: a build defect, which the
/// crate's tests catch (never an empty table, which would make every fit succeed).
pub fn paper_rows(columns: Columns) -> Vec<PaperRow> {
    match parse_paper_rows(PAPER_RESULTS_JSON, columns) {
        Ok(rows) => rows,
        Err(e) => panic!(
            "build defect: the embedded Table 2 is unusable: {e}{}",
            std::error::Error::source(&e).map_or(String::new(), |s| format!(": {s}"))
        ),
    }
}

/// The insertion of a row: the row's factor set, the others at Table 2's reference values
/// (roll 0, pitch 30 deg, 10 mm/s).
pub fn row_overrides(factor: Factor, value: f64) -> InsertionOverrides {
    let mut o = InsertionOverrides {
        pitch_deg: Some(30.0),
        roll_deg: Some(0.0),
        speed_mm_s: Some(10.0),
        ..InsertionOverrides::default()
    };
    match factor {
        Factor::Roll => o.roll_deg = Some(value),
        Factor::Pitch => o.pitch_deg = Some(value),
        Factor::Speed => o.speed_mm_s = Some(value),
    }
    o
}

/// vena's value for one row.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct VenaRow {
    /// Varied factor.
    pub factor: Factor,
    /// Its value.
    pub value: f64,
    /// Peak force, N.
    pub peak_force_n: f64,
    /// Drop on entry, %.
    pub drop_pct: f64,
    /// Vessel deformation, mm.
    pub vessel_deformation_mm: f64,
}

/// Error of reproducing a row.
#[derive(Debug, thiserror::Error)]
pub enum Table2Error {
    /// The profile cannot take the row's insertion.
    #[error("row {factor} = {value}: the profile cannot take this insertion")]
    Setup {
        /// Row factor.
        factor: &'static str,
        /// Row value.
        value: f64,
        /// Why.
        source: vena_model::ModelError,
    },
    /// The needle did not enter the vessel in that row.
    #[error("row {factor} = {value}: the needle does not enter the vessel")]
    NoEntry {
        /// Row factor.
        factor: &'static str,
        /// Row value.
        value: f64,
    },
}

impl Table2Error {
    /// Whether the user's input is at fault: always, the profile cannot reproduce the row.
    pub fn is_bad_input(&self) -> bool {
        match self {
            Self::Setup { .. } | Self::NoEntry { .. } => true,
        }
    }
}

/// Reproduces one row of `columns` on `profile`, measured as the paper measured it: the Ansys
/// simulation's exact events, or, in vitro, the force sampled at the profile's sensor rate
/// (20 Hz, section 3.1; [`sampled_entry_metrics`]).
pub fn run_row_as(
    profile: &Profile,
    columns: Columns,
    factor: Factor,
    value: f64,
) -> Result<VenaRow, Table2Error> {
    let setup = profile
        .setup(&row_overrides(factor, value))
        .map_err(|source| Table2Error::Setup {
            factor: factor.as_str(),
            value,
            source,
        })?;
    let metrics = match columns {
        Columns::Simulation => entry_metrics(&setup.scenario, setup.speed),
        Columns::InVitro => {
            sampled_entry_metrics(&setup.scenario, setup.speed, setup.sensor.rate_hz)
        }
    };
    let m: EntryMetrics = metrics.ok_or(Table2Error::NoEntry {
        factor: factor.as_str(),
        value,
    })?;
    Ok(VenaRow {
        factor,
        value,
        peak_force_n: m.peak_force_n,
        drop_pct: m.drop_pct,
        vessel_deformation_mm: m.vessel_deformation_mm,
    })
}

/// Reproduces every row of `columns` on `profile`.
pub fn run_table(
    profile: &Profile,
    columns: Columns,
) -> Result<Vec<(PaperRow, VenaRow)>, Table2Error> {
    paper_rows(columns)
        .into_iter()
        .map(|p| run_row_as(profile, columns, p.factor, p.value).map(|v| (p, v)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every file compiled into the crate parses: the reference data and the profiles.
    #[test]
    fn every_embedded_file_parses() {
        assert_eq!(
            parse_paper_rows(PAPER_RESULTS_JSON, Columns::Simulation)
                .map(|r| r.len())
                .ok(),
            Some(12)
        );
        assert_eq!(
            parse_paper_rows(PAPER_RESULTS_JSON, Columns::InVitro)
                .map(|r| r.len())
                .ok(),
            Some(7)
        );
        for (name, text) in crate::profile::BUILTIN {
            if let Err(e) = Profile::parse(text, name) {
                panic!("{name}: {e}: {:?}", std::error::Error::source(&e));
            }
        }
    }

    #[test]
    fn a_broken_or_empty_reference_is_an_error_not_an_empty_table() {
        let broken = parse_paper_rows("{\"table2_simulation\": ", Columns::Simulation);
        assert!(
            matches!(broken, Err(PaperDataError::Parse(_))),
            "{broken:?}"
        );
        let empty = r#"{"table2_simulation": {"rows": []}, "table2_in_vitro": {"rows": []}}"#;
        let e = parse_paper_rows(empty, Columns::InVitro);
        assert!(
            matches!(e, Err(PaperDataError::Empty("table2_in_vitro"))),
            "{e:?}"
        );
    }
}
