//! Conversions between wire messages and core types: round trips, and every kind of bad message
//! rejected with its reason.

use knack_core::{Proximity, Quat, Rule, RuleKind, RuleSet, SegmentClass, Target, Vec3, Waypoint};
use knack_shm::{PathAssembler, PathChunk, RuleSetMessage, WireError, CHUNK, FORMAT};

fn rules() -> RuleSet {
    RuleSet::new(&[
        Rule::new(RuleKind::VelocityScale, Target::Corner, 0.5),
        Rule::new(RuleKind::OrientationOffset, Target::Straight, -0.3),
        Rule::proximity(Target::Crossing, 0.7, 0.045),
    ])
    .expect("valid rules")
}

fn line(n: usize) -> Vec<Waypoint> {
    (0..n)
        .map(|i| Waypoint {
            position: Vec3::new(i as f32 * 0.002, 0.0, 0.15),
            orientation: Quat::identity(),
            stroke: (i / 300) as u16,
            segment: if i % 50 < 5 {
                SegmentClass::Corner
            } else {
                SegmentClass::Straight
            },
            // Tagged near a node every 40 waypoints, untagged (infinite) in every third stroke.
            proximity: if (i / 300) % 3 == 2 {
                Proximity::NONE
            } else {
                Proximity {
                    edge: 0.002 * (i % 40) as f32,
                    crossing: 0.001 * (i % 77) as f32,
                }
            },
        })
        .collect()
}

#[test]
fn a_rule_set_round_trips() {
    let m = RuleSetMessage::new(7, &rules(), 123);
    assert_eq!((m.format, m.count, m.sequence), (FORMAT, 3, 7));
    assert_eq!(
        FORMAT, 5,
        "docs/wire.md: proximity rules and distances came in format 5"
    );
    use knack_shm::{WireRule, WireWaypoint};
    use std::mem::size_of;
    assert_eq!(size_of::<WireRule>(), 16, "docs/wire.md");
    assert_eq!(size_of::<RuleSetMessage>(), 152, "docs/wire.md");
    assert_eq!(size_of::<WireWaypoint>(), 44, "docs/wire.md");
    assert_eq!(size_of::<PathChunk>(), 32 + 44 * CHUNK, "docs/wire.md");
    assert_eq!(m.rule_set().expect("valid").rules(), rules().rules());
}

#[test]
fn bad_rule_messages_are_rejected_with_their_reason() {
    let good = RuleSetMessage::new(1, &rules(), 0);
    let mut m = good;
    m.rules[0].value = f32::NAN;
    assert!(matches!(
        m.rule_set(),
        Err(WireError::Rule(knack_core::RuleError::NotFinite {
            index: 0,
            ..
        }))
    ));
    let mut m = good;
    m.rules[1].value = 2.0;
    assert!(matches!(
        m.rule_set(),
        Err(WireError::Rule(knack_core::RuleError::OutOfRange {
            index: 1,
            ..
        }))
    ));
    // The same kind twice on one class (stacked tilts lean past ±0.6 rad) is refused.
    let mut m = good;
    m.rules[1] = m.rules[0];
    assert!(matches!(
        m.rule_set(),
        Err(WireError::Rule(knack_core::RuleError::Duplicate {
            index: 1,
            first: 0,
            ..
        }))
    ));
    let mut m = good;
    m.rules[1].kind = 9;
    assert_eq!(
        m.rule_set().err(),
        Some(WireError::Kind { index: 1, code: 9 })
    );
    let mut m = good;
    m.rules[0].target = 5;
    assert_eq!(
        m.rule_set().err(),
        Some(WireError::Target { index: 0, code: 5 })
    );
    // A known target of another kind: an edge for a velocity rule, a corner for a proximity one.
    let mut m = good;
    m.rules[0].target = 3;
    assert_eq!(
        m.rule_set().unwrap_err().to_string(),
        "rule 0 (velocity_scale): target edge is not one of straight, corner, none"
    );
    let mut m = good;
    m.rules[2].target = 1;
    assert!(m.rule_set().is_err());
    // A proximity rule's threshold: NaN, negative, beyond 1 m; and one on a velocity rule.
    for t in [f32::NAN, -0.02, 1.5] {
        let mut m = good;
        m.rules[2].threshold = t;
        assert!(matches!(
            m.rule_set(),
            Err(WireError::Rule(knack_core::RuleError::Threshold {
                index: 2,
                ..
            }))
        ));
    }
    let mut m = good;
    m.rules[0].threshold = 0.05;
    assert!(m
        .rule_set()
        .unwrap_err()
        .to_string()
        .contains("only proximity_scale rules take one"));
    // A message of the format before proximity rules (4) is refused, with the reason.
    let mut m = good;
    m.format = 4;
    assert_eq!(
        m.rule_set().unwrap_err().to_string(),
        "format 4, this build speaks 5"
    );
    let mut m = good;
    m.count = 9;
    assert!(matches!(
        m.rule_set(),
        Err(WireError::Count { count: 9, .. })
    ));
    let mut m = good;
    m.format = FORMAT + 1;
    assert_eq!(
        m.rule_set().err(),
        Some(WireError::Format { got: FORMAT + 1 })
    );
    let other = format!("format {}", FORMAT + 1);
    assert!(m.rule_set().unwrap_err().to_string().contains(&other));
}

