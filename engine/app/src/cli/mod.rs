//! The `l2d2` command line: argument parsing (clap), the exit-code convention and one module
//! per command group. Errors end here: 2 for bad usage, 1 for a domain failure, each with a
//! one-line message on stderr that names what was wrong.

mod args;
mod camera_cmd;
mod drawing_cmd;
mod episode;
mod heatmap;
mod kinematics_cmd;
mod mapping_cmd;
mod plugin_args;
mod plugins_cmd;
mod plugins_new;
mod report_cmd;
mod reproduce_cmd;
mod segment_cmd;
mod segment_onnx_cmd;
mod sim_cmd;
mod synth_cmd;
mod teach_cmd;
mod train_cmd;
mod webapp_cmd;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

pub use args::{parse_numbers, parse_points};

/// A failed command: its exit code and message.
#[derive(Debug)]
pub struct CliError {
    /// 1: the input was understood but the request cannot be met; 2: bad usage.
    pub code: u8,
    /// One line for stderr.
    pub message: String,
}

impl CliError {
    /// Bad usage (exit 2).
    pub fn usage(message: impl Into<String>) -> Self {
        Self { code: 2, message: message.into() }
    }
    /// Domain failure (exit 1).
    pub fn domain(message: impl std::fmt::Display) -> Self {
        Self { code: 1, message: message.to_string() }
    }
}

impl From<l2d2_core::scene::SceneError> for CliError {
    /// A camera name given on the command line that the scene lacks is bad usage (exit 2);
    /// everything else about a scene is a domain failure (exit 1).
    fn from(e: l2d2_core::scene::SceneError) -> Self {
        match e {
            l2d2_core::scene::SceneError::UnknownCamera { .. } => Self::usage(e.to_string()),
            other => Self::domain(other),
        }
    }
}

impl From<anyhow::Error> for CliError {
    fn from(e: anyhow::Error) -> Self {
        Self::domain(format!("{e:#}"))
    }
}

/// Result of a command.
pub type CliResult = Result<(), CliError>;

const ABOUT: &str = "L2D2: teach a robot arm by drawing on images of its workspace.";

const LONG_ABOUT: &str = "\
L2D2: teach a robot arm by drawing on images of its workspace.

A person draws the gripper's path on a camera image; a learned 2D-to-3D mapping turns drawings
into demonstrations; a few physical demonstrations ground them; behaviour cloning learns the
policy. This command runs every stage on a simulated UR10 workcell.

Start here:
  l2d2 camera place --scene examples/scenes/ur10-table.toml --heatmap heatmap.png
  l2d2 fk --q -1.5708,-1.5708,-1.5708,-1.5708,1.5708,0 --json

Every command prints a short table for people, or JSON with --json.
Exit status: 0 success, 1 the request cannot be met (e.g. unreachable pose), 2 bad usage.";

/// Whether `args` (without the program's name) is a command line `l2d2` accepts: its
/// subcommand and flags exist and their values parse. Nothing runs (the documentation's
/// tests check every command it shows this way). `--help` and `--version` are accepted.
pub fn check_command_line(args: &[String]) -> Result<(), String> {
    let argv = std::iter::once("l2d2".to_string()).chain(args.iter().cloned());
    match Cli::try_parse_from(argv) {
        Ok(_) => Ok(()),
        Err(e) if matches!(e.kind(), clap::error::ErrorKind::DisplayHelp | clap::error::ErrorKind::DisplayVersion) => {
            Ok(())
        }
        Err(e) => Err(e.to_string()),
    }
}

