//! Proximity rules scale the force, and only the force, while the tool is within their
//! threshold of a skeleton node of their type, read from the distances the waypoints were
//! tagged with; with velocity rules the largest deviation from 1 wins and nothing compounds.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]
mod common;
use common::*;
use knack_core::*;
use proptest::prelude::*;

/// A straight stroke of 0.6 m along +X, tagged with its distance to an edge node at x = 0.3
/// and a crossing at x = 0.45 (both on the stroke).
fn tagged_stroke() -> Path<1024> {
    let n = 300;
    Path::from_waypoints((0..=n).map(|i| {
        let x = 0.6 * i as f32 / n as f32;
        Waypoint {
            position: Vec3::new(x, 0.0, 0.0),
            orientation: down(),
            stroke: 0,
            segment: SegmentClass::Straight,
            proximity: Proximity {
                edge: (x - 0.3).abs(),
                crossing: (x - 0.45).abs(),
            },
        }
    }))
    .expect("valid path")
}

/// Mean speed of the samples whose x lies in `a..b`.
fn speed_in(out: &[Output], a: f32, b: f32) -> f32 {
    mean(
        out.iter()
            .filter(|o| (a..b).contains(&o.pose.position.x))
            .map(|o| o.speed),
    )
}

/// The winner the rules define, and which it is (0 the class's velocity factor, 1 the edge
/// rule, 2 the crossing rule): of the class's factor and each proximity factor whose node is
/// nearer than its threshold, the one farthest from 1, the first of equals.
fn expected_force_scale(class: f32, near: &[(f32, f32, f32)]) -> (f32, usize) {
    near.iter()
        .zip(1..)
        .filter(|&(&(_, within, d), _)| d < within)
        .fold((class, 0), |best, (&(f, _, _), which)| {
            if (f - 1.0).abs() > (best.0 - 1.0).abs() {
                (f, which)
            } else {
                best
            }
        })
}

fn factor() -> impl Strategy<Value = f32> {
    prop_oneof![0.1f32..=3.0, 0.5f32..=0.9, 1.1f32..=1.5, Just(1.0)]
}

proptest! {
    /// Invariant: for any velocity factor on the class, any two proximity rules (factor,
    /// threshold) and any tagged distances, the force's factor is the candidate farthest from 1,
    /// never a product of two; the winner's bit is set, a losing proximity rule's is not, and
    /// the class's rules keep theirs (they still act on the torque).
    #[test]
    fn the_largest_deviation_wins_and_rules_never_compound(
        velocity in factor(),
        edge in factor(),
        crossing in factor(),
        edge_within in 0.0f32..=1.0,
        crossing_within in 0.0f32..=1.0,
        d_edge in prop_oneof![0.0f32..=1.2, Just(f32::INFINITY)],
        d_crossing in prop_oneof![0.0f32..=1.2, Just(f32::INFINITY)],
        class in prop_oneof![Just(SegmentClass::Straight), Just(SegmentClass::Corner)],
    ) {
        let target = match class {
            SegmentClass::Straight => Target::Straight,
            SegmentClass::Corner => Target::Corner,
        };
        let set = RuleSet::new(&[
            Rule::new(RuleKind::VelocityScale, target, velocity),
            Rule::proximity(Target::Edge, edge, edge_within),
            Rule::proximity(Target::Crossing, crossing, crossing_within),
        ])
        .unwrap();
        let effect = set.effect(Some(class));
        let near = Proximity { edge: d_edge, crossing: d_crossing };
        let (scale, acted) = set.force_scale(&effect, &near);
        let (want, which) = expected_force_scale(
            velocity,
            &[(edge, edge_within, d_edge), (crossing, crossing_within, d_crossing)],
        );
        prop_assert_eq!(scale, want);
        prop_assert_eq!(acted.contains(0), velocity != 1.0, "velocity bit {:?}", acted);
        prop_assert_eq!(acted.contains(1), which == 1, "edge bit {:?}", acted);
        prop_assert_eq!(acted.contains(2), which == 2, "crossing bit {:?}", acted);
        // The torque's factor is the class's: no proximity rule reaches it.
        prop_assert_eq!(effect.effort_scale, velocity);
    }

    /// Invariant: a path refuses a negative or NaN node distance, names the waypoint, and
    /// takes any non-negative one, infinity (no node) included.
    #[test]
    fn a_path_takes_only_non_negative_distances(
        d in prop_oneof![-1.0f32..1.0, Just(f32::NAN), Just(f32::INFINITY), Just(-0.0)],
        crossing in any::<bool>(),
    ) {
        let mut path: Path<4> = Path::new();
        let mut w = Waypoint {
            position: Vec3::zeros(),
            orientation: down(),
            stroke: 0,
            segment: SegmentClass::Straight,
            proximity: Proximity::NONE,
        };
        path.push(w).unwrap();
        w.position.x = 0.01;
        if crossing { w.proximity.crossing = d } else { w.proximity.edge = d }
        let got = path.push(w);
        if d >= 0.0 {
            prop_assert!(got.is_ok());
        } else {
            prop_assert_eq!(got, Err(PathError::Proximity { index: 1 }));
        }
    }
}

