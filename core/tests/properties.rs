//! Random paths, rules and parameters against the controller's invariants: finite outputs,
//! bounded speed, unit quaternions.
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

fn arb_path() -> impl Strategy<Value = Path<512>> {
    let step = (
        0.0005f32..0.02,
        -1.2f32..1.2,
        -0.6f32..0.6,
        any::<bool>(),
        0u16..3,
    );
    (
        prop::collection::vec(step, 2..400),
        -1.0f32..1.0,
        -1.0f32..1.0,
    )
        .prop_map(|(steps, yaw0, roll)| {
            let mut path = Path::new();
            let mut p = Vec3::zeros();
            let (mut yaw, mut pitch) = (yaw0, 0.0f32);
            let mut stroke = 0;
            for (len, turn, climb, corner, gap) in steps {
                yaw += turn * 0.3;
                pitch = (pitch + climb * 0.1).clamp(-1.0, 1.0);
                p += Vec3::new(
                    yaw.cos() * pitch.cos(),
                    yaw.sin() * pitch.cos(),
                    pitch.sin(),
                ) * len;
                if gap == 0 && path.len() > 3 && path.len() % 37 == 0 {
                    stroke += 1;
                    p += Vec3::new(0.05, 0.0, 0.0);
                }
                let orientation = Quat::from_euler_angles(roll, pitch, yaw) * down();
                let segment = if corner {
                    SegmentClass::Corner
                } else {
                    SegmentClass::Straight
                };
                let _ = path.push(Waypoint {
                    position: p,
                    orientation,
                    stroke,
                    segment,
                    proximity: Proximity::NONE,
                });
            }
            path
        })
}

fn arb_rules() -> impl Strategy<Value = RuleSet> {
    let target = prop_oneof![
        Just(Target::Straight),
        Just(Target::Corner),
        Just(Target::None)
    ];
    let rule = prop_oneof![
        (target.clone(), 0.1f32..=3.0).prop_map(|(target, value)| Rule {
            kind: RuleKind::VelocityScale,
            target,
            value,
            threshold: 0.0,
        }),
        (target, -0.6f32..=0.6).prop_map(|(target, value)| Rule {
            kind: RuleKind::OrientationOffset,
            target,
            value,
            threshold: 0.0,
        }),
    ];
    // At most one active rule per kind and target (a second is refused, tests/rules.rs).
    prop::collection::vec(rule, 0..=MAX_RULES).prop_map(|mut r| {
        let mut seen = Vec::new();
        r.retain(|x| {
            let key = (x.kind, x.target);
            let keep = x.target == Target::None || !seen.contains(&key);
            seen.push(key);
            keep
        });
        RuleSet::new(&r).unwrap()
    })
}

fn arb_params() -> impl Strategy<Value = ControlParams> {
    (
        prop_oneof![Just(50u32), Just(200), Just(1000), Just(5000)],
        0.005f32..0.05,
        10.0f32..80.0,
        0.0f32..10.0,
        2.0f32..20.0,
        1.0f32..10.0,
        1.0f32..10.0,
    )
        .prop_map(
            |(rate_hz, lookahead, kp_linear, kd_linear, kp_angular, mass, damping)| ControlParams {
                rate_hz,
                lookahead,
                kp_linear,
                kd_linear,
                kp_angular,
                body: RigidBody {
                    mass,
                    linear_damping: damping * 4.0,
                    ..RigidBody::default()
                },
                ..ControlParams::default()
            },
        )
        .prop_filter("params the controller accepts", |p| p.validate().is_ok())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn outputs_stay_finite_bounded_and_unit(path in arb_path(), rules in arb_rules(), params in arb_params()) {
        let mut c = Controller::at_start(params, &path).unwrap();
        // Speed never exceeds what the largest effort scale can drive against damping, with
        // room for the pull of a corner and for transients.
        let bound = 3.0 * params.kp_linear * (params.lookahead + 0.05) / params.body.linear_damping * 2.0;
        for _ in 0..3000 {
            let o = c.step(&path, &rules);
            let q = o.pose.orientation.quaternion();
            let values = o.pose.position.iter().chain(q.coords.iter()).chain(o.velocity.iter()).chain(o.angular_velocity.iter());
            for v in values {
                prop_assert!(v.is_finite(), "tick {}: {:?}", o.tick, o);
            }
            prop_assert!(o.speed <= bound, "tick {}: speed {} > {}", o.tick, o.speed, bound);
            prop_assert!((q.norm() - 1.0).abs() < 1e-5, "tick {}: |q| = {}", o.tick, q.norm());
        }
    }
}
