//! A recorded live tick allocates nothing: the controller loop on a real iceoryx2 bus, fed by
//! a second thread with rule sets and paths, is watched by a counting global allocator for
//! thousands of ticks during which a rule set and a path take effect and are recorded.

use knack_core::{
    ControlParams, Quat, Rule, RuleKind, RuleSet, SegmentClass, Target, Vec3, Waypoint,
};
use knack_live::controller::{ControllerLoop, Settings, TelemetryQueue};
use knack_live::record::Recorder;
use knack_shm::{send, Bus, Heartbeat, PathChunk, RuleSetMessage};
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
        })
        .collect()
}

fn rules(k: f32) -> RuleSet {
    RuleSet::new(&[
        Rule {
            kind: RuleKind::VelocityScale,
            target: Target::Straight,
            value: k,
        },
        Rule {
            kind: RuleKind::OrientationOffset,
            target: Target::Corner,
            value: 0.2,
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
    let params = ControlParams::default();
    let settings = Settings {
        service: service.clone(),
        ticks: None,
        host_timeout: Duration::from_millis(200),
        cpu: None,
        priority: 0,
        params,
    };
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
