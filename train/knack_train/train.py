"""Train, select on validation, test, export.

    python -m knack_train.train --data DATA --out models/NAME [--epochs N] [--zero-shot D ...]

writes NAME.onnx, NAME.metrics.json (test metrics, docs/formats.md format, plus zero-shot sets)
and NAME.pt (the selected checkpoint).
"""
import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import torch
from torch import nn
from tqdm import tqdm

from .data import batches, collate, concat, load_manifest, load_split
from .export import export
from .metrics import metrics
from .model import RuleNet


def value_statistics(split):
    mean, std = [], []
    for k in range(4):
        active = split.values[split.classes[:, min(k, 2)] != 2, k]
        mean.append(float(active.mean()) if len(active) else 0.0)
        std.append(float(active.std()) if len(active) > 1 else 1.0)
    return mean, std


def feature_statistics(manifest):
    """The feature columns' training statistics, as the Rust generator computed them (the
    corner flag, the last column, left raw)."""
    if manifest["features"][-3:] != ["edge_near", "crossing_near", "corner"]:
        raise SystemExit("the last features must be edge_near, crossing_near and the corner flag, "
                         f"the data set has {manifest['features']} (generator version 6 or later)")
    return list(manifest["feature_mean"]), list(manifest["feature_std"])


def turned(cloud, rng):
    """The batch's clouds, each turned by a random element of its principal frame's ambiguity
    (host/geometry/src/cloud.rs): a rotation about the third axis by any angle, then half the
    time a half turn about the first. Distances are kept, so the Rust sampling and grouping
    indices stay valid."""
    points = cloud["points"]
    angles = rng.uniform(0, 2 * np.pi, len(points))
    flips = np.where(rng.random(len(points)) < 0.5, -1.0, 1.0)
    c, s = np.cos(angles), np.sin(angles)
    rot = np.zeros((len(points), 3, 3))
    rot[:, 0, 0], rot[:, 0, 1], rot[:, 1, 0], rot[:, 1, 1] = c, -s, s, c
    rot[:, 2, 2] = 1.0
    rot = rot @ np.stack([np.diag([1.0, f, f]) for f in flips])
    turned = torch.einsum("bij,bnj->bni", torch.from_numpy(rot).float(), points)
    return {**cloud, "points": turned}


def predict(model, split, batch_size=64):
    model.eval()
    classes, values, confidences = [], [], []
    with torch.no_grad():
        for idx in batches(split, batch_size):
            x, mask, cloud, inverse, _, _ = collate(split, idx)
            cad = model.cad(**cloud)[inverse]
            v, o, p, z = model.heads(model.trajectory(x, mask), cad)
            classes.append(torch.stack([v.argmax(-1), o.argmax(-1), p.argmax(-1)], -1).numpy())
            values.append((z * model.value_std + model.value_mean).numpy())
            confidences.append(torch.stack([c.softmax(-1).amax(-1) for c in (v, o, p)], -1).numpy())
    return np.concatenate(classes), np.concatenate(values), np.concatenate(confidences)


def evaluate(model, split):
    c, v, p = predict(model, split)
    return metrics(split.classes, split.values, c, v, p)


def score(m):
    """Validation score to minimise: classification errors plus MAEs relative to each rule's
    range (selection by validation MAE, with misclassification counted)."""
    p = m["proximity_scale"]
    return (3 - m["velocity_scale"]["f1"] - m["orientation_offset"]["f1"] - p["f1"]
            + m["velocity_scale"]["mae"] / 2.9 + m["orientation_offset"]["mae"] / 1.0
            + p["mae"] / 1.0 + p["threshold_mae"] / 0.06)


