"""The proximity head's metrics split by whether the rule could show in the demonstration.

Rules never compound: where a velocity rule deviates from 1 at least as much as the proximity
rule, it wins on its class, and the proximity rule does not act there. A demonstration whose
velocity rule is inactive, or deviates less than the proximity rule, shows the proximity rule
wherever the tool passes a node (*observable*); one whose velocity rule wins on its class shows
it only on the other class (*partly masked*). A rule out-voted at every tick (a straight
velocity rule and a crossing rule on a window whose strokes pass their crossings straight)
left no trace, and since generator 9 it is labelled none (docs/design.md).

A model without the proximity head reads a proximity rule as a velocity rule; its velocity and
orientation metrics over the demonstrations that have no proximity rule (*no_proximity_rule*)
are the ones to set beside its figures on data without such rules.

    python -m knack_train.observable --checkpoint models/NAME.pt --data DATA [--split test]
"""
import argparse
import json

import numpy as np

from .data import features_for, load_split
from .metrics import macro_f1, metrics
from .model import RuleNet
from .train import predict


def observable(split):
    """Per sample: the proximity rule is active and nothing masks it."""
    c, v = split.classes, split.values
    active = c[:, 2] != 2
    velocity_wins = (c[:, 0] != 2) & (np.abs(v[:, 0] - 1) >= np.abs(v[:, 2] - 1))
    return active & ~velocity_wins, active & velocity_wins


def scores(split, classes, values, keep):
    """Proximity F1 over the samples `keep` plus every sample whose rule is inactive (so the
    classes stay three), and factor and threshold MAE over the active ones in `keep`."""
    inactive = split.classes[:, 2] == 2
    rows = keep | inactive
    active = keep & ~inactive
    return {
        "n_active": int(active.sum()),
        "f1": macro_f1(split.classes[rows, 2], classes[rows, 2]),
        "mae": float(np.abs(values[active, 2] - split.values[active, 2]).mean()) if active.any() else 0.0,
        "threshold_mae": float(np.abs(values[active, 3] - split.values[active, 3]).mean()) if active.any() else 0.0,
    }


def without_proximity(split, classes, values):
    """The trainer's metrics over the samples with no proximity rule."""
    keep = split.classes[:, 2] == 2
    m = metrics(split.classes[keep], split.values[keep], classes[keep], values[keep])
    return {k: m[k] for k in ("n", "combined_f1", "velocity_scale", "orientation_offset")}


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--checkpoint", required=True)
    p.add_argument("--data", required=True)
    p.add_argument("--split", default="test", choices=["train", "val", "test"])
    args = p.parse_args()
    model = RuleNet.from_checkpoint(args.checkpoint)
    split = load_split(args.data, args.split, features_for(args.data, model.trajectory.mean.numel()))
    classes, values, _ = predict(model, split)
    shown, masked = observable(split)
    everything = shown | masked
    print(json.dumps({"all": scores(split, classes, values, everything),
                      "observable": scores(split, classes, values, shown),
                      "partly_masked": scores(split, classes, values, masked),
                      "no_proximity_rule": without_proximity(split, classes, values)}, indent=2))


if __name__ == "__main__":
    main()
