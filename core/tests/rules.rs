//! Rules change execution where, and only where, their target class is found.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]
mod common;
use common::*;
use knack_core::*;

/// Settling margins, metres of station after a region starts (and before it ends).
const AFTER: f32 = 0.2;
const BEFORE: f32 = 0.03;

/// Mean of `f` over outputs whose body station is well inside region `class`.
fn region_mean(
    out: &[Output],
    path: &Path<1024>,
    starts: &[f32; 3],
    class: SegmentClass,
    f: impl Fn(&Output) -> f32,
) -> f32 {
    let total = path.length();
    let windows: Vec<(f32, f32)> = match class {
        SegmentClass::Straight => vec![
            (starts[0] + 0.1, starts[1] - BEFORE),
            (starts[2] + AFTER, total - 0.05),
        ],
        SegmentClass::Corner => vec![(starts[1] + AFTER, starts[2] - BEFORE)],
    };
    mean(
        out.iter()
            .step_by(7)
            .filter(|o| {
                let s = station(path, &o.pose.position).0;
                windows.iter().any(|&(a, b)| s > a && s < b)
            })
            .map(f),
    )
}

fn speeds(target: Target, k: f32) {
    let (path, starts) = straight_arc_straight();
    let params = ControlParams::default();
    let base = run(&path, &RuleSet::empty(), params, 400_000);
    let ruled = run(
        &path,
        &rules(&[(RuleKind::VelocityScale, target, k)]),
        params,
        400_000,
    );
    assert!(ruled.last().unwrap().done);
    for class in [SegmentClass::Straight, SegmentClass::Corner] {
        let nominal = region_mean(&base, &path, &starts, class, |o| o.speed);
        let got = region_mean(&ruled, &path, &starts, class, |o| o.speed);
        let expected = if matches!(
            (target, class),
            (Target::Straight, SegmentClass::Straight) | (Target::Corner, SegmentClass::Corner)
        ) {
            k * nominal
        } else {
            nominal
        };
        eprintln!("{target:?} x{k}: {class:?} speed {got:.5} (expected {expected:.5})");
        assert!(
            (got - expected).abs() / expected < 0.03,
            "{class:?}: {got} vs {expected}"
        );
    }
}

#[test]
fn velocity_rule_on_straights_scales_straight_speed_only() {
    speeds(Target::Straight, 1.8);
    speeds(Target::Straight, 0.4);
}

#[test]
fn velocity_rule_on_corners_scales_corner_speed_only() {
    speeds(Target::Corner, 0.5);
    speeds(Target::Corner, 2.5);
}

/// Angle between the tool axis and the untilted reference's tool axis.
fn tilt(o: &Output) -> f32 {
    angle_between(&o.pose.tool_axis(), &o.reference.tool_axis())
}

fn tilts(target: Target, theta: f32) {
    let (path, starts) = straight_arc_straight();
    let out = run(
        &path,
        &rules(&[(RuleKind::OrientationOffset, target, theta)]),
        ControlParams::default(),
        400_000,
    );
    for class in [SegmentClass::Straight, SegmentClass::Corner] {
        let got = region_mean(&out, &path, &starts, class, tilt);
        let on = matches!(
            (target, class),
            (Target::Straight, SegmentClass::Straight) | (Target::Corner, SegmentClass::Corner)
        );
        let expected = if on { theta.abs() } else { 0.0 };
        eprintln!("{target:?} {theta}: {class:?} tilt {got:.5} (expected {expected:.5})");
        assert!(
            (got - expected).abs() < 0.01,
            "{class:?}: {got} vs {expected}"
        );
    }
}

#[test]
fn orientation_rule_on_corners_tilts_corners_only() {
    tilts(Target::Corner, 0.3);
    tilts(Target::Corner, -0.5);
}

#[test]
fn orientation_rule_on_straights_tilts_straights_only() {
    tilts(Target::Straight, 0.2);
}

#[test]
fn positive_tilt_leans_the_spray_toward_travel() {
    let (path, _) = straight_arc_straight();
    let out = run(
        &path,
        &rules(&[(RuleKind::OrientationOffset, Target::Straight, 0.3)]),
        ControlParams::default(),
        20_000,
    );
    let o = out.iter().find(|o| o.pose.position.x > 0.2).unwrap();
    // Travel is +X and the untilted spray axis is -Z: leaning forward gives the axis a +X part.
    assert!(o.pose.tool_axis().x > 0.25, "{:?}", o.pose.tool_axis());
}

#[test]
fn inactive_rules_change_nothing() {
    let (path, _) = straight_arc_straight();
    let base = run(&path, &RuleSet::empty(), ControlParams::default(), 50_000);
    let none = run(
        &path,
        &rules(&[
            (RuleKind::VelocityScale, Target::None, 2.0),
            (RuleKind::OrientationOffset, Target::None, 0.4),
        ]),
        ControlParams::default(),
        50_000,
    );
    assert_eq!(base, none);
}

