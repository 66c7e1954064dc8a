//! Argument groups several commands share, the checks clap runs on numbers, and the helpers
//! every command uses to read a path and to print its result.

use anyhow::{Context, Result};
use clap::Args;
use knack_core::Waypoint;
use knack_formats::{output, read_path_csv, Destination, FileError};
use knack_geometry::Segmenter;
use knack_learning::RuleModel;
use knack_live::{host_path, HostPath};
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

/// A demonstration and the workpiece it was made on.
#[derive(Args, Clone, Debug)]
pub struct DemonstrationArgs {
    /// Demonstration trajectory CSV: columns t,x,y,z,qw,qx,qy,qz first (seconds, metres,
    /// quaternion w-first); knack's own trajectory CSV qualifies.
    #[arg(long, value_name = "TRAJ.csv")]
    pub demo: PathBuf,
    /// The demonstration's workpiece mesh (.obj or .stl, metres).
    #[arg(long, value_name = "PART.obj")]
    pub demo_cad: PathBuf,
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

/// A non-negative, finite number (clap value parser).
pub fn non_negative(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(v) if v.is_finite() && v >= 0.0 => Ok(v),
        Ok(v) => Err(format!("{v} is not a non-negative, finite number")),
        Err(_) => Err(format!("{text:?} is not a number")),
    }
}

/// A path file read, segmented where it has no `segment` column, and built into a controller
/// path: the first waypoint the core refuses is named by its line in the file.
pub fn tagged_path(file: &Path) -> Result<(Vec<Waypoint>, Box<HostPath>)> {
    let planned = read_path_csv(file)?;
    let tagged = Segmenter::default().tag_missing(&planned);
    let path = host_path(&tagged).map_err(|e| {
        let line = match e {
            knack_core::PathError::Full { .. } => 0,
            knack_core::PathError::NotFinite { index }
            | knack_core::PathError::NotUnitQuaternion { index }
            | knack_core::PathError::StrokeOrder { index }
            | knack_core::PathError::Duplicate { index }
            | knack_core::PathError::OutOfRange { index } => index as u64 + 2,
        };
        match line {
            0 => FileError::unusable(file, e.to_string()),
            line => FileError::invalid(file, line, e.to_string()),
        }
    })?;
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
