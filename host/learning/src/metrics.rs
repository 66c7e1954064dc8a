//! Evaluation metrics, defined as in docs/formats.md and `train/knack_train/metrics.py` (the two
//! must agree to 1e-4 on the same model and split): macro F1 over straight / corner / none per
//! rule (edge / crossing / none for the proximity rule), leaving out a class absent from both
//! truth and prediction; MAE per rule over samples whose true class is not none, and the
//! proximity threshold's; combined F1 = mean of the velocity and orientation rules' macro F1
//! (the paper's); the expected calibration error of each rule's class confidence
//! ([`calibration_error`]).

use crate::labels::NONE;
use serde::{Deserialize, Serialize};

/// Macro F1 over classes 0..3.
pub fn macro_f1(truth: &[usize], pred: &[usize]) -> f64 {
    let scores: Vec<f64> = (0..3)
        .filter_map(|c| {
            let (mut tp, mut fp, mut fn_) = (0usize, 0usize, 0usize);
            for (&t, &p) in truth.iter().zip(pred) {
                tp += usize::from(t == c && p == c);
                fp += usize::from(t != c && p == c);
                fn_ += usize::from(t == c && p != c);
            }
            (tp + fp + fn_ > 0).then(|| 2.0 * tp as f64 / (2 * tp + fp + fn_) as f64)
        })
        .collect();
    if scores.is_empty() {
        1.0
    } else {
        scores.iter().sum::<f64>() / scores.len() as f64
    }
}

/// F1 and MAE of one rule.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RuleScore {
    pub f1: f64,
    pub mae: f64,
}

/// The value MAE of one rule.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ValueError {
    pub mae: f64,
}

/// The value MAE of the rules as knack injects them.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Injected {
    pub velocity_scale: ValueError,
    pub orientation_offset: ValueError,
    /// The proximity factor's and threshold's, for a model with the proximity head.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub proximity_scale: Option<InjectedProximity>,
}

/// The value MAE of the proximity rule as knack injects it, and its threshold's (metres).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct InjectedProximity {
    pub mae: f64,
    /// Absent in metrics written before the threshold was read from the demonstration.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub threshold_mae: Option<f64>,
}

/// F1 and MAE of the proximity rule, and the MAE of its threshold, metres.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ProximityScore {
    pub f1: f64,
    pub mae: f64,
    pub threshold_mae: f64,
}

/// The metrics JSON (`knack eval`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// Samples scored.
    pub n: usize,
    pub velocity_scale: RuleScore,
    pub orientation_offset: RuleScore,
    /// For a model with the proximity head.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub proximity_scale: Option<ProximityScore>,
    pub combined_f1: f64,
    /// The value MAE of the rules as `infer` and `transfer` give them (neutral where the class
    /// is `none`, steady-state readings on straights: see `infer::Inference`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub injected: Option<Injected>,
    /// The expected calibration error of each rule's class confidence.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub calibration: Option<Calibration>,
}

/// Expected calibration errors, per rule ([`calibration_error`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    pub velocity_scale: f64,
    pub orientation_offset: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub proximity_scale: Option<f64>,
}

/// Bins of [`calibration_error`].
const CALIBRATION_BINS: usize = 10;

/// The expected calibration error of predicted classes with their confidences: the
/// confidences fall into 10 equal bins over 0..1 (exactly 1 into the last); each bin's
/// |accuracy − mean confidence|, weighted by its share of the samples. 0 is perfectly
/// calibrated: of the predictions made with confidence 0.9, 90 % are right.
pub fn calibration_error(truth: &[usize], pred: &[usize], confidence: &[f32]) -> f64 {
    let mut bins = [(0usize, 0usize, 0.0f64); CALIBRATION_BINS];
    for ((&t, &p), &c) in truth.iter().zip(pred).zip(confidence) {
        let b = ((c * CALIBRATION_BINS as f32) as usize).min(CALIBRATION_BINS - 1);
        if let Some(bin) = bins.get_mut(b) {
            *bin = (bin.0 + 1, bin.1 + usize::from(t == p), bin.2 + f64::from(c));
        }
    }
    let n = truth.len().max(1) as f64;
    bins.iter()
        .filter(|(count, _, _)| *count > 0)
        .map(|&(count, right, sum)| {
            let k = count as f64;
            k / n * (right as f64 / k - sum / k).abs()
        })
        .sum()
}

