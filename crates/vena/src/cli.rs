//! Command-line interface definitions (clap).

use std::path::PathBuf;

use clap::builder::{PossibleValuesParser, TypedValueParser};
use clap::{Args, Parser, Subcommand, ValueEnum};
use vena_store::{Named, TrialKind, TrialOutcome};

/// The default output folder of `vena run` (created whole; a given `--out` one level only).
pub const RUN_OUT: &str = "out/run";
/// The default output folder of `vena simulate`.
pub const SIMULATE_OUT: &str = "out/simulate";
/// The default output folder of `vena report`.
pub const REPORT_OUT: &str = "out/report";

/// vena: force-guided robotic venipuncture (He et al.): biomechanical model, layered-tissue
/// simulator, puncture detection and the insertion controller.
#[derive(Debug, Parser)]
#[command(name = "vena", version, about, long_about = None)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The commands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// One autonomous venipuncture on the simulated rig, or on the devices (--sensor, --feed):
    /// the controller stops on the entry.
    Run(RunArgs),
    /// Closed-loop trials over a cohort of simulated subjects.
    Cohort(CohortArgs),
    /// The recorded trials: list, show, export, import, delete.
    Trials(TrialsArgs),
    /// An HTML report with the paper-style figures (also as SVG and PNG files).
    Report(ReportArgs),
    /// Simulate one open-loop insertion: trace.csv, force.svg and a summary.
    Simulate(SimulateArgs),
    /// Reproduce Table 2 (--table2) or sweep a grid of pitch, speed and roll.
    Sweep(SweepArgs),
    /// Fit a profile's free parameters to Table 2 or the in vivo campaign (reproducible).
    Calibrate(CalibrateArgs),
    /// Fit the camera's image-to-stage transform (affine, least squares) to marks of known
    /// pixel and stage coordinates, and write it into a new rig file.
    CalibrateCamera(CalibrateCameraArgs),
    /// List the built-in profiles.
    Profiles,
    /// Evaluate entry detectors on a simulated cohort against the ground truth.
    Evaluate(EvaluateArgs),
    /// Run an entry detector on a recorded force trace (CSV).
    Detect(DetectArgs),
    /// Identify a profile's free parameters from recorded force traces (CSV files or trials of
    /// the store): estimates with their uncertainty, residuals, and what the data cannot tell
    /// apart.
    Fit(FitArgs),
    /// Serve the simulated rig on the real protocols: a Net F/T (RDT over UDP, calibration over
    /// HTTP) and a LAS actuator on a pty, until SIGINT or SIGTERM.
    ///
    /// Each new stream (a start-streaming request after a stop, or from a new client: each
    /// `vena run`) begins a fresh subject, the profile's nominal one untouched, with the needle
    /// withdrawn; the fault flags count from that start. One `vena run` at a time drives the
    /// actuator: a second one is told the serial device is in use.
    RigSim(RigSimArgs),
    /// The operator's console in a browser: live force, start and stop, the trials of the
    /// store; a JSON API for scripts. Runs until SIGINT or SIGTERM (a running trial gets an
    /// operator stop and is recorded first).
    Serve(ServeArgs),
    /// vena as a ROS 2 node on DDS (no ROS installation): the detector, controller and
    /// supervisor between a robot's force-sensor topic and its feed joint, the same runner as
    /// `vena run` on the devices. Loopback only unless --dds-interface.
    ///
    /// Without --once it waits for `std_msgs/msg/Empty` on PREFIX/start and runs one trial per
    /// request, until SIGINT or SIGTERM; PREFIX/stop is the operator's stop. It publishes
    /// PREFIX/state and PREFIX/events (JSON in `std_msgs/msg/String`).
    Ros2(Ros2Args),
    /// Move the positioning stages to a pose and report where they settled, within each
    /// axis's accuracy: a ROS 2 joint_trajectory_controller (by default; the --stage-* topics)
    /// or a Grbl / grblHAL controller (--grbl). To check a stage controller's wiring, to jog
    /// the needle's tip to a mark, or to park the stages.
    Stages(StagesArgs),
    /// The puncture site from a near-infrared vein image: the vein mask, the candidate sites
    /// (best first) and an overlay to check.
    Target(TargetArgs),
    /// Train the classic vein model (`--model classic`) on a folder of images and masks
    /// (VEINCV-RL layout), reproducibly. The U-Net is trained by
    /// `crates/vena-vision/train/train_unet.py`.
    TargetTrain(TargetTrainArgs),
    /// Cross-validate the vein segmentation and sites on a folder of images and masks by 5
    /// fixed folds, for the U-Net and the classic model: Dice, IoU, clDice, site on a vein.
    TargetEval(TargetEvalArgs),
}

/// `vena target`.
#[derive(Debug, Args)]
pub struct TargetArgs {
    /// The near-infrared image (PNG, 64..2048 px a side).
    pub image: PathBuf,
    /// Scale of the image, mm per px, 0.05..2 [default: 0.4, the middle of the VEINCV-RL
    /// images' 0.3..0.5; give your camera's].
    #[arg(long, value_name = "X", allow_negative_numbers = true)]
    pub mm_per_px: Option<f64>,
    /// Write the vein mask here (PNG, 0 or 255, the image's size).
    #[arg(long, value_name = "MASK.png")]
    pub mask_out: Option<PathBuf>,
    /// Write the overlay here (PNG): the image, the vein's outline, the sites and the needle's
    /// line.
    #[arg(long, value_name = "OVERLAY.png")]
    pub overlay_out: Option<PathBuf>,
    /// The segmentation: `classic` (the built-in hand-featured network), `unet` (the
    /// built-in U-Net: it cross-validates worse so far, see the README), a U-Net `FILE.onnx`
    /// (from `train_unet.py`) or a classic `FILE.json` (from `vena target-train`) [default:
    /// classic].
    #[arg(long, value_name = "MODEL")]
    pub model: Option<String>,
    /// Print the sites as one JSON document.
    #[arg(long)]
    pub json: bool,
}

/// `vena target-train`.
#[derive(Debug, Args)]
pub struct TargetTrainArgs {
    /// The dataset: `DIR/images/Image_NAME.png` with `DIR/masks/mask_NAME.png`.
    pub dir: PathBuf,
    /// Write the model here (JSON).
    #[arg(long, value_name = "MODEL.json")]
    pub out: PathBuf,
}

/// `vena target-eval`.
#[derive(Debug, Args)]
pub struct TargetEvalArgs {
    /// The dataset: `DIR/images/Image_NAME.png` with `DIR/masks/mask_NAME.png`.
    pub dir: PathBuf,
    /// Print the scores as one JSON document (with each image's).
    #[arg(long)]
    pub json: bool,
    /// Score the reference instead: Frangi's vesselness on the same Hessian, the top 3% of
    /// the arm (nothing trained).
    #[arg(long)]
    pub baseline: bool,
    /// Only this model [default: both].
    #[arg(long, value_enum)]
    pub model: Option<EvalModel>,
}

/// A model of `vena target-eval`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum EvalModel {
    /// The U-Net's built-in fold models.
    Unet,
    /// The classic network, trained per fold.
    Classic,
}

