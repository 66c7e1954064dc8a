#!/usr/bin/env python3
"""Python baseline for ``knack segment``: sliding-window line-fit segmentation in numpy.

    segment.py PATH_CSV OUT_CSV [--window 0.028] [--threshold 8.2e-6]

Per stroke (a contiguous run of one stroke id), for every point: the points of the stroke within
+-window/2 of arc length are fitted by their principal line; the sum of squared distances to it
is the scatter matrix's trace minus its largest eigenvalue, and the point is straight when the
RMS distance sqrt(residual / n) is below the threshold, else corner (a window of fewer than 3
points is straight). A majority vote over the same +-window/2 then smooths the labels (ties go
to straight). This is knack's definition (knack-host, segment.rs). knack slides running sums
and decides by a characteristic-polynomial sign test; this program uses prefix sums
(np.cumsum), window bounds by np.searchsorted and np.linalg.eigvalsh on the stacked 3x3 scatter
matrices: O(n) per stroke plus a batched 3x3 eigensolve, vectorised within a stroke, one Python
iteration per stroke. eigvalsh (LAPACK, one matrix at a time inside the batch) is most of the
time; ``--eigen closed`` swaps in a vectorised closed-form largest eigenvalue (the one knack
uses where its sign test cannot decide): the same classes on the test paths.

Output: the input's columns (a ``segment`` column, if any, replaced) plus ``segment``
(``straight`` / ``corner``). Throughput of the whole process goes to standard error.
"""

import time

T_PROCESS = time.perf_counter()

import argparse
import sys

import numpy as np
import polars as pl

T_IMPORTED = time.perf_counter()


def largest_eigenvalue_closed(c: np.ndarray) -> np.ndarray:
    """Largest eigenvalue of each symmetric 3x3 matrix in c (m x 3 x 3), Smith's closed form
    (the trigonometric solution of the characteristic cubic), vectorised."""
    a, b, d = c[:, 0, 0], c[:, 1, 1], c[:, 2, 2]
    e, f, g = c[:, 0, 1], c[:, 0, 2], c[:, 1, 2]
    q = (a + b + d) / 3.0
    p2 = (a - q) ** 2 + (b - q) ** 2 + (d - q) ** 2 + 2.0 * (e * e + f * f + g * g)
    p = np.sqrt(p2 / 6.0)
    safe = np.where(p2 > 1e-300, p, 1.0)
    ba, bb, bd = (a - q) / safe, (b - q) / safe, (d - q) / safe
    be, bf, bg = e / safe, f / safe, g / safe
    det = ba * (bb * bd - bg * bg) - be * (be * bd - bg * bf) + bf * (be * bg - bb * bf)
    phi = np.arccos(np.clip(det / 2.0, -1.0, 1.0)) / 3.0
    return np.where(p2 > 1e-300, q + 2.0 * p * np.cos(phi), q)


def segment_stroke(p: np.ndarray, half: float, threshold: float, closed_form: bool = False) -> np.ndarray:
    """Straight flags (bool) for the points p (n x 3, metres) of one stroke."""
    n = p.shape[0]
    # Relative to the stroke's first point: keeps the prefix sums' cancellation small.
    p = p - p[0]
    arc = np.empty(n)
    arc[0] = 0.0
    np.cumsum(np.sqrt(np.sum(np.diff(p, axis=0) ** 2, axis=1)), out=arc[1:])
    # Window of point i: the points j with |arc_j - arc_i| <= half, i.e. indices [lo, hi).
    lo = np.searchsorted(arc, arc - half, side="left")
    hi = np.searchsorted(arc, arc + half, side="right")
    count = (hi - lo).astype(np.float64)

    # Prefix sums of the first and second moments: x, y, z, xx, yy, zz, xy, xz, yz.
    x, y, z = p[:, 0], p[:, 1], p[:, 2]
    moments = np.empty((n + 1, 9))
    moments[0] = 0.0
    np.cumsum(np.column_stack([x, y, z, x * x, y * y, z * z, x * y, x * z, y * z]), axis=0, out=moments[1:])
    w = moments[hi] - moments[lo]  # window sums, n x 9
    sx, sy, sz = w[:, 0], w[:, 1], w[:, 2]
    # Scatter about the window's mean.
    c = np.empty((n, 3, 3))
    c[:, 0, 0] = w[:, 3] - sx * sx / count
    c[:, 1, 1] = w[:, 4] - sy * sy / count
    c[:, 2, 2] = w[:, 5] - sz * sz / count
    c[:, 0, 1] = c[:, 1, 0] = w[:, 6] - sx * sy / count
    c[:, 0, 2] = c[:, 2, 0] = w[:, 7] - sx * sz / count
    c[:, 1, 2] = c[:, 2, 1] = w[:, 8] - sy * sz / count
    if closed_form:
        largest = largest_eigenvalue_closed(c)
    else:
        largest = np.linalg.eigvalsh(c)[:, 2]  # LAPACK, one 3x3 at a time; ascending order
    residual = c[:, 0, 0] + c[:, 1, 1] + c[:, 2, 2] - largest
    # sqrt(residual / n) < threshold, without the square root of a rounding-negative residual
    straight = (count < 2.5) | (residual < threshold * threshold * count)

    # Majority vote over the same window: prefix sums of the straight flags.
    votes = np.empty(n + 1, dtype=np.int64)
    votes[0] = 0
    np.cumsum(straight, out=votes[1:])
    straight_votes = votes[hi] - votes[lo]
    return 2 * straight_votes >= (hi - lo)


