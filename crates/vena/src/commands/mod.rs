//! The commands, each in its own module.

use vena_sim::{InsertionOverrides, Profile, Setup};

use crate::cli::{Cli, ColumnsArg, Command, PoseArgs};

mod benchmark;
mod calibrate;
mod calibrate_camera;
mod closed_loop;
mod cohort;
mod cross_validate;
mod detect;
mod evaluate;
mod fit;
mod hw_report;
mod hw_run;
mod report;
mod rig_sim;
mod ros2;
mod serve;
mod simulate;
mod stages;
mod sweep;
mod target;
mod trials;

/// Runs a parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Run(args) if args.devices.sensor.is_some() => hw_run::run(&args),
        Command::Run(args) => closed_loop::run(&args),
        Command::Cohort(args) => cohort::run(&args),
        Command::Trials(args) => trials::run(&args),
        Command::Report(args) => report::run(&args),
        Command::Simulate(args) => simulate::run(&args),
        Command::Sweep(args) => sweep::run(&args),
        Command::Calibrate(args) => calibrate::run(&args),
        Command::CalibrateCamera(args) => calibrate_camera::run(&args),
        Command::Evaluate(args) => evaluate::run(&args),
        Command::Detect(args) => detect::run(&args),
        Command::RigSim(args) if args.ros2 => ros2::rig_sim(&args),
        Command::Fit(args) => fit::run(&args),
        Command::RigSim(args) => rig_sim::run(&args),
        Command::Serve(args) => serve::run(&args),
        Command::Ros2(args) => ros2::run(&args),
        Command::Stages(args) => stages::run(&args),
        Command::Target(args) => target::run(&args),
        Command::TargetTrain(args) => target::train(&args),
        Command::TargetEval(args) => target::eval(&args),
        Command::Profiles => {
            for p in vena_api::profiles::profiles() {
                outln!("{:<14} {}", p.name, p.description)?;
            }
            Ok(())
        }
    }
}

/// The profile and pose the flags give, checked by `vena_api` (as the Python bindings' are).
pub fn pose(pose: &PoseArgs) -> vena_api::simulate::Pose {
    vena_api::simulate::Pose {
        profile: pose.profile.clone(),
        pitch_deg: pose.pitch,
        yaw_deg: pose.yaw,
        roll_deg: pose.roll,
        speed_mm_s: pose.speed,
        rate_hz: pose.rate,
    }
}

/// Loads a profile and resolves it with `overrides`.
pub fn load_setup(
    profile: &str,
    overrides: &InsertionOverrides,
) -> anyhow::Result<(Profile, Setup)> {
    Ok(vena_api::simulate::load_setup(profile, overrides)?)
}

/// The Table 2 columns to compare `profile` with: `--columns` when given, else the profile's
/// own (by its name): the simulation columns for paper-ansys, the in vitro ones for
/// pork-phantom. Any other profile (rabbit-ear, a file of another name) has none of its own,
/// and is refused without `--columns` rather than compared with columns it does not model.
pub fn columns_for(
    profile: &Profile,
    given: Option<ColumnsArg>,
) -> anyhow::Result<vena_sim::table2::Columns> {
    use vena_sim::table2::Columns;
    match (given, profile.name.as_str()) {
        (Some(ColumnsArg::Simulation), _) | (None, "paper-ansys") => Ok(Columns::Simulation),
        (Some(ColumnsArg::InVitro), _) | (None, "pork-phantom") => Ok(Columns::InVitro),
        (None, name) => Err(crate::error::bad(format!(
            "profile '{}' has no Table 2 columns of its own: Table 2's simulation columns are \
             paper-ansys's, its in vitro columns pork-phantom's; give --columns simulation or \
             --columns in-vitro to compare it with one of them",
            name
        ))),
    }
}

/// Checks a `--rate` flag: 1..7000 Hz (the Net F/T's fastest).
pub fn check_rate(rate: Option<f64>) -> anyhow::Result<()> {
    Ok(vena_api::input::check_rate(rate)?)
}
