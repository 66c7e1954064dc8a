//! Evaluation metrics, defined as in docs/formats.md and `train/knack_train/metrics.py` (the two
//! must agree to 1e-4 on the same model and split): macro F1 over straight / corner / none per
//! rule, leaving out a class absent from both truth and prediction; MAE per rule over samples
//! whose true class is not none; combined F1 = mean of the two rules' macro F1.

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
}

/// The metrics JSON (`knack eval`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// Samples scored.
    pub n: usize,
    pub velocity_scale: RuleScore,
    pub orientation_offset: RuleScore,
    pub combined_f1: f64,
    /// The value MAE of the rules as `infer` and `transfer` give them (neutral where the class
    /// is `none`, steady-state readings on straights: see `infer::Inference`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub injected: Option<Injected>,
}

/// The metrics of predicted classes and values against the truth, per rule (velocity,
/// orientation).
pub fn metrics(
    true_class: &[[usize; 2]],
    true_value: &[[f32; 2]],
    pred_class: &[[usize; 2]],
    pred_value: &[[f32; 2]],
) -> Metrics {
    let score = |k: usize| {
        let t: Vec<usize> = true_class.iter().map(|c| c[k]).collect();
        let p: Vec<usize> = pred_class.iter().map(|c| c[k]).collect();
        let errors: Vec<f64> = (0..t.len())
            .filter(|&i| t[i] != NONE)
            .map(|i| f64::from((pred_value[i][k] - true_value[i][k]).abs()))
            .collect();
        let mae = if errors.is_empty() {
            0.0
        } else {
            errors.iter().sum::<f64>() / errors.len() as f64
        };
        RuleScore {
            f1: macro_f1(&t, &p),
            mae,
        }
    };
    let (velocity_scale, orientation_offset) = (score(0), score(1));
    Metrics {
        n: true_class.len(),
        velocity_scale,
        orientation_offset,
        combined_f1: (velocity_scale.f1 + orientation_offset.f1) / 2.0,
        injected: None,
    }
}

impl Metrics {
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
        });
        self
    }
}