#[test]
fn each_class_gets_its_own_rules() {
    let r = rules(&[
        (RuleKind::VelocityScale, Target::Straight, 1.5),
        (RuleKind::VelocityScale, Target::Corner, 0.4),
        (RuleKind::OrientationOffset, Target::Straight, 0.1),
        (RuleKind::OrientationOffset, Target::Corner, -0.2),
    ]);
    let e = r.effect(Some(SegmentClass::Straight));
    assert_eq!(e.effort_scale, 1.5);
    assert!((e.tilt - 0.1).abs() < 1e-6);
    assert!(e.acted.contains(0) && e.acted.contains(2) && !e.acted.contains(1));
    let c = r.effect(Some(SegmentClass::Corner));
    assert_eq!((c.effort_scale, c.tilt), (0.4, -0.2));
    assert!(c.acted.contains(1) && c.acted.contains(3) && !c.acted.contains(0));
    assert_eq!(r.effect(None).effort_scale, 1.0);
    assert_eq!(r.effect(None).acted, RuleMask::default());
}

/// Invariant: no rule set reaches past a kind's range on any class. Every list of up to 8
/// rules drawn at random (kinds, targets, values across and beyond the ranges) is either
/// refused, or its effect on each class lies within the ranges; a second active rule of one
/// kind on one class is always refused, naming both.
#[test]
fn no_rule_set_passes_a_kinds_range() {
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    let mut next = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        seed
    };
    let kinds = [RuleKind::VelocityScale, RuleKind::OrientationOffset];
    let targets = [Target::Straight, Target::Corner, Target::None];
    for _ in 0..20_000 {
        let n = 1 + (next() % 8) as usize;
        let list: Vec<Rule> = (0..n)
            .map(|_| {
                let kind = kinds[(next() % 2) as usize];
                let (lo, hi) = kind.range();
                let u = (next() >> 40) as f32 / (1u64 << 24) as f32;
                Rule {
                    kind,
                    target: targets[(next() % 3) as usize],
                    value: lo - 0.1 + (hi - lo + 0.2) * u,
                    threshold: 0.0,
                }
            })
            .collect();
        let active = |i: usize| list[i].target != Target::None;
        let duplicate = (0..n).any(|j| {
            (0..j).any(|i| {
                active(j) && list[i].kind == list[j].kind && list[i].target == list[j].target
            })
        });
        match RuleSet::new(&list) {
            Ok(set) => {
                assert!(!duplicate, "{list:?} accepted");
                for class in [SegmentClass::Straight, SegmentClass::Corner] {
                    let e = set.effect(Some(class));
                    assert!((0.1..=3.0).contains(&e.effort_scale), "{list:?}: {e:?}");
                    assert!(e.tilt.abs() <= 0.6, "{list:?}: {e:?}");
                }
            }
            Err(RuleError::Duplicate { index, first, .. }) => {
                assert!(first < index && list[first].kind == list[index].kind);
            }
            Err(_) => {}
        }
    }
    let stacked = RuleSet::new(&[
        Rule {
            kind: RuleKind::OrientationOffset,
            target: Target::Straight,
            value: 0.6,
            threshold: 0.0,
        },
        Rule {
            kind: RuleKind::OrientationOffset,
            target: Target::Straight,
            value: 0.6,
            threshold: 0.0,
        },
    ]);
    assert_eq!(
        stacked.unwrap_err().to_string(),
        "rule 1 (orientation_offset): rule 0 already acts on straight; one rule per kind and target"
    );
}

#[test]
fn a_new_rule_set_takes_effect_whole_at_the_next_tick() {
    let (path, _) = straight_arc_straight();
    let a = RuleSet::empty();
    let b = rules(&[
        (RuleKind::VelocityScale, Target::Straight, 2.0),
        (RuleKind::OrientationOffset, Target::Straight, 0.2),
    ]);
    let mut c = Controller::at_start(ControlParams::default(), &path).unwrap();
    for _ in 0..3000 {
        assert_eq!(c.step(&path, &a).rules_acted.bits(), 0);
    }
    let switched = c.step(&path, &b);
    assert_eq!(switched.tick, 3001);
    assert_eq!(
        switched.rules_acted.bits(),
        0b11,
        "both rules act from the first tick"
    );
}

#[test]
fn invalid_rules_are_refused_with_the_rule_named() {
    let bad = |kind, value| {
        RuleSet::new(&[
            Rule {
                kind: RuleKind::VelocityScale,
                target: Target::Straight,
                value: 1.0,
                threshold: 0.0,
            },
            Rule {
                kind,
                target: Target::Corner,
                value,
                threshold: 0.0,
            },
        ])
    };
    assert!(matches!(
        bad(RuleKind::VelocityScale, 3.5),
        Err(RuleError::OutOfRange { index: 1, .. })
    ));
    assert!(matches!(
        bad(RuleKind::VelocityScale, 0.05),
        Err(RuleError::OutOfRange { index: 1, .. })
    ));
    assert!(matches!(
        bad(RuleKind::OrientationOffset, -0.7),
        Err(RuleError::OutOfRange { index: 1, .. })
    ));
    assert!(matches!(
        bad(RuleKind::OrientationOffset, f32::NAN),
        Err(RuleError::NotFinite { index: 1, .. })
    ));
    assert!(matches!(
        bad(RuleKind::VelocityScale, f32::INFINITY),
        Err(RuleError::NotFinite { index: 1, .. })
    ));
    let msg = bad(RuleKind::VelocityScale, 3.5).unwrap_err().to_string();
    assert_eq!(msg, "rule 1 (velocity_scale): value 3.5 is outside 0.1..=3");
    let many = [Rule {
        kind: RuleKind::VelocityScale,
        target: Target::None,
        value: 1.0,
        threshold: 0.0,
    }; MAX_RULES + 1];
    assert_eq!(
        RuleSet::new(&many),
        Err(RuleError::TooMany { max: MAX_RULES })
    );
}
