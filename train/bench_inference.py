"""Inference latency of one demonstration: tract (through knack's Rust code) against
onnxruntime (single-threaded, and at its default threading), same model, same input, one run.

    python train/bench_inference.py MODEL.onnx DATA_DIR [RUNS]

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


def main():
    model, data = sys.argv[1], sys.argv[2]
    runs = int(sys.argv[3]) if len(sys.argv) > 3 else 200
    root = Path(__file__).resolve().parent.parent
    tract = subprocess.run([str(root / "target/release/infer_latency"), model, data, str(runs)],
                           check=True, capture_output=True, text=True).stdout
    rows = [json.loads(line) for line in tract.splitlines()]
    feed = inputs(data)
    with tempfile.TemporaryDirectory() as workdir:
        paths = parts(model, workdir)
        whole = ort.InferenceSession(model, providers=["CPUExecutionProvider"])
        feed["cad_embedding"] = whole.run(["cad_embedding"], {k: feed[k] for k in INPUTS})[0]
        for threads, label in ((1, "onnxruntime (1 thread)"), (0, "onnxruntime (default threads)")):
            for part, path in paths.items():
                median, p99 = time_ort(path, feed, runs, threads)
                rows.append({"engine": label, "part": part, "steps": feed["features"].shape[1], "runs": runs,
                             "median_ms": median, "p99_ms": p99})
    for r in rows:
        print(f"{r['engine']:30} {r['part']:14} steps {r['steps']:5}  median {r['median_ms']:.3f} ms  "
              f"p99 {r['p99_ms']:.3f} ms")


if __name__ == "__main__":
    main()
