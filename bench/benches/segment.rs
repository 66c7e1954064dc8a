//! Segmentation throughput (points/s) on a window-like path: many strokes of straights, bends
//! and arcs at 2 mm spacing, one million points in all.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use knack_geometry::Segmenter;
use std::hint::black_box;

fn path(points: usize) -> (Vec<[f64; 3]>, Vec<u16>) {
    let per_stroke = 1000;
    let mut p = Vec::with_capacity(points);
    let mut strokes = Vec::with_capacity(points);
    for i in 0..points {
        let (stroke, j) = (i / per_stroke, (i % per_stroke) as f64);
        let s = j * 0.002;
        // A straight, a quarter arc of radius 0.1 m, a straight, a 90° bend, a straight.
        let xy = if s < 0.5 {
            [s, 0.0]
        } else if s < 0.5 + 0.157 {
            let a = (s - 0.5) / 0.1;
            [0.5 + 0.1 * a.sin(), 0.1 - 0.1 * a.cos()]
        } else if s < 1.2 {
            [0.6, 0.1 + (s - 0.657)]
        } else {
            [0.6 - (s - 1.2), 0.643]
        };
        p.push([xy[0], xy[1], 0.01 * stroke as f64]);
        strokes.push(stroke as u16);
    }
    (p, strokes)
}

fn segmentation(c: &mut Criterion) {
    let (points, strokes) = path(1_000_000);
    let segmenter = Segmenter::default();
    let mut group = c.benchmark_group("segment");
    group.throughput(Throughput::Elements(points.len() as u64));
    group.sample_size(20);
    group.bench_function("one_million_points", |b| {
        b.iter(|| black_box(segmenter.segment(&points, &strokes)))
    });
    group.finish();
}

criterion_group!(benches, segmentation);
criterion_main!(benches);
