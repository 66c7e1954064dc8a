//! Path following with no rules.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]
mod common;
use common::*;
use knack_core::*;

/// Cross-track error bounds, metres. Pure pursuit cuts a 90° bend by design: measured 3.8 mm
/// at the bend; the overshoot after it has decayed to 0.041 mm (bound 0.05) once the tool is 100 mm past.
const CORNER_BOUND: f32 = 0.004;
const STRAIGHT_BOUND: f32 = 0.000_05;
const SETTLE_DISTANCE: f32 = 0.1;

#[test]
fn tracks_an_l_path_within_the_stated_bound() {
    let arm = 0.3;
    let path = l_path(arm);
    let out = run(&path, &RuleSet::empty(), ControlParams::default(), 60_000);
    let last = out.last().unwrap();
    assert!(
        last.done,
        "never finished: ended at {:?}",
        last.pose.position
    );
    assert!((last.pose.position - Vec3::new(arm, arm, 0.0)).norm() < 0.001);
    let mut worst_corner = 0.0f32;
    let mut worst_straight = 0.0f32;
    for o in out.iter().step_by(5) {
        let (s, d) = station(&path, &o.pose.position);
        worst_corner = worst_corner.max(d);
        if (s - arm).abs() > SETTLE_DISTANCE {
            worst_straight = worst_straight.max(d);
        }
    }
    eprintln!("cross-track: worst {worst_corner:.6} m, straights {worst_straight:.6} m");
    assert!(worst_corner < CORNER_BOUND, "cross-track {worst_corner} m");
    assert!(
        worst_straight < STRAIGHT_BOUND,
        "straight cross-track {worst_straight} m"
    );
}

#[test]
fn nominal_speed_is_the_reference_value() {
    let (path, starts) = straight_arc_straight();
    let out = run(&path, &RuleSet::empty(), ControlParams::default(), 100_000);
    let speed = mean(
        out.iter()
            .filter(|o| {
                let s = station(&path, &o.pose.position).0;
                s > 0.1 && s < starts[1] - 0.05
            })
            .map(|o| o.speed),
    );
    assert!((speed - 0.04).abs() < 0.0004, "speed {speed}");
}

#[test]
fn rate_changes_steady_state_speed_by_less_than_one_percent() {
    let path = l_path(0.4);
    let speed_at = |rate_hz| {
        let params = ControlParams {
            rate_hz,
            ..ControlParams::default()
        };
        let out = run(&path, &RuleSet::empty(), params, 400_000);
        mean(
            out.iter()
                .filter(|o| o.pose.position.x > 0.1 && o.pose.position.x < 0.3)
                .map(|o| o.speed),
        )
    };
    let (slow, fast) = (speed_at(20), speed_at(1000));
    eprintln!("steady-state speed: 20 Hz {slow}, 1 kHz {fast}");
    assert!(((slow - fast) / fast).abs() < 0.01);
}

#[test]
fn strokes_run_in_order_with_transits_between() {
    let mut path: Path<256> = Path::new();
    for (stroke, y) in [(3u16, 0.0f32), (7, 0.05), (9, 0.10)] {
        for i in 0..=40 {
            let position = Vec3::new(i as f32 * SPACING, y, 0.0);
            path.push(Waypoint {
                position,
                orientation: down(),
                stroke,
                segment: SegmentClass::Straight,
                proximity: Proximity::NONE,
            })
            .unwrap();
        }
    }
    assert_eq!(path.stroke_count(), 3);
    let out = run(&path, &RuleSet::empty(), ControlParams::default(), 100_000);
    assert!(out.last().unwrap().done);
    let mut order = vec![];
    for o in &out {
        if o.segment.is_some() && order.last() != Some(&o.stroke) {
            order.push(o.stroke);
        }
    }
    assert_eq!(order, vec![3, 7, 9]);
    let transit_ticks = out
        .iter()
        .filter(|o| o.segment.is_none() && !o.done)
        .count();
    assert!(transit_ticks > 1000, "transits: {transit_ticks} ticks");
    // During transits no rule acts, even with rules that would.
    let r = rules(&[(RuleKind::VelocityScale, Target::Straight, 2.0)]);
    let out = run(&path, &r, ControlParams::default(), 100_000);
    assert!(out
        .iter()
        .filter(|o| o.segment.is_none())
        .all(|o| o.rules_acted == RuleMask::default()));
}

#[test]
fn an_empty_path_holds_the_start_pose() {
    let path: Path<4> = Path::new();
    let start = Pose {
        position: Vec3::new(0.1, 0.2, 0.3),
        orientation: down(),
    };
    let mut c = Controller::new(ControlParams::default(), start).unwrap();
    for _ in 0..1000 {
        let o = c.step(&path, &RuleSet::empty());
        assert!(o.done);
        assert!((o.pose.position - start.position).norm() < 1e-6);
    }
}

#[test]
fn a_new_path_starts_with_a_transit_from_where_the_body_is() {
    let a = l_path(0.1);
    let mut b: Path<64> = Path::new();
    for i in 0..=20 {
        b.push(Waypoint {
            position: Vec3::new(0.0, 0.2, i as f32 * SPACING),
            orientation: down(),
            stroke: 0,
            segment: SegmentClass::Corner,
            proximity: Proximity::NONE,
        })
        .unwrap();
    }
    let mut c = Controller::at_start(ControlParams::default(), &a).unwrap();
    for _ in 0..2000 {
        c.step(&a, &RuleSet::empty());
    }
    let first = c.step(&b, &RuleSet::empty());
    assert_eq!(
        first.segment, None,
        "a swapped-in path begins with a transit"
    );
    let mut last = first;
    for _ in 0..100_000 {
        last = c.step(&b, &RuleSet::empty());
        if last.done {
            break;
        }
    }
    assert!(last.done);
    assert!((last.pose.position - Vec3::new(0.0, 0.2, 0.04)).norm() < 0.001);
}