/// The metrics of predicted classes and values against the truth, per rule (velocity,
/// orientation, proximity: classes `[usize; 3]`, values `[f32; 4]` with the proximity
/// threshold last), the proximity rule's only when `proximity` (the model has its head).
pub fn metrics(
    true_class: &[[usize; 3]],
    true_value: &[[f32; 4]],
    pred_class: &[[usize; 3]],
    pred_value: &[[f32; 4]],
    proximity: bool,
) -> Metrics {
    // The MAE of value column `v` over the samples whose rule `k` is active.
    let mae = |k: usize, v: usize| {
        let errors: Vec<f64> = (0..true_class.len())
            .filter(|&i| true_class[i][k] != NONE)
            .map(|i| f64::from((pred_value[i][v] - true_value[i][v]).abs()))
            .collect();
        if errors.is_empty() {
            0.0
        } else {
            errors.iter().sum::<f64>() / errors.len() as f64
        }
    };
    let f1 = |k: usize| {
        let t: Vec<usize> = true_class.iter().map(|c| c[k]).collect();
        let p: Vec<usize> = pred_class.iter().map(|c| c[k]).collect();
        macro_f1(&t, &p)
    };
    let score = |k: usize| RuleScore {
        f1: f1(k),
        mae: mae(k, k),
    };
    let (velocity_scale, orientation_offset) = (score(0), score(1));
    Metrics {
        n: true_class.len(),
        velocity_scale,
        orientation_offset,
        proximity_scale: proximity.then(|| ProximityScore {
            f1: f1(2),
            mae: mae(2, 2),
            threshold_mae: mae(2, 3),
        }),
        combined_f1: (velocity_scale.f1 + orientation_offset.f1) / 2.0,
        injected: None,
        calibration: None,
    }
}

impl Metrics {
    /// These metrics with the calibration errors of `confidence` (per sample and rule, the
    /// confidence of the predicted class `pred_class`).
    pub fn with_calibration(
        mut self,
        true_class: &[[usize; 3]],
        pred_class: &[[usize; 3]],
        confidence: &[[f32; 3]],
    ) -> Self {
        let ece = |k: usize| {
            let t: Vec<usize> = true_class.iter().map(|c| c[k]).collect();
            let p: Vec<usize> = pred_class.iter().map(|c| c[k]).collect();
            let c: Vec<f32> = confidence.iter().map(|c| c[k]).collect();
            calibration_error(&t, &p, &c)
        };
        self.calibration = Some(Calibration {
            velocity_scale: ece(0),
            orientation_offset: ece(1),
            proximity_scale: self.proximity_scale.map(|_| ece(2)),
        });
        self
    }

    /// These metrics with the value errors of `injected` (the same samples scored on the
    /// values knack injects).
    pub fn with_injected(mut self, injected: &Metrics) -> Self {
        self.injected = Some(Injected {
            velocity_scale: ValueError {
                mae: injected.velocity_scale.mae,
            },
            orientation_offset: ValueError {
                mae: injected.orientation_offset.mae,
            },
            proximity_scale: injected.proximity_scale.map(|p| InjectedProximity {
                mae: p.mae,
                threshold_mae: Some(p.threshold_mae),
            }),
        });
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Invariant: predictions right as often as their confidence says score 0; a model sure
    /// of itself and always wrong scores its confidence; the bins weigh by their share.
    #[test]
    fn calibration_error_measures_the_gap_between_confidence_and_accuracy() {
        // Ten predictions at 0.8, eight right; ten at 0.35, three or four right (0.35 ± 0.05).
        let truth = [0usize; 20];
        let mut pred = [0usize; 20];
        let mut confidence = [0.8f32; 20];
        pred[8..10].fill(1);
        confidence[10..].fill(0.35);
        pred[13..20].fill(1);
        // 0.8 bin: |0.8 - 0.8| = 0; 0.3 bin: |0.3 - 0.35| = 0.05, half the samples.
        let e = calibration_error(&truth, &pred, &confidence);
        assert!((e - 0.025).abs() < 1e-6, "{e}");
        let wrong = calibration_error(&[0; 4], &[1; 4], &[0.9; 4]);
        assert!((wrong - 0.9).abs() < 1e-6, "{wrong}");
        assert_eq!(calibration_error(&[2; 3], &[2; 3], &[1.0; 3]), 0.0);
    }
}
