//! The integrator, determinism, and validation of paths and parameters.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]
mod common;
use common::*;
use knack_core::*;

/// Constant force on a damped mass: v(t) = f/c + (v0 − f/c) e^(−ct/m), p(t) by integration.
fn analytic(body: &RigidBody, f: f32, v0: f32, t: f32) -> (f64, f64) {
    let (m, c, f, v0, t) = (
        body.mass as f64,
        body.linear_damping as f64,
        f as f64,
        v0 as f64,
        t as f64,
    );
    let vinf = f / c;
    let e = (-c * t / m).exp();
    (
        vinf * t + (v0 - vinf) * m / c * (1.0 - e),
        vinf + (v0 - vinf) * e,
    )
}

fn error_at(dt: f32, horizon: f32) -> f64 {
    let body = RigidBody::default();
    let wrench = Wrench {
        force: Vec3::new(3.0, 0.0, 0.0),
        torque: Vec3::zeros(),
    };
    let mut s = BodyState::at_rest(Vec3::zeros(), Quat::identity());
    s.velocity.x = -0.5;
    let steps = (horizon / dt).round() as usize;
    for _ in 0..steps {
        s = s.integrate(&body, &wrench, dt);
    }
    let (p, v) = analytic(&body, 3.0, -0.5, horizon);
    ((s.position.x as f64 - p).powi(2) + (s.velocity.x as f64 - v).powi(2)).sqrt()
}

/// Halving dt divides the error by about 2⁴. Measured 22.9 and 20.9; exact arithmetic gives
/// 23.0 and 18.9 at these steps, tending to 16 (17.4, 16.7) at finer steps whose errors f32
/// cannot resolve. A second-order method would give about 4, a first-order one about 2.
#[test]
fn rk4_is_fourth_order() {
    let (e1, e2, e3) = (error_at(0.2, 2.0), error_at(0.1, 2.0), error_at(0.05, 2.0));
    eprintln!(
        "rk4 errors: {e1:e} {e2:e} {e3:e}; ratios {} {}",
        e1 / e2,
        e2 / e3
    );
    for ratio in [e1 / e2, e2 / e3] {
        assert!(
            (14.0..24.0).contains(&ratio),
            "halving dt divided the error by {ratio}"
        );
    }
}

/// Spin about a principal axis under constant torque: ω(t) = τ/c + (ω0 − τ/c) e^(−ct/I).
#[test]
fn rk4_rotation_matches_the_analytic_spin() {
    let body = RigidBody::default();
    let wrench = Wrench {
        force: Vec3::zeros(),
        torque: Vec3::new(0.0, 0.0, 2.0),
    };
    let mut s = BodyState::at_rest(Vec3::zeros(), Quat::identity());
    for _ in 0..1000 {
        s = s.integrate(&body, &wrench, 0.001);
    }
    let (i, c, tau) = (2.0f64, 4.0f64, 2.0f64);
    let winf = tau / c;
    let angle = winf * 1.0 - winf * i / c * (1.0 - (-c / i).exp());
    let w = winf * (1.0 - (-c / i).exp());
    assert!((s.angular_velocity.z as f64 - w).abs() < 1e-5);
    assert!(
        (s.orientation.angle() as f64 - angle).abs() < 1e-5,
        "{} vs {angle}",
        s.orientation.angle()
    );
}

#[test]
fn the_gyroscopic_term_conserves_momentum_of_a_free_body() {
    let body = RigidBody {
        inertia: [1.0, 2.0, 3.0],
        angular_damping: 1e-9,
        ..RigidBody::default()
    };
    let mut s = BodyState::at_rest(Vec3::zeros(), Quat::identity());
    s.angular_velocity = Vec3::new(0.3, 1.0, 0.2);
    let momentum =
        |s: &BodyState| s.orientation * Vec3::from(body.inertia).component_mul(&s.angular_velocity);
    let l0 = momentum(&s);
    for _ in 0..5000 {
        s = s.integrate(&body, &Wrench::default(), 0.001);
    }
    assert!(
        (momentum(&s) - l0).norm() < 1e-4,
        "world angular momentum drifted: {:?} -> {:?}",
        l0,
        momentum(&s)
    );
}

fn long_run() -> Vec<Output> {
    // Zig-zag strokes long enough to keep the tool moving for 100,000 ticks.
    let mut path: Path<4096> = Path::new();
    for stroke in 0..12u16 {
        for i in 0..=300 {
            let x = if stroke % 2 == 0 {
                i as f32
            } else {
                (300 - i) as f32
            } * SPACING;
            let segment = if i % 50 < 8 {
                SegmentClass::Corner
            } else {
                SegmentClass::Straight
            };
            let position = Vec3::new(x, 0.03 * stroke as f32, 0.01 * (i as f32 * 0.05).sin());
            path.push(Waypoint {
                position,
                orientation: down(),
                stroke,
                segment,
                proximity: Proximity::NONE,
            })
            .unwrap();
        }
    }
    let r = rules(&[
        (RuleKind::VelocityScale, Target::Straight, 1.7),
        (RuleKind::OrientationOffset, Target::Corner, -0.3),
    ]);
    let mut c = Controller::at_start(ControlParams::default(), &path).unwrap();
    (0..100_000).map(|_| c.step(&path, &r)).collect()
}

