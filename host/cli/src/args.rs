//! Argument groups several commands share, the checks clap runs on numbers, and the helpers
//! every command uses to read a path and to print its result.

use anyhow::{Context, Result};
use clap::Args;
use knack_core::Waypoint;
use knack_formats::{output, read_path_csv, Destination, FileError, PlannedWaypoint};
use knack_geometry::skeleton::Skeleton;
use knack_geometry::{Preparation, PrepareError, Segmenter, Units};
use knack_learning::RuleModel;
use knack_live::{host_path, HostPath, PATH_CAPACITY};
use std::path::{Path, PathBuf};

/// The rule-inference model.
#[derive(Args, Clone, Debug)]
pub struct ModelArg {
    /// Rule-inference model: an ONNX file exported by the trainer (train/).
    #[arg(long, value_name = "MODEL.onnx")]
    pub model: PathBuf,
}

impl ModelArg {
    pub fn load(&self) -> Result<RuleModel> {
        Ok(RuleModel::load(&self.model)?)
    }
}

/// The unit of a demonstration's times.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum TimeUnit {
    /// Seconds.
    S,
    /// Milliseconds.
    Ms,
}

/// The unit a demonstration file's times were recorded in.
#[derive(Args, Clone, Debug)]
pub struct RecordingArgs {
    /// Unit of the demonstration's times: s or ms [default: s].
    #[arg(
        long,
        value_enum,
        value_name = "UNIT",
        default_value = "s",
        hide_default_value = true
    )]
    pub time_unit: TimeUnit,
}

/// Reads a demonstration with its declared units into seconds and metres, and the pace of
/// `robot`, which it was recorded on.
pub fn read_demonstration(
    file: &Path,
    units: UnitsArg,
    recording: &RecordingArgs,
    robot: &knack_core::ControlParams,
) -> Result<(Vec<knack_formats::Sample>, knack_learning::features::Pace)> {
    let mut demo = knack_formats::read_trajectory_csv(file)?;
    let metres = match units.units {
        Some(LengthUnit::Mm) => 1e-3,
        _ => 1.0,
    };
    let seconds = match recording.time_unit {
        TimeUnit::Ms => 1e-3,
        TimeUnit::S => 1.0,
    };
    // Times count from the first sample: a device's epoch time stamps are read as they are.
    let start = demo.first().map_or(0.0, |s| s.t);
    for s in &mut demo {
        s.position *= metres;
        s.t = (s.t - start) * seconds;
    }
    within_reach(file, &demo)?;
    Ok((demo, knack_learning::features::Pace::of(robot)))
}

/// Refuses a demonstration, in metres and seconds from its first sample, with a coordinate
/// beyond ±[`knack_core::MAX_COORDINATE_M`] or a time beyond [`MAX_SECONDS`], naming the
/// sample.
fn within_reach(file: &Path, demo: &[knack_formats::Sample]) -> Result<(), FileError> {
    let reach = knack_core::MAX_COORDINATE_M;
    let far = |s: &knack_formats::Sample| {
        knack_core::checked_pose(&s.position, &s.orientation)
            == Err(knack_core::PoseFault::OutOfRange)
    };
    if let Some(k) = demo.iter().position(far) {
        return Err(FileError::unusable(
            file,
            format!("sample {}: a coordinate beyond ±{reach} m (the workspace knack accepts; see --units)", k + 1),
        ));
    }
    if let Some(k) = demo.iter().position(|s| s.t.abs() > MAX_SECONDS) {
        return Err(FileError::unusable(
            file,
            format!(
                "sample {}: more than {MAX_SECONDS:e} s after the first sample (see --time-unit)",
                k + 1
            ),
        ));
    }
    Ok(())
}

/// Prints an inference's warnings, if any, on standard error as
/// `<command>: warning: FILE: ...`.
pub fn warn_of_unusual(command: &str, file: &Path, inferred: &knack_learning::Inference) {
    for warning in &inferred.warnings {
        eprintln!("{command}: warning: {}: {warning}", file.display());
    }
}

/// A demonstration and the workpiece it was made on.
#[derive(Args, Clone, Debug)]
pub struct DemonstrationArgs {
    /// Demonstration trajectory CSV: columns t,x,y,z,qw,qx,qy,qz first (seconds or see
    /// --time-unit, metres, quaternion w-first), recorded on the robot of --robot; knack's
    /// own trajectory CSV qualifies.
    #[arg(long, value_name = "TRAJ.csv")]
    pub demo: PathBuf,
    /// The demonstration's workpiece mesh (.obj, .stl or .ply, metres).
    #[arg(long, value_name = "PART.obj")]
    pub demo_cad: PathBuf,
    #[command(flatten)]
    pub recording: RecordingArgs,
}

