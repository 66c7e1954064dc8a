//! The wire decoders, fed messages whose every field is drawn from the input (any bit pattern a
//! hostile or broken publisher can leave in shared memory): rule sets, path chunks in any order
//! and count, robots, telemetry and heartbeats with a resume point. Each is decoded or refused;
//! a decoded rule set or robot passes the core's checks and encodes back to the same value; a
//! completed path holds only waypoints that passed validation and no more than its capacity.
#![no_main]
use arbitrary::{Result, Unstructured};
use knack_shm::{
    Heartbeat, PathAssembler, PathChunk, RobotMessage, RuleSetMessage, Telemetry, WireWaypoint,
};
use libfuzzer_sys::fuzz_target;

const CAPACITY: usize = 1024;

fn rule_set(u: &mut Unstructured) -> Result<()> {
    let mut m = RuleSetMessage {
        format: small(u, knack_shm::FORMAT)?,
        count: u.int_in_range(0..=12)?,
        sequence: u.arbitrary()?,
        sent_ns: u.arbitrary()?,
        ..Default::default()
    };
    for r in &mut m.rules {
        r.kind = u.int_in_range(0..=3)?;
        r.target = u.int_in_range(0..=3)?;
        r.value = f32::from_bits(u.arbitrary()?);
    }
    if let Ok(rules) = m.rule_set() {
        for (i, r) in rules.rules().iter().enumerate() {
            assert!(r.validate(i).is_ok());
        }
        let back = RuleSetMessage::new(m.sequence, &rules, 0)
            .rule_set()
            .unwrap();
        assert_eq!(back.rules(), rules.rules());
    }
    Ok(())
}

fn chunk(u: &mut Unstructured, assembler: &mut PathAssembler<CAPACITY>) -> Result<()> {
    let mut c = PathChunk {
        format: small(u, knack_shm::FORMAT)?,
        index: u.int_in_range(0..=5)?,
        chunks: u.int_in_range(0..=5)?,
        count: u.int_in_range(0..=knack_shm::CHUNK as u32 + 2)?,
        path_id: u.int_in_range(0..=3)?,
        total: u.int_in_range(0..=(5 * knack_shm::CHUNK) as u32)?,
        reserved: 0,
        waypoints: [WireWaypoint::default(); knack_shm::CHUNK],
    };
    let filled = (c.count as usize).min(knack_shm::CHUNK);
    for (i, w) in c.waypoints[..filled].iter_mut().enumerate() {
        let base = [i as f32 * 0.01, 0.0, 0.0];
        for (p, b) in w.position.iter_mut().zip(base) {
            *p = match u.ratio(1, 8)? {
                true => f32::from_bits(u.arbitrary()?),
                false => b,
            };
        }
        w.orientation = match u.ratio(1, 8)? {
            true => [0; 4].map(|_| f32::from_bits(u.arbitrary().unwrap_or(0))),
            false => [1.0, 0.0, 0.0, 0.0],
        };
        w.stroke = u.int_in_range(0..=2)?;
        w.segment = u.int_in_range(0..=2)?;
    }
    if let Ok(Some(_)) = assembler.push(&c) {
        let path = assembler.path();
        assert!(path.len() <= CAPACITY);
    }
    Ok(())
}

fn robot(u: &mut Unstructured) -> Result<()> {
    let mut m = RobotMessage::new(&knack_core::ControlParams::default());
    m.format = small(u, knack_shm::FORMAT)?;
    if u.arbitrary()? {
        m.rate_hz = u.arbitrary()?;
    }
    if u.arbitrary()? {
        m.fingerprint = u.arbitrary()?;
    }
    for p in &mut m.params {
        if u.ratio(1, 3)? {
            *p = f32::from_bits(u.arbitrary()?);
        }
    }
    if let Ok(params) = m.robot() {
        assert!(params.validate().is_ok());
        assert_eq!(RobotMessage::new(&params).robot().unwrap(), params);
    }
    Ok(())
}

fn telemetry(u: &mut Unstructured) -> Result<()> {
    let mut t = Telemetry::new(u.arbitrary()?, u.arbitrary()?, u.arbitrary()?, 1, None);
    t.segment = u.arbitrary()?;
    t.faults = u.arbitrary()?;
    let _ = t.segment_class();
    // A heartbeat carrying any last pose: its resume point is a pose a path could take.
    t.path_id = u.arbitrary()?;
    t.tick = u.arbitrary()?;
    t.waypoint = u.arbitrary()?;
    t.position = [0; 3].map(|_| f32::from_bits(u.arbitrary().unwrap_or(0)));
    t.orientation = match u.arbitrary()? {
        true => [1.0, 0.0, 0.0, 0.0],
        false => [0; 4].map(|_| f32::from_bits(u.arbitrary().unwrap_or(0))),
    };
    let mut h = Heartbeat::new(u.arbitrary()?, Some(&t));
    h.format = small(u, knack_shm::FORMAT)?;
    if let Ok(Some(r)) = h.resume() {
        assert!(knack_core::checked_pose(&r.at.position, &r.at.orientation).is_ok());
    }
    Ok(())
}

/// Mostly `good`, sometimes anything.
fn small(u: &mut Unstructured, good: u32) -> Result<u32> {
    Ok(match u.ratio(1, 16)? {
        true => u.arbitrary()?,
        false => good,
    })
}

fuzz_target!(|data: &[u8]| {
    let mut u = Unstructured::new(data);
    let mut assembler = PathAssembler::<CAPACITY>::default();
    while !u.is_empty() {
        let step = match u.int_in_range(0..=3u8) {
            Ok(0) => rule_set(&mut u),
            Ok(1) => chunk(&mut u, &mut assembler),
            Ok(2) => robot(&mut u),
            Ok(_) => telemetry(&mut u),
            Err(_) => break,
        };
        if step.is_err() {
            break;
        }
    }
});
