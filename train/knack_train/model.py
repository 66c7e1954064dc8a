"""The paper's network (docs/design.md), narrowed to train on two CPU cores.

Structure as in the paper: a 1D-conv trajectory encoder (6 -> 64 -> 128 -> 64, kernel 3,
ReLU, masked mean pooling; see below for the channels and the pooling per segment class); a PointNet++ SSG encoder (SA1, SA2, group-all SA3, head with
LayerNorm) fed with the Rust-computed sampling and grouping indices; concatenation; a shared
MLP (-> 64 -> 16); per rule one 3-class head and one regression value (the proximity rule two: its factor and
its threshold).

Changed for CPU training: the PointNet++ MLP widths are a quarter of the paper's (SA1 16,16,32;
SA2 32,32,64; SA3 64,128; head 128 -> 128 instead of 1024 -> 512 -> 256), since the CAD branch
cost about 20x the trajectory branch at full width and the current rule vocabulary does not
condition on the workpiece (the paper says the same). Sampling sizes (1024 points, 512 / 128
centroids, 32 / 64 samples, radii 0.2 / 0.4) are the paper's.

Input normalisation (dt and velocity z-scored with training statistics) and the de-normalisation
of the regression targets are buffers inside the graph, so the ONNX model takes raw features;
the z-scoring is folded into the first conv (`TrajectoryEncoder.first_conv`).

Changed inputs: the features are knack's own (host/learning/src/features.rs), computed in Rust
and only read here: per step of 4 mm travelled, ln of its duration over the robot's time scale,
its speed over the robot's nominal speed, the lean of the tool's spray axis along the direction
of travel, the path's turn and the tool's spin over the step, and the Rust segmentation's corner
flag. Every one is dimensionless and independent of the scene's pose, so a demonstration at
another pace (on a robot that much faster), or rotated, moved or rolled about the spray axis,
gives the same features. They are z-scored with the manifest's training statistics (the corner
flag left raw).

Segment-length normalisation (the paper's suggestion): the conv output is mean-pooled three
times, over all steps, over the corner steps and over the straight steps (by the corner flag),
and max-pooled over the corner steps and over the straight steps; the five 64-wide pools are
concatenated (320). With one global mean a corner's slowdown is diluted by the straights around
it in proportion to their lengths; per-class means make the velocity factor of a corner rule
visible whatever the workpiece's proportions, and the per-class maxima keep the extreme of a
corner's transient (a 28 mm corner is shorter than the body's time constant, so the slowest
speed it reaches says more than its mean).

Proximity (the third rule, conditioned on the workpiece's skeleton): two more features give
each step's distance to the nearest edge node and crossing of the skeleton Rust traces from
the mesh, over 0.15 m and capped at 1. Two more means and two more maxima pool the conv
output weighted by nearness (1 − distance feature), one pair per node type, so what the tool
does near edges and near crossings is seen apart from the rest (576 wide in all).

Changed: no dropout before the heads (the paper has 0.1). On a 16-wide layer that feeds the
regression it cost precision: window validation velocity MAE 0.063 without against 0.140 with,
after 12 epochs each.

Written for tract: the masked means are one MatMul (`means`), the class maxima one Mul and one
ReduceMax (`peaks`), the PointNet++ maxima a MaxPool (`max_over`), the gathers' flat index
int32 (`gather`) and the centre subtraction element by element (`SetAbstraction`): the same
numbers as sums, amax and broadcasting, in ops tract runs fast.
"""
import numpy as np
import torch
from torch import nn


def gather(points, index):
    """points [B, N, C], index [B, ...] -> [B, ..., C], as one flat Gather (exports to ONNX
    Gather on axis 0, which tract runs). The flat index is int32: tract takes int64 index
    arithmetic for shape arithmetic and casts every index through its symbolic integer type and
    back (0.34 ms of the CAD branch's 4.8)."""
    b, n, c = points.shape
    offset = (torch.arange(b, dtype=torch.int32, device=index.device) * n).reshape((b,) + (1,) * (index.dim() - 1))
    flat = points.reshape(b * n, c)
    return flat[(index.to(torch.int32) + offset).reshape(-1)].reshape(index.shape + (c,))


