//! Paths as robot programs and CAD tools give them: only the points a polyline needs (a MoveL
//! program's targets), prepared (resampled to 2 mm) and segmented, agree with the same path
//! given densely.
//!
//! Invariant: for every family's workpieces and for random rasters, the classes of the sparse
//! path after preparation agree with the dense path's segmentation, compared at the same arc
//! position of the same stroke, on at least 98 % of the dense waypoints; and with the dense
//! path's ground truth at least as well as the dense segmentation does, less 1 %.

use knack_core::{Quat, SegmentClass, Vec3, Waypoint};
use knack_formats::PlannedWaypoint;
use knack_geometry::segment::{corner_truth, CORNER_TURN, WINDOW};
use knack_geometry::workpiece::SPACING;
use knack_geometry::{workpiece, Family, Preparation, Segmenter};

/// The polyline's own tolerance: points within it of the chord are not needed (f32 rounding of
/// coordinates up to 1.5 m is about 0.1 µm).
const SIMPLIFY_TOLERANCE: f64 = 1e-6;

fn at(w: &PlannedWaypoint) -> [f64; 3] {
    w.position.map(f64::from).into()
}

/// Distance from `p` to the segment from `a` to `b`.
fn off_chord(p: [f64; 3], a: [f64; 3], b: [f64; 3]) -> f64 {
    let d: [f64; 3] = std::array::from_fn(|k| b[k] - a[k]);
    let v: [f64; 3] = std::array::from_fn(|k| p[k] - a[k]);
    let dd: f64 = d.iter().map(|x| x * x).sum();
    let t = match dd > 0.0 {
        true => (v.iter().zip(&d).map(|(v, d)| v * d).sum::<f64>() / dd).clamp(0.0, 1.0),
        false => 0.0,
    };
    (0..3)
        .map(|k| (v[k] - t * d[k]).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// The points of one stroke a polyline needs (Douglas–Peucker): its ends and each point off the
/// chord of its neighbours kept by more than the tolerance; classes removed.
fn polyline_points(stroke: &[PlannedWaypoint]) -> Vec<PlannedWaypoint> {
    let mut keep = vec![false; stroke.len()];
    let mut spans = vec![(0, stroke.len().saturating_sub(1))];
    while let Some((lo, hi)) = spans.pop() {
        keep[lo] = true;
        keep[hi] = true;
        let far = (lo + 1..hi)
            .map(|i| {
                (
                    i,
                    off_chord(at(&stroke[i]), at(&stroke[lo]), at(&stroke[hi])),
                )
            })
            .max_by(|a, b| a.1.total_cmp(&b.1));
        if let Some((i, _)) = far.filter(|(_, d)| *d > SIMPLIFY_TOLERANCE) {
            spans.push((lo, i));
            spans.push((i, hi));
        }
    }
    let sparse = stroke.iter().zip(keep).filter(|(_, k)| *k);
    sparse
        .map(|(w, _)| PlannedWaypoint {
            segment: None,
            proximity: knack_core::Proximity::NONE,
            ..*w
        })
        .collect()
}

fn strokes(path: &[PlannedWaypoint]) -> Vec<&[PlannedWaypoint]> {
    path.chunk_by(|a, b| a.stroke == b.stroke).collect()
}

fn sparse_of(dense: &[PlannedWaypoint]) -> Vec<PlannedWaypoint> {
    strokes(dense)
        .into_iter()
        .flat_map(polyline_points)
        .collect()
}

fn prepared(sparse: Vec<PlannedWaypoint>) -> Vec<Waypoint> {
    let preparation = Preparation {
        units: None,
        capacity: 1 << 20,
    };
    let waypoints = match preparation.prepare(sparse) {
        Ok(p) => p.waypoints,
        Err(e) => panic!("a workpiece path is refused: {e}"),
    };
    Segmenter::default().tag(&waypoints)
}

fn arc_lengths<T>(points: &[T], at: impl Fn(&T) -> [f64; 3]) -> Vec<f64> {
    let mut s = 0.0;
    let mut out = Vec::with_capacity(points.len());
    for (k, p) in points.iter().enumerate() {
        if let Some(prev) = k.checked_sub(1).and_then(|j| points.get(j)) {
            let (a, b) = (at(prev), at(p));
            s += (0..3).map(|i| (b[i] - a[i]).powi(2)).sum::<f64>().sqrt();
        }
        out.push(s);
    }
    out
}

/// For each dense waypoint, the class of the sparse waypoint nearest in arc length along the
/// same stroke.
fn classes_at_dense(dense: &[PlannedWaypoint], sparse: &[Waypoint]) -> Vec<SegmentClass> {
    let sparse_strokes: Vec<&[Waypoint]> = sparse.chunk_by(|a, b| a.stroke == b.stroke).collect();
    let mut out = Vec::with_capacity(dense.len());
    for (d, s) in strokes(dense).into_iter().zip(sparse_strokes) {
        let (ad, as_) = (
            arc_lengths(d, at),
            arc_lengths(s, |w| w.position.map(f64::from).into()),
        );
        let mut j = 0;
        for a in ad {
            while j + 1 < as_.len() && (as_[j + 1] - a).abs() <= (as_[j] - a).abs() {
                j += 1;
            }
            out.push(s[j].segment);
        }
    }
    out
}

fn agreement(a: &[SegmentClass], b: &[SegmentClass]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).filter(|(a, b)| a == b).count() as f64 / a.len() as f64
}

/// Sparse-vs-dense-segmentation, sparse-vs-truth and dense-vs-truth agreement, pooled.
#[derive(Default)]
struct Tally {
    waypoints: usize,
    sparse: usize,
    agree_dense: f64,
    agree_truth: f64,
    dense_truth: f64,
}

impl Tally {
    fn add(&mut self, dense: &[PlannedWaypoint]) {
        let truth: Vec<SegmentClass> = dense.iter().filter_map(|w| w.segment).collect();
        let sparse = sparse_of(dense);
        let n = dense.len() as f64;
        self.sparse += sparse.len();
        let from_sparse = classes_at_dense(dense, &prepared(sparse));
        let dense_tagged: Vec<SegmentClass> = Segmenter::default()
            .tag(dense)
            .iter()
            .map(|w| w.segment)
            .collect();
        self.agree_dense += n * agreement(&from_sparse, &dense_tagged);
        self.agree_truth += n * agreement(&from_sparse, &truth);
        self.dense_truth += n * agreement(&dense_tagged, &truth);
        self.waypoints += dense.len();
    }

    fn check(&self, name: &str) {
        let n = self.waypoints as f64;
        let (dense, truth, base) = (
            self.agree_dense / n,
            self.agree_truth / n,
            self.dense_truth / n,
        );
        eprintln!(
            "{name}: {} dense waypoints from {} sparse; sparse vs dense segmentation {dense:.4}, \
             vs truth {truth:.4} (dense vs truth {base:.4})",
            self.waypoints, self.sparse
        );
        assert!(
            dense >= 0.98,
            "{name}: sparse vs dense segmentation {dense}"
        );
        assert!(
            truth >= base - 0.01,
            "{name}: sparse vs truth {truth}, dense {base}"
        );
    }
}

#[test]
fn every_family_given_by_its_corner_points_segments_like_its_dense_path() {
    for family in Family::ALL {
        let mut tally = Tally::default();
        for seed in 0..12 {
            tally.add(&workpiece(family, seed).path());
        }
        tally.check(family.name());
        // The rectilinear families reduce to their corners: the test compares sparse with dense.
        // Arcs and curved surfaces keep most points at a 1 µm tolerance.
        let rectilinear = family.name() != "freeform";
        let thinned = tally.sparse * if rectilinear { 20 } else { 1 } < tally.waypoints;
        assert!(thinned, "{family}: the sparse path is sparse");
    }
}

/// A small deterministic generator (no dependency for it).
fn uniform(seed: &mut u64, lo: f64, hi: f64) -> f64 {
    *seed = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    lo + (hi - lo) * ((*seed >> 11) as f64 / (1u64 << 53) as f64)
}

/// A raster (boustrophedon) as one stroke's corners: passes of length 0.2–1 m along a random
/// heading, joined by hairpins of pitch 10–80 mm, some passes turning through a short jog.
fn raster(seed: &mut u64) -> Vec<[f64; 3]> {
    let heading = uniform(seed, 0.0, std::f64::consts::TAU);
    let (along, across) = (
        [heading.cos(), heading.sin()],
        [-heading.sin(), heading.cos()],
    );
    let length = uniform(seed, 0.2, 1.0);
    let origin = [uniform(seed, -1.0, 1.0), uniform(seed, -1.0, 1.0)];
    let passes = uniform(seed, 2.0, 7.0) as usize;
    let mut corners = Vec::new();
    let mut offset = 0.0;
    for k in 0..passes {
        let (a, b) = if k % 2 == 0 {
            (0.0, length)
        } else {
            (length, 0.0)
        };
        for t in [a, b] {
            corners.push([
                origin[0] + along[0] * t + across[0] * offset,
                origin[1] + along[1] * t + across[1] * offset,
                0.2,
            ]);
        }
        offset += uniform(seed, 0.01, 0.08);
    }
    corners
}

/// The dense version of a polyline: points at most `spacing` apart, classed by the definition
/// of a corner (`corner_truth`, the workpieces' ground truth).
fn dense_polyline(corners: &[[f64; 3]], spacing: f64, stroke: u16) -> Vec<PlannedWaypoint> {
    let mut points: Vec<[f64; 3]> = Vec::new();
    for pair in corners.windows(2) {
        let len = (0..3)
            .map(|i| (pair[1][i] - pair[0][i]).powi(2))
            .sum::<f64>()
            .sqrt();
        let n = (len / spacing).ceil().max(1.0) as usize;
        points.extend((0..n).map(|i| {
            let t = i as f64 / n as f64;
            std::array::from_fn(|j| pair[0][j] + (pair[1][j] - pair[0][j]) * t)
        }));
    }
    points.extend(corners.last());
    let truth = corner_truth(&points, &vec![stroke; points.len()], WINDOW, CORNER_TURN);
    let down = Quat::from_axis_angle(&Vec3::x_axis(), std::f32::consts::PI);
    points
        .iter()
        .zip(truth)
        .map(|(p, class)| PlannedWaypoint {
            position: Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32),
            orientation: down,
            stroke,
            segment: Some(class),
            proximity: knack_core::Proximity::NONE,
        })
        .collect()
}

#[test]
fn random_rasters_given_by_their_corners_segment_like_their_dense_versions() {
    let mut seed = 15;
    let mut tally = Tally::default();
    for _ in 0..60 {
        // A dense version as a CAD tool might export it: 0.5 to 2 mm spacing.
        let spacing = uniform(&mut seed, 0.25, 1.0) * SPACING;
        let dense: Vec<PlannedWaypoint> = (0..3)
            .flat_map(|stroke| dense_polyline(&raster(&mut seed), spacing, stroke))
            .collect();
        tally.add(&dense);
    }
    tally.check("random rasters");
}