/// Insertion overrides shared by the simulation commands.
#[derive(Debug, Args, Clone)]
pub struct PoseArgs {
    /// Profile: a built-in name (see `vena profiles`) or a TOML file.
    #[arg(long, default_value = vena_sim::profile::DEFAULT_PROFILE)]
    pub profile: String,
    /// Pitch: insertion angle to the skin, deg, 1..89 [default: the profile's].
    #[arg(long, value_name = "DEG", allow_negative_numbers = true)]
    pub pitch: Option<f64>,
    /// Yaw: angle between the needle and the vein axis, deg, -89..89 [default: the profile's].
    #[arg(long, value_name = "DEG", allow_negative_numbers = true)]
    pub yaw: Option<f64>,
    /// Roll of the bevel about the needle, deg, -360..360, 0 = bevel up [default: the
    /// profile's].
    #[arg(long, value_name = "DEG", allow_negative_numbers = true)]
    pub roll: Option<f64>,
    /// Feed speed, mm/s, 0.1..30 (the feed axis's top speed) [default: the profile's].
    #[arg(long, value_name = "MM_S", allow_negative_numbers = true)]
    pub speed: Option<f64>,
    /// Sensor sample rate, Hz, 1..7000 [default: the profile's].
    #[arg(long, value_name = "HZ", allow_negative_numbers = true)]
    pub rate: Option<f64>,
}

/// `vena simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// Profile and insertion.
    #[command(flatten)]
    pub pose: PoseArgs,
    /// Seed of the sensor noise.
    #[arg(long, default_value_t = 1, allow_negative_numbers = true)]
    pub seed: u64,
    /// Output directory for trace.csv and force.svg (created if missing; its parent must exist).
    #[arg(long, value_name = "DIR", default_value = SIMULATE_OUT)]
    pub out: PathBuf,
    /// Print the summary as one JSON document.
    #[arg(long)]
    pub json: bool,
}

/// Output format of a sweep.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Format {
    /// A table for people.
    Table,
    /// CSV with a header.
    Csv,
    /// One JSON document.
    Json,
    /// A Markdown table (`--table2`: the README's "Table 2, paper vs vena", checked by a test).
    Markdown,
}

/// Which columns of Table 2.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ColumnsArg {
    /// The Ansys simulation columns (12 rows).
    Simulation,
    /// The pork-phantom columns (7 rows), compared on the force sampled at 20 Hz as the paper
    /// measured them.
    InVitro,
}

/// The minimiser of `vena calibrate`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum OptimiserArg {
    /// Nelder-Mead simplexes, restarted with smaller steps (in vitro: from 12 starts).
    NelderMead,
    /// CMA-ES, restarted with a doubled population.
    CmaEs,
}

impl OptimiserArg {
    /// The library's optimiser.
    pub fn optimiser(self) -> vena_fit::calibrate::Optimiser {
        match self {
            Self::NelderMead => vena_fit::calibrate::Optimiser::NelderMead,
            Self::CmaEs => vena_fit::calibrate::Optimiser::Cmaes,
        }
    }
}

/// `vena sweep`.
#[derive(Debug, Args)]
pub struct SweepArgs {
    /// Reproduce the 12 rows of Table 2's simulation columns (paper-ansys) or the 7 of its in
    /// vitro columns (pork-phantom).
    #[arg(long)]
    pub table2: bool,
    /// Table 2 columns to compare with [default: the profile's own: simulation for paper-ansys,
    /// in-vitro for pork-phantom; any other profile (rabbit-ear, a file of another name) has
    /// none and is refused without --columns].
    #[arg(long, requires = "table2")]
    pub columns: Option<ColumnsArg>,
    /// Profile: a built-in name or a TOML file [default: paper-ansys].
    #[arg(long, default_value = "paper-ansys")]
    pub profile: String,
    /// Pitch values, deg, each 1..89: `A:B:STEP`, `A,B,C` or one value.
    #[arg(
        long,
        value_name = "RANGE",
        conflicts_with = "table2",
        allow_hyphen_values = true
    )]
    pub pitch: Option<String>,
    /// Speed values, mm/s, each 0.1..30: `A:B:STEP`, `A,B,C` or one value.
    #[arg(
        long,
        value_name = "RANGE",
        conflicts_with = "table2",
        allow_hyphen_values = true
    )]
    pub speed: Option<String>,
    /// Roll values, deg, each -360..360: `A:B:STEP`, `A,B,C` or one value.
    #[arg(
        long,
        value_name = "RANGE",
        conflicts_with = "table2",
        allow_hyphen_values = true
    )]
    pub roll: Option<String>,
    /// Output format: table, csv, json or markdown [default: table when stdout is a terminal, csv when it is a pipe or a file
    /// (--out); --json wins].
    #[arg(long, value_enum)]
    pub format: Option<Format>,
    /// Shorthand for --format json.
    #[arg(long)]
    pub json: bool,
    /// Write to this file instead of stdout (written whole or not at all; its folder must exist).
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
}

/// `vena calibrate-camera`.
#[derive(Debug, Args)]
pub struct CalibrateCameraArgs {
    /// The marks, CSV: the header `u_px,v_px,x_mm,y_mm`, then one mark a line (its pixel in
    /// the image and the stage x, y with the needle tip on it); 3 or more marks, not on one
    /// line (4 or more to check the fit).
    pub marks: PathBuf,
    /// The rig file to start from (kept whole, comments too) [default: the paper's robot].
    #[arg(long, value_name = "FILE")]
    pub rig: Option<PathBuf>,
    /// The new rig file, with the transform in its `[camera]` table (written whole or not at
    /// all; never the `--rig` file itself).
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// Print the fit as one JSON document.
    #[arg(long)]
    pub json: bool,
}

/// `vena calibrate`.
#[derive(Debug, Args)]
pub struct CalibrateArgs {
    /// The profile to fit (paper-ansys fits Table 2's simulation columns, pork-phantom the in
    /// vitro ones, rabbit-ear the in vivo campaign of section 4.2).
    pub profile: String,
    /// Fit to the in vivo campaign (closed-loop cohorts) [default: for rabbit-ear].
    #[arg(long, conflicts_with = "columns")]
    pub in_vivo: bool,
    /// Table 2 columns to fit [default: the profile's own: simulation for paper-ansys, in-vitro
    /// for pork-phantom; any other profile but rabbit-ear (in vivo) is refused without it].
    #[arg(long)]
    pub columns: Option<ColumnsArg>,
    /// Write the fitted values into this profile TOML file in place (comments kept).
    #[arg(long, value_name = "FILE")]
    pub write: Option<PathBuf>,
    /// Fit without these rows of Table 2 and predict them: `FACTOR=VALUE[,FACTOR=VALUE...]`
    /// (factors roll, pitch, speed). roll=0, pitch=30 and speed=10 are one insertion: leaving
    /// out one of them leaves out all three.
    #[arg(long, value_name = "LIST", conflicts_with = "in_vivo")]
    pub leave_out: Option<String>,
    /// Leave-one-condition-out: one fit per condition of Table 2 without it, each held-out row's
    /// error beside its error in the fit to every row, and how many are within the tolerances.
    #[arg(long, conflicts_with_all = ["in_vivo", "write", "leave_out"])]
    pub cross_validate: bool,
    /// The minimiser of the Table 2 fits (both deterministic).
    #[arg(long, value_enum, default_value_t = OptimiserArg::NelderMead, conflicts_with = "in_vivo")]
    pub optimiser: OptimiserArg,
    /// Print the result as one JSON document.
    #[arg(long)]
    pub json: bool,
}

