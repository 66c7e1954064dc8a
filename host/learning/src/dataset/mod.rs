//! Dataset generation: random workpieces of a family, or the user's own parts ([`parts`]),
//! random rules, segment tags from the segmentation, demonstrations simulated by knack-core,
//! features, point clouds and labels, split 80/10/10 by object. Written as one `.npz` per split
//! plus `manifest.json` (docs/formats.md).
//!
//! Each object's work depends only on (seed, object index). Objects are made in parallel, a
//! batch at a time, and written in split order as each batch completes, so the files are
//! byte-identical for any thread count and memory does not grow with the count.

pub mod parts;
mod read;
mod robots;
mod rules;
mod write;

pub use parts::{generate_from, read_parts, Part, Parts, PartsSpec};
pub use read::{read_split, SplitData};
pub use robots::{column_ranges, Robots};
pub use rules::{as_shown, draw_proximity, draw_rules};
pub use write::{Summary, ARRAYS};

use rules::{inactive, out_voted};

use crate::features::{features, prepare, Pace, FEATURES};
use crate::recording::{Recorder, Recording};
use knack_core::{ControlParams, Path, Rule, RuleSet};
use knack_formats::Mesh;
use knack_formats::Sample;
use knack_geometry::skeleton::{Skeleton, SKELETON_CELL};
use knack_geometry::{workpiece, Cloud, CloudSpec, Family, Segmenter};
use knack_live::simulate::{simulate, SimulateError};
use knack_live::HostPath;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::path::Path as FsPath;

/// Version of the dataset layout and generator; bump on any change to what is written.
pub const GENERATOR_VERSION: u32 = 11;

/// What to generate.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct Spec {
    pub family: Family,
    pub count: usize,
    pub seed: u64,
    pub demos_per_object: usize,
    /// The robot the demonstrations are simulated on.
    pub robot: ControlParams,
    /// Each demonstration runs on a robot of its own, drawn around `robot` ([`Robots`]).
    pub vary_robot: bool,
    /// How each demonstration is recorded (the manifest's `recording`).
    #[serde(skip)]
    pub recording: Recording,
}

impl Spec {
    /// The robots the demonstrations run on.
    pub fn robots(&self) -> Robots {
        Robots {
            base: self.robot,
            varied: self.vary_robot,
        }
    }

    /// Workpieces the dataset draws.
    pub fn objects(&self) -> usize {
        objects_for(self.count, self.demos_per_object)
    }

    /// Demonstrations on object `index`.
    pub fn demos_on(&self, index: usize) -> usize {
        demos_on(self.count, self.demos_per_object, index)
    }
}

/// Objects that `count` demonstrations at `per` an object make.
fn objects_for(count: usize, per: usize) -> usize {
    count.div_ceil(per.max(1))
}

/// Demonstrations on object `index` when `count` are spread `per` an object.
fn demos_on(count: usize, per: usize, index: usize) -> usize {
    per.min(count.saturating_sub(index * per))
}

/// What the writer needs of a dataset to draw: its objects, each one, and what the manifest
/// says of where they came from. Every object depends only on the dataset and its index.
pub(crate) trait Draw: Sync {
    fn objects(&self) -> usize;
    fn demos_on(&self, index: usize) -> usize;
    fn seed(&self) -> u64;
    /// The robots the demonstrations are simulated on.
    fn robots(&self) -> Robots;
    fn recording(&self) -> Recording;
    fn object(&self, index: usize, cloud: &CloudSpec) -> Result<Object, DatasetError>;
    /// The manifest's `spec`, and any keys it adds (each object's part, for user parts), given
    /// the object indices of each split.
    fn describe(&self, splits: &[Vec<usize>; 3]) -> serde_json::Map<String, serde_json::Value>;
}

impl Draw for Spec {
    fn objects(&self) -> usize {
        Spec::objects(self)
    }

    fn demos_on(&self, index: usize) -> usize {
        Spec::demos_on(self, index)
    }

    fn seed(&self) -> u64 {
        self.seed
    }

    fn robots(&self) -> Robots {
        Spec::robots(self)
    }

    fn recording(&self) -> Recording {
        self.recording
    }

    fn object(&self, index: usize, cloud: &CloudSpec) -> Result<Object, DatasetError> {
        object(self, index, cloud)
    }