/// The `l2d2` command.
#[derive(Debug, Parser)]
#[command(name = "l2d2", version, about = ABOUT, long_about = LONG_ABOUT)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
    #[command(flatten)]
    plugin_args: plugin_args::PluginArgs,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Forward kinematics: the pose of the tip link (tool0) for joint angles.
    Fk(kinematics_cmd::FkArgs),
    /// Inverse kinematics: joint angles that put the tip link (tool0) at a pose.
    Ik(kinematics_cmd::IkArgs),
    /// Camera placement by information loss, and projection of points.
    #[command(subcommand)]
    Camera(camera_cmd::CameraCommand),
    /// List and check plugins (tasks, dynamics rules, segmenters, baselines).
    #[command(subcommand)]
    Plugins(plugins_cmd::PluginsCommand),
    /// The tasks the engine can see, with their objects and prompts.
    Tasks(sim_cmd::TasksArgs),
    /// Render a task's scene as a person would see it (PNG), optionally with the expert's path.
    Render(sim_cmd::RenderArgs),
    /// Run a task's expert plan in the simulator for some seeds and score it.
    Expert(sim_cmd::ExpertArgs),
    /// Find prompted objects in an image (a render or a photo) with a segmenter plugin.
    Segment(segment_cmd::SegmentArgs),
    /// Measure a segmenter against the renderer's ground-truth masks (IoU, centroid error, time).
    SegmentEval(segment_cmd::SegmentEvalArgs),
    /// Train the learned segmenter on rendered scenes and their ground-truth masks, as a folder plugin.
    SegmentTrain(segment_cmd::SegmentTrainArgs),
    /// Wrap your own ONNX segmentation model and its label file as a folder plugin.
    SegmentOnnx(segment_onnx_cmd::SegmentOnnxArgs),
    /// Synthetic variations of one image: the prompted objects moved to new places on the table.
    Synth(synth_cmd::SynthArgs),
    /// Train the 2D-to-3D mapping f_phi for a camera (from W or recorded pairs) and save it.
    #[command(subcommand)]
    Mapping(mapping_cmd::MappingCommand),
    /// Reproduce one of the paper's experiments in the simulator and write a report.
    Reproduce(reproduce_cmd::ReproduceArgs),
    /// Combine the partial reports of a sharded reproduction into one report.
    #[command(subcommand)]
    Report(report_cmd::ReportCommand),
    /// Check drawing files.
    #[command(subcommand)]
    Drawing(drawing_cmd::DrawingCommand),
    /// Simulated drawings into a teaching folder (images, drawings, their metadata).
    Draw(teach_cmd::DrawArgs),
    /// Simulated physical demonstrations into a teaching folder.
    Teleop(teach_cmd::TeleopArgs),
    /// Train a method on a teaching folder's drawings and physical demonstrations.
    Train(train_cmd::TrainArgs),
    /// Run a trained policy in the simulator and score it.
    Rollout(train_cmd::RolloutArgs),
    /// The web app: draw, tele-operate, train and watch in a browser.
    Teach(webapp_cmd::TeachArgs),
}

/// A full or failing standard output (`l2d2 fk > /dev/full`) makes `println!` panic; every
/// command prints through it, so the one place to turn that into the promised exit 1 with a
/// message is the panic hook. Any other panic still reports as a bug does.
fn exit_on_unwritable_stdout() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let text = info
            .payload()
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| info.payload().downcast_ref::<&str>().copied())
            .unwrap_or("");
        if let Some(why) = text.strip_prefix("failed printing to stdout: ") {
            eprintln!("error: cannot write to standard output: {why}");
            std::process::exit(1);
        }
        default(info);
    }));
}

/// Runs the command line with the process arguments.
pub fn main() -> ExitCode {
    exit_on_unwritable_stdout();
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    let result = match cli.command {
        Command::Fk(a) => kinematics_cmd::fk(a),
        Command::Ik(a) => kinematics_cmd::ik(a),
        Command::Camera(c) => camera_cmd::run(c),
        Command::Plugins(c) => plugins_cmd::run(c, &cli.plugin_args),
        Command::Tasks(a) => sim_cmd::tasks(a, &cli.plugin_args),
        Command::Render(a) => sim_cmd::render(a, &cli.plugin_args),
        Command::Expert(a) => sim_cmd::expert(a, &cli.plugin_args),
        Command::Segment(a) => segment_cmd::segment(a, &cli.plugin_args),
        Command::SegmentEval(a) => segment_cmd::segment_eval(a, &cli.plugin_args),
        Command::SegmentTrain(a) => segment_cmd::segment_train(a, &cli.plugin_args),
        Command::SegmentOnnx(a) => segment_onnx_cmd::segment_onnx(a, &cli.plugin_args),
        Command::Synth(a) => synth_cmd::synth(a, &cli.plugin_args),
        Command::Mapping(c) => mapping_cmd::run(c),
        Command::Reproduce(a) => reproduce_cmd::reproduce(a, &cli.plugin_args),
        Command::Report(c) => report_cmd::run(c),
        Command::Drawing(c) => drawing_cmd::run(c),
        Command::Draw(a) => teach_cmd::draw(a, &cli.plugin_args),
        Command::Teleop(a) => teach_cmd::teleop(a, &cli.plugin_args),
        Command::Train(a) => train_cmd::train(a, &cli.plugin_args),
        Command::Rollout(a) => train_cmd::rollout_cmd(a, &cli.plugin_args),
        Command::Teach(a) => webapp_cmd::teach(a, &cli.plugin_args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", e.message);
            ExitCode::from(e.code)
        }
    }
}

/// A progress bar on stderr for long work (hidden with `--json` and when stderr is not a
/// terminal).
pub(crate) fn progress(len: u64, message: &str, quiet: bool) -> indicatif::ProgressBar {
    if quiet {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(len);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} ({eta} left)")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar.set_message(message.to_string());
    bar
}

/// Prints a value as pretty JSON on stdout.
pub(crate) fn print_json<T: serde::Serialize>(value: &T) -> CliResult {
    let s = serde_json::to_string_pretty(value).map_err(|e| CliError::domain(format!("encoding JSON: {e}")))?;
    println!("{s}");
    Ok(())
}