#[test]
fn a_long_path_round_trips_through_chunks() {
    let path = line(3 * CHUNK + 17);
    let chunks = PathChunk::split(5, &path);
    assert_eq!(chunks.len(), 4);
    let mut a = PathAssembler::<4096>::default();
    for c in &chunks[..3] {
        assert_eq!(a.push(c), Ok(None));
    }
    assert_eq!(a.push(&chunks[3]), Ok(Some(5)));
    let got: Vec<Waypoint> = a.path().waypoints().copied().collect();
    assert_eq!(got, path);
}

#[test]
fn a_bad_chunk_discards_the_partial_path_and_keeps_the_last_good_one() {
    let mut a = PathAssembler::<4096>::default();
    for c in PathChunk::split(1, &line(100)) {
        a.push(&c).expect("valid");
    }
    let before = a.path().fingerprint();
    let chunks = PathChunk::split(2, &line(2 * CHUNK));
    // Out of order: chunk 1 before chunk 0.
    assert!(matches!(
        a.push(&chunks[1]),
        Err(WireError::Chunk {
            path_id: 2,
            index: 1,
            ..
        })
    ));
    // A NaN waypoint.
    let mut bad = chunks[0];
    bad.waypoints[3].position[1] = f32::NAN;
    assert_eq!(
        a.push(&bad),
        Err(WireError::Path(knack_core::PathError::NotFinite {
            index: 3
        }))
    );
    assert_eq!(
        a.push(&chunks[1])
            .map_err(|e| matches!(e, WireError::Chunk { .. })),
        Err(true)
    );
    // A lying header, a hostile count, an unknown segment code, an unnormalised quaternion.
    let mut lie = chunks[0];
    lie.total = 100_000;
    assert!(a.push(&lie).is_err());
    let mut huge = chunks[0];
    huge.count = u32::MAX;
    assert!(matches!(a.push(&huge), Err(WireError::Count { .. })));
    let mut code = chunks[0];
    code.waypoints[0].segment = 7;
    assert_eq!(a.push(&code), Err(WireError::Segment { index: 0, code: 7 }));
    for d in [f32::NAN, -1e-3] {
        let mut near = chunks[0];
        near.waypoints[4].crossing = d;
        assert_eq!(
            a.push(&near),
            Err(WireError::Path(knack_core::PathError::Proximity {
                index: 4
            }))
        );
    }
    let mut q = chunks[0];
    q.waypoints[2].orientation = [2.0, 0.0, 0.0, 0.0];
    assert_eq!(
        a.push(&q),
        Err(WireError::Path(knack_core::PathError::NotUnitQuaternion {
            index: 2
        }))
    );
    assert_eq!(
        a.path().fingerprint(),
        before,
        "the path in force is untouched"
    );
    // Then the whole path in order is accepted.
    assert_eq!(a.push(&chunks[0]), Ok(None));
    assert_eq!(a.push(&chunks[1]), Ok(Some(2)));
}