    fn describe(&self, _: &[Vec<usize>; 3]) -> serde_json::Map<String, serde_json::Value> {
        let mut keys = serde_json::Map::new();
        keys.insert("spec".into(), serde_json::json!(self));
        keys
    }
}

/// One demonstration: its features and its rules (velocity, orientation, proximity).
#[derive(Clone, Debug)]
pub struct Demo {
    pub features: Vec<[f32; FEATURES]>,
    pub rules: [Rule; 3],
}

/// One object: its cloud and its demonstrations.
#[derive(Clone, Debug)]
pub struct Object {
    pub cloud: Cloud,
    pub demos: Vec<Demo>,
}

#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    #[error("object {object}: {what}")]
    Object { object: usize, what: String },
    #[error(transparent)]
    Simulate(#[from] SimulateError),
    #[error(transparent)]
    Rules(#[from] knack_core::RuleError),
    #[error(transparent)]
    File(#[from] knack_formats::FileError),
    #[error(
        "{count} demonstrations at {per} per workpiece make {objects} workpiece(s); train, \
         validation and test need one each at least: raise --count or lower --demos-per-object"
    )]
    TooFewObjects {
        count: usize,
        per: usize,
        objects: usize,
    },
    #[error(
        "{count} demonstrations at {per} per object make {objects} object(s) for {parts} parts; \
         each part needs one at least: raise --count to {} or lower --demos-per-object",
        .parts * .per
    )]
    FewerObjectsThanParts {
        count: usize,
        per: usize,
        objects: usize,
        parts: usize,
    },
}

