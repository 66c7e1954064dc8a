"""ONNX export with named inputs and outputs, dynamic batch and sequence length, metadata that
the Rust loader checks, and a PyTorch / onnxruntime agreement check (1e-4)."""
import json
import warnings

import numpy as np
import onnx
import onnxruntime as ort
import torch

from .data import collate
from .stamp import stamp

INPUTS = ["features", "mask", "points", "sa1_centroids", "sa1_groups", "sa2_centroids", "sa2_groups"]
OUTPUTS = ["velocity_logits", "orientation_logits", "proximity_logits", "values", "cad_embedding"]
FORMAT = "knack-rules/5"


def example(split, n=3):
    idx = np.arange(min(n, len(split)))
    x, mask, cloud, inverse, _, _ = collate(split, idx)
    per_sample = {k: v[inverse] for k, v in cloud.items()}
    return (x, mask, per_sample["points"], per_sample["sa1_centroids"], per_sample["sa1_groups"],
            per_sample["sa2_centroids"], per_sample["sa2_groups"])


def seen(manifest, split):
    """What the training demonstrations span, for the Rust side's warning of unusual ones:
    their lengths in feature steps and their straight paces (per demonstration, the element
    n // 2 of its n sorted straight-step speeds; knack-learning's `straight_pace`), and how
    many had an active proximity rule (a head that saw none is not asked)."""
    speed, corner = (manifest["features"].index(k) for k in ("speed", "corner"))
    lengths, paces = np.diff(split.offsets), []
    for a, b in zip(split.offsets[:-1], split.offsets[1:]):
        rows = split.features[a:b]
        straight = np.sort(rows[rows[:, corner] == 0.0, speed])
        if len(straight):
            paces.append(float(straight[len(straight) // 2]))
    return {"steps": [int(lengths.min()), int(lengths.max())],
            "straight_pace": [min(paces), max(paces)] if paces else [0.0, float("inf")],
            "proximity_rules": int(np.sum(split.classes[:, 2] != 2))}


def export(model, manifest, split, path, train=None):
    """Writes the ONNX file; `train` (the training split) gives the `seen` metadata."""
    model.eval()
    args = example(split)
    dynamic = {"features": {0: "batch", 1: "steps"}, "mask": {0: "batch", 1: "steps"}}
    dynamic.update({k: {0: "batch"} for k in INPUTS[2:]})
    dynamic.update({k: {0: "batch"} for k in OUTPUTS})
    with warnings.catch_warnings():  # the traced group sizes are constants on purpose (model.max_over)
        warnings.simplefilter("ignore", torch.jit.TracerWarning)
        warnings.simplefilter("ignore", DeprecationWarning)
        torch.onnx.export(model, args, str(path), input_names=INPUTS, output_names=OUTPUTS,
                          dynamic_axes=dynamic, opset_version=17, dynamo=False)
    graph = onnx.load(str(path))
    meta = {
        "format": FORMAT,
        "generator_version": str(manifest["generator_version"]),
        "sample_spacing_m": str(manifest["sample_spacing_m"]),
        "features": ",".join(manifest["features"]),
        "classes": ",".join(manifest["classes"]),
        "proximity_classes": ",".join(manifest["proximity_classes"]),
        "cloud": json.dumps(manifest["cloud"]),
        "family": manifest["spec"]["family"],
        "robot": json.dumps(manifest["robot"]),
    }
    if train is not None:
        meta["seen"] = json.dumps(seen(manifest, train))
    for k, v in meta.items():
        graph.metadata_props.add(key=k, value=v)
    onnx.checker.check_model(graph)
    onnx.save(graph, str(path))
    stamp(path)
    check(model, path, args)


def check(model, path, args):
    """PyTorch and onnxruntime agree to 1e-4 on every output."""
    with torch.no_grad():
        expected = [t.numpy() for t in model(*args)]
    session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    got = session.run(OUTPUTS, {k: a.numpy() for k, a in zip(INPUTS, args)})
    worst = max(float(np.max(np.abs(e - g))) for e, g in zip(expected, got))
    if worst > 1e-4:
        raise SystemExit(f"{path}: onnxruntime differs from PyTorch by {worst:.2e} (> 1e-4)")
    print(f"{path}: onnxruntime agrees with PyTorch to {worst:.1e}")


def main():
    """Re-export a trained checkpoint (NAME.pt) without training:

        python -m knack_train.export --checkpoint models/NAME.pt --data DATA --out models/NAME.onnx [--hold]
    """
    import argparse

    from .data import features_for, load_manifest, load_split
    from .model import RuleNet

    p = argparse.ArgumentParser(description=main.__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--checkpoint", required=True)
    p.add_argument("--data", required=True, help="the dataset the checkpoint was trained on (manifest, test split)")
    p.add_argument("--out", required=True)
    p.add_argument("--hold", action="store_true",
                   help="hold the feature columns the training split never varied (TrajectoryEncoder.hold), as the "
                        "trainer does, for a checkpoint trained before it did; the checkpoint is rewritten once the "
                        "export has succeeded")
    args = p.parse_args()
    model = RuleNet.from_checkpoint(args.checkpoint)
    names = features_for(args.data, model.trajectory.mean.numel())
    train = load_split(args.data, "train", names)
    if args.hold:
        model.trajectory.hold(train)
    export(model, load_manifest(args.data), load_split(args.data, "test", names), args.out, train=train)
    if args.hold:
        torch.save(model.state_dict(), args.checkpoint)
        held = {n: float(h) for n, h in zip(names, model.trajectory.held) if not torch.isnan(h)}
        print(f"{args.checkpoint}: holds feature columns {held}")


if __name__ == "__main__":
    main()
