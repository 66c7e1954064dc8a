#!/usr/bin/env python3
"""Runs the two baselines RUNS times each on the benchmark inputs and prints medians.

    bench.py [--runs 3] [--data DIR] [--python PYTHON] [--knack KNACK_BINARY]

Makes the inputs with make_paths.py when they are missing (DIR/straight_16000.csv, 16,000
waypoints, about 800,000 ticks; DIR/window_2000000.csv, 2,000,000 points in 2,000 strokes),
then runs simulate.py and segment.py (both --eigen choices) as separate processes. Each figure
is the median over the runs of what the program prints, plus the process's wall time seen from
outside (interpreter start and imports included). With --knack, each run is followed by the
matching knack command on the same input (``knack simulate`` with an empty rules file,
``segment_pipeline`` beside the knack binary, which runs ``knack segment``'s library calls on a
path longer than ``knack segment`` takes), timed the same way, so both sides see the same
machine load.
"""

import argparse
import os
import re
import statistics
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))


def run(cmd):
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        sys.exit(f"failed: {' '.join(cmd)}\n{proc.stderr}")
    return wall, proc.stderr + proc.stdout


def seconds(text, label):
    m = re.search(rf"^\s*{re.escape(label)}\s+([0-9.]+) s", text, re.M)
    return float(m.group(1))


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--data", default=os.path.join(HERE, "..", "data"))
    ap.add_argument("--python", default=sys.executable)
    ap.add_argument("--knack", help="a knack binary to time beside the baselines")
    args = ap.parse_args()
    os.makedirs(args.data, exist_ok=True)
    py = args.python
    straight = os.path.join(args.data, "straight_16000.csv")
    window = os.path.join(args.data, "window_2000000.csv")
    if not os.path.exists(straight):
        run([py, os.path.join(HERE, "make_paths.py"), "straight", straight, "--n", "16000"])
    if not os.path.exists(window):
        run([py, os.path.join(HERE, "make_paths.py"), "window", window, "--n", "2000000"])

    med = statistics.median
    knack_sim, knack_seg = [], []
    if args.knack:
        rules = os.path.join(args.data, "no_rules.json")
        with open(rules, "w") as f:
            f.write('{"rules":[]}\n')
    # simulate
    rows = []
    for i in range(args.runs):
        wall, err = run([py, os.path.join(HERE, "simulate.py"), straight, os.path.join(args.data, "traj_16000.csv")])
        ticks = int(re.search(r"(\d+) ticks", err).group(1))
        r = {k: seconds(err, k) for k in ("read+prepare", "compile", "loop", "frame+write", "whole (main)")}
        r["process"] = wall
        rows.append(r)
        print(f"simulate run {i + 1}: {ticks} ticks, " + ", ".join(f"{k} {v:.3f} s" for k, v in r.items()), flush=True)
        if args.knack:
            kwall, kout = run([args.knack, "simulate", "--path", straight, "--rules", rules,
                            "--out", os.path.join(args.data, "knack_traj_16000.csv")])
            # knack 0.5 says "simulate: N ticks", 0.4 said "N+1 samples".
            found = re.search(r"simulate: (\d+) ticks", kout)
            knack_ticks = int(found.group(1)) if found else int(re.search(r"(\d+) samples", kout).group(1)) - 1
            knack_sim.append(kwall)
            print(f"knack simulate run {i + 1}: {knack_ticks} ticks, process {kwall:.3f} s", flush=True)
    m = {k: med(r[k] for r in rows) for k in rows[0]}
    print(
        f"simulate median over {args.runs}: {ticks} ticks; loop {m['loop']:.3f} s = {m['loop'] / ticks * 1e6:.3f} us/tick (steady); "
        f"main {m['whole (main)']:.3f} s = {m['whole (main)'] / ticks * 1e6:.3f} us/tick (with compile); "
        f"main without compile {m['whole (main)'] - m['compile']:.3f} s = {(m['whole (main)'] - m['compile']) / ticks * 1e6:.3f} us/tick; "
        f"process {m['process']:.3f} s = {m['process'] / ticks * 1e6:.3f} us/tick; "
        f"compile {m['compile']:.3f} s, read {m['read+prepare']:.3f} s, write {m['frame+write']:.3f} s",
        flush=True,
    )
    if knack_sim:
        k = med(knack_sim)
        print(f"knack simulate median over {args.runs}: {knack_ticks} ticks, process {k:.3f} s = {k / knack_ticks * 1e6:.3f} us/tick", flush=True)
    # segment
    for eigen in ("eigvalsh", "closed"):
        rows = []
        for i in range(args.runs):
            wall, err = run(
                [py, os.path.join(HERE, "segment.py"), window, os.path.join(args.data, f"window_seg_{eigen}.csv"), "--eigen", eigen]
            )
            n = int(re.search(r"(\d+) points", err).group(1))
            r = {k: seconds(err, k) for k in ("read", "compute", "write", "whole (main)")}
            r["process"] = wall
            rows.append(r)
            print(f"segment --eigen {eigen} run {i + 1}: " + ", ".join(f"{k} {v:.3f} s" for k, v in r.items()), flush=True)
            if args.knack and eigen == "eigvalsh":
                # knack segment refuses a path longer than the controller holds (16,384
                # waypoints); segment_pipeline, built beside it, runs its library calls.
                pipeline = os.path.join(os.path.dirname(args.knack), "segment_pipeline")
                kwall, kerr = run([pipeline, window, os.path.join(args.data, "knack_window_seg.csv"), "1"])
                knack_seg.append((seconds(kerr, "whole (main)"), kwall))
                print(f"knack segment_pipeline run {i + 1}: main {knack_seg[-1][0]:.3f} s, process {kwall:.3f} s", flush=True)
        m = {k: med(r[k] for r in rows) for k in rows[0]}
        print(
            f"segment --eigen {eigen} median over {args.runs}: {n} points; main {m['whole (main)']:.3f} s = "
            f"{n / m['whole (main)'] / 1e6:.3f} M points/s; process {m['process']:.3f} s = {n / m['process'] / 1e6:.3f} M points/s; "
            f"compute {m['compute']:.3f} s = {n / m['compute'] / 1e6:.3f} M points/s; read {m['read']:.3f} s, write {m['write']:.3f} s",
            flush=True,
        )
    if knack_seg:
        main_s, process = med(k for k, _ in knack_seg), med(w for _, w in knack_seg)
        print(f"knack segment_pipeline median over {args.runs}: main {main_s:.3f} s = {n / main_s / 1e6:.3f} M points/s; "
              f"process {process:.3f} s = {n / process / 1e6:.3f} M points/s", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
