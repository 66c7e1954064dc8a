//! SVD sliding-window segmentation (the paper's, docs/design.md), as one O(n) pass.
//!
//! For every waypoint, the points of its stroke within ±`window`/2 of arc length are fitted by
//! their principal line (the first singular vector of the centred points). The sum of squared
//! distances to that line is the scatter matrix's trace minus its largest eigenvalue; the
//! waypoint is `straight` when the RMS distance, √(residual / n), is below `threshold`, else
//! `corner`. A majority vote over ±`vote_window`/2 of arc length then smooths the labels.
//!
//! Running sums of x and x xᵀ slide with the window, so each waypoint costs O(1) (one closed-form
//! 3×3 eigenvalue), never an SVD from scratch. Windows are truncated at stroke ends (the
//! reference pads with the edge value), and a stroke shorter than the window is one window.
//!
//! Units: metres. The defaults match the reference's 15-point window at 2 mm spacing (28 mm) and
//! its residual bound of 0.001 mm² over 15 points, an RMS distance of 8.2 µm.

use knack_core::{SegmentClass, Waypoint};
use knack_formats::PlannedWaypoint;

/// Segmentation settings, metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segmenter {
    /// Arc length of the fitting window.
    pub window: f64,
    /// RMS distance from the principal line under which a window is straight.
    pub threshold: f64,
    /// Arc length of the majority vote.
    pub vote_window: f64,
}

impl Default for Segmenter {
    fn default() -> Self {
        Self {
            window: 0.028,
            threshold: 8.2e-6,
            vote_window: 0.028,
        }
    }
}

/// Running first and second moments of a set of points.
#[derive(Clone, Copy, Default)]
struct Moments {
    n: f64,
    sum: [f64; 3],
    /// xx, yy, zz, xy, xz, yz
    outer: [f64; 6],
}

impl Moments {
    fn add(&mut self, p: &[f64; 3], sign: f64) {
        let [x, y, z] = *p;
        self.n += sign;
        for (s, v) in self.sum.iter_mut().zip([x, y, z]) {
            *s += sign * v;
        }
        for (o, v) in self
            .outer
            .iter_mut()
            .zip([x * x, y * y, z * z, x * y, x * z, y * z])
        {
            *o += sign * v;
        }
    }

    /// Scatter matrix of the points about their mean, [xx, yy, zz, xy, xz, yz].
    fn scatter(&self) -> [f64; 6] {
        let [sx, sy, sz] = self.sum;
        let n = self.n.max(1.0);
        let [xx, yy, zz, xy, xz, yz] = self.outer;
        [
            xx - sx * sx / n,
            yy - sy * sy / n,
            zz - sz * sz / n,
            xy - sx * sy / n,
            xz - sx * sz / n,
            yz - sy * sz / n,
        ]
    }

    /// True when the sum of squared distances of the points to their principal line, i.e. the
    /// scatter's trace minus its largest eigenvalue λ1, is below `bound`.
    ///
    /// Decided without solving for λ1: with λ0 = trace − bound, the residual is below the bound
    /// exactly when λ1 > λ0. Whenever λ0 > trace / 2 (which exceeds the middle eigenvalue), the
    /// monic characteristic polynomial det(λ0 I − C) is negative between the middle and the
    /// largest root and positive beyond it, so its sign decides. Otherwise (a window whose whole
    /// spread is within twice the bound) λ1 is computed in closed form.
    fn within(&self, bound: f64) -> bool {
        if self.n < 2.5 {
            return true;
        }
        let c = self.scatter();
        let [a, b, d, e, f, g] = c;
        let trace = a + b + d;
        let l0 = trace - bound;
        if l0 <= trace / 2.0 {
            return trace - largest_eigenvalue(&c) < bound;
        }
        let (a, b, d) = (l0 - a, l0 - b, l0 - d);
        let det = a * (b * d - g * g) - e * (e * d + g * f) - f * (e * g + b * f);
        det < 0.0
    }
}

