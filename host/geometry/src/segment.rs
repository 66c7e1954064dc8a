//! Segmentation by the turn of the path over a window of arc length, as one O(n) pass.
//!
//! **What a corner is.** A waypoint at arc length s of its stroke is a `corner` when the
//! direction of travel at s − `window`/2 and at s + `window`/2 differ by `corner_turn` or more,
//! else `straight`. Directions beyond a stroke's ends are taken at the ends. With the defaults
//! (28 mm, 30°), a bend of 30° or more makes the waypoints within 14 mm of it corners, and an
//! arc of radius R turns 28 mm / R over the window: arcs tighter than 53.5 mm radius are
//! corners along their length and for 14 mm beyond each end, wider arcs are straight. The
//! definition uses the path alone, so it holds for any turn, any sampling and any pose:
//! [`corner_truth`] applies it exactly to a clean polyline, [`Segmenter`] estimates it from
//! waypoints that may carry noise.
//!
//! **The estimate.** Arc length is measured on the path smoothed by a moving average over
//! `smoothing` of arc length, so that noise does not lengthen it. The direction at arc length c
//! is the difference of the mean positions of the points in [c, c + `tangent`/2] and in
//! [c − `tangent`/2, c), with c kept at least `tangent`/2 inside the stroke: averaging over
//! `tangent` makes the estimate robust to noise of a millimetre at 2 mm spacing, and on an arc
//! it is exactly the tangent at c. A majority vote over ±`vote_window`/2 of arc length then
//! removes isolated labels. Every window slides with monotone pointers over running sums, so
//! each point enters and leaves each window once.
//!
//! Units: metres. Work in f64, relative to the stroke's first point. Windows never span two
//! strokes, so the jump to the next stroke is no corner.

use knack_core::{SegmentClass, Waypoint};
use knack_formats::PlannedWaypoint;
use rayon::prelude::*;

/// Segmentation settings, metres and radians.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segmenter {
    /// Arc length between the two directions compared.
    pub window: f64,
    /// Turn between them at or above which a waypoint is a corner, radians.
    pub corner_turn: f64,
    /// Arc length over which a direction is estimated.
    pub tangent: f64,
    /// Arc length of the moving average that arc length is measured on.
    pub smoothing: f64,
    /// Arc length of the majority vote.
    pub vote_window: f64,
}

/// The default window: the reference's 15 points at 2 mm spacing.
pub const WINDOW: f64 = 0.028;
/// The default corner turn, 30 degrees.
pub const CORNER_TURN: f64 = std::f64::consts::PI / 6.0;

impl Default for Segmenter {
    fn default() -> Self {
        Self {
            window: WINDOW,
            corner_turn: CORNER_TURN,
            tangent: 0.016,
            smoothing: 0.012,
            vote_window: WINDOW,
        }
    }
}

impl Segmenter {
    /// The planned waypoints with their classes decided by segmentation.
    pub fn tag(&self, planned: &[PlannedWaypoint]) -> Vec<Waypoint> {
        let lengths = stroke_lengths_of(planned.iter().map(|w| w.stroke));
        let classes = per_stroke(planned, &lengths, |stroke| {
            let at = |w: &PlannedWaypoint| -> [f64; 3] { w.position.map(f64::from).into() };
            self.segment_local(&relative_to_first(stroke.iter().map(at)))
        });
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
        per_stroke(points, &stroke_lengths(strokes), |stroke| {
            self.segment_local(&relative_to_first(stroke.iter().copied()))
        })
    }

    /// Classes for one stroke's points, relative to its first.
    fn segment_local(&self, local: &[[f64; 3]]) -> Vec<SegmentClass> {
        let raw = arc_lengths(local);
        let smooth = moving_average(local, &raw, self.smoothing);
        let arc = arc_lengths(&smooth);
        let turned = self.turns(local, &arc);
        vote(&arc, &turned, self.vote_window)
    }

    /// Per point, whether the estimated turn over the window reaches the corner turn.
    fn turns(&self, points: &[[f64; 3]], arc: &[f64]) -> Vec<bool> {
        let length = arc.last().copied().unwrap_or(0.0);
        let half = self.tangent / 2.0;
        let reach = self.window / 2.0;
        let centre = |c: f64| c.clamp(0.0, length);
        let mut before = Direction::new(points, arc, half);
        let mut after = Direction::new(points, arc, half);
        let turned = Turn::new(self.corner_turn);
        arc.iter()
            .map(|&s| {
                let a = before.at(centre(s - reach));
                let b = after.at(centre(s + reach));
                turned.reaches(a, b)
            })
            .collect()
    }
}

