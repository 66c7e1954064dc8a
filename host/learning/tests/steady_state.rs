//! The steady-state reading of straight-segment rules, against demonstrations the core made
//! with known rules on every family: its sign conventions are the core's.

use knack_core::{ControlParams, Rule, RuleKind, RuleSet, Target};
use knack_geometry::{workpiece, Family, Segmenter};
use knack_learning::dataset::demonstrate;
use knack_learning::features::{
    features, proximity_steady_state, proximity_threshold, straight_steady_state, NodeReach,
};
use knack_learning::features::{Pace, FEATURES, LEAN, SPEED};
use knack_live::host_path;

fn reading(family: Family, rules: &[Rule]) -> [Option<f32>; 2] {
    let part = workpiece(family, 3);
    let path = host_path(&Segmenter::default().tag(&part.path())).unwrap();
    let demo = demonstrate(
        &*path,
        &RuleSet::new(rules).unwrap(),
        knack_core::ControlParams::default(),
    )
    .unwrap()
    .samples;
    let far = knack_geometry::skeleton::Skeleton::default();
    straight_steady_state(
        &features(&demo, Pace::of(&ControlParams::default()), &far),
        None,
    )
}

fn rule(kind: RuleKind, target: Target, value: f32) -> Rule {
    Rule {
        kind,
        target,
        value,
        threshold: 0.0,
    }
}

/// How close a reading must come, a fifth to a half of the network's error on straight rules
/// (MODELS.md): a speed factor within 0.01, a tilt within 0.01 rad. A fast demonstration's
/// short straights still climb the last thousandths to a fast rule's speed (an L-shape's arm at
/// 2.9 times the nominal reads 0.0065 low) and hold a small tilt's swings (a T-shape's at 1.6
/// times reads 0.004 rad high).
const WITHIN: [f32; 2] = [0.01, 0.01];

/// The straight readings of `family`'s demonstration with a straight velocity rule `k` and a
/// straight tilt `theta`, each checked within [`WITHIN`] where it is given.
fn checked_reading(family: Family, k: f32, theta: f32) -> [Option<f32>; 2] {
    use RuleKind::{OrientationOffset, VelocityScale};
    let read = reading(
        family,
        &[
            rule(VelocityScale, Target::Straight, k),
            rule(OrientationOffset, Target::Straight, theta),
        ],
    );
    eprintln!("{}: k {k}, tilt {theta}: read {read:?}", family.name());
    for ((truth, read), within) in [k, theta].into_iter().zip(read).zip(WITHIN) {
        if let Some(read) = read {
            let off = (read - truth).abs();
            assert!(off < within, "{}: {truth} read {read}", family.name());
        }
    }
    read
}

/// Every reading given is within [`WITHIN`] of the rule, and 20 of the 24 are given. The
/// window's straights settle at every speed, the L-shape's at all but three times the nominal
/// (where the tilt still swings); this T-shape's short straights settle in speed below three
/// times the nominal and in tilt in two of the four draws, its long transit at the nominal pace
/// left out of the reading.
#[test]
fn straight_rules_read_back_where_the_straights_settle() {
    let mut given = 0;
    for family in [Family::Lshape, Family::Window, Family::Tshape] {
        for (k, theta) in [(2.9, 0.45), (0.3, -0.2), (1.6, 0.1), (0.8, -0.45)] {
            given += checked_reading(family, k, theta).iter().flatten().count();
        }
    }
    assert!(given >= 20, "only {given} of 24 readings given");
}

