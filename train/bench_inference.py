"""Inference latency of one demonstration: tract (through knack's Rust code) against
onnxruntime (single-threaded, and at its default threading), same model, same input, one run.

    python train/bench_inference.py MODEL.onnx DATA_DIR [RUNS [ROUNDS]]

Three parts are timed for each engine: the whole model (cloud and demonstration), the
demonstration alone (the graph from features, mask and the CAD embedding to the rules, the
embedding computed once per workpiece beforehand), and the CAD branch alone. For onnxruntime the
graph is cut at the same tensor (`cad_embedding`) with onnx.utils.extract_model.
"""
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import onnx.utils
import onnxruntime as ort

sys.path.insert(0, str(Path(__file__).parent))
from knack_train.data import load_split  # noqa: E402
from knack_train.export import INPUTS, OUTPUTS  # noqa: E402


def inputs(data):
    s = load_split(data, "test")
    n = s.length(0)
    feats = s.features[s.offsets[0]:s.offsets[0] + n][None]
    o = s.object[0]
    cloud = {k: s.cloud[k][o:o + 1] for k in s.cloud}
    return {"features": feats, "mask": np.ones((1, n), np.float32), "points": cloud["points"].astype(np.float32),
            **{k: cloud[k].astype(np.int64) for k in ("sa1_centroids", "sa1_groups", "sa2_centroids", "sa2_groups")}}


def parts(model, workdir):
    """The whole model and its two halves, cut at the CAD embedding."""
    demo, cad = str(Path(workdir) / "demonstration.onnx"), str(Path(workdir) / "cad.onnx")
    onnx.utils.extract_model(model, demo, ["features", "mask", "cad_embedding"], OUTPUTS[:3])
    onnx.utils.extract_model(model, cad, INPUTS[2:], ["cad_embedding"])
    return {"whole": model, "demonstration": demo, "cad": cad}


def time_ort(path, feed, runs, threads):
    opts = ort.SessionOptions()
    if threads:
        opts.intra_op_num_threads = threads
        opts.inter_op_num_threads = 1
    session = ort.InferenceSession(path, opts, providers=["CPUExecutionProvider"])
    names = {i.name for i in session.get_inputs()}
    feed = {k: v for k, v in feed.items() if k in names}
    for _ in range(10):
        session.run(None, feed)
    times = []
    for _ in range(runs):
        t = time.perf_counter()
        session.run(None, feed)
        times.append((time.perf_counter() - t) * 1e3)
    return float(np.median(times)), float(np.percentile(times, 99))


ENGINES = ("tract", "onnxruntime (1 thread)", "onnxruntime (default threads)")


def one_round(model, data, paths, feed, runs):
    """Every engine on every part once, back to back: {(engine, part): (median, p99)}."""
    root = Path(__file__).resolve().parent.parent
    tract = subprocess.run([str(root / "target/release/infer_latency"), model, data, str(runs)],
                           check=True, capture_output=True, text=True).stdout
    got = {("tract", r["part"]): (r["median_ms"], r["p99_ms"]) for r in map(json.loads, tract.splitlines())}
    for threads, engine in zip((1, 0), ENGINES[1:]):
        for part, path in paths.items():
            got[(engine, part)] = time_ort(path, feed, runs, threads)
    return got


def main():
    """Rounds of every engine back to back, so that each round's ratios are measured under the
    same load: per engine and part the median over rounds of the medians (and of the p99s), and
    the median over rounds of tract's median over each onnxruntime's."""
    model, data = sys.argv[1], sys.argv[2]
    runs = int(sys.argv[3]) if len(sys.argv) > 3 else 200
    rounds = int(sys.argv[4]) if len(sys.argv) > 4 else 5
    feed = inputs(data)
    with tempfile.TemporaryDirectory() as workdir:
        paths = parts(model, workdir)
        whole = ort.InferenceSession(model, providers=["CPUExecutionProvider"])
        feed["cad_embedding"] = whole.run(["cad_embedding"], {k: feed[k] for k in INPUTS})[0]
        results = [one_round(model, data, paths, feed, runs) for _ in range(rounds)]
    steps = feed["features"].shape[1]
    print(f"{Path(model).name}: {steps} steps, {rounds} rounds of {runs} runs")
    for part in paths:
        for engine in ENGINES:
            medians = [r[(engine, part)][0] for r in results]
            p99s = [r[(engine, part)][1] for r in results]
            print(f"  {part:14} {engine:30} median {np.median(medians):.3f} ms (rounds {min(medians):.3f}"
                  f"-{max(medians):.3f})  p99 {np.median(p99s):.3f} ms")
        for engine in ENGINES[1:]:
            ratios = [r[("tract", part)][0] / r[(engine, part)][0] for r in results]
            print(f"  {part:14} tract / {engine:22} {np.median(ratios):.2f} (rounds {min(ratios):.2f}-{max(ratios):.2f})")


if __name__ == "__main__":
    main()