/// Whether two directions differ by a turn or more, decided without roots or divisions.
struct Turn {
    cos: f64,
}

impl Turn {
    fn new(turn: f64) -> Self {
        Self { cos: turn.cos() }
    }

    /// The angle between `a` and `b` is at least the turn; `false` when either has no length.
    fn reaches(&self, a: [f64; 3], b: [f64; 3]) -> bool {
        let (aa, bb, ab) = (dot(a, a), dot(b, b), dot(a, b));
        if aa <= 1e-24 || bb <= 1e-24 {
            return false;
        }
        // cos(angle) = ab / √(aa bb) ≤ cos(turn), squared with the signs kept.
        let lhs = ab * ab.abs();
        let rhs = self.cos * self.cos.abs() * aa * bb;
        lhs <= rhs
    }
}

/// The direction of travel estimated at arc lengths that never decrease between calls.
struct Direction<'a> {
    points: &'a [[f64; 3]],
    back: RangeMean<'a>,
    ahead: RangeMean<'a>,
    half: f64,
}

impl<'a> Direction<'a> {
    fn new(points: &'a [[f64; 3]], arc: &'a [f64], half: f64) -> Self {
        Self {
            points,
            back: RangeMean::new(points, arc),
            ahead: RangeMean::new(points, arc),
            half,
        }
    }

    /// Mean position of [c, c + half] minus that of [c − half, c), times a positive factor
    /// (both counts: no division).
    fn at(&mut self, c: f64) -> [f64; 3] {
        let (before, nb) = match self.back.over(c - self.half, c) {
            (_, 0) => (self.point(self.back.hi.saturating_sub(1)), 1.0),
            (sum, n) => (sum, n as f64),
        };
        let (after, na) = match self.ahead.over(c, c + self.half * (1.0 + 1e-9)) {
            (_, 0) => (self.point(self.ahead.lo), 1.0),
            (sum, n) => (sum, n as f64),
        };
        std::array::from_fn(|k| after[k] * nb - before[k] * na)
    }

    fn point(&self, i: usize) -> [f64; 3] {
        let last = self.points.len().saturating_sub(1);
        self.points.get(i.min(last)).copied().unwrap_or([0.0; 3])
    }
}

/// The mean of the points whose arc length lies in a range whose ends never decrease.
struct RangeMean<'a> {
    points: &'a [[f64; 3]],
    arc: &'a [f64],
    lo: usize,
    hi: usize,
    sum: [f64; 3],
}

impl<'a> RangeMean<'a> {
    fn new(points: &'a [[f64; 3]], arc: &'a [f64]) -> Self {
        Self {
            points,
            arc,
            lo: 0,
            hi: 0,
            sum: [0.0; 3],
        }
    }

    /// Sum and count of the points with arc ∈ [from, to).
    fn over(&mut self, from: f64, to: f64) -> ([f64; 3], usize) {
        while self.arc.get(self.hi).is_some_and(|&a| a < to) {
            self.sum = add(self.sum, self.points[self.hi]);
            self.hi += 1;
        }
        while self.lo < self.hi && self.arc.get(self.lo).is_some_and(|&a| a < from) {
            self.sum = sub(self.sum, self.points[self.lo]);
            self.lo += 1;
        }
        (self.sum, self.hi - self.lo)
    }
}

/// The ground truth of a clean polyline: per point, whether the directions of the polyline's
/// legs at arc length s ± `window`/2 (clamped to the stroke) differ by `corner_turn` or more.
pub fn corner_truth(
    points: &[[f64; 3]],
    strokes: &[u16],
    window: f64,
    corner_turn: f64,
) -> Vec<SegmentClass> {
    per_stroke(points, &stroke_lengths(strokes), |stroke| {
        let local = relative_to_first(stroke.iter().copied());
        let arc = arc_lengths(&local);
        let turned = Turn::new(corner_turn);
        arc.iter()
            .map(|&s| {
                let a = leg_direction(&local, &arc, s - window / 2.0);
                let b = leg_direction(&local, &arc, s + window / 2.0);
                class_of(turned.reaches(a, b))
            })
            .collect()
    })
}