/// Invariant: a straight rule drawn from the whole range an active rule has (factor 0.1 to 0.9
/// or 1.1 to 3, tilt ±0.1 to 0.5 rad) on a family whose transits run at the nominal pace and
/// orientation (a T-shape's back along the bar it painted, a window's between its bars) reads
/// back within [`WITHIN`] wherever it is given, and the speed is given for every factor below
/// nominal: the transit is not part of the plateau.
#[test]
fn a_transit_at_the_nominal_pace_does_not_pull_the_reading() {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(18);
    let mut slow = 0;
    for draw in 0..40 {
        let family = [
            Family::Tshape,
            Family::Window,
            Family::Ushape,
            Family::Lshape,
        ][draw % 4];
        let k = if rng.random_bool(0.5) {
            rng.random_range(0.1..0.9)
        } else {
            rng.random_range(1.1..3.0)
        };
        let theta = rng.random_range(0.1..0.5) * if rng.random_bool(0.5) { 1.0 } else { -1.0 };
        let read = checked_reading(family, k, theta);
        if k < 1.0 {
            assert!(read[0].is_some(), "{}: k {k} not read", family.name());
            slow += 1;
        }
    }
    assert!(slow >= 10, "only {slow} slow draws");
}

/// Invariant: where only corner rules act, the straights sit at the neutral values, which are
/// no straight rule's: no reading is given (the network's value stands).
#[test]
fn rules_on_corners_give_no_straight_reading() {
    use RuleKind::{OrientationOffset, VelocityScale};
    let read = reading(
        Family::Window,
        &[
            rule(VelocityScale, Target::Corner, 0.3),
            rule(OrientationOffset, Target::Corner, 0.4),
        ],
    );
    assert_eq!(read, [None, None], "read {read:?}");
}

#[test]
fn no_reading_without_settled_straights() {
    assert_eq!(
        straight_steady_state(&[[0.1; FEATURES]; 3], None),
        [None, None]
    );
    let mut swinging = [[0.0; FEATURES]; 8];
    for (i, f) in swinging.iter_mut().enumerate() {
        f[SPEED] = 1.0 + 0.1 * i as f32;
        f[LEAN] = 0.0;
    }
    let [speed, tilt] = straight_steady_state(&swinging, None);
    assert_eq!(
        speed, None,
        "speeds 1.0 to 1.7 of nominal are no steady state"
    );
    assert_eq!(tilt, None, "a lean of 0 is no straight rule's");
}

/// Invariant: a proximity rule drawn as the reference draws it (crossing or edge, threshold 20
/// to 80 mm, factor 0.5 to 0.9 or 1.1 to 1.5) on random windows, beside a straight velocity
/// rule a half of the time, reads back from the speed near its nodes wherever a reading is
/// given: within 0.015 for a crossing, 0.03 for an edge (a fifth and two fifths of the
/// network's factor MAE, 0.078: MODELS.md). Not every rule gives one: a short reach, a rule the
/// straights out-vote, an edge's reach around a frame corner (mostly corner and settling), a
/// window without crossings; 14 of these 30 do (9 crossings, 5 edges). Where a threshold
/// is read from where the speed changes (12 of the 14: two edges' zones are entered or left on
/// corners only), it is within 2 mm of the rule's.
#[test]
fn a_proximity_rule_reads_back_from_the_speed_near_its_nodes() {
    // A quarter of the network's threshold MAE (7.7 mm); these read within 1.2 mm.
    const THRESHOLD_WITHIN: f32 = 0.002;
    // Crossing, edge: an edge's zone is around a frame's corner, where a fast factor's speed
    // still climbs out of the corner's slow-down (these read up to 0.024 low).
    let factor_within = [0.015, 0.03];
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(19);
    let (mut given, mut thresholds) = (0, 0);
    for draw in 0..30u64 {
        let part = workpiece(Family::Window, 100 + draw);
        let node = [Target::Crossing, Target::Edge][draw as usize % 2];
        let factor = if rng.random_bool(0.5) {
            rng.random_range(0.5..0.9)
        } else {
            rng.random_range(1.1..1.5)
        };
        let threshold = rng.random_range(0.02..0.08);
        let k = match rng.random_range(0..4) {
            0 => rng.random_range(0.5..0.9),
            1 => rng.random_range(1.1..2.0),
            _ => 1.0,
        };
        let rules = [
            rule(RuleKind::VelocityScale, Target::Straight, k),
            Rule::proximity(node, factor, threshold),
        ];
        let path = host_path(&Segmenter::default().tag(&part.path())).unwrap();
        let robot = ControlParams::default();
        let demo = demonstrate(&*path, &RuleSet::new(&rules).unwrap(), robot)
            .unwrap()
            .samples;
        let f = features(&demo, Pace::of(&robot), &part.skeleton);
        // As `knack infer` reads it: the straights' speed from their own reading, away from
        // the reach, where a straight rule acts.
        let reach = NodeReach::of(node, threshold).unwrap();
        let straights = match straight_steady_state(&f, Some(reach))[0] {
            read if k != 1.0 => read.map(Some),
            _ => Some(None),
        };
        let read = straights.and_then(|s| proximity_steady_state(&f, reach, s));
        let within = straights
            .zip(read)
            .and_then(|(s, r)| proximity_threshold(&f, reach, r, s.unwrap_or(1.0)));
        eprintln!(
            "{node:?} {factor} within {threshold} beside straight {k}: read {read:?} {within:?}"
        );
        if let Some(read) = read {
            assert!(
                (read - factor).abs() < factor_within[draw as usize % 2],
                "{node:?}: {factor} read {read}"
            );
            given += 1;
        }
        if let Some(within) = within {
            assert!(
                (within - threshold).abs() < THRESHOLD_WITHIN,
                "{node:?}: threshold {threshold} read {within}"
            );
            thresholds += 1;
        }
    }
    assert!(given >= 12, "only {given} of 30 read");
    assert!(thresholds >= 11, "only {thresholds} of 30 thresholds read");
}

