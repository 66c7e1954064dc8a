//! How far the segmentation agrees with the generator's ground truth: per shape kind, on clean
//! paths and with position noise, outside bands around the truth's class changes (where a
//! class boundary a few millimetres off is no error) and over every waypoint.

use crate::segment::{arc_lengths, points_and_strokes, relative_to_first, stroke_lengths};
use crate::workpiece::{with_noise, workpiece, Family};
use crate::Segmenter;
use knack_core::SegmentClass;
use std::collections::BTreeMap;

/// Waypoints (agreeing, counted), outside the bands and over all of them.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Agreement {
    pub outside_bands: (usize, usize),
    pub all: (usize, usize),
}

impl Agreement {
    /// The share agreeing outside the bands.
    pub fn outside(&self) -> f64 {
        ratio(self.outside_bands)
    }

    /// The share agreeing over every waypoint.
    pub fn overall(&self) -> f64 {
        ratio(self.all)
    }
}

fn ratio((agree, counted): (usize, usize)) -> f64 {
    agree as f64 / counted.max(1) as f64
}

/// Agreement per shape kind over the draws `seeds` of `family`, segmented with Gaussian noise
/// of `sigma` metres on every coordinate, bands of `band` metres of arc length.
pub fn by_kind(
    segmenter: &Segmenter,
    family: Family,
    seeds: std::ops::Range<u64>,
    sigma: f64,
    band: f64,
) -> BTreeMap<&'static str, Agreement> {
    let mut out: BTreeMap<&'static str, Agreement> = BTreeMap::new();
    for seed in seeds {
        let part = workpiece(family, seed);
        let clean = part.path();
        let noisy = with_noise(&clean, sigma, seed ^ 0x5eed);
        let got: Vec<SegmentClass> = segmenter.tag(&noisy).iter().map(|w| w.segment).collect();
        let truth: Vec<SegmentClass> = clean.iter().filter_map(|w| w.segment).collect();
        let (points, strokes) = points_and_strokes(&clean);
        let mut start = 0;
        for (stroke, len) in part.strokes.iter().zip(stroke_lengths(&strokes)) {
            let r = start..start + len;
            let (a, n) =
                outside_bands(&points[r.clone()], &truth[r.clone()], &got[r.clone()], band);
            let all = truth[r.clone()]
                .iter()
                .zip(&got[r])
                .filter(|(t, g)| t == g)
                .count();
            let entry = out.entry(stroke.kind).or_default();
            entry.outside_bands = (entry.outside_bands.0 + a, entry.outside_bands.1 + n);
            entry.all = (entry.all.0 + all, entry.all.1 + len);
            start += len;
        }
    }
    out
}

/// Agreement of `got` with `truth` on one stroke, over the waypoints farther than `band` of
/// arc length from every class change of the truth: (agreeing, counted).
pub fn outside_bands(
    points: &[[f64; 3]],
    truth: &[SegmentClass],
    got: &[SegmentClass],
    band: f64,
) -> (usize, usize) {
    let arc = arc_lengths(&relative_to_first(points.iter().copied()));
    let changes: Vec<f64> = (1..truth.len())
        .filter(|&i| truth[i] != truth[i - 1])
        .map(|i| 0.5 * (arc[i] + arc[i - 1]))
        .collect();
    let counted = || {
        arc.iter()
            .enumerate()
            .filter(|(_, s)| changes.iter().all(|c| (*s - c).abs() > band))
    };
    let agree = counted().filter(|(k, _)| truth[*k] == got[*k]).count();
    (agree, counted().count())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::segment::{corner_truth, CORNER_TURN, WINDOW};
    use SegmentClass::{Corner, Straight};

    #[test]
    fn bands_exclude_the_waypoints_near_class_changes() {
        // An L of two 200 mm legs at 2 mm.
        let points: Vec<[f64; 3]> = (0..=200)
            .map(|i| {
                let s = i as f64 * 0.002;
                if i <= 100 {
                    [s, 0.0, 0.0]
                } else {
                    [0.2, s - 0.2, 0.0]
                }
            })
            .collect();
        let truth = corner_truth(&points, &vec![0; 201], WINDOW, CORNER_TURN);
        // Changes at ±14 mm of the bend; ±16 mm bands around them leave only the legs beyond
        // 30 mm of the bend: 2 × 85 waypoints, give or take the tie at a vertex.
        let (agree, counted) = outside_bands(&points, &truth, &vec![Straight; 201], 0.016);
        assert!((168..=173).contains(&counted), "{counted}");
        assert_eq!(agree, counted);
        let (agree, _) = outside_bands(&points, &truth, &vec![Corner; 201], 0.016);
        assert_eq!(agree, 0);
    }
}
