//! The commands, each in its own module.

use anyhow::Context;
use vena_sim::{InsertionOverrides, Profile, Setup};

use crate::cli::{Cli, ColumnsArg, Command, PoseArgs};
use crate::range;

mod calibrate;
mod closed_loop;
mod cohort;
mod detect;
mod evaluate;
mod hw_report;
mod hw_run;
mod report;
mod rig_sim;
mod simulate;
mod sweep;
mod trials;

/// Runs a parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Run(args) if args.sensor.is_some() => hw_run::run(&args),
        Command::Run(args) => closed_loop::run(&args),
        Command::Cohort(args) => cohort::run(&args),
        Command::Trials(args) => trials::run(&args),
        Command::Report(args) => report::run(&args),
        Command::Simulate(args) => simulate::run(&args),
        Command::Sweep(args) => sweep::run(&args),
        Command::Calibrate(args) => calibrate::run(&args),
        Command::Evaluate(args) => evaluate::run(&args),
        Command::Detect(args) => detect::run(&args),
        Command::RigSim(args) => rig_sim::run(&args),
        Command::Profiles => {
            for (name, text) in vena_sim::profile::BUILTIN {
                let description = Profile::parse(text, name)
                    .map(|p| p.description)
                    .unwrap_or_default();
                outln!("{name:<14} {description}")?;
            }
            Ok(())
        }
    }
}

/// The overrides given by the pose flags, each checked against its range.
pub fn overrides(pose: &PoseArgs) -> anyhow::Result<InsertionOverrides> {
    use vena_sim::limits::{PITCH_DEG, ROLL_DEG, SPEED_MM_S, YAW_DEG};
    range::check("pitch", pose.pitch, &PITCH_DEG)?;
    range::check("yaw", pose.yaw, &YAW_DEG)?;
    range::check("roll", pose.roll, &ROLL_DEG)?;
    range::check("speed", pose.speed, &SPEED_MM_S)?;
    check_rate(pose.rate)?;
    Ok(InsertionOverrides {
        pitch_deg: pose.pitch,
        yaw_deg: pose.yaw,
        roll_deg: pose.roll,
        speed_mm_s: pose.speed,
        rate_hz: pose.rate,
    })
}

/// Loads a profile and resolves it with `overrides`.
pub fn load_setup(
    profile: &str,
    overrides: &InsertionOverrides,
) -> anyhow::Result<(Profile, Setup)> {
    let p = Profile::load(profile)?;
    let setup = p
        .setup(overrides)
        .with_context(|| format!("profile '{profile}' with the given flags"))?;
    Ok((p, setup))
}

/// The Table 2 columns for a profile, unless given.
pub fn columns_for(profile: &str, given: Option<ColumnsArg>) -> vena_sim::table2::Columns {
    use vena_sim::table2::Columns;
    match given {
        Some(ColumnsArg::Simulation) => Columns::Simulation,
        Some(ColumnsArg::InVitro) => Columns::InVitro,
        None if profile == "pork-phantom" => Columns::InVitro,
        None => Columns::Simulation,
    }
}

/// Checks a `--rate` flag: 1..7000 Hz (the Net F/T's fastest).
pub fn check_rate(rate: Option<f64>) -> anyhow::Result<()> {
    range::check("rate", rate, &vena_sim::limits::RATE_HZ)
}