def train(args):
    torch.manual_seed(args.seed)
    torch.use_deterministic_algorithms(True)
    torch.set_num_threads(args.threads)
    rng = np.random.default_rng(args.seed)
    manifest = load_manifest(args.data)
    tr, va, te = (load_split(args.data, s) for s in ("train", "val", "test"))
    vmean, vstd = value_statistics(tr)
    fmean, fstd = feature_statistics(manifest)
    model = RuleNet(fmean, fstd, vmean, vstd)
    model.trajectory.hold(tr)
    opt = torch.optim.AdamW(model.parameters(), lr=args.lr, weight_decay=1e-2)
    steps = args.epochs * len(batches(tr, args.batch_size))
    schedule = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=args.lr, total_steps=max(steps, 1), pct_start=0.15)
    ce, huber = nn.CrossEntropyLoss(), nn.HuberLoss(reduction="none", delta=1.0)
    best, best_state, history = float("inf"), None, []
    started = time.time()
    for epoch in range(args.epochs):
        model.train()
        total = 0.0
        bar = tqdm(batches(tr, args.batch_size, rng), desc=f"epoch {epoch + 1}/{args.epochs}", leave=False,
                   disable=not sys.stderr.isatty())
        for idx in bar:
            x, mask, cloud, inverse, classes, values = collate(tr, idx)
            cad = model.cad(**turned(cloud, rng))[inverse]
            v, o, p, z = model.heads(model.trajectory(x, mask), cad)
            target = (values - model.value_mean) / model.value_std
            # The threshold (column 3) is learnt where the proximity rule (column 2) is active.
            active = (classes[:, [0, 1, 2, 2]] != 2).float()
            reg = (huber(z, target) * active).sum() / active.sum().clamp(min=1.0)
            loss = ce(v, classes[:, 0]) + ce(o, classes[:, 1]) + ce(p, classes[:, 2]) + reg
            opt.zero_grad()
            loss.backward()
            opt.step()
            schedule.step()
            total += loss.item() * len(idx)
        m = evaluate(model, va) if len(va) else evaluate(model, tr)
        s = score(m)
        history.append({"epoch": epoch + 1, "loss": total / len(tr), "val": m, "score": s})
        tqdm.write(f"epoch {epoch + 1}: loss {total / len(tr):.4f}  val vF1 {m['velocity_scale']['f1']:.4f} "
                   f"vMAE {m['velocity_scale']['mae']:.4f}  oF1 {m['orientation_offset']['f1']:.4f} "
                   f"oMAE {m['orientation_offset']['mae']:.4f}  pF1 {m['proximity_scale']['f1']:.4f} "
                   f"pMAE {m['proximity_scale']['mae']:.4f} tMAE {m['proximity_scale']['threshold_mae'] * 1e3:.1f} mm "
                   f"({time.time() - started:.0f} s)")
        if s < best:
            best, best_state = s, {k: t.clone() for k, t in model.state_dict().items()}
    model.load_state_dict(best_state)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    torch.save(model.state_dict(), out.with_suffix(".pt"))
    result = {**(evaluate(model, te) if len(te) else evaluate(model, tr)),
              "data": str(args.data), "epochs": args.epochs, "train_seconds": round(time.time() - started, 1),
              "selected_epoch": int(np.argmin([h["score"] for h in history]) + 1), "history": history}
    for extra in args.zero_shot:
        whole = concat([load_split(extra, s, manifest["features"]) for s in ("train", "val", "test")])
        result.setdefault("zero_shot", {})[Path(extra).name] = evaluate(model, whole)
    export(model, manifest, te if len(te) else tr, out.with_suffix(".onnx"), train=tr)
    out.with_suffix(".metrics.json").write_text(json.dumps(result, indent=2))
    print(json.dumps({k: result[k] for k in ("n", "velocity_scale", "orientation_offset", "proximity_scale",
                                             "combined_f1")}))


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--data", required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--epochs", type=int, default=30)
    p.add_argument("--batch-size", type=int, default=40)
    p.add_argument("--lr", type=float, default=2e-3)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--zero-shot", nargs="*", default=[])
    train(p.parse_args())


if __name__ == "__main__":
    main()