/// A seed for (dataset seed, object, stream) that does not collide across objects.
fn mix(seed: u64, object: usize, stream: u64) -> u64 {
    let mut z = seed
        ^ (object as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15)
        ^ stream.wrapping_mul(0xd1b5_4a32_d192_ed03);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Simulates `path` with `rules` on the robot `params` and returns the demonstration, every
/// tick recorded exactly, prepared for the features ([`prepare`]).
pub fn demonstrate<const N: usize>(
    path: &Path<N>,
    rules: &RuleSet,
    params: ControlParams,
) -> Result<Demonstration, SimulateError> {
    let exact = Recording::default().recorder(params.rate_hz, 0);
    demonstrate_recorded(path, rules, params, exact)
}

/// A demonstration's samples, and the rules that acted on some tick of it.
pub struct Demonstration {
    pub samples: Vec<Sample>,
    /// Bit `i` set: rule `i` of the set acted on a tick (`Output::rules_acted`).
    pub acted: u8,
}

/// [`demonstrate`], the samples taken and degraded by `recorder` before they are prepared.
pub fn demonstrate_recorded<const N: usize>(
    path: &Path<N>,
    rules: &RuleSet,
    params: ControlParams,
    mut recorder: Recorder,
) -> Result<Demonstration, SimulateError> {
    let dt = f64::from(params.dt());
    let (mut recorded, mut acted) = (Vec::new(), 0);
    simulate(path, rules, params, None, |o| {
        let tick = Sample {
            t: o.tick as f64 * dt,
            position: o.pose.position,
            orientation: o.pose.orientation,
        };
        acted |= o.rules_acted.bits();
        recorded.extend(recorder.record(tick));
    })?;
    Ok(Demonstration {
        samples: prepare(recorded, Pace::of(&params)).0,
        acted,
    })
}

/// The rules a demonstration of `drawn` on `path` by `params` shows, `acted` its bits
/// ([`Demonstration::acted`]): [`as_shown`], and a velocity rule out-voted by a proximity rule
/// on every tick of its class where the tool does not turn labelled none as well. Such a rule
/// still counts as acting there (it scales the torque, which is zero), but the run without it
/// has the same pose at every tick, to the bit; the two runs are compared only where a
/// proximity rule deviates farther from 1 than the velocity rule, the only case in which that
/// can happen (18 of 400 random window demonstrations: two more runs each).
pub fn shown<const N: usize>(
    path: &Path<N>,
    drawn: [Rule; 3],
    acted: u8,
    params: ControlParams,
) -> Result<[Rule; 3], DatasetError> {
    let shown = as_shown(drawn, acted);
    if !out_voted(&shown) {
        return Ok(shown);
    }
    let mut without = shown;
    without[0] = inactive(shown[0]);
    // Every tick's pose, bit for bit.
    let poses = |rules: &[Rule; 3]| -> Result<Vec<[u32; 7]>, DatasetError> {
        let mut poses = Vec::new();
        simulate(path, &RuleSet::new(rules)?, params, None, |o| {
            let (p, q) = (o.pose.position, o.pose.orientation.coords);
            poses.push([p.x, p.y, p.z, q.x, q.y, q.z, q.w].map(f32::to_bits));
        })?;
        Ok(poses)
    };
    Ok(if poses(&shown)? == poses(&without)? {
        without
    } else {
        shown
    })
}

/// Object `index` of the dataset: its workpiece, cloud and demonstrations.
pub fn object(spec: &Spec, index: usize, cloud_spec: &CloudSpec) -> Result<Object, DatasetError> {
    let fail = |what: String| DatasetError::Object {
        object: index,
        what,
    };
    let part = workpiece(spec.family, mix(spec.seed, index, 0));
    let tagged = Segmenter::default().tag(&part.path());
    let path = knack_live::host_path(&tagged).map_err(|e| fail(e.to_string()))?;
    let cloud = cloud_spec.cloud(&part.mesh, mix(spec.seed, index, 1));
    // Windows' and freeform frames' bars make edges and crossings: the reference draws
    // proximity rules for them (the other freeform parts have no skeleton; the other families
    // are zero-shot tests). The path is tagged from the generator's plan (the physics); the
    // features read the mesh's skeleton, as inference must.
    let nodes = match spec.family {
        Family::Window | Family::Freeform => part.skeleton.counts().map(|n| n > 0),
        _ => [false; 2],
    };
    let demos = demos(
        &path,
        &mesh_skeleton(&part.mesh),
        (spec.robots(), spec.recording),
        spec.demos_on(index),
        (spec.seed, index, nodes),
    )?;
    Ok(Object { cloud, demos })
}

/// The skeleton the features read: the mesh's, as [`Skeleton::of_mesh`] traces it; none
/// (every node far) where the mesh has none.
pub fn mesh_skeleton(mesh: &Mesh) -> Skeleton {
    Skeleton::of_mesh(mesh, SKELETON_CELL).unwrap_or_default()
}

/// `count` demonstrations on `path` of object `index` of the dataset seeded `seed`, by
/// `robots` as `recording` records them, each with rules drawn from the object's rule stream
/// in turn (a proximity rule, for a part with `nodes` of the types `[edge, crossing]`, from a
/// stream of its own), its recording noise from another and its robot, where they vary, from
/// a third (so the rules do not depend on either); the features read `skeleton`.
fn demos(
    path: &HostPath,
    skeleton: &Skeleton,
    (robots, recording): (Robots, Recording),
    count: usize,
    (seed, index, nodes): (u64, usize, [bool; 2]),
) -> Result<Vec<Demo>, DatasetError> {
    let mut rng = ChaCha8Rng::seed_from_u64(mix(seed, index, 2));
    let mut near = ChaCha8Rng::seed_from_u64(mix(seed, index, 6));
    let mut drawn = ChaCha8Rng::seed_from_u64(mix(seed, index, 7));
    let noise = mix(seed, index, 4);
    let fail = |what: String| DatasetError::Object {
        object: index,
        what,
    };
    (0..count)
        .map(|k| {
            let [velocity, orientation] = draw_rules(&mut rng);
            let rules = [velocity, orientation, draw_proximity(&mut near, nodes)];
            let set = RuleSet::new(&rules).map_err(|e| fail(e.to_string()))?;
            let robot = robots.next(&mut drawn).map_err(fail)?;
            let recorder = recording.recorder(robot.rate_hz, mix(noise, k, 5));
            let run = demonstrate_recorded(path, &set, robot, recorder).map_err(|e| {
                match robots.varied {
                    // A drawn robot is not in any file: name it.
                    true => fail(format!(
                        "demonstration {k}, rules {rules:?}, on the drawn robot {}: {e}",
                        serde_json::json!(robot)
                    )),
                    false => e.into(),
                }
            })?;
            Ok(Demo {
                features: features(&run.samples, Pace::of(&robot), skeleton),
                rules: shown(path, rules, run.acted, robot)?,
            })
        })
        .collect()
}

/// Generates the dataset into `out`; `progress` hears of each object's demonstrations as they
/// are made (from any thread).
pub fn generate(
    spec: &Spec,
    out: &FsPath,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Summary, DatasetError> {
    let objects = spec.objects();
    if objects < 3 {
        return Err(DatasetError::TooFewObjects {
            count: spec.count,
            per: spec.demos_per_object,
            objects,
        });
    }
    write::write_dataset(spec, &CloudSpec::default(), out, progress)
}

/// Object indices of each split, 80/10/10, shuffled by the seed; with three objects or more,
/// none is empty.
pub fn split(objects: usize, seed: u64) -> [Vec<usize>; 3] {
    use rand::seq::SliceRandom;
    let mut order: Vec<usize> = (0..objects).collect();
    order.shuffle(&mut ChaCha8Rng::seed_from_u64(mix(seed, usize::MAX, 3)));
    let train = (objects * 8)
        .div_ceil(10)
        .min(objects.saturating_sub(2))
        .max(objects.min(1));
    let val = ((objects - train) / 2).max(usize::from(objects - train >= 2));
    let (a, rest) = order.split_at(train);
    let (b, c) = rest.split_at(val.min(rest.len()));
    [a.to_vec(), b.to_vec(), c.to_vec()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splits_are_80_10_10_and_none_is_empty_from_three_objects() {
        for (n, sizes) in [
            (3, [1, 1, 1]),
            (5, [3, 1, 1]),
            (9, [7, 1, 1]),
            (10, [8, 1, 1]),
            (12, [10, 1, 1]),
            (200, [160, 20, 20]),
            (1000, [800, 100, 100]),
        ] {
            let s = split(n, 7);
            assert_eq!(s.clone().map(|v| v.len()), sizes, "{n} objects");
            let mut all: Vec<usize> = s.concat();
            all.sort();
            assert_eq!(all, (0..n).collect::<Vec<_>>());
        }
    }

    /// The generator's demonstration of `rules` on `path`, recorded exactly.
    fn demonstration(path: &knack_live::HostPath, rules: &[Rule; 3]) -> Demonstration {
        let set = RuleSet::new(rules).unwrap();
        demonstrate(path, &set, ControlParams::default()).unwrap()
    }

    /// Asserts what a label promises: the rules as shown make the same demonstration, to the
    /// bit, as the rules drawn. `all_ticks`: also that its bits are those of every tick's
    /// `rules_acted` (a second run).
    fn assert_shown_as_run(
        path: &knack_live::HostPath,
        drawn: [Rule; 3],
        all_ticks: bool,
    ) -> [Rule; 3] {
        let demo = demonstration(path, &drawn);
        if all_ticks {
            let set = RuleSet::new(&drawn).unwrap();
            let run =
                knack_live::simulate::simulate_all(path, &set, ControlParams::default(), None);
            let acted = run.unwrap().iter().fold(0, |m, o| m | o.rules_acted.bits());
            assert_eq!(demo.acted, acted);
        }
        let shown = shown(path, drawn, demo.acted, ControlParams::default()).unwrap();
        if shown != drawn {
            let same = demonstration(path, &shown).samples == demo.samples;
            assert!(
                same,
                "{drawn:?} shown as {shown:?} makes another demonstration"
            );
        }
        shown
    }

    #[test]
    fn a_label_leaves_out_only_rules_without_a_trace_in_the_run() {
        // Invariant: see assert_shown_as_run. Windows, every rule kind drawn at random, 60
        // demonstrations: some proximity rules are out-voted everywhere and some act, or the
        // test proves nothing.
        let (mut hidden, mut acting) = (0, 0);
        for index in 0..6 {
            let part = workpiece(Family::Window, mix(3, index, 0));
            let path = knack_live::host_path(&Segmenter::default().tag(&part.path())).unwrap();
            let nodes = part.skeleton.counts().map(|n| n > 0);
            let (mut rng, mut near) = (
                ChaCha8Rng::seed_from_u64(index as u64),
                ChaCha8Rng::seed_from_u64(100 + index as u64),
            );
            for k in 0..10 {
                let [v, o] = draw_rules(&mut rng);
                let drawn = [v, o, draw_proximity(&mut near, nodes)];
                let shown = assert_shown_as_run(&path, drawn, k == 0);
                assert_eq!(shown[1], drawn[1], "a window has both classes");
                match (drawn[2].target, shown[2].target) {
                    (knack_core::Target::None, _) => {}
                    (_, knack_core::Target::None) => hidden += 1,
                    _ => acting += 1,
                }
            }
        }
        assert!(hidden > 0 && acting > 0, "hidden {hidden}, acting {acting}");
        eprintln!("proximity rules: {hidden} without a trace, {acting} acting");
    }

    #[test]
    fn an_out_voted_velocity_rule_is_labelled_by_its_trace() {
        // Invariant: a velocity rule out-voted by a farther proximity rule is labelled none
        // exactly when the run without it is the same to the bit. Windows with a corner slow-
        // down under 1.4x near every edge or crossing node within 20 to 80 mm, and a tilt or
        // none: some such rules leave no trace (the tool never turns on a corner that is all
        // near an edge node) and some do, or the test proves nothing.
        use knack_core::{RuleKind, Target};
        use rand::Rng;
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let (mut hidden, mut kept) = (0, 0);
        for index in 0..16 {
            let part = workpiece(Family::Window, 1000 + index);
            let path = knack_live::host_path(&Segmenter::default().tag(&part.path())).unwrap();
            let velocity = Rule::new(
                RuleKind::VelocityScale,
                Target::Corner,
                rng.random_range(0.65..0.95),
            );
            let tilt = match rng.random_bool(0.5) {
                true => Rule::new(RuleKind::OrientationOffset, Target::Straight, -0.2),
                false => Rule::new(RuleKind::OrientationOffset, Target::None, 0.0),
            };
            let crossings = part.skeleton.counts()[1] > 0;
            let node = match index % 2 == 1 && crossings {
                true => Target::Crossing,
                false => Target::Edge,
            };
            let near = Rule::proximity(node, 1.4, rng.random_range(0.02..0.08));
            let drawn = [velocity, tilt, near];
            let shown = assert_shown_as_run(&path, drawn, false);
            assert_eq!(shown[2], near, "the proximity rule acts");
            // Independently of the label's own check: every tick's output, from another run.
            let run = |rules: &[Rule; 3]| {
                let set = RuleSet::new(rules).unwrap();
                let run = knack_live::simulate::simulate_all(&path, &set, Default::default(), None);
                run.unwrap().iter().map(|o| o.pose).collect::<Vec<_>>()
            };
            let same = run(&[inactive(velocity), tilt, near]) == run(&drawn);
            assert_eq!(shown[0].target == Target::None, same, "{drawn:?}");
            match same {
                true => hidden += 1,
                false => kept += 1,
            }
        }
        assert!(hidden > 0 && kept > 0, "hidden {hidden}, kept {kept}");
        eprintln!("out-voted velocity rules: {hidden} without a trace, {kept} with one");
    }

    #[test]
    fn a_corner_rule_on_a_stroke_without_corners_is_labelled_none() {
        // A straight stroke (a freeform part can have no corner): corner rules of either kind
        // never act and are labelled none with their neutral value; straight ones are kept.
        use knack_core::{Proximity, Quat, RuleKind, SegmentClass, Target, Vec3, Waypoint};
        let down = Quat::from_axis_angle(&Vec3::x_axis(), std::f32::consts::PI);
        let straight: Vec<Waypoint> = (0..100)
            .map(|i| Waypoint {
                position: Vec3::new(0.002 * i as f32, 0.0, 0.1),
                orientation: down,
                stroke: 0,
                segment: SegmentClass::Straight,
                proximity: Proximity::NONE,
            })
            .collect();
        let path = knack_live::host_path(&straight).unwrap();
        let rule = |kind, target, value| Rule {
            kind,
            target,
            value,
            threshold: 0.0,
        };
        let none = Rule::proximity(Target::None, 1.0, 0.0);
        let (v, o) = (RuleKind::VelocityScale, RuleKind::OrientationOffset);
        let shown = assert_shown_as_run(
            &path,
            [
                rule(v, Target::Corner, 0.5),
                rule(o, Target::Corner, 0.3),
                none,
            ],
            true,
        );
        assert_eq!(
            shown,
            [rule(v, Target::None, 1.0), rule(o, Target::None, 0.0), none]
        );
        let drawn = [
            rule(v, Target::Straight, 0.5),
            rule(o, Target::Corner, -0.3),
            none,
        ];
        let shown = assert_shown_as_run(&path, drawn, true);
        assert_eq!(shown, [drawn[0], rule(o, Target::None, 0.0), none]);
    }
}