/// Largest eigenvalue of a symmetric 3×3 matrix [xx, yy, zz, xy, xz, yz] (Smith's closed form).
fn largest_eigenvalue(c: &[f64; 6]) -> f64 {
    let [a, b, d, e, f, g] = *c;
    let off = e * e + f * f + g * g;
    let q = (a + b + d) / 3.0;
    let p2 = (a - q).powi(2) + (b - q).powi(2) + (d - q).powi(2) + 2.0 * off;
    if p2 <= 1e-300 {
        return q;
    }
    let p = libm::sqrt(p2 / 6.0);
    let (ba, bb, bd) = ((a - q) / p, (b - q) / p, (d - q) / p);
    let (be, bf, bg) = (e / p, f / p, g / p);
    let det = ba * (bb * bd - bg * bg) - be * (be * bd - bg * bf) + bf * (be * bg - bb * bf);
    let phi = libm::acos((det / 2.0).clamp(-1.0, 1.0)) / 3.0;
    q + 2.0 * p * libm::cos(phi)
}

impl Segmenter {
    /// The planned waypoints with their classes decided by segmentation.
    pub fn tag(&self, planned: &[PlannedWaypoint]) -> Vec<Waypoint> {
        let points: Vec<[f64; 3]> = planned
            .iter()
            .map(|w| w.position.map(f64::from).into())
            .collect();
        let strokes: Vec<u16> = planned.iter().map(|w| w.stroke).collect();
        let classes = self.segment(&points, &strokes);
        planned
            .iter()
            .zip(classes)
            .map(|(w, segment)| w.with_segment(segment))
            .collect()
    }

    /// The waypoints as tagged in the file when every one has a class, else segmented.
    pub fn tag_missing(&self, planned: &[PlannedWaypoint]) -> Vec<Waypoint> {
        let given: Option<Vec<Waypoint>> = planned
            .iter()
            .map(|w| w.segment.map(|segment| w.with_segment(segment)))
            .collect();
        given.unwrap_or_else(|| self.tag(planned))
    }

    /// Classes for `points` (metres), strokes given per point; strokes are contiguous runs.
    pub fn segment(&self, points: &[[f64; 3]], strokes: &[u16]) -> Vec<SegmentClass> {
        let mut out = Vec::with_capacity(points.len());
        let mut start = 0;
        while start < points.len() {
            let id = strokes.get(start);
            let len = strokes
                .get(start..)
                .map_or(0, |s| s.iter().take_while(|s| Some(*s) == id).count())
                .max(1);
            let end = (start + len).min(points.len());
            out.extend(self.segment_stroke(points.get(start..end).unwrap_or(&[])));
            start = end;
        }
        out
    }

    fn segment_stroke(&self, points: &[[f64; 3]]) -> Vec<SegmentClass> {
        let Some(origin) = points.first().copied() else {
            return Vec::new();
        };
        // Relative to the stroke's first point: keeps the moments' cancellation small.
        let local: Vec<[f64; 3]> = points
            .iter()
            .map(|p| [p[0] - origin[0], p[1] - origin[1], p[2] - origin[2]])
            .collect();
        let arc = arc_lengths(&local);
        let straight: Vec<bool> = sliding(&arc, self.window, |lo, hi, m: &mut Moments, add| {
            for p in local.get(lo..hi).unwrap_or(&[]) {
                m.add(p, if add { 1.0 } else { -1.0 });
            }
        })
        .into_iter()
        .map(|m| m.within(self.threshold * self.threshold * m.n))
        .collect();
        sliding(
            &arc,
            self.vote_window,
            |lo, hi, votes: &mut (i64, i64), add| {
                for s in straight.get(lo..hi).unwrap_or(&[]) {
                    let d = if add { 1 } else { -1 };
                    if *s {
                        votes.0 += d
                    } else {
                        votes.1 += d
                    }
                }
            },
        )
        .into_iter()
        .map(|(s, c)| {
            if s >= c {
                SegmentClass::Straight
            } else {
                SegmentClass::Corner
            }
        })
        .collect()
    }
}

fn arc_lengths(points: &[[f64; 3]]) -> Vec<f64> {
    let mut s = 0.0;
    let mut prev = points.first().copied().unwrap_or([0.0; 3]);
    points
        .iter()
        .map(|p| {
            s += ((p[0] - prev[0]).powi(2) + (p[1] - prev[1]).powi(2) + (p[2] - prev[2]).powi(2))
                .sqrt();
            prev = *p;
            s
        })
        .collect()
}

