"""The metrics of docs/formats.md, defined once (the Rust `knack eval` implements the same):
macro F1 over straight / corner / none per rule (edge / crossing / none for the proximity
rule; a class absent from both truth and prediction is left out of the mean), MAE per rule
over samples whose true class is not none (and the proximity threshold's, metres), the
combined F1 as the mean of the velocity and orientation rules' macro F1 (the paper's), and each
rule's expected calibration error."""
import numpy as np

RULES = ("velocity_scale", "orientation_offset", "proximity_scale")
THRESHOLD = 3  # the column of the proximity threshold in the values


def macro_f1(truth, pred, classes=3):
    scores = []
    for c in range(classes):
        tp = np.sum((pred == c) & (truth == c))
        fp = np.sum((pred == c) & (truth != c))
        fn = np.sum((pred != c) & (truth == c))
        if tp + fp + fn > 0:
            scores.append(2 * tp / (2 * tp + fp + fn))
    return float(np.mean(scores)) if scores else 1.0


def calibration_error(truth, pred, confidence, bins=10):
    """Expected calibration error: confidences in 10 equal bins over 0..1 (exactly 1 in the
    last); each bin's |accuracy - mean confidence| weighted by its share of the samples."""
    idx = np.minimum((confidence.astype(np.float32) * np.float32(bins)).astype(np.int64), bins - 1)
    ece = 0.0
    for b in range(bins):
        m = idx == b
        if m.any():
            ece += m.mean() * abs(float((truth[m] == pred[m]).mean()) - float(confidence[m].astype(np.float64).mean()))
    return float(ece)


def metrics(true_classes, true_values, pred_classes, pred_values, confidences=None):
    out = {"n": int(len(true_classes))}
    f1s = []
    for k, name in enumerate(RULES):
        active = true_classes[:, k] != 2
        f1 = macro_f1(true_classes[:, k], pred_classes[:, k])
        mae = float(np.mean(np.abs(pred_values[active, k] - true_values[active, k]))) if active.any() else 0.0
        out[name] = {"f1": f1, "mae": mae}
        f1s.append(f1)
    active = true_classes[:, 2] != 2
    out["proximity_scale"]["threshold_mae"] = (
        float(np.mean(np.abs(pred_values[active, THRESHOLD] - true_values[active, THRESHOLD]))) if active.any() else 0.0)
    out["combined_f1"] = float(np.mean(f1s[:2]))
    if confidences is not None:
        out["calibration"] = {name: calibration_error(true_classes[:, k], pred_classes[:, k], confidences[:, k])
                              for k, name in enumerate(RULES)}
    return out