/// `vena evaluate`.
#[derive(Debug, Args)]
pub struct EvaluateArgs {
    /// Profile: a built-in name or a TOML file; its variability gives the cohort.
    #[arg(long, default_value = "rabbit-ear")]
    pub profile: String,
    /// Number of subjects, 1..=1000000.
    #[arg(long, default_value_t = 1000, allow_negative_numbers = true)]
    pub trials: u64,
    /// Seed of the cohort (subjects and sensor noise).
    #[arg(long, default_value_t = 1, allow_negative_numbers = true)]
    pub seed: u64,
    /// Detector to evaluate: paper, sudden-drop, default or predictive (the default rule gated
    /// by the model-based predictor's window, reported last); repeat for a side-by-side
    /// comparison.
    #[arg(long = "detector", value_name = "D", default_value = "default")]
    pub detectors: Vec<String>,
    /// Sensor sample rate, Hz, 1..7000 [default: the profile's].
    #[arg(long, value_name = "HZ", allow_negative_numbers = true)]
    pub rate: Option<f64>,
    /// Pitch: insertion angle to the skin, deg, 1..89 [default: the profile's].
    #[arg(long, value_name = "DEG", allow_negative_numbers = true)]
    pub pitch: Option<f64>,
    /// Feed speed, mm/s, 0.1..30 (the feed axis's top speed) [default: the profile's].
    #[arg(long, value_name = "MM_S", allow_negative_numbers = true)]
    pub speed: Option<f64>,
    /// Systematic error of every planned vein depth, mm, -10..10 (positive: planned deeper
    /// than it is).
    #[arg(
        long,
        value_name = "MM",
        allow_negative_numbers = true,
        default_value_t = 0.0
    )]
    pub depth_bias_mm: f64,
    /// Benchmark every detector on the labelled traces of DIR (trace CSVs, JSON sidecars,
    /// labels.csv with trace,entry_t_s) instead of a simulated cohort; --seed seeds the
    /// bootstrap; the predictive detector plans on --profile's nominal subject at --pitch.
    #[arg(long, value_name = "DIR", conflicts_with = "write_traces")]
    pub traces: Option<PathBuf>,
    /// Write a simulated benchmark set in the --traces layout to DIR (--trials traces of
    /// --profile with --seed, --rate, --pitch, --speed), then stop.
    #[arg(long, value_name = "DIR")]
    pub write_traces: Option<PathBuf>,
    /// With --traces: longest time after a true entry that a detection may come, ms, 0..=10000.
    #[arg(
        long,
        value_name = "MS",
        default_value_t = 50.0,
        allow_negative_numbers = true
    )]
    pub tolerance_ms: f64,
    /// With --traces: bootstrap resamples of the traces for the 95% intervals, 0..=100000.
    #[arg(
        long,
        value_name = "N",
        default_value_t = 1000,
        allow_negative_numbers = true
    )]
    pub bootstrap: usize,
    /// With --traces: write an SVG per trace (force, true entries, every detector's events)
    /// to DIR.
    #[arg(long, value_name = "DIR", requires = "traces")]
    pub figures: Option<PathBuf>,
    /// Print the result as one JSON document.
    #[arg(long)]
    pub json: bool,
}

/// `vena detect`.
#[derive(Debug, Args)]
pub struct DetectArgs {
    /// Trace CSV: a `t_s` column, `fz_n` (or `force_n`), optionally `depth_mm`.
    #[arg(value_name = "TRACE.csv")]
    pub trace: PathBuf,
    /// Detector: paper, sudden-drop or default.
    #[arg(long, value_name = "D", default_value = "default")]
    pub detector: String,
    /// Planned depth of the vein's upper wall, mm, in the trace's `depth_mm` convention: opens
    /// the sudden-drop detector's depth gate 2 mm before it (with --predictive: the planned
    /// wall; default: the profile's nominal one).
    #[arg(long, value_name = "X", allow_negative_numbers = true)]
    pub vein_depth_mm: Option<f64>,
    /// The predictive detector: the default rule fed only the samples inside the window of
    /// the vessel wall that the model-based predictor fits as the force comes, planned on
    /// --profile's nominal subject at --pitch (the trace needs `depth_mm`).
    #[arg(long, conflicts_with = "detector")]
    pub predictive: bool,
    /// With --predictive: the profile planned on (a built-in name or a TOML file).
    #[arg(
        long,
        value_name = "P",
        default_value = "rabbit-ear",
        requires = "predictive"
    )]
    pub profile: String,
    /// With --predictive: the insertion's pitch, deg, 1..89 [default: the profile's].
    #[arg(
        long,
        value_name = "DEG",
        allow_negative_numbers = true,
        requires = "predictive"
    )]
    pub pitch: Option<f64>,
    /// With --predictive: the feed speed, mm/s, 0.1..30 [default: the profile's].
    #[arg(
        long,
        value_name = "MM_S",
        allow_negative_numbers = true,
        requires = "predictive"
    )]
    pub speed: Option<f64>,
    /// Print the events as one JSON document.
    #[arg(long)]
    pub json: bool,
}

/// `vena fit`.
#[derive(Debug, Args)]
pub struct FitArgs {
    /// Trace CSVs: `t_s`, `fz_n` (or `force_n`), and `depth_mm` (vertical depth of the tip) on
    /// every sample, or force against time with --speed-mm-s.
    #[arg(value_name = "TRACE.csv")]
    pub traces: Vec<PathBuf>,
    /// Recorded trials of the store to fit (repeatable); their pitch, roll and yaw are the
    /// first one's.
    #[arg(long, value_name = "ID", allow_negative_numbers = true)]
    pub trial: Vec<i64>,
    /// Trial database, with --trial.
    #[arg(long, value_name = "PATH", default_value = "vena.db")]
    pub db: PathBuf,
    /// The base profile: a built-in name or a TOML file; its other values stay as they are.
    #[arg(long, default_value = vena_sim::profile::DEFAULT_PROFILE)]
    pub profile: String,
    /// The keys to fit, comma-separated, as in the TOML (`vessel.wall.rupture_force_n`,
    /// `layers.NAME.winkler_kpa_per_mm` ...) [default: vessel.wall.rupture_force_n,
    /// vessel.wall.modulus_factor, friction.kinetic_coefficient].
    #[arg(long, value_name = "KEY,KEY", value_delimiter = ',')]
    pub free: Vec<String>,
    /// Feed speed, mm/s, 0.1..30: the traces are force against time [default: against depth].
    #[arg(long, value_name = "V", allow_negative_numbers = true)]
    pub speed_mm_s: Option<f64>,
    /// Pitch the traces were recorded at, deg, 1..89 [default: the first trial's, else the
    /// profile's].
    #[arg(long, value_name = "DEG", allow_negative_numbers = true)]
    pub pitch: Option<f64>,
    /// Roll of the bevel, deg, -360..360 [default: the first trial's, else the profile's].
    #[arg(long, value_name = "DEG", allow_negative_numbers = true)]
    pub roll: Option<f64>,
    /// Write the base profile with the estimates into this TOML file (created from the base
    /// when it does not exist; comments kept; each estimate tagged `[fitted] vena fit`).
    #[arg(long, value_name = "OUT.toml")]
    pub write: Option<PathBuf>,
    /// Print the result as one JSON document.
    #[arg(long)]
    pub json: bool,
}