def read_path(file: str) -> pl.DataFrame:
    """A path CSV with its column types fixed: a file whose first rows print a coordinate as
    "0" (as knack writes them) would otherwise be inferred as integers."""
    schema = {c: pl.Float64 for c in ("x", "y", "z", "qw", "qx", "qy", "qz")}
    schema.update(stroke=pl.Int64, segment=pl.String)
    return pl.read_csv(file, schema_overrides=schema)


def main() -> int:
    t_main = time.perf_counter()
    ap = argparse.ArgumentParser(description="knack segment, in numpy")
    ap.add_argument("path_csv")
    ap.add_argument("out_csv")
    ap.add_argument("--window", type=float, default=0.028, help="fitting and vote window, metres of arc")
    ap.add_argument("--threshold", type=float, default=8.2e-6, help="RMS distance bound, metres")
    ap.add_argument(
        "--eigen",
        choices=("eigvalsh", "closed"),
        default="eigvalsh",
        help="largest eigenvalue by np.linalg.eigvalsh (default) or a vectorised closed form",
    )
    args = ap.parse_args()

    df = read_path(args.path_csv)
    if "segment" in df.columns:
        df = df.drop("segment")
    t_read = time.perf_counter()

    points = np.column_stack([df[c].to_numpy().astype(np.float64) for c in ("x", "y", "z")])
    stroke = df["stroke"].to_numpy()
    # Strokes are contiguous runs of one id.
    starts = np.flatnonzero(np.concatenate([[True], stroke[1:] != stroke[:-1]]))
    ends = np.append(starts[1:], len(stroke))
    straight = np.empty(len(stroke), dtype=bool)
    half = args.window / 2.0
    for s0, s1 in zip(starts, ends):
        straight[s0:s1] = segment_stroke(points[s0:s1], half, args.threshold, args.eigen == "closed")
    t_compute = time.perf_counter()

    df = df.with_columns(
        pl.Series("segment", straight).replace_strict({True: "straight", False: "corner"}, return_dtype=pl.String)
    )
    df.write_csv(args.out_csv)
    t_end = time.perf_counter()

    n = len(stroke)
    corners = int(n - straight.sum())
    whole = t_end - t_main
    print(
        f"segment.py ({args.eigen}): {n} points, {len(starts)} strokes: {n - corners} straight, {corners} corner -> {args.out_csv}\n"
        f"  imports      {T_IMPORTED - T_PROCESS:8.3f} s (module start to main, not in 'whole')\n"
        f"  read         {t_read - t_main:8.3f} s\n"
        f"  compute      {t_compute - t_read:8.3f} s  {n / (t_compute - t_read) / 1e6:.3f} M points/s\n"
        f"  write        {t_end - t_compute:8.3f} s\n"
        f"  whole (main) {whole:8.3f} s  {n / whole / 1e6:.3f} M points/s\n"
        f"  with imports {t_end - T_PROCESS:8.3f} s  {n / (t_end - T_PROCESS) / 1e6:.3f} M points/s",
        file=sys.stderr,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
