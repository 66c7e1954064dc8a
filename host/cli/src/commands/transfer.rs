//! `knack transfer`: a demonstration's rules injected into a new path.

use crate::args::{
    print_json, tagged_path, DemonstrationArgs, EveryArg, ModelArg, PlotArg, RobotArg, UnitsArg,
};
use crate::plot::{self, Trace};
use anyhow::Result;
use knack_core::RuleSet;
use knack_formats::rules_json::RulesFile;
use knack_formats::trajectory_csv::{Row, TrajectoryWriter};
use knack_formats::{output, read_rules_json, Destination};
use knack_learning::transfer::{transfer, Fidelity};
use knack_live::simulate::simulate_all;
use std::path::PathBuf;

/// Infer rules from a demonstration on one workpiece and inject them into a new path; the
/// inferred rules (and the fidelity, with --true-rules) as JSON on standard output.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    model: ModelArg,
    #[command(flatten)]
    demonstration: DemonstrationArgs,
    /// The new path CSV (x,y,z,qw,qx,qy,qz,stroke[,segment]; metres, or see --units);
    /// segmented, after resampling to 2 mm, when it has no `segment` column.
    #[arg(long, value_name = "NEW.csv")]
    path: PathBuf,
    #[command(flatten)]
    units: UnitsArg,
    /// The robot that ran the demonstration and runs the new path.
    #[command(flatten)]
    robot: RobotArg,
    /// The new workpiece's mesh (.obj, .stl or .ply, in the path's units): the new path is
    /// tagged with its distances to the mesh's skeleton nodes, where an inferred proximity
    /// rule acts [default: none; distances in the path file, if any, are used].
    #[arg(long, value_name = "NEW.obj")]
    cad: Option<PathBuf>,
    /// Refined trajectory CSV to write [default: none].
    #[arg(long, value_name = "REFINED.csv")]
    out: Option<PathBuf>,
    #[command(flatten)]
    every: EveryArg,
    /// Also run the new path with these (true) rules and report the transfer fidelity.
    #[arg(long, value_name = "RULES.json")]
    true_rules: Option<PathBuf>,
    #[command(flatten)]
    plot: PlotArg,
}

/// What `knack transfer` prints.
#[derive(serde::Serialize)]
struct Report {
    #[serde(flatten)]
    rules: RulesFile,
    #[serde(skip_serializing_if = "Option::is_none")]
    fidelity: Option<Fidelity>,
}

pub fn run(args: Args) -> Result<()> {
    args.plot.check()?;
    let destination = args.out.as_deref().map(Destination::of).transpose()?;
    anyhow::ensure!(
        destination != Some(Destination::Stdout),
        "--out -: standard output carries the inferred rules; give --out a file"
    );
    let model = args.model.load()?;
    let params = args.robot.params("transfer")?;
    let (demo, demo_cad, _) = args.demonstration.read(&params)?;
    let near = match &args.cad {
        Some(cad) => Some(knack_learning::dataset::mesh_skeleton(
            &args.units.read_mesh(cad)?,
        )),
        None => None,
    };
    let (tagged, path) = tagged_path(&args.path, args.units, "transfer", near.as_ref())?;
    let truth = args
        .true_rules
        .as_deref()
        .map(read_rules_json)
        .transpose()?;
    let (inferred, refined) = transfer(&model, &demo, &demo_cad, &*path, params)?;
    crate::args::warn_of_unusual("transfer", &args.demonstration.demo, &inferred);
    let near = inferred
        .rules
        .iter()
        .find(|r| r.kind == knack_core::RuleKind::ProximityScale);
    if let Some(rule) = near.filter(|r| r.target != knack_core::Target::None) {
        if !tagged.iter().any(|w| w.proximity.is_tagged()) {
            eprintln!(
                "transfer: the inferred {} rule cannot act on {}: it carries no node distances (give --cad NEW.obj)",
                rule.target.name(),
                args.path.display()
            );
        }
    }
    let fidelity = match &truth {
        Some(rules) => {
            let truth = simulate_all(&*path, rules, params, None)?;
            Some(Fidelity::of(&refined, &truth, params.nominal_speed()))
        }
        None => None,
    };
    if let Some(file) = &args.plot.plot {
        let nominal = simulate_all(&*path, &RuleSet::empty(), params, None)?;
        let title = format!(
            "{}: refined (black) and nominal (blue)",
            args.path.display()
        );
        plot::speed_and_tilt(
            file,
            &title,
            &[
                ("refined", &Trace::of(&refined)),
                ("nominal", &Trace::of(&nominal)),
            ],
        )?;
    }
    if let Some(destination) = &destination {
        output::write_with(destination, |w| {
            let distances = refined.iter().any(|o| o.proximity.is_tagged());
            let mut csv = TrajectoryWriter::new(w, params.rate_hz, args.every.every, distances)?;
            refined.iter().try_for_each(|o| csv.row(&Row::from(o)))?;
            csv.finish().map(drop)
        })?;
    }
    print_json(&Report {
        rules: RulesFile::new(&inferred.rules, Some(&inferred.confidence)),
        fidelity,
    })
}
