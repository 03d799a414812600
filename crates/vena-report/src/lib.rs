//! vena's reports and figures, for every front-end (the CLI's `vena report`, `vena simulate`
//! and `vena run` figures, the console's trial details): the paper-style figures as SVG
//! ([`plot`], [`figures`]; a trial's impedance at the tip under its force, [`impedance`]), the report as one HTML page with each figure also as PNG ([`html`],
//! [`build`]), and text as a person reads it ([`text`]).

pub mod benchmark;
pub mod figures;
pub mod html;
pub mod impedance;
pub mod plot;
pub mod text;

pub use figures::{Figure, trial_figure};
pub use plot::{force_svg, run_svg};

/// Why a figure or the report could not be made.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A built-in profile could not be loaded.
    #[error(transparent)]
    Profile(#[from] vena_sim::ProfileError),
    /// A profile's model does not hold.
    #[error(transparent)]
    Model(#[from] vena_model::ModelError),
    /// Table 2 could not be run.
    #[error(transparent)]
    Table2(#[from] vena_sim::table2::Table2Error),
    /// The store could not be read.
    #[error(transparent)]
    Store(#[from] vena_store::StoreError),
    /// The detector of the imported traces could not be built.
    #[error(transparent)]
    Detector(#[from] vena_detect::ConfigError),
    /// Drawing a figure failed (plotters).
    #[error("cannot draw: {0}")]
    Draw(String),
    /// Rendering a figure to PNG failed (resvg).
    #[error("cannot render: {0}")]
    Render(String),
    /// One figure failed: which, and why.
    #[error("{what}")]
    Figure {
        /// The figure or trial.
        what: String,
        /// What went wrong.
        #[source]
        source: Box<ReportError>,
    },
}

impl ReportError {
    /// This error, said of `what` (a figure, a trial).
    #[must_use]
    pub fn context(self, what: String) -> Self {
        Self::Figure {
            what,
            source: Box::new(self),
        }
    }

    /// Whether the user's input is at fault (a store that cannot be read as a store).
    pub fn is_bad_input(&self) -> bool {
        match self {
            Self::Profile(e) => e.is_bad_input(),
            Self::Table2(e) => e.is_bad_input(),
            Self::Store(e) => e.is_bad_input(),
            Self::Model(_) | Self::Detector(_) => true,
            Self::Draw(_) | Self::Render(_) => false,
            Self::Figure { source, .. } => source.is_bad_input(),
        }
    }
}

impl<E: std::error::Error + Send + Sync> From<plotters::drawing::DrawingAreaErrorKind<E>>
    for ReportError
{
    fn from(e: plotters::drawing::DrawingAreaErrorKind<E>) -> Self {
        Self::Draw(e.to_string())
    }
}

/// The report of the trials in `store` (`db`: where they come from, as shown on the page): its
/// files, each figure as `STEM.svg` and `STEM.png`, then `report.html` (the figures embedded),
/// all made in memory first, so a failure leaves nothing half-written.
///
/// # Errors
/// [`ReportError`]: a figure cannot be made, drawn or rendered, or the store cannot be read.
pub fn build(store: &vena_store::Store, db: &str) -> Result<Report, ReportError> {
    let ansys = vena_sim::Profile::load("paper-ansys")?;
    let mut figures = vec![figures::fig10a(&ansys)?];
    for (stem, factor, values) in [
        ("fig11_pitch", "pitch", [10.0, 20.0, 30.0].as_slice()),
        ("fig12_speed", "speed", [5.0, 10.0, 15.0, 20.0].as_slice()),
        (
            "fig13_roll",
            "roll",
            [0.0, 45.0, 90.0, 135.0, 180.0].as_slice(),
        ),
    ] {
        figures.push(figures::conditions(&ansys, stem, factor, values)?);
    }
    if let Some(f) = figures::recorded_trial(store)? {
        figures.push(f);
    }
    figures.extend(figures::imported_traces(store)?);
    let outcomes = figures::cohort_outcomes(store)?;
    if !outcomes.is_empty() {
        figures.push(figures::outcome_bars(&outcomes)?);
    }
    let table2 = html::table2_html(&ansys)?;
    let fontdb = html::fonts();
    let mut files = Vec::with_capacity(2 * figures.len() + 1);
    for f in &figures {
        let png = html::to_png(&f.svg, &fontdb).map_err(|e| {
            e.context(match f.trial {
                Some(id) => format!("cannot draw trial {id} ({})", f.stem),
                None => format!("cannot draw figure {}", f.stem),
            })
        })?;
        files.push((format!("{}.svg", f.stem), f.svg.clone().into_bytes()));
        files.push((format!("{}.png", f.stem), png));
    }
    let page = html::page(&figures, &table2, &outcomes, db);
    files.push(("report.html".to_string(), page.into_bytes()));
    Ok(Report {
        figures: figures.len(),
        files,
    })
}

/// A report made in memory.
#[derive(Debug)]
pub struct Report {
    /// How many figures it has.
    pub figures: usize,
    /// Its files: (name, content), `report.html` last.
    pub files: Vec<(String, Vec<u8>)>,
}
