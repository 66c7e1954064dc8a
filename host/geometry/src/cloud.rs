//! CAD point clouds for the PointNet++ encoder, and its sampling and grouping indices.
//!
//! One source of truth: the trainer reads these arrays and never recomputes them, so training
//! and inference see the same points and groups. Everything is deterministic: a seeded
//! generator for the surface samples, farthest-point sampling from index 0, ball queries in
//! index order.

use knack_formats::Mesh;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// One set-abstraction level: how many centroids, the ball radius, the points per ball.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Level {
    pub centroids: usize,
    pub radius: f32,
    pub samples: usize,
}

/// The paper's PointNet++ SSG sampling: 1024 points; SA1 512 / 0.2 / 32; SA2 128 / 0.4 / 64.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CloudSpec {
    pub points: usize,
    pub levels: [Level; 2],
}

impl Default for CloudSpec {
    fn default() -> Self {
        Self {
            points: 1024,
            levels: [
                Level {
                    centroids: 512,
                    radius: 0.2,
                    samples: 32,
                },
                Level {
                    centroids: 128,
                    radius: 0.4,
                    samples: 64,
                },
            ],
        }
    }
}

/// A sampled, normalised cloud and its indices.
///
/// The points are in the cloud's own principal frame: centred on their mean, axes along the
/// principal directions by decreasing spread, each of the first two pointing where the
/// points' third moment along it is positive, the third completing a right-handed frame, and
/// scaled into the unit sphere. So a workpiece rotated or moved anywhere in the world gives
/// the same cloud, up to the frame's ambiguities: axes of equal spread (a square plate's two
/// in-plane axes) and signs where the third moment vanishes (a symmetric part). The trainer
/// augments the clouds with exactly those ambiguities (MODELS.md, "Pose").
#[derive(Clone, Debug, PartialEq)]
pub struct Cloud {
    /// Points centred on their mean and scaled into the unit sphere.
    pub points: Vec<[f32; 3]>,
    /// Per level: centroid indices into the previous level's points (level 0: into `points`).
    pub centroids: [Vec<u32>; 2],
    /// Per level: `samples` indices per centroid into the previous level's points.
    pub groups: [Vec<u32>; 2],
}

impl CloudSpec {
    /// Samples `mesh` (area-weighted, seeded) and computes both levels' indices.
    pub fn cloud(&self, mesh: &Mesh, seed: u64) -> Cloud {
        let points = normalised(&surface_samples(mesh, self.points, seed));
        let [l1, l2] = self.levels;
        let c1 = farthest_points(&points, l1.centroids);
        let g1 = ball_query(&points, &c1, l1.radius, l1.samples);
        let level1: Vec<[f32; 3]> = c1.iter().map(|&i| points[i as usize]).collect();
        let c2 = farthest_points(&level1, l2.centroids);
        let g2 = ball_query(&level1, &c2, l2.radius, l2.samples);
        Cloud {
            points,
            centroids: [c1, c2],
            groups: [g1, g2],
        }
    }
}

/// `count` points uniformly distributed over the mesh's surface.
fn surface_samples(mesh: &Mesh, count: usize, seed: u64) -> Vec<[f64; 3]> {
    let mut cumulative = Vec::with_capacity(mesh.triangles.len());
    let mut total = 0.0;
    for i in 0..mesh.triangles.len() {
        total += mesh.triangle_area(i);
        cumulative.push(total);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..count)
        .map(|_| {
            let pick = rng.random::<f64>() * total;
            let t = cumulative
                .partition_point(|&c| c < pick)
                .min(cumulative.len().saturating_sub(1));
            let [a, b, c] = mesh.corners(t);
            let (r1, r2) = (rng.random::<f64>().sqrt(), rng.random::<f64>());
            let (u, v, w) = (1.0 - r1, r1 * (1.0 - r2), r1 * r2);
            [0, 1, 2].map(|k| u * a[k] + v * b[k] + w * c[k])
        })
        .collect()
}

fn normalised(points: &[[f64; 3]]) -> Vec<[f32; 3]> {
    let n = points.len().max(1) as f64;
    let mean = [0, 1, 2].map(|k| points.iter().map(|p| p[k]).sum::<f64>() / n);
    let centred: Vec<nalgebra::Vector3<f64>> = points
        .iter()
        .map(|p| nalgebra::Vector3::from([0, 1, 2].map(|k| p[k] - mean[k])))
        .collect();
    let frame = principal_frame(&centred);
    let centred: Vec<[f64; 3]> = centred.iter().map(|p| (frame * p).into()).collect();
    let radius = centred
        .iter()
        .map(|p| (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt())
        .fold(0.0, f64::max);
    let scale = if radius > 0.0 { 1.0 / radius } else { 1.0 };
    centred
        .iter()
        .map(|p| p.map(|c| (c * scale) as f32))
        .collect()
}

/// The rotation into the principal frame of centred points (see [`Cloud`]): its rows are the
/// frame's axes.
fn principal_frame(centred: &[nalgebra::Vector3<f64>]) -> nalgebra::Matrix3<f64> {
    let covariance = centred
        .iter()
        .fold(nalgebra::Matrix3::zeros(), |c, p| c + p * p.transpose());
    let eigen = nalgebra::SymmetricEigen::new(covariance);
    let mut order = [0, 1, 2];
    order.sort_by(|&a, &b| eigen.eigenvalues[b].total_cmp(&eigen.eigenvalues[a]));
    let oriented = |k: usize| {
        let axis: nalgebra::Vector3<f64> = eigen.eigenvectors.column(order[k]).into();
        let skew: f64 = centred.iter().map(|p| p.dot(&axis).powi(3)).sum();
        if skew < 0.0 {
            -axis
        } else {
            axis
        }
    };
    let (x, y) = (oriented(0), oriented(1));
    nalgebra::Matrix3::from_rows(&[x.transpose(), y.transpose(), x.cross(&y).transpose()])
}

fn distance2(a: &[f32; 3], b: &[f32; 3]) -> f32 {
    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)
}

