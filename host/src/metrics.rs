//! Evaluation metrics, defined as in INTERFACE.md and `train/knack_train/metrics.py` (the two
//! must agree to 1e-4 on the same model and split): macro F1 over straight / corner / none per
//! rule, leaving out a class absent from both truth and prediction; MAE per rule over samples
//! whose true class is not none; combined F1 = mean of the two rules' macro F1.

use serde_json::{json, Value};

/// Macro F1 over classes 0..3.
pub fn macro_f1(truth: &[usize], pred: &[usize]) -> f64 {
    let scores: Vec<f64> = (0..3)
        .filter_map(|c| {
            let tp = truth
                .iter()
                .zip(pred)
                .filter(|(t, p)| **t == c && **p == c)
                .count();
            let fp = truth
                .iter()
                .zip(pred)
                .filter(|(t, p)| **t != c && **p == c)
                .count();
            let fn_ = truth
                .iter()
                .zip(pred)
                .filter(|(t, p)| **t == c && **p != c)
                .count();
            (tp + fp + fn_ > 0).then(|| 2.0 * tp as f64 / (2 * tp + fp + fn_) as f64)
        })
        .collect();
    if scores.is_empty() {
        1.0
    } else {
        scores.iter().sum::<f64>() / scores.len() as f64
    }
}

/// The metrics JSON for true and predicted classes and values, per rule (velocity, orientation).
pub fn metrics(
    true_class: &[[usize; 2]],
    true_value: &[[f32; 2]],
    pred_class: &[[usize; 2]],
    pred_value: &[[f32; 2]],
) -> Value {
    let mut out = serde_json::Map::new();
    out.insert("n".into(), json!(true_class.len()));
    let mut f1s = Vec::new();
    for (k, name) in ["velocity_scale", "orientation_offset"].iter().enumerate() {
        let t: Vec<usize> = true_class.iter().map(|c| c[k]).collect();
        let p: Vec<usize> = pred_class.iter().map(|c| c[k]).collect();
        let f1 = macro_f1(&t, &p);
        let errors: Vec<f64> = (0..t.len())
            .filter(|&i| t[i] != 2)
            .map(|i| f64::from((pred_value[i][k] - true_value[i][k]).abs()))
            .collect();
        let mae = if errors.is_empty() {
            0.0
        } else {
            errors.iter().sum::<f64>() / errors.len() as f64
        };
        out.insert((*name).into(), json!({"f1": f1, "mae": mae}));
        f1s.push(f1);
    }
    out.insert("combined_f1".into(), json!((f1s[0] + f1s[1]) / 2.0));
    Value::Object(out)
}

/// `network` (the metrics of the network's own values, as the trainer scores them) with an
/// `"injected"` entry: the value MAE per rule of the rules as knack injects them
/// (`injected`'s metrics: neutral where the class is `none`, steady-state readings on
/// straights, see `infer::Inference`).
pub fn with_injected(mut network: Value, injected: &Value) -> Value {
    let mae = |name: &str| injected[name]["mae"].clone();
    network["injected"] = json!({
        "velocity_scale": {"mae": mae("velocity_scale")},
        "orientation_offset": {"mae": mae("orientation_offset")},
    });
    network
}