def max_over(x, dim):
    """`x.amax(dim)` for x [B, centroids, samples, C] and dim 2 (or [B, centroids, C] and dim 1),
    as a max pool with the centroids as channels and a (samples, 1) kernel: the same numbers,
    max being exact, and no transpose (C stays the innermost axis, which the pool runs along).
    tract runs ReduceMax one output element at a time (about 0.2 µs each, a third of the whole
    model's time over SA1's 16k outputs); this pool it runs in one scan, ten times faster than
    the channels-first pool of the permuted tensor it replaced (0.16 against 1.6 ms per pool)."""
    if dim == 1:
        return max_over(x.unsqueeze(1), 2).squeeze(1)
    return torch.nn.functional.max_pool2d(x, (int(x.shape[2]), 1)).squeeze(2)


def mlp(widths):
    layers = []
    for a, b in zip(widths[:-1], widths[1:]):
        layers += [nn.Linear(a, b), nn.ReLU()]
    return nn.Sequential(*layers)


class SetAbstraction(nn.Module):
    def __init__(self, in_features, widths):
        super().__init__()
        self.mlp = mlp([in_features + 3] + list(widths))

    def forward(self, xyz, features, centroids, groups):
        # Each group member's own copy of its centre, so the subtraction is element by element:
        # tract runs the broadcast over a 3-wide axis at 8 ns an element (0.6 ms of the branch).
        own_centre = centroids.unsqueeze(-1) + torch.zeros_like(groups)
        local = gather(xyz, groups) - gather(xyz, own_centre)
        grouped = local if features is None else torch.cat([local, gather(features, groups)], -1)
        return gather(xyz, centroids), max_over(self.mlp(grouped), 2)


class CadEncoder(nn.Module):
    def __init__(self, widths=((16, 16, 32), (32, 32, 64), (64, 128)), out=128):
        super().__init__()
        self.sa1 = SetAbstraction(0, widths[0])
        self.sa2 = SetAbstraction(widths[0][-1], widths[1])
        self.sa3 = mlp([widths[1][-1] + 3] + list(widths[2]))
        self.head = nn.Sequential(nn.Linear(widths[2][-1], out), nn.LayerNorm(out), nn.ReLU())

    def forward(self, points, sa1_centroids, sa1_groups, sa2_centroids, sa2_groups):
        xyz1, f1 = self.sa1(points, None, sa1_centroids, sa1_groups)
        xyz2, f2 = self.sa2(xyz1, f1, sa2_centroids, sa2_groups)
        g = max_over(self.sa3(torch.cat([xyz2, f2], -1)), 1)
        return self.head(g)


CORNER = -1  # the Rust segmentation's corner flag: the last feature (checked at load)
EDGE, CROSSING = -3, -2  # the node-distance features, just before it (checked at load)


class TrajectoryEncoder(nn.Module):
    WIDTH = 9 * 64

    def __init__(self, mean, std):
        """`mean`, `std`: the feature columns' training statistics (the manifest's)."""
        super().__init__()
        self.register_buffer("mean", torch.tensor(mean, dtype=torch.float32))
        self.register_buffer("std", torch.tensor(std, dtype=torch.float32))
        # Per column, the value every training step had where the training split never varied
        # it, else NaN (`hold`).
        self.register_buffer("held", torch.full((len(mean),), float("nan")))
        self.convs = nn.ModuleList([nn.Conv1d(a, b, 3, padding=1) for a, b in ((len(mean), 64), (64, 128), (128, 64))])

    def hold(self, split):
        """Holds each feature column that is the same on every step of `split` (the training
        split) at that value: the network never saw it vary, so its answer to another value is
        untrained (the general models' freeform parts have no crossing: MODELS.md)."""
        lo, hi = split.features.min(0), split.features.max(0)
        self.held.copy_(torch.from_numpy(np.where(lo == hi, lo, np.nan).astype(np.float32)))

    def forward(self, features, mask):
        # Padding is zeroed after every layer, so a padded batch computes exactly what each
        # sequence computes alone (what the Rust side runs, one demonstration at a time).
        held = ~torch.isnan(self.held)
        if held.any():  # in the graph only where a column is held (`hold`)
            features = torch.where(held, self.held, features)
        m = mask.unsqueeze(1)
        h = torch.cat([features.transpose(1, 2) * m, m], 1)
        h = torch.relu(nn.functional.conv1d(h, *self.first_conv(), padding=1)) * m
        for conv in self.convs[1:]:
            h = torch.relu(conv(h)) * m
        corner = m * features[..., CORNER].unsqueeze(1)
        straight = m - corner
        edge = m * (1.0 - features[..., EDGE]).unsqueeze(1)
        crossing = m * (1.0 - features[..., CROSSING]).unsqueeze(1)
        return torch.cat([means(h, m, corner, straight, edge, crossing),
                          peaks(h, corner, straight, edge, crossing)], -1)

    def first_conv(self):
        """The first conv's weight and bias with the z-scoring folded in: (x - mean) / std
        through W is x through W / std plus the mask (an extra channel, 0 on padding like the
        z-scored padding it replaces) through -sum_c W mean / std. The same function, one
        broadcast Sub and Mul over the whole demonstration fewer (tract: 8 % of its time)."""
        conv = self.convs[0]
        w = conv.weight / self.std[:, None]
        return torch.cat([w, -(w * self.mean[:, None]).sum(1, keepdim=True)], 1), conv.bias