/// Settings of the closed-loop controller on the simulated rig.
#[derive(Debug, Args, Clone)]
pub struct ClosedLoopArgs {
    /// Entry detector: paper, sudden-drop or default.
    #[arg(long, value_name = "D", default_value = "default")]
    pub detector: String,
    /// Sensor sample rate, Hz, 1..7000, and at least 4 x speed / the entry window (the vein's
    /// radius along the needle + 0.5 mm; rabbit-ear at its defaults: 8.31 Hz; see docs/control.md).
    /// The simulated loop cycles every 1 ms, or on every sample above 1 kHz: the record keeps
    /// every sample (docs/record.md) [default: the profile's].
    #[arg(long, value_name = "HZ", allow_negative_numbers = true)]
    pub rate: Option<f64>,
    /// Time from the detection to the needle at rest, s, 0..2 (the paper's robot: 0.162), by a
    /// slower simulated axis [default: as fast as the axis allows].
    #[arg(long, value_name = "X", allow_negative_numbers = true)]
    pub response_s: Option<f64>,
    /// Feed after the detection before stopping, mm, 0..5 (0: stop on the detection, as the
    /// paper's robot) [default: on to the planned vein centre, 0.3 to 3 mm past the detection].
    #[arg(long, value_name = "MM", allow_negative_numbers = true)]
    pub advance_mm: Option<f64>,
    /// Axial force limit of the safety supervisor, N, 0.1..20.
    #[arg(
        long,
        value_name = "N",
        default_value_t = 1.5,
        allow_negative_numbers = true
    )]
    pub max_force_n: f64,
    /// The rig, a TOML file (the keys of rigs/paper-robot.toml: the stages' travel and angle
    /// ranges, each axis's speed, acceleration, deceleration and accuracy, the link's latencies
    /// and watchdog; recorded with every trial) [default: the paper's robot].
    #[arg(long, value_name = "FILE")]
    pub rig: Option<PathBuf>,
    /// The second channel: the simulated rig's impedance meter at the tip (100 readings a
    /// second), or with --sensor the meter of --impedance. `verdict`: its verdict at rest is
    /// recorded beside the force's, the force alone stops; `gate`: an entry's stop stands only
    /// when it reads blood at rest, else the insertion resumes (under the supervisor: a channel
    /// silent for 0.1 s aborts) [default: no channel on the simulated rig; with --impedance,
    /// verdict].
    #[arg(long, value_name = "MODE")]
    pub confirm: Option<ConfirmArg>,
    /// Feed the model-based predictor forward (the simulated rig; docs/prediction.md): slower
    /// near the predicted vessel wall, the detector fed only inside the predicted window, and,
    /// when the vessel is pushed aside or the window passes, a redirection under the same skin
    /// puncture (withdraw above the vessel, pivot toward it, insert again; at most two)
    /// [default: off, today's insertion].
    #[arg(long)]
    pub predictive: bool,
}

/// What `--confirm` does with the confirmation channel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ConfirmArg {
    /// Record the verdict beside the force's.
    Verdict,
    /// Stop on the force, keep the stop only on blood.
    Gate,
}

impl ConfirmArg {
    /// The controller's settings of the channel.
    pub fn settings(self) -> vena_control::ConfirmSettings {
        vena_control::ConfirmSettings {
            mode: match self {
                ConfirmArg::Verdict => vena_control::ConfirmMode::Record,
                ConfirmArg::Gate => vena_control::ConfirmMode::Gate,
            },
            ..vena_control::ConfirmSettings::default()
        }
    }
}

/// The planned insertion, as `vena run` and `vena ros2` take it (the robot's ranges).
#[derive(Debug, Args, Clone)]
pub struct InsertionArgs {
    /// Profile: a built-in name or a TOML file (the planned insertion: vein depth, speed; and
    /// the simulated subject of `vena run` without --sensor).
    #[arg(long, default_value = "rabbit-ear")]
    pub profile: String,
    /// Pitch, deg, 1..30 (the robot's range; with --rig, that rig's) [default: the profile's].
    #[arg(long, value_name = "DEG", allow_negative_numbers = true)]
    pub pitch: Option<f64>,
    /// Feed speed, mm/s, 0.1..30 (the feed axis's top speed; with --rig, that rig's) [default:
    /// the profile's].
    #[arg(long, value_name = "MM_S", allow_negative_numbers = true)]
    pub speed: Option<f64>,
}

/// `vena run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// The profile, pitch and speed.
    #[command(flatten)]
    pub insertion: InsertionArgs,
    /// Seed of the subject and the sensor noise; 0 runs the profile's nominal subject (the
    /// simulated rig only: with --sensor the subject is the device's, `vena rig-sim --seed`).
    #[arg(
        long,
        default_value_t = 0,
        conflicts_with = "sensor",
        allow_negative_numbers = true
    )]
    pub seed: u64,
    /// Output directory for trace.csv and force.svg (created if missing; its parent must exist).
    #[arg(long, value_name = "DIR", default_value = RUN_OUT)]
    pub out: PathBuf,
    /// Pace the control loop by the wall clock (1 ms cycles) instead of as fast as possible.
    #[arg(long)]
    pub realtime: bool,
    /// Where trials are recorded.
    #[command(flatten)]
    pub record: RecordArgs,
    /// The controller.
    #[command(flatten)]
    pub control: ClosedLoopArgs,
    /// Print the summary as one JSON document.
    #[arg(long)]
    pub json: bool,
    /// The devices (--sensor, --feed, --netft-http).
    #[command(flatten)]
    pub devices: DeviceArgs,
    /// With --sensor: the tip's impedance meter, HOST:PORT, the confirmation channel (an LCR
    /// meter over SCPI on TCP, the Keysight E4980A's commands; `vena rig-sim --impedance`
    /// serves one on 127.0.0.1:5025). Its verdict at rest judges the outcome on the devices
    /// (success only on blood, false_stop on tissue, unconfirmed on neither), and with
    /// `--confirm gate` it gates the stop.
    #[arg(long, value_name = "HOST:PORT", requires = "sensor")]
    pub impedance: Option<String>,
    /// Real-time priority of the control loop with --sensor.
    #[command(flatten)]
    pub rt: RtArgs,
    /// Plan from a near-infrared vein image (see `vena target`): the best site that the robot
    /// reaches sets the stages' XYZ and a yaw along the vein (the image's centre over the
    /// workspace's centre, its columns along the robot's x, rows along y); the pitch is the
    /// profile's. On the devices, the stages (--stages) are moved there before the tare.
    #[arg(long, value_name = "IMAGE.png")]
    pub target_image: Option<PathBuf>,
    /// The image's scale with --target-image, mm per px, 0.05..2 [default: 0.4].
    #[arg(
        long,
        value_name = "X",
        requires = "target_image",
        allow_negative_numbers = true
    )]
    pub mm_per_px: Option<f64>,
}

