//! Answers against pose, pace and a wrongly declared robot (MODELS.md, "Pose and pace").
//!
//! `cargo run --release -p knack-bench --bin invariance -- MODEL.onnx FAMILY COUNT [ROBOT.toml]`
//!
//! COUNT demonstrations on workpieces of FAMILY no data set used (seeds from 900,000), with
//! rules drawn as in the data sets, simulated by the core on the robot (default: the default
//! robot) at every tick. Each is inferred as recorded, then again: replayed at 0.25×, 0.5×, 2×
//! and 4× against a robot that much faster; in the named poses and in 8 poses drawn
//! uniformly from SO(3) (translated up to 20 m, the tool rolled); recorded from 0.5, 1 and 2 mm
//! along the path (where the 4 mm feature steps fall); and with the robot's nominal
//! speed declared 20 % low and high. Per variant the table gives the share of demonstrations
//! whose two classes equal the as-recorded answer, the largest and the 95th-percentile
//! difference of each value from it, and the class accuracy and active-rule MAE against the
//! truth.

use knack_core::{ControlParams, Rule, RuleSet, Target};
use knack_formats::{Mesh, Sample};
use knack_geometry::{workpiece, Family, Segmenter};
use knack_learning::dataset::{as_shown, draw_rules};
use knack_learning::features::Pace;
use knack_learning::scene::{retimed, ScenePose};
use knack_learning::transfer::samples;
use knack_learning::{Inference, RuleModel};
use knack_live::host_path;
use knack_live::simulate::simulate_all;
use rand::SeedableRng;
use std::path::PathBuf;

/// One way of presenting a demonstration to the model.
struct Variant {
    name: String,
    pace: f64,
    declared: f32,
    pose: ScenePose,
    /// Path the recording misses at its start, metres.
    late: f64,
}

