//! `vena report`: a self-contained HTML report with the paper-style figures (embedded as SVG),
//! each figure also written as SVG and PNG files. The figures and the page are `vena_report`'s
//! (the console shows the same figures); this writes them, whole or not at all.

use crate::cli::ReportArgs;
use crate::output::{check_output_dir, write_folder_atomic};

use super::trials::open_for_reading;

/// Runs `vena report`.
pub fn run(args: &ReportArgs) -> anyhow::Result<()> {
    let store = open_for_reading(&args.db)?;
    check_output_dir(&args.out, crate::cli::REPORT_OUT)?;
    let report = vena_report::build(&store, &args.db.display().to_string())?;
    write_folder_atomic(&args.out, crate::cli::REPORT_OUT, &report.files)?;
    let index = args.out.join("report.html");
    outln!(
        "wrote {} with {} figures (each also as SVG and PNG in {})",
        crate::paths::display(&index),
        report.figures,
        crate::paths::display(&args.out)
    )?;
    Ok(())
}