/// Real-time priority of the control loop's thread (on the devices, over ROS 2) or of rig-sim's
/// device threads.
#[derive(Debug, Args, Clone, Copy)]
pub struct RtArgs {
    /// SCHED_FIFO priority of the loop's thread, 1..99; the process's memory is locked
    /// (mlockall) and the thread's stack pre-faulted with it. Where the host refuses (no
    /// CAP_SYS_NICE, RLIMIT_RTPRIO), one line says so and the trial records it.
    #[arg(long, value_name = "N", default_value_t = vena_rt::DEFAULT_PRIORITY)]
    pub rt_priority: u8,
    /// Do not ask for real-time priority (nor lock memory).
    #[arg(long)]
    pub no_rt: bool,
}

impl RtArgs {
    /// The priority to ask for, `None` with --no-rt.
    ///
    /// # Errors
    /// A priority out of 1..99 (bad input).
    pub fn priority(&self) -> anyhow::Result<Option<u8>> {
        if self.no_rt {
            return Ok(None);
        }
        if !vena_rt::PRIORITIES.contains(&self.rt_priority) {
            return Err(crate::error::bad(format!(
                "--rt-priority {} is out of range: must be 1..99",
                self.rt_priority
            )));
        }
        Ok(Some(self.rt_priority))
    }
}

/// The devices of `vena run` and `vena serve`.
#[derive(Debug, Args, Clone)]
pub struct DeviceArgs {
    /// Run on a real (or `vena rig-sim`) force sensor instead of the simulated rig, in real time:
    /// `netft://HOST:PORT` (ATI Net F/T, RDT over UDP), with the calibration from --netft-http
    /// or in the URL (`?counts_per_force=X&counts_per_torque=X[&force_unit=N&torque_unit=N-m]`),
    /// and `axial=-z` for a sensor whose -z points along the needle. Needs --feed.
    #[arg(long, value_name = "URL", requires = "feed")]
    pub sensor: Option<String>,
    /// The feed axis with --sensor: `las:///dev/ttyX` (Inspire LAS on a serial line), with
    /// optional `?baud=921600&id=1&counts_per_mm=125&stroke_mm=16&speed_raw_per_mm_s=1000`
    /// (these defaults; see PROTOCOLS.md for what is unconfirmed).
    #[arg(long, value_name = "URL", requires = "sensor")]
    pub feed: Option<String>,
    /// With --sensor: the sensor's web server (HOST:PORT), to read its calibration from
    /// /netftapi2.xml [default: the calibration in the --sensor URL, else rig-sim's, 1000000
    /// counts per N and N·m, with a warning].
    #[arg(long, value_name = "ADDR", requires = "sensor")]
    pub netft_http: Option<String>,
    /// With --sensor: the positioning stages' Grbl / grblHAL controller (X Y Z A B: x, y, z
    /// in mm, yaw and pitch in deg, machine positions `$10=1`) on this serial device, e.g.
    /// /dev/ttyACM0 or rig-sim's `stages:` pty. The trial moves them to the planned pose
    /// before the tare, watches them still to the end of the withdraw, and parks them after.
    #[arg(long, value_name = "DEVICE", requires = "sensor")]
    pub stages: Option<String>,
    /// The stage controller's line speed, bit/s (ignored by a pty).
    #[arg(
        long,
        value_name = "BAUD",
        default_value_t = vena_hw::grbl::GRBL_BAUD,
        requires = "stages",
        allow_negative_numbers = true
    )]
    pub stages_baud: u32,
    /// Home the stages (`$H`) when opening the controller, instead of unlocking it (`$X`).
    #[arg(long, requires = "stages")]
    pub stages_home: bool,
}

impl DeviceArgs {
    /// The stage controller's settings of --stages-baud and --stages-home.
    pub fn stages_config(&self) -> vena_hw::driver::GrblStagesConfig {
        vena_hw::driver::GrblStagesConfig {
            baud: self.stages_baud,
            home: self.stages_home,
            ..vena_hw::driver::GrblStagesConfig::default()
        }
    }
}

/// `vena rig-sim`.
#[derive(Debug, Args)]
pub struct RigSimArgs {
    /// Profile: a built-in name or a TOML file (its nominal subject).
    #[arg(long, default_value = "rabbit-ear")]
    pub profile: String,
    /// The rig whose feed axis is simulated, a TOML file (as `vena run --rig`) [default: the
    /// paper's robot].
    #[arg(long, value_name = "FILE")]
    pub rig: Option<PathBuf>,
    /// The sensor's RDT address (UDP); port 0 picks a free one.
    #[arg(long, value_name = "ADDR", default_value = "127.0.0.1:49152")]
    pub netft: String,
    /// The sensor's web server (calibration page); port 0 picks a free one. Not 8080, which
    /// is `vena serve`'s.
    #[arg(long, value_name = "ADDR", default_value = "127.0.0.1:8081")]
    pub http: String,
    /// Streaming rate, Hz, 1..7000 (give `vena run` the same --rate) [default: the profile's].
    #[arg(long, value_name = "HZ", allow_negative_numbers = true)]
    pub rate: Option<f64>,
    /// Seed of the sensor noise and the fault injection.
    #[arg(long, default_value_t = 1, allow_negative_numbers = true)]
    pub seed: u64,
    /// Real-time priority of the device threads (the sensor's stream, the actuator's line, the
    /// ROS 2 robot's loop).
    #[command(flatten)]
    pub rt: RtArgs,
    /// The sensor's axis along the needle: +z, or -z for a sensor mounted the other way round
    /// (`vena run` then needs `netft://…?axial=-z`).
    #[arg(
        long,
        value_name = "AXIS",
        default_value = "+z",
        allow_hyphen_values = true
    )]
    pub axial: String,
    /// Records lost, percent, 0..100.
    #[arg(
        long,
        value_name = "PCT",
        default_value_t = 0.0,
        allow_negative_numbers = true
    )]
    pub loss: f64,
    /// Records sent after the next one, percent, 0..100.
    #[arg(
        long,
        value_name = "PCT",
        default_value_t = 0.0,
        allow_negative_numbers = true
    )]
    pub reorder: f64,
    /// Records sent twice, percent, 0..100.
    #[arg(
        long,
        value_name = "PCT",
        default_value_t = 0.0,
        allow_negative_numbers = true
    )]
    pub duplicate: f64,
    /// The sensor stops streaming this long after the first start request, s.
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub stall_after_s: Option<f64>,
    /// The status word reports an error (bit 31) from then on, s after the first start request.
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub status_error_after_s: Option<f64>,
    /// The status word reports saturation (bit 17) from then on, s.
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub saturate_after_s: Option<f64>,
    /// The actuator stops replying (still obeying) from then on, s.
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub feed_silent_after_s: Option<f64>,
    /// The actuator reports a fault code (bit 0, stall) from then on, s.
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub feed_fault_after_s: Option<f64>,
    /// The stage controller (Grbl on its own pty) goes into alarm 1 (hard limit) from then
    /// on, s after its first move settled (a trial's positioning: the fault falls in the
    /// insertion; the other --stage-* faults count alike).
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub stage_alarm_after_s: Option<f64>,
    /// The stage controller reports the x limit switch closed from then on, s.
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub stage_limit_after_s: Option<f64>,
    /// The stage controller stops answering status requests (with --ros2: stops publishing
    /// joint states) from then on, s (with --ros2: after its first trajectory).
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub stage_silent_after_s: Option<f64>,
    /// The stage controller's z axis drifts (beyond its accuracy) from then on, s: at 1 mm/s
    /// on the Grbl controller, 0.1 mm/s with --ros2 (after its first trajectory).
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub stage_drift_after_s: Option<f64>,
    /// The stage controller answers every line with garbage (no Grbl line).
    #[arg(long)]
    pub stage_garbage: bool,
    /// Also serve an LCR meter at the needle's tip: the simulated tip impedance (100 kHz) over
    /// SCPI on TCP, on this address [default when given alone: 127.0.0.1:5025]. Not yet read by
    /// `vena run --sensor` (docs/detection.md).
    #[arg(
        long,
        value_name = "ADDR",
        num_args = 0..=1,
        default_missing_value = "127.0.0.1:5025",
        conflicts_with = "ros2"
    )]
    pub impedance: Option<String>,
    /// The LCR meter stops replying from then on, s.
    #[arg(
        long,
        value_name = "S",
        allow_negative_numbers = true,
        requires = "impedance"
    )]
    pub impedance_silent_after_s: Option<f64>,
    /// Serve the rig as a ROS 2 robot on DDS instead: its wrench and feed joint state on the
    /// topics below, following the velocity commands (--stall-after-s and
    /// --feed-silent-after-s, counted from the first command, silence them).
    #[arg(long)]
    pub ros2: bool,
    /// With --ros2: the topics and the DDS network.
    #[command(flatten)]
    pub dds: Ros2Wiring,
    /// With --ros2: the simulated stage controller's topics and joints.
    #[command(flatten)]
    pub stage: StageWiring,
    /// With --ros2: the stage controller leaves this axis's joint (x, y, z, yaw or pitch)
    /// out of every joint state.
    #[arg(long, value_name = "AXIS", requires = "ros2")]
    pub stage_missing_joint: Option<String>,
}

