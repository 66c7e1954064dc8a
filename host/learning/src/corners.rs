//! Corner rules by the shape of their corners (issue 17's "corner rules in their own right").
//!
//! A demonstration's corners are measured from its own features, the one source the network
//! sees: each run of corner-flagged steps is a corner, its turn is the `turn` column summed over
//! the run and [`MARGIN`] steps either side (the flag leads the tool by its lookahead, and the
//! tool rounds a bend), and a run longer than [`ARC_STEPS`] steps is an arc. A demonstration is
//! binned by its sharpest corner: a bend under 60°, 60 to 120°, over 120°, or an arc.

use crate::features::{CORNER_FLAG, FEATURES, SAMPLE_SPACING, TURN};
use serde::Serialize;

/// Steps either side of a corner run whose turn counts toward the corner (40 mm).
pub const MARGIN: usize = 10;
/// A corner run over this many steps (80 mm) is an arc, not a bend.
pub const ARC_STEPS: usize = 20;

/// The shape of a demonstration's sharpest corner.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum CornerShape {
    #[serde(rename = "bend under 60°")]
    Under60,
    #[serde(rename = "bend 60 to 120°")]
    From60To120,
    #[serde(rename = "bend over 120°")]
    Over120,
    #[serde(rename = "arc")]
    Arc,
}

/// The bins, in report order.
pub const SHAPES: [CornerShape; 4] = [
    CornerShape::Under60,
    CornerShape::From60To120,
    CornerShape::Over120,
    CornerShape::Arc,
];

/// One corner of a demonstration: its turn, degrees, and its corner run's length, metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Corner {
    pub turn_deg: f64,
    pub length: f64,
}

impl Corner {
    pub fn shape(&self) -> CornerShape {
        match self.turn_deg {
            _ if self.length > ARC_STEPS as f64 * f64::from(SAMPLE_SPACING) => CornerShape::Arc,
            t if t < 60.0 => CornerShape::Under60,
            t if t <= 120.0 => CornerShape::From60To120,
            _ => CornerShape::Over120,
        }
    }
}

/// Every corner of a demonstration, in order.
pub fn corners(features: &[[f32; FEATURES]]) -> Vec<Corner> {
    let flagged = |k: usize| features.get(k).is_some_and(|f| f[CORNER_FLAG] > 0.5);
    let mut runs = Vec::new();
    let mut k = 0;
    while k < features.len() {
        if flagged(k) {
            let start = k;
            while flagged(k) {
                k += 1;
            }
            runs.push((start, k));
        }
        k += 1;
    }
    (0..runs.len())
        .map(|i| {
            let (a, b) = runs[i];
            let before = if i == 0 { 0 } else { runs[i - 1].1 };
            let after = runs.get(i + 1).map_or(features.len(), |r| r.0);
            let (lo, hi) = (
                a.saturating_sub(MARGIN).max(before),
                (b + MARGIN).min(after),
            );
            let turn: f64 = features[lo..hi].iter().map(|f| f64::from(f[TURN])).sum();
            Corner {
                turn_deg: turn.to_degrees(),
                length: (b - a) as f64 * f64::from(SAMPLE_SPACING),
            }
        })
        .collect()
}

/// The shape of the demonstration's sharpest corner (largest turn), if it has one.
pub fn sharpest(features: &[[f32; FEATURES]]) -> Option<CornerShape> {
    corners(features)
        .into_iter()
        .max_by(|a, b| a.turn_deg.total_cmp(&b.turn_deg))
        .map(|c| c.shape())
}

/// The value MAE of the rules of one rule kind that target corners, in one bin.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct BinError {
    /// Rules scored.
    pub n: usize,
    /// Null when the bin is empty.
    pub mae: Option<f64>,
}

/// Corner rules' value errors in one bin.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct CornerBin {
    pub shape: CornerShape,
    pub velocity_scale: BinError,
    pub orientation_offset: BinError,
}

/// The MAE of corner-targeting rules by the shape of each demonstration's sharpest corner:
/// `shapes[i]` is demonstration `i`'s, and a rule counts where its true class is `corner`.
pub fn by_shape(
    shapes: &[Option<CornerShape>],
    truth_class: &[[usize; 2]],
    truth: &[[f32; 2]],
    predicted: &[[f32; 2]],
) -> Vec<CornerBin> {
    let corner = crate::labels::CORNER;
    let error = |shape: CornerShape, k: usize| {
        let errors: Vec<f64> = (0..shapes.len())
            .filter(|&i| shapes[i] == Some(shape) && truth_class[i][k] == corner)
            .map(|i| f64::from((predicted[i][k] - truth[i][k]).abs()))
            .collect();
        BinError {
            n: errors.len(),
            mae: (!errors.is_empty()).then(|| errors.iter().sum::<f64>() / errors.len() as f64),
        }
    };
    SHAPES
        .iter()
        .map(|&shape| CornerBin {
            shape,
            velocity_scale: error(shape, 0),
            orientation_offset: error(shape, 1),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Feature rows of a path that turns `turn_deg` spread evenly over `steps` flagged steps,
    /// with 30 straight steps either side.
    fn bend(turn_deg: f64, steps: usize) -> Vec<[f32; FEATURES]> {
        let straight = [0.0; FEATURES];
        let mut step = [0.0; FEATURES];
        step[TURN] = (turn_deg.to_radians() / steps as f64) as f32;
        step[CORNER_FLAG] = 1.0;
        let mut rows = vec![straight; 30];
        rows.extend(std::iter::repeat_n(step, steps));
        rows.extend(std::iter::repeat_n(straight, 30));
        rows
    }

    #[test]
    fn a_corner_is_binned_by_its_turn_and_a_long_one_is_an_arc() {
        // Invariant: the measured turn is the turn the rows carry, whatever the run's length;
        // the bin follows the turn for short runs and is `arc` past 80 mm.
        for (turn, steps, shape) in [
            (45.0, 8, CornerShape::Under60),
            (90.0, 8, CornerShape::From60To120),
            (170.0, 15, CornerShape::Over120),
            (90.0, 30, CornerShape::Arc),
        ] {
            let rows = bend(turn, steps);
            let found = corners(&rows);
            assert_eq!(found.len(), 1);
            assert!((found[0].turn_deg - turn).abs() < 1e-3, "{found:?}");
            assert_eq!(sharpest(&rows), Some(shape));
        }
        assert_eq!(sharpest(&[[0.0; FEATURES]; 40]), None);
        let mut two = bend(45.0, 8);
        two.extend(bend(150.0, 10));
        assert_eq!(
            sharpest(&two),
            Some(CornerShape::Over120),
            "the sharpest wins"
        );
    }

    #[test]
    fn only_corner_rules_count_in_their_demonstrations_bin() {
        let shapes = [Some(CornerShape::Under60), Some(CornerShape::Under60), None];
        let classes = [[1, 0], [0, 1], [1, 1]];
        let truth = [[1.0, 0.1], [2.0, 0.2], [1.5, 0.3]];
        let predicted = [[1.5, 0.0], [2.0, 0.4], [0.0, 0.0]];
        let bins = by_shape(&shapes, &classes, &truth, &predicted);
        assert_eq!(
            bins[0].velocity_scale,
            BinError {
                n: 1,
                mae: Some(0.5)
            }
        );
        let o = bins[0].orientation_offset;
        assert_eq!(o.n, 1);
        assert!((o.mae.unwrap() - 0.2).abs() < 1e-6);
        assert!(bins[1..]
            .iter()
            .all(|b| b.velocity_scale.n == 0 && b.velocity_scale.mae.is_none()));
    }
}