/// Direction of the polyline leg that holds arc length `s` (its first or last leg beyond the
/// ends; a vertex belongs to the leg after it).
fn leg_direction(points: &[[f64; 3]], arc: &[f64], s: f64) -> [f64; 3] {
    let legs = points.len().saturating_sub(1);
    let after = arc.partition_point(|&a| a <= s).clamp(1, legs.max(1));
    let mut i = after;
    // Skip zero-length legs: look for the nearest leg that has a direction.
    while i > 1 && arc[i] - arc[i - 1] <= 0.0 {
        i -= 1;
    }
    match (points.get(i - 1), points.get(i)) {
        (Some(a), Some(b)) => sub(*b, *a),
        _ => [0.0; 3],
    }
}

/// Positions (f64) and stroke ids of planned waypoints.
pub fn points_and_strokes(planned: &[PlannedWaypoint]) -> (Vec<[f64; 3]>, Vec<u16>) {
    planned
        .iter()
        .map(|w| -> ([f64; 3], u16) { (w.position.map(f64::from).into(), w.stroke) })
        .unzip()
}

/// Runs `f` on each stroke (`lengths` of consecutive items), the strokes spread over the
/// cores, and joins the results in stroke order: a stroke's result is its own whatever the
/// number of threads.
fn per_stroke<P: Sync, T: Send>(
    items: &[P],
    lengths: &[usize],
    f: impl Fn(&[P]) -> Vec<T> + Sync,
) -> Vec<T> {
    let mut start = 0;
    let strokes: Vec<&[P]> = lengths
        .iter()
        .map(|len| {
            let end = (start + len).min(items.len());
            let stroke = items.get(start..end).unwrap_or(&[]);
            start = end;
            stroke
        })
        .collect();
    let results: Vec<Vec<T>> = strokes.into_par_iter().map(&f).collect();
    let mut out = Vec::with_capacity(items.len());
    results.into_iter().for_each(|r| out.extend(r));
    out
}

/// Lengths of the runs of equal stroke ids.
pub(crate) fn stroke_lengths(strokes: &[u16]) -> Vec<usize> {
    stroke_lengths_of(strokes.iter().copied())
}

/// Lengths of the runs of equal stroke ids.
fn stroke_lengths_of(strokes: impl Iterator<Item = u16>) -> Vec<usize> {
    let mut lengths: Vec<usize> = Vec::new();
    let mut last = None;
    for stroke in strokes {
        match lengths.last_mut() {
            Some(len) if last == Some(stroke) => *len += 1,
            _ => lengths.push(1),
        }
        last = Some(stroke);
    }
    lengths
}

/// The points relative to the first.
pub(crate) fn relative_to_first(mut points: impl Iterator<Item = [f64; 3]>) -> Vec<[f64; 3]> {
    let Some(origin) = points.next() else {
        return Vec::new();
    };
    std::iter::once([0.0; 3])
        .chain(points.map(|p| sub(p, origin)))
        .collect()
}

pub(crate) fn arc_lengths(points: &[[f64; 3]]) -> Vec<f64> {
    let mut s = 0.0;
    let mut prev = points.first().copied().unwrap_or([0.0; 3]);
    points
        .iter()
        .map(|p| {
            s += norm(sub(*p, prev));
            prev = *p;
            s
        })
        .collect()
}

/// Each point replaced by the mean of the points within ±`width`/2 of its arc length.
fn moving_average(points: &[[f64; 3]], arc: &[f64], width: f64) -> Vec<[f64; 3]> {
    let mut mean = RangeMean::new(points, arc);
    arc.iter()
        .zip(points)
        .map(
            |(&s, p)| match mean.over(s - width / 2.0, s + width / 2.0 * (1.0 + 1e-9)) {
                (_, 0) => *p,
                (sum, n) => {
                    let k = 1.0 / n as f64;
                    sum.map(|v| v * k)
                }
            },
        )
        .collect()
}

/// Majority vote over ±`width`/2 of arc length; a tie counts as straight.
fn vote(arc: &[f64], corner: &[bool], width: f64) -> Vec<SegmentClass> {
    let (mut lo, mut hi, mut net) = (0, 0, 0i64);
    let weight = |c: bool| if c { 1 } else { -1 };
    arc.iter()
        .map(|&s| {
            while arc.get(hi).is_some_and(|&a| a <= s + width / 2.0) {
                net += weight(corner[hi]);
                hi += 1;
            }
            while arc.get(lo).is_some_and(|&a| a < s - width / 2.0) {
                net -= weight(corner[lo]);
                lo += 1;
            }
            class_of(net > 0)
        })
        .collect()
}

