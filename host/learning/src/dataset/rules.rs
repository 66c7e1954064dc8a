//! Random rules as in the reference implementation (docs/design.md): a velocity rule active with p = 2/3, factor
//! U(0.1, 0.9) or U(1.1, 3.0) half each; an orientation rule active with p = 1/2, tilt
//! ±U(0.1, 0.5) rad; each active rule targets straight or corner half each. Inactive rules are
//! labelled class `none` with the neutral value (1.0, 0.0).

use knack_core::{Rule, RuleKind, Target};
use rand::Rng;

fn target(rng: &mut impl Rng) -> Target {
    if rng.random_bool(0.5) {
        Target::Straight
    } else {
        Target::Corner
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
