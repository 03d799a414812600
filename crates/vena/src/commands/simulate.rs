//! `vena simulate`: one open-loop insertion.

use serde::Serialize;
use vena_api::simulate::{SimulationReport, simulate};

use crate::cli::SimulateArgs;
use crate::output::{num, output_dir, print_json, trace_csv, write_atomic};
use vena_report::force_svg;

/// `vena_api`'s report (the Python bindings return the same), with the files written.
#[derive(Serialize)]
struct Report<'a> {
    #[serde(flatten)]
    report: SimulationReport<'a>,
    trace_csv: String,
    force_svg: String,
}

/// Runs `vena simulate`.
pub fn run(args: &SimulateArgs) -> anyhow::Result<()> {
    let simulation = simulate(&super::pose(&args.pose), args.seed)?;
    output_dir(&args.out, crate::cli::SIMULATE_OUT)?;
    let (profile, setup) = (&simulation.profile, &simulation.setup);
    let (sc, insertion, summary) = (&setup.scenario, &simulation.insertion, &simulation.summary);

    let trace_path = args.out.join("trace.csv");
    let svg_path = args.out.join("force.svg");
    let pose = sc.pose;
    let title = format!(
        "{}: pitch {} deg, roll {} deg, {} mm/s, {} Hz",
        profile.name,
        num(pose.pitch.to_degrees()),
        num(pose.roll.to_degrees()),
        num(setup.speed * 1e3),
        num(setup.sensor.rate_hz)
    );
    let svg = force_svg(&title, &insertion.trace, summary)?;
    write_atomic(
        &trace_path,
        &trace_csv(sc, &insertion.trace, &simulation.impedance_ohm()),
    )?;
    write_atomic(&svg_path, svg.as_bytes())?;

    if args.json {
        return print_json(&Report {
            report: simulation.report(),
            trace_csv: trace_path.display().to_string(),
            force_svg: svg_path.display().to_string(),
        });
    }
    outln!("{title}, seed {}", args.seed)?;
    outln!("ruptures:")?;
    for r in &summary.ruptures {
        outln!(
            "  {:<12} t {:>7.3} s   depth {:>6.3} mm   force {:>6.3} N   deflection {:.3} mm",
            r.surface_name,
            num(r.t_s),
            num(r.depth_mm),
            num(r.force_n),
            num(r.deflection_mm)
        )?;
    }
    outln!(
        "peak {:.3} N at {:.3} s; drop {:.1}% on entry",
        num(summary.peak_force_n),
        num(summary.peak_time_s),
        num(summary.drop_pct)
    )?;
    match (summary.entry_time_s, summary.entry_depth_mm) {
        (Some(t), Some(d)) => outln!("lumen entry at {:.3} s, tip depth {:.3} mm", num(t), num(d))?,
        _ => outln!("no lumen entry")?,
    }
    if let Some(d) = summary.vessel_deformation_mm {
        outln!("vessel deformation {:.3} mm", num(d))?;
    }
    outln!(
        "outcome: {}",
        serde_json::to_value(summary.outcome)?
            .as_str()
            .unwrap_or("?")
    )?;
    outln!(
        "wrote {} ({} samples) and {}",
        crate::paths::display(&trace_path),
        summary.samples,
        crate::paths::display(&svg_path)
    )?;
    Ok(())
}
