//! Robots compared field by field.

use knack_core::ControlParams;

/// A parameter's name in a robot file, and a change of it.
type Change = (&'static str, fn(&mut ControlParams));

#[test]
fn a_changed_parameter_is_named_and_the_same_robot_is_the_same() {
    // Invariant: two robots are the same exactly when every parameter is bit-identical, and
    // the first that is not is named as in a robot file.
    let base = ControlParams::default();
    assert_eq!(base.first_difference(&base), None);
    let changed: [Change; 5] = [
        ("rate_hz", |p| p.rate_hz = 500),
        ("lookahead", |p| p.lookahead = 0.05),
        ("kd_angular", |p| p.kd_angular = 1.0),
        ("stall_timeout", |p| p.stall_timeout = 3.0),
        ("body.inertia[2]", |p| p.body.inertia[2] = 0.5),
    ];
    for (name, change) in changed {
        let mut p = base;
        change(&mut p);
        assert_eq!(base.first_difference(&p), Some(name));
        assert_eq!(p.first_difference(&base), Some(name));
        assert_ne!(
            base.fingerprint(),
            p.fingerprint(),
            "{name} changes the fingerprint"
        );
    }
    assert_eq!(base.fingerprint(), ControlParams::default().fingerprint());
    let mut tiny = base;
    tiny.body.mass = f32::from_bits(base.body.mass.to_bits() + 1);
    assert_eq!(
        base.first_difference(&tiny),
        Some("body.mass"),
        "one ulp is a difference"
    );
    assert_ne!(
        base.fingerprint(),
        tiny.fingerprint(),
        "and changes the fingerprint"
    );
}

#[test]
fn a_robot_survives_its_fields() {
    // Invariant: `with_fields` is the inverse of `fields`, so the wire can carry any robot.
    let mut p = ControlParams {
        kp_linear: 1600.0,
        kd_angular: 2.0,
        ..ControlParams::default()
    };
    p.body.inertia = [0.4, 0.3, 0.2];
    let values = p.fields().map(|(_, v)| v);
    assert_eq!(ControlParams::with_fields(p.rate_hz, values), p);
}
