"""Checks that two metrics JSON files (the trainer's, and `knack eval`'s on the same model and
split) agree to 1e-4 on every number: the cross-language round trip.

    python -m knack_train.compare PYTHON.json RUST.json
"""
import json
import sys

KEYS = [("n",), ("combined_f1",), ("velocity_scale", "f1"), ("velocity_scale", "mae"),
        ("orientation_offset", "f1"), ("orientation_offset", "mae"),
        ("proximity_scale", "f1"), ("proximity_scale", "mae"), ("proximity_scale", "threshold_mae"),
        ("calibration", "velocity_scale"), ("calibration", "orientation_offset"),
        ("calibration", "proximity_scale")]


def main():
    a, b = (json.load(open(p)) for p in sys.argv[1:3])
    worst = 0.0
    for key in KEYS:
        x, y = a, b
        for k in key:
            x, y = x[k], y[k]
        worst = max(worst, abs(float(x) - float(y)))
        print(f"{'.'.join(key):28} python {float(x):.6f}  rust {float(y):.6f}")
    if worst > 1e-4:
        sys.exit(f"python and rust metrics differ by {worst:.2e} (> 1e-4)")
    print(f"python and rust metrics agree (largest difference {worst:.1e})")


if __name__ == "__main__":
    main()