fn bits(o: &Output) -> Vec<u32> {
    let p = &o.pose;
    p.position
        .iter()
        .chain(p.orientation.coords.iter())
        .chain(o.velocity.iter())
        .chain(o.angular_velocity.iter())
        .chain(std::iter::once(&o.speed))
        .map(|x| x.to_bits())
        .collect()
}

#[test]
fn two_runs_of_100k_ticks_are_bit_identical() {
    let (a, b) = (long_run(), long_run());
    assert_eq!(a.len(), 100_000);
    assert!(
        !a.last().unwrap().done,
        "the run should still be moving at the end"
    );
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(bits(x), bits(y), "tick {}", x.tick);
        assert_eq!(
            (x.segment, x.stroke, x.rules_acted, x.done),
            (y.segment, y.stroke, y.rules_acted, y.done)
        );
    }
}

#[test]
fn the_scenario_digest_is_stable() {
    let a = scenario::run(|_| {}).unwrap();
    let b = scenario::run(|_| {}).unwrap();
    assert_eq!(a, b);
}

fn wp(x: f32, stroke: u16) -> Waypoint {
    Waypoint {
        position: Vec3::new(x, 0.0, 0.0),
        orientation: down(),
        stroke,
        segment: SegmentClass::Straight,
        proximity: Proximity::NONE,
    }
}

#[test]
fn invalid_waypoints_are_refused_and_named() {
    let mut p: Path<3> = Path::new();
    p.push(wp(0.0, 1)).unwrap();
    assert_eq!(
        p.push(wp(f32::NAN, 1)),
        Err(PathError::NotFinite { index: 1 })
    );
    assert_eq!(p.push(wp(0.0, 1)), Err(PathError::Duplicate { index: 1 }));
    assert_eq!(p.push(wp(0.1, 0)), Err(PathError::StrokeOrder { index: 1 }));
    assert_eq!(
        p.push(wp(2000.0, 1)),
        Err(PathError::OutOfRange { index: 1 })
    );
    let mut skew = wp(0.1, 1);
    skew.orientation = Quat::new_unchecked(nalgebra::Quaternion::new(1.1, 0.0, 0.0, 0.0));
    assert_eq!(p.push(skew), Err(PathError::NotUnitQuaternion { index: 1 }));
    p.push(wp(0.1, 1)).unwrap();
    p.push(wp(0.0, 2)).unwrap();
    assert_eq!(p.push(wp(0.2, 2)), Err(PathError::Full { capacity: 3 }));
    assert_eq!(p.len(), 3);
    assert_eq!(p.stroke_count(), 2);
    assert!((p.length() - 0.1).abs() < 1e-6);
}

#[test]
fn fingerprints_tell_paths_apart() {
    let a: Path<4> = Path::from_waypoints([wp(0.0, 0), wp(0.1, 0)]).unwrap();
    let b: Path<4> = Path::from_waypoints([wp(0.0, 0), wp(0.1, 0)]).unwrap();
    let c: Path<4> = Path::from_waypoints([wp(0.0, 0), wp(0.1, 1)]).unwrap();
    assert_eq!(a.fingerprint(), b.fingerprint());
    assert_ne!(a.fingerprint(), c.fingerprint());
}

#[test]
fn bad_parameters_are_refused_and_named() {
    let d = ControlParams::default();
    assert_eq!(
        ControlParams { rate_hz: 5, ..d }.validate(),
        Err(ParamError::Rate)
    );
    assert_eq!(
        ControlParams {
            lookahead: 0.0,
            ..d
        }
        .validate(),
        Err(ParamError::NotPositive("lookahead"))
    );
    assert_eq!(
        ControlParams {
            kd_linear: f32::NAN,
            ..d
        }
        .validate(),
        Err(ParamError::Negative("kd_linear"))
    );
    let light = RigidBody {
        mass: 0.0001,
        ..d.body
    };
    assert_eq!(
        ControlParams { body: light, ..d }.validate(),
        Err(ParamError::TooStiff("kp_linear / body.mass"))
    );
    assert_eq!(
        ControlParams { rate_hz: 20, ..d }.validate(),
        Ok(()),
        "the reference's 20 Hz is fine"
    );
    assert!(Controller::new(
        ControlParams {
            lookahead: -1.0,
            ..d
        },
        Pose::at(Vec3::zeros())
    )
    .is_err());
}
