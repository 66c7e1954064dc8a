//! The steady-state reading of straight-segment rules, against demonstrations the core made
//! with known rules on every family: its sign conventions are the core's.

use knack_core::{ControlParams, Rule, RuleKind, RuleSet, Target};
use knack_geometry::{workpiece, Family, Segmenter};
use knack_learning::dataset::demonstrate;
use knack_learning::features::{features, straight_steady_state};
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
    straight_steady_state(&features(&demo, Pace::of(&ControlParams::default()), &far))
}

fn rule(kind: RuleKind, target: Target, value: f32) -> Rule {
    Rule {
        kind,
        target,
        value,
        threshold: 0.0,
    }
}

/// Every reading given is within 0.002 of the rule. The window's straights settle at every
/// speed, the L-shape's at all but three times the nominal (where the tilt still swings and the
/// speed still climbs); this T-shape's short straights settle only in speed, below nominal.
#[test]
fn straight_rules_read_back_where_the_straights_settle() {
    use RuleKind::{OrientationOffset, VelocityScale};
    let mut given = 0;
    for family in [Family::Lshape, Family::Window, Family::Tshape] {
        for (k, theta) in [(2.9, 0.45), (0.3, -0.2), (1.6, 0.1), (0.8, -0.45)] {
            let read = reading(
                family,
                &[
                    rule(VelocityScale, Target::Straight, k),
                    rule(OrientationOffset, Target::Straight, theta),
                ],
            );
            eprintln!("{}: k {k}, tilt {theta}: read {read:?}", family.name());
            for (truth, read) in [k, theta].into_iter().zip(read) {
                if let Some(read) = read {
                    assert!(
                        (read - truth).abs() < 0.002,
                        "{}: {truth} read {read}",
                        family.name()
                    );
                    given += 1;
                }
            }
        }
    }
    assert!(given >= 15, "only {given} of 24 readings given");
}

#[test]
fn rules_on_corners_leave_the_straights_at_nominal() {
    use RuleKind::{OrientationOffset, VelocityScale};
    let [Some(speed), Some(tilt)] = reading(
        Family::Window,
        &[
            rule(VelocityScale, Target::Corner, 0.3),
            rule(OrientationOffset, Target::Corner, 0.4),
        ],
    ) else {
        panic!("the window's straights settle at nominal")
    };
    assert!((speed - 1.0).abs() < 0.002, "read {speed}");
    assert!(tilt.abs() < 0.002, "read {tilt}");
}

#[test]
fn no_reading_without_settled_straights() {
    assert_eq!(straight_steady_state(&[[0.1; FEATURES]; 3]), [None, None]);
    let mut swinging = [[0.0; FEATURES]; 8];
    for (i, f) in swinging.iter_mut().enumerate() {
        f[SPEED] = 1.0 + 0.1 * i as f32;
        f[LEAN] = 0.0;
    }
    let [speed, tilt] = straight_steady_state(&swinging);
    assert_eq!(
        speed, None,
        "speeds 1.0 to 1.7 of nominal are no steady state"
    );
    assert_eq!(tilt, Some(0.0));
}
