//! Transfer fidelity: rules drawn at random (as in the datasets: with a proximity rule when the
//! source is a window) are demonstrated on a source workpiece, inferred by the source family's
//! model, injected into a target workpiece's segmented path tagged with its distances to the
//! target's skeleton nodes; the refined run is compared with the target run under the true
//! rules: those the demonstration shows (a rule that acted on no tick of it, a proximity rule
//! out-voted everywhere by a velocity rule, left no trace and is not among them; the table
//! counts such trials).
//!
//! `cargo run --release -p knack-bench --bin transfer_fidelity -- MODELS_DIR TRIALS` (a
//! source family's model is `FAMILY_proximity.onnx` where that exists, else `FAMILY.onnx`)
//! prints, per (source, target) pair, the median and 90th percentile of speed RMSE (as a
//! fraction of nominal speed) and tilt RMSE (rad), and the share of trials within the targets
//! (5 % of nominal, 0.02 rad); each trial outside them is described on standard error.

use knack_core::{ControlParams, RuleKind, RuleSet, Target};
use knack_geometry::{workpiece, Family, Segmenter};
use knack_learning::dataset::{demonstrate, draw_proximity, draw_rules, shown as shown_rules};
use knack_learning::transfer::{fidelity, profile, transfer};
use knack_learning::RuleModel;
use knack_live::host_path;
use knack_live::simulate::simulate_all;
use rand::SeedableRng;
use std::path::PathBuf;

fn quantile(v: &mut [f32], q: f64) -> f32 {
    v.sort_by(f32::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let models = PathBuf::from(args.get(1).map_or("models", |s| s.as_str()));
    let trials: usize = args.get(2).map_or(Ok(20), |s| s.parse())?;
    let pairs = [
        (Family::Lshape, Family::Window),
        (Family::Window, Family::Lshape),
        (Family::Lshape, Family::Ushape),
        (Family::Lshape, Family::Tshape),
        (Family::Window, Family::Ushape),
        (Family::Window, Family::Tshape),
        // A window's crossings: where an inferred proximity rule acts.
        (Family::Window, Family::Window),
    ];
    let nominal = ControlParams::default().nominal_speed();
    println!("| source -> target | trials | speed RMSE / nominal (median, p90) | tilt RMSE rad (median, p90) | within both targets | rules with no trace in the demonstration |");
    println!("| --- | --- | --- | --- | --- | --- |");
    // Progress on a terminal only (indicatif draws nothing when standard error is piped).
    let bar = indicatif::ProgressBar::new((pairs.len() * trials) as u64);
    for (source, target) in pairs {
        // A family's model with the proximity head, where there is one (the window's).
        let with_head = models.join(format!("{}_proximity.onnx", source.name()));
        let model = RuleModel::load(&if with_head.exists() {
            with_head
        } else {
            models.join(format!("{}.onnx", source.name()))
        })?;
        let (mut speeds, mut tilts, mut ok, mut hidden) = (Vec::new(), Vec::new(), 0, 0);
        for trial in 0..trials {
            let seed = 1_000_000 + trial as u64;
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let [velocity, orientation] = draw_rules(&mut rng);
            let demo_part = workpiece(source, seed);
            let nodes = match source {
                Family::Window => demo_part.skeleton.counts().map(|n| n > 0),
                _ => [false; 2],
            };
            let mut near = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x9e37_79b9);
            let drawn = [velocity, orientation, draw_proximity(&mut near, nodes)];
            let demo_path = host_path(&Segmenter::default().tag(&demo_part.path()))?;
            let shown = demonstrate(
                &*demo_path,
                &RuleSet::new(&drawn)?,
                ControlParams::default(),
            )?;
            let demo = shown.samples;
            // What the demonstration shows is what can be transferred: a rule that left no
            // trace in it (a proximity rule out-voted everywhere, a velocity rule out-voted by
            // one where the tool does not turn) is not in the truth.
            let drawn_shown =
                shown_rules(&*demo_path, drawn, shown.acted, ControlParams::default())?;
            hidden += usize::from(drawn_shown != drawn);
            let truth = RuleSet::new(&drawn_shown)?;
            let new_part = workpiece(target, seed + 7);
            let new_path = host_path(&Segmenter::default().tag(&new_part.path()))?;
            let (inferred, refined) = transfer(
                &model,
                &demo,
                &demo_part.mesh,
                &*new_path,
                ControlParams::default(),
            )?;
            let reference = simulate_all(&*new_path, &truth, ControlParams::default(), None)?;
            let (s, t) = fidelity(&profile(&refined), &profile(&reference));
            let within = s / nominal <= 0.05 && t <= 0.02;
            ok += usize::from(within);
            if !within {
                let show = |rules: &[knack_core::Rule]| {
                    rules
                        .iter()
                        .map(|r| match r.kind {
                            RuleKind::ProximityScale if r.target != Target::None => {
                                let mm = r.threshold * 1000.0;
                                format!(
                                    "{:?} {:?} {:.3} within {mm:.0} mm",
                                    r.kind, r.target, r.value
                                )
                            }
                            _ => format!("{:?} {:?} {:.3}", r.kind, r.target, r.value),
                        })
                        .collect::<Vec<_>>()
                        .join(", ")
                };
                bar.suspend(|| eprintln!(
                    "outside the targets: {} -> {} seed {seed}: speed {:.4} of nominal, tilt {:.4} rad; true [{}], inferred [{}]",
                    source.name(),
                    target.name(),
                    s / nominal,
                    t,
                    show(&drawn_shown),
                    show(&inferred.rules)
                ));
            }
            speeds.push(s / nominal);
            tilts.push(t);
            bar.inc(1);
        }
        bar.suspend(|| {
            println!(
                "| {} -> {} | {trials} | {:.4}, {:.4} | {:.4}, {:.4} | {ok}/{trials} | {hidden} |",
                source.name(),
                target.name(),
                quantile(&mut speeds, 0.5),
                quantile(&mut speeds, 0.9),
                quantile(&mut tilts, 0.5),
                quantile(&mut tilts, 0.9)
            )
        });
    }
    bar.finish_and_clear();
    Ok(())
}
