//! `vena calibrate PROFILE --cross-validate`: leave-one-condition-out over Table 2.

use vena_fit::holdout::{RowError, cross_validate, cross_validate_stages};
use vena_sim::Profile;
use vena_sim::table2::Columns;

use crate::cli::CalibrateArgs;
use crate::output::{num, print_json};

/// `+1.2%`, `-3.4 pts`: one error with its sign.
fn signed(v: f64, unit: &str) -> String {
    format!("{:+.1}{unit}", num(v))
}

/// The three errors of a row, `peak / drop / deformation`.
fn errors(e: &RowError) -> [String; 3] {
    [
        signed(e.peak_pct, "%"),
        signed(e.drop_pts, " pts"),
        e.deformation_pct
            .map_or("-".to_string(), |d| signed(d, "%")),
    ]
}

/// Runs the cross-validation and prints its table (markdown).
pub fn run(args: &CalibrateArgs, profile: &Profile, columns: Columns) -> anyhow::Result<()> {
    let bar = crate::progress::bar(
        Some(cross_validate_stages(columns, args.optimiser.optimiser())),
        "descents",
    );
    let result = cross_validate(profile, columns, args.optimiser.optimiser(), &|| bar.inc(1));
    bar.finish_and_clear();
    let result = result?;
    if args.json {
        return print_json(&result);
    }
    outln!(
        "leave-one-condition-out, {} ({} conditions): error of each condition held out, beside its error in the fit to every row",
        result.profile,
        result.conditions.len()
    )?;
    outln!()?;
    outln!(
        "| held out | peak held out | peak in fit | drop held out | drop in fit | deformation held out | deformation in fit | within held out |"
    )?;
    outln!("|---|---|---|---|---|---|---|---|")?;
    for c in &result.conditions {
        let [hp, hd, hv] = errors(&c.held_out);
        let [fp, fd, fv] = errors(&c.in_fit);
        outln!(
            "| {} | {hp} | {fp} | {hd} | {fd} | {hv} | {fv} | {} |",
            c.condition,
            if c.held_out.within { "yes" } else { "no" }
        )?;
    }
    outln!()?;
    outln!(
        "within the tolerances (peak 10%, drop {} points{}): {} of {} held out, {} of {} in the fit to every row",
        if columns == Columns::Simulation { 5 } else { 8 },
        if columns == Columns::Simulation {
            ", deformation 15%"
        } else {
            ""
        },
        result.held_out_within,
        result.conditions.len(),
        result.in_fit_within,
        result.conditions.len()
    )?;
    Ok(())
}
