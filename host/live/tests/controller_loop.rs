//! The controller loop on a real iceoryx2 bus, ticked by the test.
//! - A recorded live tick allocates nothing: fed by a second thread with rule sets and paths,
//!   the loop is watched by a counting global allocator for thousands of ticks during which a
//!   rule set and a path take effect and are recorded.
//! - A path that arrives before the host's first heartbeat waits for it, so that a restarted
//!   controller resumes where the heartbeat says the tool was.

use knack_core::{
    ControlParams, Proximity, Quat, Rule, RuleKind, RuleSet, SegmentClass, Target, Vec3, Waypoint,
};
use knack_live::controller::{ControllerLoop, Settings, TelemetryQueue};
use knack_live::record::Recorder;
use knack_shm::{send, Bus, Heartbeat, PathChunk, RuleSetMessage, Telemetry};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

struct Counting;

// SAFETY: every call is forwarded unchanged to the system allocator; counting has no effect on
// the memory handed out.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> u64 {
    ALLOCATIONS.with(|c| c.get())
}

fn path(offset: f32) -> Vec<Waypoint> {
    let down = Quat::from_axis_angle(&Vec3::x_axis(), core::f32::consts::PI);
    (0..600)
        .map(|i| Waypoint {
            position: Vec3::new(
                0.002 * (i % 300) as f32,
                offset + 0.02 * (i / 300) as f32,
                0.1,
            ),
            orientation: down,
            stroke: (i / 300) as u16,
            segment: if i % 50 < 8 {
                SegmentClass::Corner
            } else {
                SegmentClass::Straight
            },
            proximity: Proximity::NONE,
        })
        .collect()
}

fn rules(k: f32) -> RuleSet {
    RuleSet::new(&[
        Rule {
            kind: RuleKind::VelocityScale,
            target: Target::Straight,
            value: k,
            threshold: 0.0,
        },
        Rule {
            kind: RuleKind::OrientationOffset,
            target: Target::Corner,
            value: 0.2,
            threshold: 0.0,
        },
    ])
    .unwrap()
}