fn class_of(corner: bool) -> SegmentClass {
    if corner {
        SegmentClass::Corner
    } else {
        SegmentClass::Straight
    }
}

fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use SegmentClass::{Corner, Straight};

    /// Two legs of `arm` points at 2 mm, the second turned by `turn` radians in the plane.
    fn bend(arm: usize, turn: f64) -> Vec<[f64; 3]> {
        let corner = [arm as f64 * 0.002, 0.0, 0.0];
        (0..=2 * arm)
            .map(|i| {
                if i <= arm {
                    [i as f64 * 0.002, 0.0, 0.0]
                } else {
                    let d = (i - arm) as f64 * 0.002;
                    [corner[0] + d * turn.cos(), d * turn.sin(), 0.0]
                }
            })
            .collect()
    }

    #[test]
    fn an_l_has_corners_within_half_a_window_of_its_bend_only() {
        let points = bend(100, std::f64::consts::FRAC_PI_2);
        let classes = Segmenter::default().segment(&points, &vec![0; points.len()]);
        let corners: Vec<usize> = (0..points.len())
            .filter(|&i| classes[i] == Corner)
            .collect();
        // 14 mm each side is 7 waypoints; the estimate may differ by the tangent's half width.
        assert!(
            corners.iter().all(|&i| i.abs_diff(100) <= 11),
            "{corners:?}"
        );
        assert!((94..=106).all(|i| classes[i] == Corner), "{corners:?}");
    }

    #[test]
    fn bends_are_corners_from_the_corner_turn_up_to_a_full_reversal() {
        // Invariant: the waypoint at the bend is a corner exactly when the turn reaches 30°,
        // for every turn up to 180° (the second leg back along the first).
        for degrees in (0..=180).step_by(5) {
            let turn = f64::from(degrees).to_radians();
            let points = bend(60, turn);
            let truth = corner_truth(&points, &vec![0; points.len()], WINDOW, CORNER_TURN);
            let got = Segmenter::default().segment(&points, &vec![0; points.len()]);
            let expected = if degrees >= 35 {
                Corner
            } else if degrees <= 25 {
                Straight
            } else {
                continue;
            };
            assert_eq!(truth[60], expected, "truth at {degrees}°");
            assert_eq!(got[60], expected, "estimate at {degrees}°");
            assert!(
                got[..40].iter().chain(&got[81..]).all(|&c| c == Straight),
                "{degrees}°"
            );
        }
    }

    #[test]
    fn tight_arcs_are_corners_and_wide_arcs_straight() {
        // Invariant: inside an arc (the window within the stroke), the estimate and the truth
        // both say corner below 53.5 mm radius and straight above it.
        let arc = |radius: f64| -> Vec<[f64; 3]> {
            let n = (0.2f64.max(1.5 * radius) / 0.002).ceil() as usize;
            (0..=n)
                .map(|i| {
                    let a = i as f64 * 0.002 / radius;
                    [radius * a.sin(), radius - radius * a.cos(), 0.1]
                })
                .collect()
        };
        for (radius, expected) in [
            (0.002, Corner),
            (0.01, Corner),
            (0.04, Corner),
            (0.07, Straight),
            (1.0, Straight),
        ] {
            let points = arc(radius);
            let strokes = vec![4; points.len()];
            let classes = Segmenter::default().segment(&points, &strokes);
            let truth = corner_truth(&points, &strokes, WINDOW, CORNER_TURN);
            let interior = 7..points.len() - 7;
            assert!(
                classes[interior.clone()].iter().all(|&c| c == expected),
                "radius {radius}"
            );
            assert!(
                truth[interior].iter().all(|&c| c == expected),
                "truth, radius {radius}"
            );
        }
    }

    #[test]
    fn strokes_are_segmented_apart_and_short_ones_work() {
        let mut points: Vec<[f64; 3]> = (0..50).map(|i| [i as f64 * 0.002, 0.0, 0.0]).collect();
        points.extend((0..3).map(|i| [0.5 + i as f64 * 0.002, 0.5, 0.0]));
        points.push([0.7, 0.7, 0.0]);
        let mut strokes = vec![0; 50];
        strokes.extend([1, 1, 1, 2]);
        let classes = Segmenter::default().segment(&points, &strokes);
        assert_eq!(classes.len(), 54);
        // The jump between strokes is no corner: windows never span two strokes.
        assert!(classes.iter().all(|&c| c == Straight), "{classes:?}");
    }
}
