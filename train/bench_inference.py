"""Inference latency of one demonstration: tract (through knack's Rust code) against
onnxruntime (single-threaded, and at its default threading), same model, same input, one run.

    python train/bench_inference.py MODEL.onnx DATA_DIR [RUNS]
"""
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import onnxruntime as ort

sys.path.insert(0, str(Path(__file__).parent))
from knack_train.data import load_split  # noqa: E402


def inputs(data):
    s = load_split(data, "test")
    n = s.length(0)
    feats = s.features[s.offsets[0]:s.offsets[0] + n][None]
    o = s.object[0]
    cloud = {k: s.cloud[k][o:o + 1] for k in s.cloud}
    return {"features": feats, "mask": np.ones((1, n), np.float32), "points": cloud["points"].astype(np.float32),
            **{k: cloud[k].astype(np.int64) for k in ("sa1_centroids", "sa1_groups", "sa2_centroids", "sa2_groups")}}


def time_ort(model, feed, runs, threads):
    opts = ort.SessionOptions()
    if threads:
        opts.intra_op_num_threads = threads
        opts.inter_op_num_threads = 1
    session = ort.InferenceSession(model, opts, providers=["CPUExecutionProvider"])
    for _ in range(10):
        session.run(None, feed)
    times = []
    for _ in range(runs):
        t = time.perf_counter()
        session.run(None, feed)
        times.append((time.perf_counter() - t) * 1e3)
    return {"engine": f"onnxruntime ({'1 thread' if threads else 'default threads'})", "steps": feed["features"].shape[1],
            "runs": runs, "median_ms": float(np.median(times)), "p99_ms": float(np.percentile(times, 99))}


def main():
    model, data = sys.argv[1], sys.argv[2]
    runs = int(sys.argv[3]) if len(sys.argv) > 3 else 200
    root = Path(__file__).resolve().parent.parent
    tract = subprocess.run([str(root / "target/release/infer_latency"), model, data, str(runs)],
                           check=True, capture_output=True, text=True).stdout
    results = [json.loads(tract), time_ort(model, inputs(data), runs, 1), time_ort(model, inputs(data), runs, 0)]
    for r in results:
        print(f"{r['engine']:32} steps {r['steps']:5}  median {r['median_ms']:.3f} ms  p99 {r['p99_ms']:.3f} ms")


if __name__ == "__main__":
    main()
