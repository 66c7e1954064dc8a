//! Random rules as in the reference implementation (docs/design.md): a velocity rule active with p = 2/3, factor
//! U(0.1, 0.9) or U(1.1, 3.0) half each; an orientation rule active with p = 1/2, tilt
//! ±U(0.1, 0.5) rad; each active rule targets straight or corner half each. On a part whose
//! skeleton has nodes, a proximity rule active with p = 1/2, targeting edge or crossing half
//! each (the type the part has, if it has one), threshold U(20, 80) mm, factor U(0.5, 0.9) or
//! U(1.1, 1.5) half each. Inactive rules are labelled class `none` with the neutral value
//! (1.0, 0.0, 1.0; threshold 0), and so is a rule that left no trace in its demonstration
//! ([`as_shown`], [`super::shown`]).

use knack_core::{Rule, RuleKind, Target};
use rand::Rng;

fn target(rng: &mut impl Rng) -> Target {
    if rng.random_bool(0.5) {
        Target::Straight
    } else {
        Target::Corner
    }
}

/// A proximity rule for a part with edge nodes and crossings as `nodes` says (`[edge,
/// crossing]` present), drawn from its own stream so that the other rules do not depend on it.
pub fn draw_proximity(rng: &mut impl Rng, nodes: [bool; 2]) -> Rule {
    let target = match nodes {
        [true, true] => Some(if rng.random_bool(0.5) {
            Target::Edge
        } else {
            Target::Crossing
        }),
        [true, false] => Some(Target::Edge),
        [false, true] => Some(Target::Crossing),
        [false, false] => None,
    };
    match target {
        Some(target) if rng.random_bool(0.5) => {
            let threshold = rng.random_range(0.02..0.08);
            let factor = if rng.random_bool(0.5) {
                rng.random_range(0.5..0.9)
            } else {
                rng.random_range(1.1..1.5)
            };
            Rule::proximity(target, factor, threshold)
        }
        _ => Rule::proximity(Target::None, 1.0, 0.0),
    }
}

/// One velocity rule and one orientation rule, in that order.
pub fn draw_rules(rng: &mut impl Rng) -> [Rule; 2] {
    let velocity = if rng.random_bool(2.0 / 3.0) {
        let value = if rng.random_bool(0.5) {
            rng.random_range(0.1..0.9)
        } else {
            rng.random_range(1.1..3.0)
        };
        Rule {
            kind: RuleKind::VelocityScale,
            target: target(rng),
            value,
            threshold: 0.0,
        }
    } else {
        Rule {
            kind: RuleKind::VelocityScale,
            target: Target::None,
            value: 1.0,
            threshold: 0.0,
        }
    };
    let orientation = if rng.random_bool(0.5) {
        let magnitude: f32 = rng.random_range(0.1..0.5);
        let value = if rng.random_bool(0.5) {
            magnitude
        } else {
            -magnitude
        };
        Rule {
            kind: RuleKind::OrientationOffset,
            target: target(rng),
            value,
            threshold: 0.0,
        }
    } else {
        Rule {
            kind: RuleKind::OrientationOffset,
            target: Target::None,
            value: 0.0,
            threshold: 0.0,
        }
    };
    [velocity, orientation]
}

/// The rules as their demonstration shows them, `acted` having bit `i` set where rule `i` acted
/// on some tick: a rule that acted on none is labelled class `none` with the neutral value.
/// Rules never compound, so a proximity rule is out-voted wherever a velocity rule deviates
/// from 1 as far or farther on the segments near its nodes (a straight rule hides a crossing
/// rule on a window whose strokes pass their crossings straight), and a corner rule never acts
/// on a part without corners; such a rule leaves no trace: without it the tool's poses are the
/// same to the bit, and no method could read it from the motion. The reference labels it
/// active (docs/design.md).
pub fn as_shown<const N: usize>(rules: [Rule; N], acted: u8) -> [Rule; N] {
    let mut shown = rules;
    for (i, rule) in shown.iter_mut().enumerate() {
        if rule.target != Target::None && acted & (1 << i) == 0 {
            *rule = inactive(*rule);
        }
    }
    shown
}

/// `rule` made inactive: class `none` with its kind's neutral value.
pub fn inactive(rule: Rule) -> Rule {
    Rule {
        target: Target::None,
        value: if rule.kind == RuleKind::OrientationOffset {
            0.0
        } else {
            1.0
        },
        threshold: 0.0,
        ..rule
    }
}

/// Whether the velocity rule of `[velocity, orientation, proximity]` can be out-voted on every
/// tick it acts on: the proximity rule is active and farther from 1, so it takes the force
/// wherever the tool is near its nodes, and the velocity rule then only scales the torque,
/// which changes nothing where the tool does not turn ([`super::shown`] runs it to know).
pub fn out_voted(rules: &[Rule; 3]) -> bool {
    let [velocity, _, proximity] = rules;
    velocity.target != Target::None
        && proximity.target != Target::None
        && (proximity.value - 1.0).abs() > (velocity.value - 1.0).abs()
}