/// Within the threshold of its node the tool settles at the factor times the nominal speed,
/// elsewhere at nominal, for factors drawn from the reference's two ranges and thresholds
/// from 20 to 80 mm.
#[test]
fn a_proximity_rule_scales_the_speed_near_its_node_only() {
    let path = tagged_stroke();
    let params = ControlParams::default();
    let nominal = params.nominal_speed();
    let mut draw = Fnv64::new();
    for case in 0..6u8 {
        draw.write(&[case]);
        let u = (draw.finish() % 10_000) as f32 / 10_000.0;
        let factor = if case % 2 == 0 {
            0.5 + 0.4 * u
        } else {
            1.1 + 0.4 * u
        };
        let within = 0.02 + 0.06 * u;
        let rules = RuleSet::new(&[Rule::proximity(Target::Edge, factor, within)]).unwrap();
        let out = run(&path, &rules, params, 400_000);
        assert!(out.last().unwrap().done, "case {case}: the run finishes");
        // Settled: 10 mm (two time constants at most) inside the reach, and well outside it.
        let near = speed_in(&out, 0.3 - within + 0.01, 0.3 + within - 0.01);
        let far = speed_in(&out, 0.05, 0.3 - within - 0.03);
        let settle = if within < 0.03 { 0.06 } else { 0.03 };
        assert!(
            (near / (factor * nominal) - 1.0).abs() < settle,
            "case {case}: factor {factor} within {within} m: {near} m/s near, want {}",
            factor * nominal
        );
        assert!(
            (far / nominal - 1.0).abs() < 0.01,
            "case {case}: {far} m/s away from the node, want {nominal}"
        );
        assert!(out
            .iter()
            .filter(|o| (o.pose.position.x - 0.3).abs() > within + 0.005)
            .all(|o| !o.rules_acted.contains(0)));
    }
}

/// A straight at 1.8× meets a proximity factor of 1.3 (smaller deviation) near the edge node and
/// 0.1 (larger) near the crossing: the speed stays 1.8× at the first, never 2.34× (compounded),
/// and drops to 0.1× at the second.
#[test]
fn with_a_velocity_rule_the_larger_deviation_sets_the_speed() {
    let path = tagged_stroke();
    let params = ControlParams::default();
    let nominal = params.nominal_speed();
    let rules = RuleSet::new(&[
        Rule::new(RuleKind::VelocityScale, Target::Straight, 1.8),
        Rule::proximity(Target::Edge, 1.3, 0.05),
        Rule::proximity(Target::Crossing, 0.1, 0.05),
    ])
    .unwrap();
    let out = run(&path, &rules, params, 2_000_000);
    assert!(out.last().unwrap().done);
    let at_edge = speed_in(&out, 0.27, 0.33);
    let at_crossing = speed_in(&out, 0.43, 0.47);
    assert!((at_edge / (1.8 * nominal) - 1.0).abs() < 0.02, "{at_edge}");
    assert!(
        (at_crossing / (0.1 * nominal) - 1.0).abs() < 0.05,
        "{at_crossing}"
    );
}