/// The ROS 2 topics and the DDS network (`vena ros2`, `vena rig-sim --ros2`).
#[derive(Debug, Args, Clone)]
pub struct Ros2Wiring {
    /// The force sensor's geometry_msgs/msg/WrenchStamped topic.
    #[arg(long, value_name = "TOPIC", default_value = "/ft_sensor/wrench")]
    pub wrench_topic: String,
    /// The feed joint's sensor_msgs/msg/JointState topic (position in m).
    #[arg(long, value_name = "TOPIC", default_value = "/feed/joint_states")]
    pub feed_state_topic: String,
    /// The feed's std_msgs/msg/Float64MultiArray velocity command topic (one value, m/s).
    #[arg(
        long,
        value_name = "TOPIC",
        default_value = "/feed_controller/commands"
    )]
    pub feed_command_topic: String,
    /// The feed joint's name in the joint state.
    #[arg(long, value_name = "NAME", default_value = "feed")]
    pub feed_joint: String,
    /// The DDS domain (ROS_DOMAIN_ID), 0..232.
    #[arg(long, value_name = "ID", default_value_t = 0)]
    pub domain: u16,
    /// Open DDS to this network interface (by name, e.g. eth0) for a lab's robot; without it
    /// DDS runs on loopback only (no multicast, discovery by unicast to 127.0.0.1).
    #[arg(long, value_name = "NAME")]
    pub dds_interface: Option<String>,
}

/// The ROS 2 stage controller: its topics and the five joints (`vena stages`, `vena ros2
/// --stages`, `vena rig-sim --ros2`).
#[derive(Debug, Args, Clone)]
pub struct StageWiring {
    /// The stage controller's trajectory_msgs/msg/JointTrajectory topic (a ros2_control
    /// joint_trajectory_controller's).
    #[arg(
        long,
        value_name = "TOPIC",
        default_value = "/stage_controller/joint_trajectory"
    )]
    pub stage_trajectory_topic: String,
    /// The sensor_msgs/msg/JointState topic with the stage joints.
    #[arg(long, value_name = "TOPIC", default_value = "/joint_states")]
    pub stage_state_topic: String,
    /// The stage joints' names, comma-separated, for x, y, z (prismatic, m) then yaw, pitch
    /// (revolute, rad).
    #[arg(
        long,
        value_name = "X,Y,Z,YAW,PITCH",
        default_value = "stage_x,stage_y,stage_z,stage_yaw,stage_pitch"
    )]
    pub stage_joints: String,
}

/// `vena stages`.
#[derive(Debug, Args)]
pub struct StagesArgs {
    /// The pose: x, y, z in mm from the workspace's origin, yaw and pitch in deg,
    /// comma-separated.
    #[arg(long, value_name = "X,Y,Z,YAW,PITCH", allow_hyphen_values = true)]
    pub to: String,
    /// The rig whose stage axes (travel, speed, accuracy) are driven, a TOML file [default:
    /// the paper's robot].
    #[arg(long, value_name = "FILE")]
    pub rig: Option<PathBuf>,
    /// A Grbl / grblHAL controller on this serial device, instead of ROS 2.
    #[arg(long, value_name = "PATH")]
    pub grbl: Option<String>,
    /// Longest the move may take to settle, s, 0.1..3600.
    #[arg(
        long,
        value_name = "S",
        default_value_t = 30.0,
        allow_negative_numbers = true
    )]
    pub timeout_s: f64,
    /// The ROS 2 stage controller.
    #[command(flatten)]
    pub stage: StageWiring,
    /// The DDS domain (ROS_DOMAIN_ID), 0..232.
    #[arg(long, value_name = "ID", default_value_t = 0)]
    pub domain: u16,
    /// Open DDS to this network interface (by name); without it DDS runs on loopback only.
    #[arg(long, value_name = "NAME")]
    pub dds_interface: Option<String>,
    /// Print where the stages settled as one JSON document.
    #[arg(long)]
    pub json: bool,
}