def means(h, *weights):
    """Masked means over time, one per weight [B, 1, T], concatenated: the segment-length
    normalisation (each class averaged over its own steps, so short corners weigh as much as
    long straights). One MatMul of [h; mask] by the weights gives every sum and every count."""
    w = torch.cat(weights, 1).transpose(1, 2)  # [B, T, k]
    sums = torch.cat([h, weights[0]], 1) @ w  # [B, C + 1, k]; weights[0] is the mask
    per_class = sums[:, :-1] / sums[:, -1:].clamp(min=1.0)  # [B, C, k]
    return per_class.transpose(1, 2).flatten(1)


def peaks(h, *weights):
    """Masked maxima over time, one per weight [B, 1, T], concatenated (h >= 0 after ReLU, so
    steps outside a class read 0): the extreme a corner's transient reaches, which a mean over
    the corner smears. One Mul and one ReduceMax for all classes."""
    w = torch.stack(weights, 1)  # [B, k, 1, T]
    return (h.unsqueeze(1) * w).amax(-1).flatten(1)  # [B, k * C]


class RuleNet(nn.Module):
    def __init__(self, feature_mean, feature_std, value_mean, value_std):
        super().__init__()
        self.trajectory = TrajectoryEncoder(feature_mean, feature_std)
        self.cad = CadEncoder()
        self.shared = nn.Sequential(nn.Linear(TrajectoryEncoder.WIDTH + 128, 64), nn.ReLU(), nn.Linear(64, 16), nn.ReLU())
        self.velocity_class = nn.Linear(16, 3)
        self.orientation_class = nn.Linear(16, 3)
        self.proximity_class = nn.Linear(16, 3)
        self.value = nn.Linear(16, 4)
        self.register_buffer("value_mean", torch.tensor(value_mean, dtype=torch.float32))
        self.register_buffer("value_std", torch.tensor(value_std, dtype=torch.float32))

    @classmethod
    def from_checkpoint(cls, path):
        """The network saved at `path` (a trainer's NAME.pt)."""
        state = torch.load(path, weights_only=True)
        model = cls(state["trajectory.mean"].tolist(), state["trajectory.std"].tolist(),
                    state["value_mean"].tolist(), state["value_std"].tolist())
        # Checkpoints from before the hold hold no column (`TrajectoryEncoder.hold`).
        state.setdefault("trajectory.held", model.trajectory.held)
        model.load_state_dict(state)
        return model

    def heads(self, trajectory, cad):
        h = self.shared(torch.cat([trajectory, cad], -1))
        return self.velocity_class(h), self.orientation_class(h), self.proximity_class(h), self.value(h)

    def forward(self, features, mask, points, sa1_centroids, sa1_groups, sa2_centroids, sa2_groups):
        """Raw features in; class logits per rule (straight, corner, none; for the proximity
        rule edge, crossing, none), the rule values in their units (factor, radians, factor,
        and the proximity threshold in metres), and the CAD embedding out. The embedding
        depends only on the workpiece: a runtime may compute it once per workpiece and feed it
        back in its place (the Rust side cuts the graph there)."""
        cad = self.cad(points, sa1_centroids, sa1_groups, sa2_centroids, sa2_groups)
        v, o, p, z = self.heads(self.trajectory(features, mask), cad)
        return v, o, p, z * self.value_std + self.value_mean, cad
