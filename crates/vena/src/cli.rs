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
    /// List the built-in profiles.
    Profiles,
    /// Evaluate entry detectors on a simulated cohort against the ground truth.
    Evaluate(EvaluateArgs),
    /// Run an entry detector on a recorded force trace (CSV).
    Detect(DetectArgs),
    /// Serve the simulated rig on the real protocols: a Net F/T (RDT over UDP, calibration over
    /// HTTP) and a LAS actuator on a pty, until SIGINT or SIGTERM.
    ///
    /// Each new stream (a start-streaming request after a stop, or from a new client: each
    /// `vena run`) begins a fresh subject, the profile's nominal one untouched, with the needle
    /// withdrawn; the fault flags count from that start. One `vena run` at a time drives the
    /// actuator: a second one is told the serial device is in use.
    RigSim(RigSimArgs),
    /// The puncture site from a near-infrared vein image: the vein mask, the candidate sites
    /// (best first) and an overlay to check.
    Target(TargetArgs),
    /// Train the vein model on a folder of images and masks (VEINCV-RL layout), reproducibly.
    TargetTrain(TargetTrainArgs),
    /// Cross-validate the vein segmentation and sites on a folder of images and masks by 5
    /// fixed folds: Dice, IoU and site-on-vein.
    TargetEval(TargetEvalArgs),
}

/// `vena target`.
#[derive(Debug, Args)]
pub struct TargetArgs {
    /// The near-infrared image (PNG, 64..2048 px a side).
    pub image: PathBuf,
    /// Scale of the image, mm per px, 0.01..5 [default: 0.4, the middle of the VEINCV-RL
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
    /// A model trained by `vena target-train` [default: the built-in one].
    #[arg(long, value_name = "MODEL.json")]
    pub model: Option<PathBuf>,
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
    /// Detector to evaluate: paper, sudden-drop or default; repeat for a side-by-side comparison.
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
    /// the sudden-drop detector's depth gate 2 mm before it.
    #[arg(long, value_name = "X", allow_negative_numbers = true)]
    pub vein_depth_mm: Option<f64>,
    /// Print the events as one JSON document.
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
    /// radius along the needle + 0.5 mm; rabbit-ear: 8.3 Hz; see docs/control.md) [default: the
    /// profile's].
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
}

/// `vena run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// Profile: a built-in name or a TOML file.
    #[arg(long, default_value = "rabbit-ear")]
    pub profile: String,
    /// Pitch, deg, 1..30 (the robot's range) [default: the profile's].
    #[arg(long, value_name = "DEG", allow_negative_numbers = true)]
    pub pitch: Option<f64>,
    /// Feed speed, mm/s, 0.1..30 (the feed axis's top speed) [default: the profile's].
    #[arg(long, value_name = "MM_S", allow_negative_numbers = true)]
    pub speed: Option<f64>,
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
    /// Plan from a near-infrared vein image (see `vena target`): the best site that the robot
    /// reaches sets the stages' XYZ and a yaw along the vein (the image's centre over the
    /// workspace's centre, its columns along the robot's x, rows along y); the pitch is the
    /// profile's. The simulated rig only.
    #[arg(long, value_name = "IMAGE.png", conflicts_with = "sensor")]
    pub target_image: Option<PathBuf>,
    /// The image's scale with --target-image, mm per px, 0.01..5 [default: 0.4].
    #[arg(
        long,
        value_name = "X",
        requires = "target_image",
        allow_negative_numbers = true
    )]
    pub mm_per_px: Option<f64>,
}

/// `vena rig-sim`.
#[derive(Debug, Args)]
pub struct RigSimArgs {
    /// Profile: a built-in name or a TOML file (its nominal subject).
    #[arg(long, default_value = "rabbit-ear")]
    pub profile: String,
    /// The sensor's RDT address (UDP); port 0 picks a free one.
    #[arg(long, value_name = "ADDR", default_value = "127.0.0.1:49152")]
    pub netft: String,
    /// The sensor's web server (calibration page); port 0 picks a free one.
    #[arg(long, value_name = "ADDR", default_value = "127.0.0.1:8080")]
    pub http: String,
    /// Streaming rate, Hz, 1..7000 (give `vena run` the same --rate) [default: the profile's].
    #[arg(long, value_name = "HZ", allow_negative_numbers = true)]
    pub rate: Option<f64>,
    /// Seed of the sensor noise and the fault injection.
    #[arg(long, default_value_t = 1, allow_negative_numbers = true)]
    pub seed: u64,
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
    /// Pitch, deg, 1..30 (the robot's range) [default: the profile's].
    #[arg(long, value_name = "DEG", allow_negative_numbers = true)]
    pub pitch: Option<f64>,
    /// Feed speed, mm/s, 0.1..30 (the feed axis's top speed) [default: the profile's].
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
    /// A trial's samples as CSV (readable by `vena detect`) or JSON.
    Export {
        /// Trial id.
        #[arg(allow_negative_numbers = true)]
        id: i64,
        /// CSV (the default).
        #[arg(long, conflicts_with = "json")]
        csv: bool,
        /// JSON.
        #[arg(long)]
        json: bool,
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
        let robot = crate::range::ROBOT_PITCH_DEG;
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