/// `vena ros2`.
#[derive(Debug, Args)]
pub struct Ros2Args {
    /// The profile, pitch and speed.
    #[command(flatten)]
    pub insertion: InsertionArgs,
    /// The sensor's axis along the needle: z (or +z), or -z for a sensor mounted the other way.
    #[arg(
        long,
        value_name = "AXIS",
        default_value = "z",
        allow_hyphen_values = true
    )]
    pub axial: String,
    /// The prefix of the node's own topics (state, events, start, stop).
    #[arg(long, value_name = "PREFIX", default_value = "/vena")]
    pub node_topics: String,
    /// Start one trial at once and exit at its end.
    #[arg(long)]
    pub once: bool,
    /// The node's clock is /clock (rosgraph_msgs/msg/Clock), as a ROS 2 node with use_sim_time:
    /// the watchdogs and the wrench stamp screen run on the simulator's time. If /clock stands
    /// still for 0.1 s of this host's time, the clock runs on by itself.
    #[arg(long)]
    pub use_sim_time: bool,
    /// The wrench stamps have their own origin (the publisher's boot or start): screen them on
    /// their offset from the node's clock (the least delayed message's), not on their value.
    #[arg(long)]
    pub relative_stamps: bool,
    /// Output directory for trace.csv and force.svg (created if missing; its parent must exist).
    #[arg(long, value_name = "DIR", default_value = RUN_OUT)]
    pub out: PathBuf,
    /// Where trials are recorded.
    #[command(flatten)]
    pub record: RecordArgs,
    /// The controller.
    #[command(flatten)]
    pub control: ClosedLoopArgs,
    /// The topics and the DDS network.
    #[command(flatten)]
    pub dds: Ros2Wiring,
    /// Before each trial, move the positioning stages (a ROS 2 joint_trajectory_controller on
    /// the --stage-* topics) to the trial's planned pose and check it within each axis's
    /// accuracy; a move that fails ends the node before the trial (exit 1).
    #[arg(long)]
    pub stages: bool,
    /// The stage controller (--stages), and the stage joints shown on /tf.
    #[command(flatten)]
    pub stage: StageWiring,
    /// Real-time priority of the control loop.
    #[command(flatten)]
    pub rt: RtArgs,
    /// The confirmation channel over ROS 2: `impedance`, the tip's impedance as
    /// std_msgs/msg/Float64 (ohm) on /vena/tip_impedance_ohm, or `flashback`, a flashback
    /// detector's std_msgs/msg/Bool on /vena/blood_confirmed (each published at a steady
    /// rate, at least every 0.1 s). Its verdict at rest judges the outcome (success only on
    /// blood); with `--confirm gate` it gates the stop [default: none].
    #[arg(long, value_name = "CHANNEL")]
    pub confirmation: Option<Ros2Confirmation>,
    /// Print each trial's summary as one JSON document (that of `vena run --json`).
    #[arg(long)]
    pub json: bool,
}

/// The confirmation channel of `vena ros2`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Ros2Confirmation {
    /// The tip's impedance, std_msgs/msg/Float64 on /vena/tip_impedance_ohm.
    Impedance,
    /// A flashback detector's level, std_msgs/msg/Bool on /vena/blood_confirmed.
    Flashback,
}

impl Ros2Confirmation {
    /// Its topic.
    pub fn topic(self) -> &'static str {
        match self {
            Self::Impedance => vena_ros2::confirmation::TIP_IMPEDANCE_TOPIC,
            Self::Flashback => vena_ros2::confirmation::BLOOD_CONFIRMED_TOPIC,
        }
    }
}

/// `vena cohort`.
#[derive(Debug, Args)]
pub struct CohortArgs {
    /// Profile: a built-in name or a TOML file; its variability gives the subjects.
    #[arg(long, default_value = "rabbit-ear")]
    pub profile: String,
    /// Number of subjects, 1..=1000000.
    #[arg(long, default_value_t = 1000, allow_negative_numbers = true)]
    pub trials: u64,
    /// Seed of the cohort.
    #[arg(long, default_value_t = 1, allow_negative_numbers = true)]
    pub seed: u64,
    /// Pitch, deg, 1..30 (the robot's range; with --rig, that rig's) [default: the profile's].
    #[arg(long, value_name = "DEG", allow_negative_numbers = true)]
    pub pitch: Option<f64>,
    /// Feed speed, mm/s, 0.1..30 (the feed axis's top speed; with --rig, that rig's) [default:
    /// the profile's].
    #[arg(long, value_name = "MM_S", allow_negative_numbers = true)]
    pub speed: Option<f64>,
    /// Attempts after a failed first one (miss or false stop), 0..=5; 0 is the paper's protocol.
    #[arg(long, default_value_t = 0, allow_negative_numbers = true)]
    pub retries: usize,
    /// Where trials are recorded.
    #[command(flatten)]
    pub record: RecordArgs,
    /// The controller.
    #[command(flatten)]
    pub control: ClosedLoopArgs,
    /// Print the report as one JSON document.
    #[arg(long)]
    pub json: bool,
}

/// Recording of trials (evidence is kept unless the user says otherwise).
#[derive(Debug, Args, Clone)]
pub struct RecordArgs {
    /// The trial database (SQLite; created if absent).
    #[arg(long, value_name = "PATH", default_value = "vena.db")]
    pub db: PathBuf,
    /// Do not record.
    #[arg(long)]
    pub no_record: bool,
}

/// `vena trials`.
#[derive(Debug, Args)]
pub struct TrialsArgs {
    /// The trial database: list, show and export open it read-only and never create it (a
    /// missing file is an error); import and delete create it if absent.
    #[arg(long, value_name = "PATH", default_value = "vena.db", global = true)]
    pub db: PathBuf,
    /// What to do.
    #[command(subcommand)]
    pub command: TrialsCommand,
}

/// The `vena trials` commands.
#[derive(Debug, Subcommand)]
pub enum TrialsCommand {
    /// List the trials, newest first; the filters combine (a trial must match every one given).
    List {
        /// Only the trials of this kind (what produced them).
        #[arg(long, value_name = "KIND", value_parser = store_names::<TrialKind>())]
        kind: Option<TrialKind>,
        /// Only the trials with this outcome.
        #[arg(long, value_name = "OUTCOME", value_parser = store_names::<TrialOutcome>())]
        outcome: Option<TrialOutcome>,
        /// Only the trials of this profile (its name, exactly).
        #[arg(long, value_name = "NAME")]
        profile: Option<String>,
        /// Only the trials with this label (exactly).
        #[arg(long, value_name = "LABEL")]
        label: Option<String>,
        /// One JSON document.
        #[arg(long)]
        json: bool,
    },
    /// One trial: configuration, events, outcome, metrics.
    Show {
        /// Trial id.
        #[arg(allow_negative_numbers = true)]
        id: i64,
        /// One JSON document.
        #[arg(long)]
        json: bool,
    },
    /// A trial's samples as CSV (readable by `vena detect`) or JSON; or trials as MCAP for
    /// Foxglove and Lichtblick (`--mcap`: samples, phases, events, configuration and outcome).
    Export {
        /// Trial id.
        #[arg(allow_negative_numbers = true, required_unless_present = "all")]
        id: Option<i64>,
        /// CSV (the default).
        #[arg(long, conflicts_with_all = ["json", "mcap"])]
        csv: bool,
        /// JSON.
        #[arg(long, conflicts_with = "mcap")]
        json: bool,
        /// MCAP (binary: into `--out FILE` or a pipe, never a terminal): topics `/vena/wrench`,
        /// `/vena/feed`, `/vena/phase`, `/vena/events`, log times on the trial's clock.
        #[arg(long)]
        mcap: bool,
        /// Every trial of the database into one MCAP file, each on its own topics
        /// (`/vena/trial/ID/wrench`, ...). Needs `--mcap` and `--out`.
        #[arg(long, conflicts_with = "id", requires_all = ["mcap", "out"])]
        all: bool,
        /// Write to this file instead of stdout (written whole or not at all; its folder must exist).
        #[arg(long, value_name = "FILE")]
        out: Option<PathBuf>,
    },
    /// Import an external trace (CSV with `t_s` and `fz_n` or `force_n`, optional `depth_mm`).
    Import {
        /// The trace.
        trace: PathBuf,
        /// A label for it.
        #[arg(long)]
        label: String,
    },
    /// Delete a trial with its samples and events.
    Delete {
        /// Trial id.
        #[arg(allow_negative_numbers = true)]
        id: i64,
    },
}