/// An untagged path (every distance infinite) runs bit for bit as it does with no proximity
/// rules, and so does a tagged one under proximity rules of target `none`.
#[test]
fn proximity_rules_without_a_node_change_nothing() {
    let path = tagged_stroke();
    let untagged: Path<1024> = Path::from_waypoints(path.waypoints().map(|w| Waypoint {
        proximity: Proximity::NONE,
        ..*w
    }))
    .unwrap();
    let params = ControlParams::default();
    let base = run(&untagged, &RuleSet::empty(), params, 400_000);
    let near = RuleSet::new(&[
        Rule::proximity(Target::Edge, 0.5, 1.0),
        Rule::proximity(Target::Crossing, 2.0, 1.0),
    ])
    .unwrap();
    let inactive = RuleSet::new(&[Rule::proximity(Target::None, 0.5, 1.0)]).unwrap();
    let poses = |o: &[Output]| o.iter().map(|o| o.pose).collect::<Vec<_>>();
    assert_eq!(poses(&run(&untagged, &near, params, 400_000)), poses(&base));
    assert_eq!(poses(&run(&path, &inactive, params, 400_000)), poses(&base));
}

#[test]
fn bad_proximity_rules_are_refused_with_the_rule_named() {
    let with =
        |rule: Rule| RuleSet::new(&[Rule::new(RuleKind::VelocityScale, Target::None, 1.0), rule]);
    let says = |rule: Rule| with(rule).unwrap_err().to_string();
    assert_eq!(
        says(Rule::proximity(Target::Straight, 0.7, 0.05)),
        "rule 1 (proximity_scale): target straight is not one of edge, crossing, none"
    );
    assert_eq!(
        says(Rule::new(RuleKind::VelocityScale, Target::Edge, 1.2)),
        "rule 1 (velocity_scale): target edge is not one of straight, corner, none"
    );
    for t in [-0.01, f32::NAN, 1.5, f32::INFINITY] {
        assert!(
            matches!(
                with(Rule::proximity(Target::Edge, 0.7, t)),
                Err(RuleError::Threshold { index: 1, .. })
            ),
            "threshold {t}"
        );
    }
    assert_eq!(
        says(Rule::proximity(Target::Crossing, 0.7, -0.01)),
        "rule 1 (proximity_scale): threshold -0.01 m is outside 0..=1 m"
    );
    let tilt = Rule {
        threshold: 0.05,
        ..Rule::new(RuleKind::OrientationOffset, Target::Corner, 0.1)
    };
    assert_eq!(
        says(tilt),
        "rule 1 (orientation_offset): threshold 0.05 given; only proximity_scale rules take one"
    );
    assert_eq!(
        says(Rule::proximity(Target::Edge, 3.5, 0.05)),
        "rule 1 (proximity_scale): value 3.5 is outside 0.1..=3"
    );
    assert!(matches!(
        RuleSet::new(&[
            Rule::proximity(Target::Edge, 0.7, 0.05),
            Rule::proximity(Target::Edge, 1.2, 0.02)
        ]),
        Err(RuleError::Duplicate {
            index: 1,
            first: 0,
            ..
        })
    ));
}

/// A slow proximity factor lengthens the time bound like a slow velocity rule does.
#[test]
fn a_slow_proximity_rule_counts_in_the_slowest_factor() {
    let rules = RuleSet::new(&[
        Rule::new(RuleKind::VelocityScale, Target::Straight, 0.8),
        Rule::proximity(Target::Crossing, 0.3, 0.05),
        Rule::proximity(Target::Edge, 0.2, 0.0),
    ])
    .unwrap();
    assert_eq!(rules.slowest_factor(), 0.3, "a reach of 0 never acts");
}