/// For each point i, the accumulator over points with |arc − arc_i| <= width / 2, kept up to
/// date by `update(lo, hi, acc, add)` as the window's ends move: each point enters and leaves
/// once, so the pass is O(n).
fn sliding<A: Copy + Default>(
    arc: &[f64],
    width: f64,
    mut update: impl FnMut(usize, usize, &mut A, bool),
) -> Vec<A> {
    let half = width / 2.0;
    let (mut lo, mut hi) = (0, 0);
    let mut acc = A::default();
    let mut out = Vec::with_capacity(arc.len());
    for &s in arc {
        let new_hi = hi
            + arc.get(hi..).map_or(0, |rest| {
                rest.iter().take_while(|&&a| a <= s + half).count()
            });
        update(hi, new_hi, &mut acc, true);
        hi = new_hi;
        let new_lo = lo
            + arc
                .get(lo..)
                .map_or(0, |rest| rest.iter().take_while(|&&a| a < s - half).count());
        update(lo, new_lo, &mut acc, false);
        lo = new_lo;
        out.push(acc);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use SegmentClass::{Corner, Straight};

    fn l_shape(arm: usize) -> Vec<[f64; 3]> {
        (0..=2 * arm)
            .map(|i| {
                if i <= arm {
                    [i as f64 * 0.002, 0.0, 0.0]
                } else {
                    [arm as f64 * 0.002, (i - arm) as f64 * 0.002, 0.0]
                }
            })
            .collect()
    }

    #[test]
    fn a_line_is_straight_and_an_l_has_one_corner_at_its_bend() {
        let points = l_shape(100);
        let classes = Segmenter::default().segment(&points, &vec![0; points.len()]);
        let corners: Vec<usize> = (0..points.len())
            .filter(|&i| classes[i] == Corner)
            .collect();
        assert!(!corners.is_empty());
        assert!(corners.iter().all(|&i| i.abs_diff(100) <= 7), "{corners:?}");
        assert!(classes[..90]
            .iter()
            .chain(&classes[111..])
            .all(|&c| c == Straight));
    }

    #[test]
    fn an_arc_is_a_corner() {
        let points: Vec<[f64; 3]> = (0..200)
            .map(|i| {
                let a = i as f64 * 0.002 / 0.3;
                [0.3 * a.sin(), 0.3 - 0.3 * a.cos(), 0.1]
            })
            .collect();
        let classes = Segmenter::default().segment(&points, &vec![4; points.len()]);
        assert!(classes.iter().all(|&c| c == Corner));
    }

    #[test]
    fn strokes_are_segmented_apart_and_short_ones_work() {
        let mut points: Vec<[f64; 3]> = (0..50).map(|i| [i as f64 * 0.002, 0.0, 0.0]).collect();
        points.extend((0..3).map(|i| [0.5 + i as f64 * 0.002, 0.5, 0.0]));
        let mut strokes = vec![0; 50];
        strokes.extend([1, 1, 1]);
        let classes = Segmenter::default().segment(&points, &strokes);
        assert_eq!(classes.len(), 53);
        // The jump between strokes is no corner: windows never span two strokes.
        assert!(classes.iter().all(|&c| c == Straight), "{classes:?}");
    }

    #[test]
    fn the_sign_test_decides_as_the_eigenvalue_does() {
        let mut seed = 12345u64;
        let mut next = move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let mut decided = [0, 0];
        for case in 0..20_000 {
            // Points near a line with a random amount of scatter around it.
            let spread = 10f64.powf(-7.0 + 4.0 * (next() + 0.5));
            let dir = [next(), next(), next()];
            let mut m = Moments::default();
            for i in 0..15 {
                let t = i as f64 * 0.002;
                let p = [
                    dir[0] * t + spread * next(),
                    dir[1] * t + spread * next(),
                    dir[2] * t + spread * next(),
                ];
                m.add(&p, 1.0);
            }
            let bound = 15.0 * 8.2e-6f64.powi(2);
            let c = m.scatter();
            let exact = c[0] + c[1] + c[2] - largest_eigenvalue(&c) < bound;
            assert_eq!(m.within(bound), exact, "case {case}: spread {spread}");
            decided[usize::from(exact)] += 1;
        }
        assert!(decided[0] > 1000 && decided[1] > 1000, "{decided:?}");
    }

    #[test]
    fn eigenvalue_matches_a_known_matrix() {
        // diag(3, 1, 2) rotated is still {3, 2, 1}.
        assert!((largest_eigenvalue(&[3.0, 1.0, 2.0, 0.0, 0.0, 0.0]) - 3.0).abs() < 1e-12);
        // [[2,1,0],[1,2,0],[0,0,1]] has eigenvalues 3, 1, 1.
        assert!((largest_eigenvalue(&[2.0, 2.0, 1.0, 1.0, 0.0, 0.0]) - 3.0).abs() < 1e-12);
    }
}
