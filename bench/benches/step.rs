//! `step()` latency on an L path and on one 100x longer, and whole-trajectory throughput.

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use knack_core::*;
use std::hint::black_box;
use std::time::Instant;

/// A staircase of `arms` arms of 150 segments (0.3 m), alternating +X and +Y, tagged corner
/// within 20 mm of each bend. Two arms make the L; two hundred make a path 100x longer with the
/// same share of corners, so the two latencies differ only by path length.
fn staircase<const N: usize>(arms: usize) -> Box<Path<N>> {
    const PER_ARM: usize = 150;
    let down = Quat::from_axis_angle(&Vec3::x_axis(), core::f32::consts::PI);
    let mut path: Box<Path<N>> = Box::default();
    let mut position = Vec3::zeros();
    for i in 0..=arms * PER_ARM {
        if i > 0 {
            let arm = (i - 1) / PER_ARM;
            position += if arm.is_multiple_of(2) {
                Vec3::x()
            } else {
                Vec3::y()
            } * 0.002;
        }
        let from_bend = (i % PER_ARM).min(PER_ARM - i % PER_ARM);
        let bend = i > 0 && i < arms * PER_ARM && from_bend <= 10;
        let segment = if bend {
            SegmentClass::Corner
        } else {
            SegmentClass::Straight
        };
        path.push(Waypoint {
            position,
            orientation: down,
            stroke: 0,
            segment,
            proximity: Proximity::NONE,
        })
        .unwrap();
    }
    path
}

/// The built-in scenario's rules: velocity x1.8 on straights, a 0.25 rad tilt on corners.
fn rules() -> RuleSet {
    scenario::rules().expect("the built-in rules are valid")
}

/// Per-step latency while the tool is moving along `path` (restarted whenever it finishes).
fn step_latency<const N: usize>(c: &mut Criterion, name: &str, path: &Path<N>) {
    let rules = rules();
    let start = Controller::at_start(ControlParams::default(), path).unwrap();
    c.bench_function(name, |b| {
        let mut controller = start.clone();
        b.iter_custom(|iters| {
            let t = Instant::now();
            for _ in 0..iters {
                if black_box(controller.step(black_box(path), &rules)).done {
                    controller = start.clone();
                }
            }
            t.elapsed()
        })
    });
}

fn latency(c: &mut Criterion) {
    let short: Box<Path<512>> = staircase(2);
    let long: Box<Path<32768>> = staircase(200);
    assert_eq!(long.len(), 100 * (short.len() - 1) + 1);
    step_latency(c, "step/l_path_301", &short);
    step_latency(c, "step/l_path_30001", &long);
}

fn throughput(c: &mut Criterion) {
    let mut group = c.benchmark_group("trajectory");
    group.throughput(Throughput::Elements(scenario::TICKS));
    group.bench_function("scenario_15000_ticks", |b| {
        b.iter_batched(
            || (),
            |_| {
                scenario::run(|o| {
                    black_box(o);
                })
                .unwrap()
            },
            BatchSize::SmallInput,
        )
    });
    group.finish();
}

criterion_group!(benches, latency, throughput);
criterion_main!(benches);
