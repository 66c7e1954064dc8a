//! `knack eval`: a model scored on a dataset split, as the trainer scores it.

use crate::args::{print_json, ModelArg, PlotArg};
use anyhow::Result;
use knack_learning::dataset::read_split;
use knack_learning::eval::evaluate;
use std::path::PathBuf;

/// Evaluate a model on a dataset split; metrics JSON on standard output.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    model: ModelArg,
    /// Dataset folder, as `knack generate` writes it.
    #[arg(long, value_name = "DIR")]
    data: PathBuf,
    /// Split to score: train, val or test.
    #[arg(long, default_value = "test", value_parser = ["train", "val", "test"])]
    split: String,
    /// Predicted against actual rule values per target class (the paper's Fig. 2): .png or
    /// .svg [default: no plot].
    #[arg(long, value_name = "FILE")]
    plot: Option<PathBuf>,
}

pub fn run(args: Args) -> Result<()> {
    PlotArg {
        plot: args.plot.clone(),
    }
    .check()?;
    let model = args.model.load()?;
    let data = read_split(&args.data, &args.split)?;
    anyhow::ensure!(!data.is_empty(), "split {} has no samples", args.split);
    let bar = crate::progress::bar(data.len() as u64, "samples");
    let evaluation = evaluate(&model, &data, &|n| bar.inc(n))?;
    bar.finish_and_clear();
    if let Some(plot) = &args.plot {
        crate::plot::prediction_scatter(plot, &evaluation.predictions)?;
    }
    print_json(&Report {
        metrics: &evaluation.metrics,
        corners: &evaluation.corners,
    })
}

/// The metrics JSON, with corner rules' errors by corner shape.
#[derive(serde::Serialize)]
struct Report<'a> {
    #[serde(flatten)]
    metrics: &'a knack_learning::metrics::Metrics,
    corners: &'a [knack_learning::corners::CornerBin],
}