/// A flag whose values are the names of one of the store's closed sets: clap lists them in
/// the help and refuses any other (exit 2, naming the flag and the allowed values).
fn store_names<T: Named + Send + Sync>() -> impl TypedValueParser<Value = T> {
    PossibleValuesParser::new(T::ALL.iter().map(|n| n.as_str())).try_map(|s| T::from_name(&s))
}

/// `vena report`.
#[derive(Debug, Args)]
pub struct ReportArgs {
    /// The trial database, opened read-only and never created (a missing file is an error).
    #[arg(long, value_name = "PATH", default_value = "vena.db")]
    pub db: PathBuf,
    /// Output directory for report.html and the figures (created if missing; its parent must
    /// exist).
    #[arg(long, value_name = "DIR", default_value = REPORT_OUT)]
    pub out: PathBuf,
}

#[cfg(test)]
mod tests {
    use std::any::TypeId;

    use clap::CommandFactory;

    use super::Cli;

    /// The README's steps, `vena rig-sim &` then `vena serve --sensor ...`: their web
    /// servers' default addresses differ, and rig-sim's is the library's default.
    #[test]
    fn rig_sim_and_serve_listen_on_different_ports_by_default() {
        let default_of = |sub: &str, flag: &str| -> String {
            let cmd = Cli::command();
            let sub = cmd.find_subcommand(sub).unwrap();
            let arg = sub.get_arguments().find(|a| a.get_id() == flag).unwrap();
            arg.get_default_values()[0].to_string_lossy().into_owned()
        };
        let rig = default_of("rig-sim", "http");
        assert_ne!(rig, default_of("serve", "addr"));
        let port = vena_rig_sim::DEFAULT_HTTP_PORT;
        assert_eq!(rig, format!("127.0.0.1:{port}"));
    }

    /// Every numeric flag takes a negative value as a value (`--pitch -5`), so that its range
    /// check, not clap, answers with the flag's range.
    #[test]
    fn every_numeric_flag_takes_a_negative_value() {
        fn walk(cmd: &clap::Command, path: &str, checked: &mut usize) {
            let numeric = [
                TypeId::of::<f64>(),
                TypeId::of::<u64>(),
                TypeId::of::<i64>(),
                TypeId::of::<usize>(),
                TypeId::of::<u32>(),
            ];
            for arg in cmd.get_arguments() {
                let t = arg.get_value_parser().type_id();
                if numeric.iter().any(|n| t == *n) {
                    *checked += 1;
                    assert!(
                        arg.is_allow_negative_numbers_set() || arg.is_allow_hyphen_values_set(),
                        "{path} --{}",
                        arg.get_id()
                    );
                }
            }
            for sub in cmd.get_subcommands() {
                walk(sub, &format!("{path} {}", sub.get_name()), checked);
            }
        }
        let mut checked = 0;
        walk(&Cli::command(), "vena", &mut checked);
        assert!(checked > 30, "{checked}");
    }

    /// The help states the range each flag is checked against.
    #[test]
    fn the_help_states_the_ranges_checked() {
        use vena_sim::limits::{PITCH_DEG, RATE_HZ, ROLL_DEG, SPEED_MM_S, YAW_DEG};
        let range = |l: &vena_sim::limits::Limit| format!("{}..{}", l.lo, l.hi);
        let robot = vena_api::run::pitch_deg(&vena_control::RigConfig::paper_robot());
        let mut cli = Cli::command();
        cli.build();
        let help = |sub: &str, flag: &str| -> String {
            let cmd = cli.find_subcommand(sub).unwrap();
            let arg = cmd.get_arguments().find(|a| a.get_id() == flag).unwrap();
            arg.get_help().map(|h| h.to_string()).unwrap_or_default()
        };
        for (sub, flag, expected) in [
            ("simulate", "pitch", range(&PITCH_DEG)),
            ("simulate", "yaw", range(&YAW_DEG)),
            ("simulate", "roll", range(&ROLL_DEG)),
            ("simulate", "speed", range(&SPEED_MM_S)),
            ("simulate", "rate", range(&RATE_HZ)),
            ("sweep", "pitch", range(&PITCH_DEG)),
            ("sweep", "speed", range(&SPEED_MM_S)),
            ("sweep", "roll", range(&ROLL_DEG)),
            ("evaluate", "pitch", range(&PITCH_DEG)),
            ("evaluate", "speed", range(&SPEED_MM_S)),
            ("evaluate", "rate", range(&RATE_HZ)),
            ("run", "pitch", range(&robot)),
            ("run", "speed", range(&SPEED_MM_S)),
            ("run", "rate", range(&RATE_HZ)),
            ("cohort", "pitch", range(&robot)),
            ("cohort", "speed", range(&SPEED_MM_S)),
            ("cohort", "rate", range(&RATE_HZ)),
            ("rig-sim", "rate", range(&RATE_HZ)),
        ] {
            let text = help(sub, flag);
            assert!(
                text.contains(&expected),
                "{sub} --{flag}: {expected} not in {text}"
            );
        }
    }
}

/// `vena serve`.
#[derive(Debug, Args)]
pub struct ServeArgs {
    /// Where to listen. Off loopback (e.g. 0.0.0.0:8080) it needs a token.
    #[arg(long, value_name = "ADDR", default_value = "127.0.0.1:8080")]
    pub addr: String,
    /// The trial database (SQLite; created if absent): every trial started is recorded there.
    #[arg(long, value_name = "PATH", default_value = "vena.db")]
    pub db: PathBuf,
    /// The profile new trials use unless they name another: a built-in name or a TOML file.
    #[arg(long, default_value = "rabbit-ear")]
    pub profile: String,
    /// A token every request must carry (at least 16 of A-Z a-z 0-9 - _ . ~). Visible in
    /// `ps`: prefer --token-file or VENA_TOKEN. The address to open, with the token, is
    /// printed at start; it sets a cookie and the page drops it from the address bar. Scripts
    /// send `Authorization: Bearer T`.
    #[arg(long, value_name = "T", conflicts_with = "token_file")]
    pub token: Option<String>,
    /// The token, read from this file (its first line; a regular file of at most 4 KiB). The
    /// environment variable VENA_TOKEN is the third way, used when neither flag is given.
    #[arg(long, value_name = "PATH")]
    pub token_file: Option<PathBuf>,
    /// The devices trials run on, as `vena run`'s (without: the simulated rig, in real time).
    #[command(flatten)]
    pub devices: DeviceArgs,
    /// The rig, a TOML file (as `vena run --rig`) [default: the paper's robot].
    #[arg(long, value_name = "FILE")]
    pub rig: Option<PathBuf>,
}