/// Invariant: the same readings on freeform frames, whose bars meet at any angle and whose
/// skeleton the features trace from the mesh alone (the physics is tagged from the plan), on
/// 24 frames with a rule drawn as the reference draws it, beside no straight rule: every
/// factor read within 0.015 (crossing) or 0.05 (edge: within 35 mm of a frame's corner the
/// zone is mostly the corner and the climb out of its slow-down, and fast factors read up to
/// 0.043 low), every threshold within 2 mm (these: 1.4); 21 factors and 17 thresholds read.
#[test]
fn a_proximity_rule_reads_back_on_oblique_frames() {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(23);
    let (mut frames, mut factors, mut thresholds) = (0, 0, 0);
    for seed in 0..400u64 {
        let part = workpiece(Family::Freeform, seed);
        let [edges, crossings] = part.skeleton.counts();
        if edges == 0 {
            continue;
        }
        let node = if crossings > 0 && rng.random_bool(0.5) {
            Target::Crossing
        } else {
            Target::Edge
        };
        let factor = if rng.random_bool(0.5) {
            rng.random_range(0.5..0.9)
        } else {
            rng.random_range(1.1..1.5)
        };
        let threshold = rng.random_range(0.02..0.08);
        let rules = [Rule::proximity(node, factor, threshold)];
        let path = host_path(&Segmenter::default().tag(&part.path())).unwrap();
        let robot = ControlParams::default();
        let demo = demonstrate(&*path, &RuleSet::new(&rules).unwrap(), robot)
            .unwrap()
            .samples;
        let skeleton = knack_learning::dataset::mesh_skeleton(&part.mesh);
        let f = features(&demo, Pace::of(&robot), &skeleton);
        let reach = NodeReach::of(node, threshold).unwrap();
        let read = proximity_steady_state(&f, reach, None);
        let within = read.and_then(|r| proximity_threshold(&f, reach, r, 1.0));
        eprintln!("frame {seed} {node:?} {factor:.3} within {threshold:.4}: {read:?} {within:?}");
        if let Some(read) = read {
            let bound = if node == Target::Crossing {
                0.015
            } else {
                0.05
            };
            assert!(
                (read - factor).abs() < bound,
                "{seed}: {factor} read {read}"
            );
            factors += 1;
        }
        if let Some(within) = within {
            assert!(
                (within - threshold).abs() < 0.002,
                "{seed}: {threshold} read {within}"
            );
            thresholds += 1;
        }
        frames += 1;
        if frames == 24 {
            break;
        }
    }
    eprintln!("{factors} factors and {thresholds} thresholds read of {frames}");
    assert_eq!(frames, 24);
    assert!(
        factors >= 18 && thresholds >= 14,
        "{factors} factors, {thresholds} thresholds"
    );
}