impl DemonstrationArgs {
    /// The demonstration (in seconds and metres), its workpiece, and the pace of `robot`,
    /// which it was recorded on.
    pub fn read(
        &self,
        robot: &knack_core::ControlParams,
    ) -> Result<(
        Vec<knack_formats::Sample>,
        knack_formats::Mesh,
        knack_learning::features::Pace,
    )> {
        let metres = UnitsArg { units: None };
        let (demo, pace) = read_demonstration(&self.demo, metres, &self.recording, robot)?;
        Ok((demo, knack_formats::read_mesh(&self.demo_cad)?, pace))
    }
}

/// The robot that runs (or ran) the controller.
#[derive(Args, Clone, Debug)]
pub struct RobotArg {
    /// Robot file: the robot that runs the controller, and that a demonstration was recorded
    /// on (TOML: rate, lookahead, gains, body; presets in robots/, format in docs/formats.md)
    /// [default: knack's default robot, 0.04 m/s at 1 kHz].
    #[arg(long, value_name = "ROBOT.toml")]
    pub robot: Option<PathBuf>,
}

impl RobotArg {
    /// The robot's parameters, validated by the core; a robot read from a file is described
    /// on standard error as `<command>: robot FILE: ...`.
    pub fn params(&self, command: &str) -> Result<knack_core::ControlParams> {
        let Some(file) = &self.robot else {
            return Ok(knack_core::ControlParams::default());
        };
        let params = knack_formats::read_robot(file)?;
        eprintln!(
            "{command}: robot {}: {}",
            file.display(),
            knack_formats::describe_robot(&params)
        );
        Ok(params)
    }
}

/// A plot to draw.
#[derive(Args, Clone, Debug)]
pub struct PlotArg {
    /// Draw a plot into this file: .png or .svg [default: no plot].
    #[arg(long, value_name = "FILE")]
    pub plot: Option<PathBuf>,
}

impl PlotArg {
    /// Refuses an unusable plot file before any work is done.
    pub fn check(&self) -> Result<()> {
        if let Some(file) = &self.plot {
            crate::plot::format_of(file)?;
            Destination::of(file)?;
        }
        Ok(())
    }
}

/// How much of a trajectory to write.
#[derive(Args, Clone, Debug)]
pub struct EveryArg {
    /// Write every Nth sample of the trajectory (the last one always).
    #[arg(long, default_value_t = 1, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    pub every: u64,
}

/// A positive, finite number (clap value parser).
pub fn positive(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        Ok(v) => Err(format!("{v} is not a positive, finite number")),
        Err(_) => Err(format!("{text:?} is not a number")),
    }
}

/// The longest time a command waits for, seconds (about 31 years): a bound that keeps a time
/// a `Duration`.
pub const MAX_SECONDS: f64 = 1e9;

/// A time in seconds, above 0 and at most [`MAX_SECONDS`] (clap value parser).
pub fn seconds(text: &str) -> Result<f64, String> {
    positive(text).and_then(at_most_the_longest_wait)
}

/// A delay in seconds, at least 0 and at most [`MAX_SECONDS`] (clap value parser).
pub fn delay_seconds(text: &str) -> Result<f64, String> {
    non_negative(text).and_then(at_most_the_longest_wait)
}

fn at_most_the_longest_wait(v: f64) -> Result<f64, String> {
    match v <= MAX_SECONDS {
        true => Ok(v),
        false => Err(format!(
            "{v} s is longer than the longest wait, {MAX_SECONDS:e} s"
        )),
    }
}

/// A turn in degrees, above 0 and at most 180 (clap value parser).
pub fn turn_degrees(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(v) if v > 0.0 && v <= 180.0 => Ok(v),
        Ok(v) => Err(format!("{v} is not a turn above 0 and at most 180 degrees")),
        Err(_) => Err(format!("{text:?} is not a number")),
    }
}

/// A non-negative, finite number (clap value parser).
pub fn non_negative(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(v) if v.is_finite() && v >= 0.0 => Ok(v),
        Ok(v) => Err(format!("{v} is not a non-negative, finite number")),
        Err(_) => Err(format!("{text:?} is not a number")),
    }
}

/// The unit of a path file's positions.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum LengthUnit {
    /// Metres.
    M,
    /// Millimetres.
    Mm,
}

