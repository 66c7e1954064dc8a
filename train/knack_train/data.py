"""Reading `knack generate` datasets: one .npz per split plus manifest.json."""
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

CLOUD_ARRAYS = ("points", "sa1_centroids", "sa1_groups", "sa2_centroids", "sa2_groups")


@dataclass
class Split:
    features: np.ndarray  # [steps, features] float32 (manifest["features"])
    offsets: np.ndarray  # [n + 1] int64
    object: np.ndarray  # [n] int64, into this split's clouds
    classes: np.ndarray  # [n, 3] int64 (velocity, orientation: 0 straight, 1 corner; proximity: 0 edge, 1 crossing; 2 none)
    values: np.ndarray  # [n, 4] float32: the three rules' values, then the proximity threshold (m)
    cloud: dict  # name -> [objects, ...]

    def __len__(self):
        return len(self.object)

    def length(self, i):
        return int(self.offsets[i + 1] - self.offsets[i])


ROBOT_COLUMNS = ("reach", "damping_ratio", "tilt_rate", "tilt_damping_ratio")


def trained_columns(manifest):
    """Indices of the feature columns a model trains on: all of them for a data set of many
    robots (`robot.varied`), all but the four robot columns for one of one robot. There they
    are the same on every step: z-scored to 0, their weights would learn nothing, and a
    demonstration of another robot would move them at random. knack reads the columns a
    model's metadata names (host/learning/src/infer.rs `feature_columns`)."""
    varied = manifest.get("robot", {}).get("varied", False)
    return [i for i, n in enumerate(manifest["features"]) if varied or n not in ROBOT_COLUMNS]


def load_manifest(root):
    """The manifest, its `features` and their statistics cut to the columns a model trains on
    (`trained_columns`)."""
    m = json.loads((Path(root) / "manifest.json").read_text())
    keep = trained_columns(m)
    return {**m, **{k: [m[k][i] for i in keep] for k in ("features", "feature_mean", "feature_std")}}


def features_for(root, width):
    """The feature names a checkpoint `width` columns wide reads from the data set at `root`:
    the columns a model trains on, or all of them (a many-robot model on a one-robot set)."""
    written = json.loads((Path(root) / "manifest.json").read_text())["features"]
    for names in (load_manifest(root)["features"], written):
        if len(names) == width:
            return names
    raise SystemExit(f"{root}: a model of {width} feature columns cannot read this data set ({written})")


def load_split(root, name, features=None):
    """A split's arrays, its feature columns those named in `features` (default: the ones a
    model trains on, `load_manifest(root)["features"]`)."""
    written = json.loads((Path(root) / "manifest.json").read_text())["features"]
    features = features or load_manifest(root)["features"]
    missing = [f for f in features if f not in written]
    if missing:
        raise SystemExit(f"{root}: the data set has no feature {missing} (it has {written})")
    z = np.load(Path(root) / f"{name}.npz")
    return Split(
        features=z["features"][:, [written.index(f) for f in features]].astype(np.float32),
        offsets=z["offsets"].astype(np.int64),
        object=z["object"].astype(np.int64),
        classes=np.stack([z["velocity_class"], z["orientation_class"], z["proximity_class"]], 1).astype(np.int64),
        values=np.stack([z["velocity_value"], z["orientation_value"], z["proximity_value"],
                         z["proximity_threshold"]], 1).astype(np.float32),
        cloud={k: z[k] for k in CLOUD_ARRAYS},
    )


def concat(splits):
    """Several splits as one (for zero-shot evaluation over a whole held-out family)."""
    feats, offs, objs, cls, vals = [], [0], [], [], []
    cloud = {k: [] for k in CLOUD_ARRAYS}
    base_obj = 0
    for s in splits:
        feats.append(s.features)
        offs.extend((s.offsets[1:] + offs[-1]).tolist())
        objs.append(s.object + base_obj)
        base_obj += len(s.cloud["points"])
        cls.append(s.classes)
        vals.append(s.values)
        for k in CLOUD_ARRAYS:
            cloud[k].append(s.cloud[k])
    return Split(np.concatenate(feats), np.array(offs, np.int64), np.concatenate(objs),
                 np.concatenate(cls), np.concatenate(vals), {k: np.concatenate(v) for k, v in cloud.items()})


def batches(split, batch_size, rng=None):
    """Index batches. Training batches group demonstrations of few objects together, so the CAD
    branch runs once per object in the batch."""
    order = np.arange(len(split))
    if rng is not None:
        objects = np.unique(split.object)
        rng.shuffle(objects)
        rank = np.empty(objects.max() + 1, np.int64)
        rank[objects] = np.arange(len(objects))
        jitter = rng.random(len(order))
        order = np.lexsort((jitter, rank[split.object]))
    return [order[i:i + batch_size] for i in range(0, len(order), batch_size)]


def collate(split, idx):
    """Padded features [B, T, F], mask [B, T], the batch's unique clouds and each sample's
    index into them, classes [B, 3], values [B, 4]."""
    lengths = [split.length(i) for i in idx]
    t = max(max(lengths), 1)
    x = np.zeros((len(idx), t, split.features.shape[1]), np.float32)
    mask = np.zeros((len(idx), t), np.float32)
    for row, (i, n) in enumerate(zip(idx, lengths)):
        x[row, :n] = split.features[split.offsets[i]:split.offsets[i] + n]
        mask[row, :n] = 1.0
    objects, inverse = np.unique(split.object[idx], return_inverse=True)
    cloud = {k: torch.from_numpy(split.cloud[k][objects].astype(np.float32 if k == "points" else np.int64))
             for k in CLOUD_ARRAYS}
    return (torch.from_numpy(x), torch.from_numpy(mask), cloud, torch.from_numpy(inverse.astype(np.int64)),
            torch.from_numpy(split.classes[idx]), torch.from_numpy(split.values[idx]))
