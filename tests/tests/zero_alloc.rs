//! The hot path allocates nothing: a counting global allocator watches path load, rule set and
//! 100,000 `step()` calls on this thread.

use knack_core::*;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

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

#[test]
fn the_counter_sees_allocations() {
    let before = allocations();
    let v = std::hint::black_box(vec![1u8; 64]);
    assert_eq!(allocations() - before, 1);
    drop(v);
}

#[test]
fn path_load_rules_and_100k_steps_allocate_nothing() {
    let before = allocations();
    let down = Quat::from_axis_angle(&Vec3::x_axis(), core::f32::consts::PI);
    let waypoints = (0..2000).map(|i| Waypoint {
        position: Vec3::new(0.002 * (i % 500) as f32, 0.01 * (i / 500) as f32, 0.0),
        orientation: down,
        stroke: (i / 500) as u16,
        segment: if i % 100 < 10 {
            SegmentClass::Corner
        } else {
            SegmentClass::Straight
        },
        proximity: Proximity::NONE,
    });
    let path: Path<2048> = Path::from_waypoints(waypoints).unwrap();
    let rules = RuleSet::new(&[
        Rule {
            kind: RuleKind::VelocityScale,
            target: Target::Straight,
            value: 2.0,
            threshold: 0.0,
        },
        Rule {
            kind: RuleKind::OrientationOffset,
            target: Target::Corner,
            value: 0.3,
            threshold: 0.0,
        },
    ])
    .unwrap();
    let mut controller = Controller::at_start(ControlParams::default(), &path).unwrap();
    let mut moved = 0.0f32;
    for _ in 0..100_000 {
        moved += controller.step(&path, &rules).speed;
    }
    let during = allocations() - before;
    assert!(moved > 0.0);
    assert_eq!(during, 0, "{during} allocations in the hot path");
}