/// The units of a path file.
#[derive(Args, Clone, Copy, Debug)]
pub struct UnitsArg {
    /// Unit of the path's positions: m or mm [default: m; a path over 50 m across or beyond
    /// ±1000 m looks like millimetres and is refused until its unit is given].
    #[arg(long, value_enum, value_name = "UNIT")]
    pub units: Option<LengthUnit>,
}

impl From<LengthUnit> for Units {
    fn from(unit: LengthUnit) -> Self {
        match unit {
            LengthUnit::M => Units::Metres,
            LengthUnit::Mm => Units::Millimetres,
        }
    }
}

impl UnitsArg {
    fn declared(self) -> Option<Units> {
        self.units.map(Units::from)
    }

    /// A part's mesh, in the path's units, in metres.
    pub fn read_mesh(self, file: &Path) -> Result<knack_formats::Mesh> {
        let metres = self.declared().map_or(1.0, Units::metres);
        Ok(knack_formats::read_mesh_scaled(file, metres)?)
    }
}

/// What becomes of the classes a path file gives.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Classes {
    /// Kept; a path with every class given is taken as it is.
    Keep,
    /// Dropped: the path is segmented afresh (and so resampled).
    Replace,
}

/// A path file read and prepared as every command prepares it (`knack_geometry::prepare`):
/// metres, checked as the controller checks it, duplicates dropped, resampled to 2 mm where it
/// is to be segmented. Each notice goes to standard error as `<command>: notice: ...`.
pub fn prepared_path(
    file: &Path,
    units: UnitsArg,
    command: &str,
    classes: Classes,
) -> Result<Vec<PlannedWaypoint>> {
    let mut planned = read_path_csv(file)?;
    if classes == Classes::Replace {
        planned.iter_mut().for_each(|w| w.segment = None);
    }
    let preparation = Preparation {
        units: units.declared(),
        capacity: PATH_CAPACITY,
    };
    let prepared = preparation
        .prepare(planned)
        .map_err(|e| refusal(file, &e, units))?;
    for notice in &prepared.notices {
        let place = |index| format!("{}:{}", file.display(), line_of(file, index));
        eprintln!("{command}: notice: {}", notice.describe(place));
    }
    Ok(prepared.waypoints)
}

/// A preparation's refusal, with the file's line and what to do about the units.
fn refusal(file: &Path, e: &PrepareError, units: UnitsArg) -> FileError {
    let hint = match e {
        PrepareError::LooksLikeMillimetres { .. } => {
            "; pass --units mm if they are millimetres (or --units m to read them as metres)"
        }
        PrepareError::TooLong {
            resampled_from: Some(_),
            ..
        } if units.units.is_none() => " (if its numbers are millimetres, pass --units mm)",
        _ => "",
    };
    match e.index() {
        Some(index) => FileError::invalid(file, line_of(file, index), e.to_string()),
        None => FileError::unusable(file, format!("{e}{hint}")),
    }
}

/// The line of `file` that holds waypoint `index`.
fn line_of(file: &Path, index: usize) -> u64 {
    std::fs::read(file).map_or(index as u64 + 2, |text| {
        knack_formats::path_csv::waypoint_line(&text, index)
    })
}

/// A path file prepared ([`prepared_path`]), segmented where it has no `segment` column,
/// tagged with its distances to `near`'s nodes when a skeleton is given, and built into a
/// controller path.
pub fn tagged_path(
    file: &Path,
    units: UnitsArg,
    command: &str,
    near: Option<&Skeleton>,
) -> Result<(Vec<Waypoint>, Box<HostPath>)> {
    let planned = prepared_path(file, units, command, Classes::Keep)?;
    let mut tagged = Segmenter::default().tag_missing(&planned);
    if let Some(skeleton) = near {
        skeleton.tag(&mut tagged);
    }
    // Preparation refuses what the core refuses: this is a bug if it fails.
    let path = host_path(&tagged)
        .map_err(|e| FileError::unusable(file, format!("prepared path refused: {e}")))?;
    Ok((tagged, path))
}

/// Writes `value` as pretty JSON and a newline to standard output.
pub fn print_json(value: &impl serde::Serialize) -> Result<()> {
    let text = serde_json::to_string_pretty(value).context("formatting JSON")?;
    output::write_with(&Destination::Stdout, |w| {
        w.write_all(text.as_bytes())?;
        w.write_all(b"\n")
    })?;
    Ok(())
}
