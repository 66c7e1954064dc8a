#!/usr/bin/env python3
"""Test inputs for the Python baselines (and for the knack commands they are compared with).

Two path CSVs in knack's format (``x,y,z,qw,qx,qy,qz,stroke[,segment]``, metres, quaternion
w-first), tool pointing down (180 degrees about x: w=0, x=1, y=0, z=0), 2 mm spacing:

    make_paths.py straight OUT.csv [--n 16000]
        One straight stroke along +x, every waypoint tagged ``straight``. 16,000 waypoints are
        31.998 m of path: about 800,000 ticks at the nominal 0.04 m/s and 1 kHz (knack's host
        path holds at most 16,384 waypoints).

    make_paths.py window OUT.csv [--n 2000000] [--per-stroke 1000]
        Many strokes, each a straight, a quarter arc of radius 0.1 m, a straight, a 90 degree
        bend and a straight (the shape of knack's own segmentation benchmark,
        bench/benches/segment.rs), stroke k lifted to z = 0.01 k. No ``segment`` column: this
        is the input of segmentation.

Coordinates are rounded to the nanometre so the CSV holds short decimals; the output is the
same bytes on every run.
"""

import argparse
import sys

import numpy as np
import polars as pl

SPACING_M = 0.002


def tool_down(n: int) -> dict:
    """Quaternion columns for n waypoints, tool +Z pointing along world -Z."""
    return {
        "qw": np.zeros(n),
        "qx": np.ones(n),
        "qy": np.zeros(n),
        "qz": np.zeros(n),
    }


def straight(n: int) -> pl.DataFrame:
    x = np.round(np.arange(n) * SPACING_M, 9)
    zeros = np.zeros(n)
    return pl.DataFrame(
        {
            "x": x,
            "y": zeros,
            "z": zeros,
            **tool_down(n),
            "stroke": np.zeros(n, dtype=np.int64),
            "segment": np.full(n, "straight"),
        }
    )


def window(n: int, per_stroke: int) -> pl.DataFrame:
    i = np.arange(n)
    stroke = i // per_stroke
    s = (i % per_stroke) * SPACING_M  # arc parameter within the stroke, metres
    a = (s - 0.5) / 0.1  # angle along the quarter arc
    # Same piecewise shape as bench/benches/segment.rs.
    x = np.select(
        [s < 0.5, s < 0.5 + 0.157, s < 1.2],
        [s, 0.5 + 0.1 * np.sin(a), np.full(n, 0.6)],
        default=0.6 - (s - 1.2),
    )
    y = np.select(
        [s < 0.5, s < 0.5 + 0.157, s < 1.2],
        [np.zeros(n), 0.1 - 0.1 * np.cos(a), 0.1 + (s - 0.657)],
        default=np.full(n, 0.643),
    )
    z = 0.01 * stroke
    return pl.DataFrame(
        {
            "x": np.round(x, 9),
            "y": np.round(y, 9),
            "z": np.round(z, 9),
            **tool_down(n),
            "stroke": stroke.astype(np.int64),
        }
    )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="kind", required=True)
    st = sub.add_parser("straight", help="one straight stroke (simulation input)")
    st.add_argument("out")
    st.add_argument("--n", type=int, default=16_000)
    wi = sub.add_parser("window", help="many strokes with arcs and bends (segmentation input)")
    wi.add_argument("out")
    wi.add_argument("--n", type=int, default=2_000_000)
    wi.add_argument("--per-stroke", type=int, default=1000)
    args = ap.parse_args()

    if args.kind == "straight":
        df = straight(args.n)
    else:
        if args.n // args.per_stroke > 65_535:
            ap.error("knack stroke ids are u16: at most 65,536 strokes")
        df = window(args.n, args.per_stroke)
    df.write_csv(args.out)
    print(f"{args.out}: {df.height} waypoints, {df['stroke'].n_unique()} strokes", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