/// The host's side, on its own thread: heartbeats, the first path and rules at once, then
/// (when told) a second rule set and a second path.
fn host(service: String, go: Arc<AtomicBool>, done: Arc<AtomicBool>) {
    let bus = Bus::open(&service).unwrap();
    let (rules_out, path_out, beat_out) = (
        bus.rules_publisher().unwrap(),
        bus.path_publisher().unwrap(),
        bus.heartbeat_publisher().unwrap(),
    );
    std::thread::sleep(Duration::from_millis(200));
    send(&rules_out, RuleSetMessage::new(1, &rules(1.5), 0)).unwrap();
    for c in PathChunk::split(11, &path(0.0)) {
        send(&path_out, c).unwrap();
    }
    let mut sent_second = false;
    let mut beat = 0;
    while !done.load(Ordering::Relaxed) {
        beat += 1;
        send(&beat_out, Heartbeat::new(beat, None)).unwrap();
        if go.load(Ordering::Relaxed) && !sent_second {
            send(&rules_out, RuleSetMessage::new(2, &rules(0.5), 0)).unwrap();
            for c in PathChunk::split(22, &path(0.1)) {
                send(&path_out, c).unwrap();
            }
            sent_second = true;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

#[test]
fn a_recorded_live_tick_allocates_nothing() {
    let service = format!("alloc-{}", std::process::id());
    let settings = settings(&service);
    let params = settings.params;
    let mut lp = ControllerLoop::open(&settings, Recorder::new(true, params)).unwrap();
    // The loop's telemetry goes into the queue its publisher thread drains, as in `run`.
    let mut queue: Box<TelemetryQueue> = Box::default();
    let (mut telemetry, mut published) = queue.split();
    let (go, done) = (
        Arc::new(AtomicBool::new(false)),
        Arc::new(AtomicBool::new(false)),
    );
    let feeder = {
        let (s, g, d) = (service.clone(), go.clone(), done.clone());
        std::thread::spawn(move || host(s, g, d))
    };
    // Warm up until the first path and rules are in force.
    let mut warm = 0;
    let mut tick = |lp: &mut ControllerLoop| {
        let t = lp.tick(false).unwrap();
        telemetry.enqueue(t).unwrap();
        t
    };
    while tick(&mut lp).path_id != 11 {
        while published.dequeue().is_some() {}
        std::thread::sleep(Duration::from_millis(1));
        warm += 1;
        assert!(warm < 20_000, "the first path never arrived");
    }
    for _ in 0..200 {
        tick(&mut lp);
        published.dequeue();
    }
    while published.dequeue().is_some() {}
    go.store(true, Ordering::Relaxed);
    let before = allocations();
    let mut last = None;
    for _ in 0..3000 {
        last = Some(tick(&mut lp));
        std::thread::sleep(Duration::from_micros(200));
    }
    let during = allocations() - before;
    let mut queued = 0;
    while published.dequeue().is_some() {
        queued += 1;
    }
    assert_eq!(queued, 3000, "every tick's telemetry queued");
    done.store(true, Ordering::Relaxed);
    feeder.join().unwrap();
    let last = last.unwrap();
    assert_eq!(
        (last.path_id, last.rule_sequence),
        (22, 2),
        "the second path and rules took effect while counted"
    );
    assert_eq!(
        during, 0,
        "{during} allocations in 3000 recorded live ticks"
    );
    let (report, recorder) = lp.finish(Vec::new(), Default::default());
    let file = recorder.to_file();
    assert_eq!(file.events.len(), 4, "two rule sets and two paths recorded");
    assert!(!report.record_cut_short);
    // The record replays to the live digest.
    assert_eq!(
        format!("{:#018x}", file.replay(|_| {}).unwrap()),
        report.digest
    );
}

fn settings(service: &str) -> Settings {
    Settings {
        service: service.into(),
        ticks: None,
        host_timeout: Duration::from_millis(200),
        cpu: None,
        priority: 0,
        params: ControlParams::default(),
    }
}

/// The order a restarted controller can see: the path from the bus's history first, the
/// heartbeat naming the tool's pose on it up to a heartbeat period later. Invariants: no path
/// is applied before a heartbeat; once one comes, the core starts at rest at the heartbeat's
/// pose (not at the path's first waypoint) and goes on from its waypoint.
#[test]
fn a_path_that_comes_before_the_first_heartbeat_waits_for_it_and_resumes_there() {
    let service = format!("order-{}", std::process::id());
    let settings = settings(&service);
    let mut lp = ControllerLoop::open(&settings, Recorder::new(false, settings.params)).unwrap();
    let bus = Bus::open(&service).unwrap();
    let (rules_out, path_out, beat_out) = (
        bus.rules_publisher().unwrap(),
        bus.path_publisher().unwrap(),
        bus.heartbeat_publisher().unwrap(),
    );
    let waypoints = path(0.0);
    send(&rules_out, RuleSetMessage::new(1, &rules(1.0), 0)).unwrap();
    for c in PathChunk::split(11, &waypoints) {
        send(&path_out, c).unwrap();
    }
    for _ in 0..50 {
        let t = lp.tick(false).unwrap();
        assert_eq!(t.path_id, 0, "a path applied before any heartbeat");
        std::thread::sleep(Duration::from_millis(1));
    }
    // Where the host last saw the tool: between waypoints 400 and 401, 1 mm off the path.
    let seen = {
        let w = &waypoints[400];
        let q = w.orientation;
        let mut t = Telemetry::new(1, 1000, settings.params.fingerprint(), 7, None);
        (t.path_id, t.tick, t.waypoint, t.segment) = (11, 5000, 400, 0);
        t.position = [w.position.x + 0.001, w.position.y + 0.001, w.position.z];
        t.orientation = [q.w, q.i, q.j, q.k];
        t
    };
    send(&beat_out, Heartbeat::new(1, Some(&seen))).unwrap();
    let started = (0..2000)
        .find_map(|_| {
            let t = lp.tick(false).unwrap();
            std::thread::sleep(Duration::from_millis(1));
            (t.path_id == 11).then_some(t)
        })
        .expect("the path applied once the heartbeat came");
    let moved = (0..3)
        .map(|k| (started.position[k] - seen.position[k]).powi(2))
        .sum::<f32>()
        .sqrt();
    assert!(
        moved < 1e-3,
        "the core started {moved} m from the heartbeat's pose"
    );
    assert!(
        started.waypoint >= 400,
        "resumed at waypoint {}",
        started.waypoint
    );
    let (report, _) = lp.finish(Vec::new(), Default::default());
    assert_eq!(report.resumed.map(|r| r.next), Some(401));
}
