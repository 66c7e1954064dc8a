"""Models against demonstrations recorded the way a teaching device records them.

    python3 bench/recordings.py --knack target/release/knack --work data/recordings \
        --family lshape:1000 --family window:400 --model models/general.onnx ...

For each family and each recording below, `knack generate` makes a seed-11 data set (workpieces
no shipped model was trained on) and `knack eval` scores every model on its train split (80 %
of it). Prints one Markdown row per recording and family: combined F1 (F1 velocity /
orientation), network MAE velocity / orientation (rad), and the confidence's calibration error.
Standard library only; data sets already made are reused.
"""

import argparse
import json
import pathlib
import subprocess

RECORDINGS = [
    ("exact, every tick at 1 kHz", []),
    ("50 Hz", ["--record-hz", "50"]),
    ("20 Hz", ["--record-hz", "20"]),
    ("10 Hz", ["--record-hz", "10"]),
    ("50 Hz, time-stamp jitter σ 2 ms", ["--record-hz", "50", "--time-jitter", "0.002"]),
    ("orientation noise σ 0.01 rad", ["--orientation-noise", "0.01"]),
    ("position noise σ 0.5 mm", ["--position-noise", "0.0005"]),
    ("position noise σ 1 mm", ["--position-noise", "0.001"]),
    ("position noise σ 2 mm", ["--position-noise", "0.002"]),
    ("tremor 1 mm", ["--tremor", "0.001"]),
    ("tremor 5 mm", ["--tremor", "0.005"]),
    ("20 Hz and position noise σ 1 mm", ["--record-hz", "20", "--position-noise", "0.001"]),
    (
        "20 Hz, position noise σ 1 mm, orientation noise σ 0.01 rad, jitter σ 2 ms",
        ["--record-hz", "20", "--position-noise", "0.001", "--orientation-noise", "0.01",
         "--time-jitter", "0.002"],
    ),
]


def dataset(knack, work, family, count, name, options):
    out = work / f"{family}-{count}-{name}"
    if not (out / "manifest.json").exists():
        subprocess.run(
            [knack, "generate", "--family", family, "--count", str(count), "--seed", "11",
             *options, "--out", str(out)],
            check=True, capture_output=True,
        )
    return out


def score(knack, model, data):
    run = subprocess.run(
        [knack, "eval", "--model", model, "--data", str(data), "--split", "train"],
        check=True, capture_output=True, text=True,
    )
    m = json.loads(run.stdout)
    v, o = m["velocity_scale"], m["orientation_offset"]
    ece = m["calibration"]
    return (f"{m['combined_f1']:.4f} ({v['f1']:.3f} / {o['f1']:.3f}), "
            f"{v['mae']:.4f} / {o['mae']:.4f}, ECE "
            f"{ece['velocity_scale']:.3f} / {ece['orientation_offset']:.3f}")


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--knack", default="target/release/knack")
    p.add_argument("--work", default="data/recordings")
    p.add_argument("--family", action="append", required=True, help="FAMILY:COUNT")
    p.add_argument("--model", action="append", required=True)
    a = p.parse_args()
    work = pathlib.Path(a.work)
    work.mkdir(parents=True, exist_ok=True)
    print("| recording | family | " + " | ".join(a.model) + " |")
    print("| --- | --- |" + " --- |" * len(a.model))
    for i, (label, options) in enumerate(RECORDINGS):
        for spec in a.family:
            family, count = spec.split(":")
            data = dataset(a.knack, work, family, int(count), f"r{i}", options)
            cells = [score(a.knack, model, data) for model in a.model]
            print(f"| {label} | {family} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