/// Farthest-point sampling from index 0; ties go to the lowest index.
pub fn farthest_points(points: &[[f32; 3]], count: usize) -> Vec<u32> {
    let mut nearest = vec![f32::INFINITY; points.len()];
    let mut chosen = Vec::with_capacity(count);
    let mut current = 0usize;
    for _ in 0..count.min(points.len()) {
        chosen.push(current as u32);
        let c = points[current];
        let mut best = (0usize, -1.0f32);
        for (i, p) in points.iter().enumerate() {
            let d = distance2(p, &c).min(nearest[i]);
            nearest[i] = d;
            if d > best.1 {
                best = (i, d);
            }
        }
        current = best.0;
    }
    chosen
}

/// For each centroid, the first `samples` points (in index order) within `radius`, padded with
/// the first one found (the centroid itself is always within).
pub fn ball_query(points: &[[f32; 3]], centroids: &[u32], radius: f32, samples: usize) -> Vec<u32> {
    let r2 = radius * radius;
    let mut out = Vec::with_capacity(centroids.len() * samples);
    for &c in centroids {
        let centre = points[c as usize];
        let start = out.len();
        out.extend(
            points
                .iter()
                .enumerate()
                .filter(|(_, p)| distance2(p, &centre) <= r2)
                .map(|(i, _)| i as u32)
                .take(samples),
        );
        let first = out.get(start).copied().unwrap_or(c);
        out.resize(start + samples, first);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::workpiece::{workpiece, Family};

    #[test]
    fn clouds_are_deterministic_normalised_and_well_indexed() {
        let w = workpiece(Family::Window, 3);
        let spec = CloudSpec::default();
        let a = spec.cloud(&w.mesh, 7);
        assert_eq!(a, spec.cloud(&w.mesh, 7));
        assert_ne!(a.points, spec.cloud(&w.mesh, 8).points);
        assert_eq!(a.points.len(), 1024);
        let max = a
            .points
            .iter()
            .map(|p| distance2(p, &[0.0; 3]).sqrt())
            .fold(0.0, f32::max);
        assert!((max - 1.0).abs() < 1e-5);
        assert_eq!(a.centroids[0].len(), 512);
        assert_eq!(a.groups[0].len(), 512 * 32);
        assert_eq!(a.centroids[1].len(), 128);
        assert_eq!(a.groups[1].len(), 128 * 64);
        assert!(a.groups[0].iter().all(|&i| i < 1024) && a.groups[1].iter().all(|&i| i < 512));
        let mut distinct = a.centroids[0].clone();
        distinct.sort();
        distinct.dedup();
        assert_eq!(distinct.len(), 512, "farthest points are distinct");
    }

    /// Invariant: a workpiece rotated by any rotation and moved anywhere gives the same
    /// cloud (to float precision) when its principal frame is unambiguous: an L-shape, whose
    /// spreads differ and whose third moments do not vanish.
    #[test]
    fn clouds_do_not_depend_on_the_workpiece_pose() {
        use rand::Rng;
        let mesh = workpiece(Family::Lshape, 5).mesh;
        let spec = CloudSpec::default();
        let base = spec.cloud(&mesh, 3);
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for _ in 0..20 {
            let axis = nalgebra::Vector3::new(
                rng.random::<f64>() - 0.5,
                rng.random::<f64>() - 0.5,
                rng.random::<f64>() - 0.5,
            );
            let rotation = nalgebra::Rotation3::new(
                axis.normalize() * rng.random_range(0.0..std::f64::consts::PI),
            );
            let shift = nalgebra::Vector3::new(rng.random_range(-20.0..20.0), 5.0, -3.0);
            let mut moved = mesh.clone();
            for v in &mut moved.vertices {
                *v = (rotation * nalgebra::Vector3::from(*v) + shift).into();
            }
            let cloud = spec.cloud(&moved, 3);
            let worst = cloud
                .points
                .iter()
                .zip(&base.points)
                .map(|(a, b)| distance2(a, b).sqrt())
                .fold(0.0, f32::max);
            assert!(worst < 1e-4, "moved cloud off by {worst}");
        }
    }
}