/// Invariant: a velocity rule's factor is the steady speed's factor on any robot, damped by
/// its body alone or by a D gain as well: factors across the rule's range, on the default
/// robot and on a damped paint-line robot (kd_linear 120 beside a body damping of 40).
#[test]
fn a_velocity_rule_scales_the_steady_speed_by_its_factor_on_any_robot() {
    let path = l_path(1.0);
    let paint_line = ControlParams {
        lookahead: 0.05,
        kp_linear: 1600.0,
        kd_linear: 120.0,
        kp_angular: 60.0,
        kd_angular: 2.0,
        body: RigidBody {
            mass: 8.0,
            inertia: [0.4, 0.4, 0.2],
            linear_damping: 40.0,
            angular_damping: 4.0,
        },
        ..ControlParams::default()
    };
    for robot in [ControlParams::default(), paint_line] {
        for k in [0.3, 1.8, 3.0] {
            let rules = RuleSet::new(&[Rule {
                kind: RuleKind::VelocityScale,
                target: Target::Straight,
                value: k,
                threshold: 0.0,
            }])
            .unwrap();
            let out = run(&path, &rules, robot, 1_000_000);
            let speed = mean(
                out.iter()
                    .filter(|o| o.pose.position.x > 0.75 && o.pose.position.x < 0.9)
                    .filter(|o| o.pose.position.y.abs() < 1e-3)
                    .map(|o| o.speed),
            );
            let expected = k * robot.nominal_speed();
            assert!(
                ((speed - expected) / expected).abs() < 0.005,
                "kd_linear {}: ×{k} gave {speed} m/s, expected {expected}",
                robot.kd_linear
            );
        }
    }
}

/// A velocity rule changes how fast the tool goes, not how its tilt rings: a tilt stepped on
/// from rest overshoots by the fraction M = exp(−π ζ / √(1 − ζ²)) of a second-order mode with
/// ζ = (c + kd) / (2 √(kp I)) at every factor from 1 to 3 (before 0.9 the factor raised the
/// stiffness alone and a ×3 rule rang with ζ / √3: 43 % instead of 21 % on the default robot).
#[test]
fn a_velocity_rule_keeps_the_tilts_overshoot() {
    let path = l_path(0.5);
    let paint_line = ControlParams {
        kp_angular: 60.0,
        kd_angular: 2.0,
        body: RigidBody {
            inertia: [0.4, 0.4, 0.2],
            ..RigidBody::default()
        },
        ..ControlParams::default()
    };
    let tilt = 0.4;
    for robot in [ControlParams::default(), paint_line] {
        let damping = robot.body.angular_damping + robot.kd_angular;
        let zeta = damping / (2.0 * (robot.kp_angular * robot.body.inertia[0]).sqrt());
        let expected = (-core::f32::consts::PI * zeta / (1.0 - zeta * zeta).sqrt()).exp();
        for k in [1.0, 1.8, 3.0] {
            let rules = rules(&[
                (RuleKind::VelocityScale, Target::Straight, k),
                (RuleKind::OrientationOffset, Target::Straight, tilt),
            ]);
            let out = run(&path, &rules, robot, 4_000);
            let peak = out
                .iter()
                .map(|o| angle_between(&o.pose.tool_axis(), &o.reference.tool_axis()))
                .fold(0.0, f32::max);
            let overshoot = (peak - tilt) / tilt;
            assert!(
                (overshoot - expected).abs() < 0.03,
                "ζ {zeta:.3}, ×{k}: the tilt overshot by {overshoot:.3} of its step, the mode's is {expected:.3}"
            );
        }
    }
}

/// Invariant: a controller resumed part-way along a path (a restarted controller, its robot
/// where the last run left it) goes on from there: its station along the path never falls
/// more than one waypoint spacing behind where it resumed, it strays from the path no further
/// than the uninterrupted run does (plus 0.5 mm), and it finishes; for 12 resume points along
/// an L with a slow corner rule.
#[test]
fn a_resumed_controller_goes_on_from_where_the_tool_is() {
    let path = l_path(0.2);
    let rules = rules(&[(RuleKind::VelocityScale, Target::Corner, 0.5)]);
    let params = ControlParams::default();
    let whole = run(&path, &rules, params, 200_000);
    assert!(whole.last().unwrap().done);
    let strays = |o: &Output| station(&path, &o.pose.position).1;
    let bound = whole.iter().map(strays).fold(0.0, f32::max) + 0.0005;
    for k in 1..=12 {
        let at = whole[whole.len() * k / 14];
        let (resumed_at, _) = station(&path, &at.pose.position);
        let mut c = Controller::resume(params, &path, at.pose, at.waypoint + 1).unwrap();
        let mut done = false;
        for _ in 0..200_000 {
            let o = c.step(&path, &rules);
            let (s, off) = station(&path, &o.pose.position);
            assert!(
                s >= resumed_at - 0.0021,
                "resume {k}: fell back to {s} from {resumed_at}"
            );
            assert!(
                off < bound,
                "resume {k}: {off} m off the path (bound {bound})"
            );
            if o.done {
                done = true;
                break;
            }
        }
        assert!(done, "resume {k} at {resumed_at} m did not finish");
    }
}