fn variants() -> Vec<Variant> {
    let plain = |name: &str, pace: f64, declared: f32| Variant {
        name: name.into(),
        pace,
        declared,
        pose: ScenePose::default(),
        late: 0.0,
    };
    let mut v = vec![plain("as recorded", 1.0, 1.0)];
    for k in [0.25, 0.5, 2.0, 4.0] {
        v.push(plain(&format!("pace {k}×"), k, 1.0));
    }
    for (name, pose) in ScenePose::named() {
        v.push(Variant {
            name,
            pace: 1.0,
            declared: 1.0,
            pose,
            late: 0.0,
        });
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(17);
    for i in 0..8 {
        v.push(Variant {
            name: format!("SO(3) draw {i}, moved, rolled"),
            pace: 1.0,
            declared: 1.0,
            pose: ScenePose::uniform(&mut rng),
            late: 0.0,
        });
    }
    for mm in [0.5, 1.0, 2.0] {
        v.push(Variant {
            late: mm * 1e-3,
            ..plain(&format!("recording starts {mm} mm later"), 1.0, 1.0)
        });
    }
    v.push(plain("nominal declared −20 %", 1.0, 0.8));
    v.push(plain("nominal declared +20 %", 1.0, 1.2));
    v
}

fn infer(
    model: &RuleModel,
    demo: &[Sample],
    mesh: &Mesh,
    robot: &ControlParams,
    v: &Variant,
) -> anyhow::Result<Inference> {
    let pace = Pace::of(robot).faster(v.pace as f32 * v.declared);
    let demo = v.pose.samples(&retimed(started_late(demo, v.late), v.pace));
    Ok(model.infer_demonstration(&demo, &v.pose.mesh(mesh), pace)?)
}

/// `demo` from its first sample at least `late` metres along its path.
fn started_late(demo: &[Sample], late: f64) -> &[Sample] {
    let mut travelled = 0.0;
    let start = demo
        .windows(2)
        .position(|w| {
            travelled += (w[1].position - w[0].position).map(f64::from).norm();
            travelled >= late
        })
        .map_or(0, |i| i + usize::from(late > 0.0));
    &demo[start..]
}

fn quantile(mut v: Vec<f32>, q: f64) -> f32 {
    v.sort_by(f32::total_cmp);
    v.get(((v.len().max(1) - 1) as f64 * q).round() as usize)
        .copied()
        .unwrap_or(0.0)
}

/// Per variant: the answers, one per demonstration.
type Answers = Vec<Vec<Vec<Rule>>>;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let usage = "usage: invariance MODEL.onnx FAMILY COUNT [ROBOT.toml]";
    let model = RuleModel::load(&PathBuf::from(
        args.get(1).ok_or_else(|| anyhow::anyhow!(usage))?,
    ))?;
    let family = Family::ALL
        .into_iter()
        .find(|f| Some(f.name()) == args.get(2).map(String::as_str))
        .ok_or_else(|| anyhow::anyhow!(usage))?;
    let count: usize = args.get(3).ok_or_else(|| anyhow::anyhow!(usage))?.parse()?;
    let robot = match args.get(4) {
        Some(file) => knack_formats::read_robot(&PathBuf::from(file))?,
        None => ControlParams::default(),
    };
    let variants = variants();
    let mut answers: Answers = vec![Vec::new(); variants.len()];
    let mut truths = Vec::new();
    for i in 0..count {
        let seed = 900_000 + i as u64;
        let truth = draw_rules(&mut rand_chacha::ChaCha8Rng::seed_from_u64(seed));
        let part = workpiece(family, seed);
        let path = host_path(&Segmenter::default().tag(&part.path()))?;
        let run = simulate_all(&*path, &RuleSet::new(&truth)?, robot, None)?;
        let demo = samples(&run, robot.rate_hz);
        // The rules the demonstration shows (a corner rule on a part without corners is none).
        let acted = run.iter().fold(0, |m, o| m | o.rules_acted.bits());
        let truth = as_shown(truth, acted);
        for (k, v) in variants.iter().enumerate() {
            answers[k].push(infer(&model, &demo, &part.mesh, &robot, v)?.rules);
        }
        truths.push(truth);
    }
    println!(
        "{} model on {count} {} demonstrations, robot {} ({:.3} m/s)",
        model.family(),
        family.name(),
        args.get(4).map_or("default", |s| s.as_str()),
        robot.nominal_speed()
    );
    println!("| variant | classes as recorded | velocity Δ max / p95 | tilt Δ max / p95 rad | class accuracy | velocity MAE | tilt MAE rad |");
    println!("| --- | --- | --- | --- | --- | --- | --- |");
    for (v, got) in variants.iter().zip(&answers) {
        let same = got
            .iter()
            .zip(&answers[0])
            .filter(|(a, b)| a[0].target == b[0].target && a[1].target == b[1].target)
            .count();
        let delta = |k: usize| -> Vec<f32> {
            got.iter()
                .zip(&answers[0])
                .map(|(a, b)| (a[k].value - b[k].value).abs())
                .collect()
        };
        let right = got
            .iter()
            .zip(&truths)
            .map(|(a, t)| {
                usize::from(a[0].target == t[0].target) + usize::from(a[1].target == t[1].target)
            })
            .sum::<usize>();
        let mae = |k: usize| {
            let active: Vec<f32> = got
                .iter()
                .zip(&truths)
                .filter(|(_, t)| t[k].target != Target::None)
                .map(|(a, t)| (a[k].value - t[k].value).abs())
                .collect();
            active.iter().sum::<f32>() / active.len().max(1) as f32
        };
        let (dv, dt) = (delta(0), delta(1));
        println!(
            "| {} | {}/{count} | {:.4} / {:.4} | {:.4} / {:.4} | {:.3} | {:.4} | {:.4} |",
            v.name,
            same,
            quantile(dv.clone(), 1.0),
            quantile(dv, 0.95),
            quantile(dt.clone(), 1.0),
            quantile(dt, 0.95),
            right as f64 / (2 * count) as f64,
            mae(0),
            mae(1)
        );
    }
    Ok(())
}