#[test]
fn a_robot_round_trips_and_a_bad_one_is_rejected_with_its_reason() {
    // Invariant: the robot message carries any valid robot exactly; a damaged value, a
    // fingerprint that does not match, another format or an invalid robot is rejected.
    use knack_core::ControlParams;
    use knack_shm::{RobotMessage, Telemetry};
    assert_eq!(std::mem::size_of::<RobotMessage>(), 72, "docs/wire.md");
    assert_eq!(std::mem::size_of::<Telemetry>(), 144, "docs/wire.md");
    let mut robot = ControlParams {
        kp_linear: 1600.0,
        ..ControlParams::default()
    };
    robot.body.inertia = [0.4, 0.4, 0.2];
    let m = RobotMessage::new(&robot);
    assert_eq!(m.robot(), Ok(robot));
    let mut damaged = m;
    damaged.params[1] = 1601.0;
    assert!(matches!(
        damaged.robot(),
        Err(WireError::Fingerprint { .. })
    ));
    let mut other = m;
    other.format = FORMAT - 1;
    assert_eq!(other.robot(), Err(WireError::Format { got: FORMAT - 1 }));
    let mut invalid = robot;
    invalid.body.mass = -1.0;
    assert!(matches!(
        RobotMessage::new(&invalid).robot(),
        Err(WireError::Robot(knack_core::ParamError::NotPositive(
            "body.mass"
        )))
    ));
}

#[test]
fn a_heartbeat_says_where_to_resume_and_an_unusable_pose_is_refused() {
    // Invariant: a heartbeat built from a running sample carries its pose exactly and the
    // waypoint after the segment the tool was on (the destination itself in a transit); an
    // idle, finished or pathless sample gives nothing to resume; a pose no path could take
    // (NaN, beyond 1 km, a quaternion that is not unit) is refused, never used.
    use knack_shm::{Heartbeat, Telemetry};
    assert_eq!(std::mem::size_of::<Heartbeat>(), 56, "docs/wire.md");
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x5eed_4ea7);
    for _ in 0..2_000 {
        let mut t = Telemetry {
            path_id: rng.random_range(1..=u64::MAX),
            tick: rng.random_range(1..=u64::MAX),
            waypoint: rng.random_range(0..16_384),
            segment: rng.random_range(0..3),
            position: [0; 3].map(|_| rng.random_range(-999.0..999.0)),
            ..Telemetry::default()
        };
        let half = rng.random_range(-std::f32::consts::PI..std::f32::consts::PI);
        t.orientation = [half.cos(), 0.0, 0.0, half.sin()];
        let r = Heartbeat::new(7, Some(&t)).resume().unwrap().unwrap();
        assert_eq!(r.path_id, t.path_id);
        let expected = if t.segment == 2 {
            t.waypoint
        } else {
            t.waypoint + 1
        };
        assert_eq!(r.next, expected, "segment {}", t.segment);
        assert_eq!(r.at.position.as_slice(), &t.position[..]);
        for nothing in [
            Telemetry { done: 1, ..t },
            Telemetry { tick: 0, ..t },
            Telemetry { path_id: 0, ..t },
        ] {
            assert_eq!(Heartbeat::new(7, Some(&nothing)).resume(), Ok(None));
        }
        let mut bad = Heartbeat::new(7, Some(&t));
        match rng.random_range(0..3) {
            0 => bad.position[rng.random_range(0..3)] = f32::NAN,
            1 => bad.position[rng.random_range(0..3)] = 1_000.5,
            _ => bad.orientation = bad.orientation.map(|c| c * 1.01),
        }
        assert!(bad.resume().is_err(), "{bad:?}");
    }
    assert_eq!(Heartbeat::new(1, None).resume(), Ok(None));
}
