"""knack's MaskPlanner / PaintNet import against scipy's own Euler conversion.

    python -m knack_train.check_maskplanner --knack target/release/knack

Draws 2,000 waypoints with Euler angles from the whole range (A, C in -180..180, B in -90..90
degrees, and the gimbal-lock poles B = +-90), writes them as PaintNet's `trajectory.txt`
(header line included), converts them with `knack import-maskplanner`, and checks every
waypoint: knack's tool +Z (the spray direction) must be R @ [1, 0, 0], its +X R @ [0, 1, 0] and
its +Y R @ [0, 0, 1], with R = scipy's Rotation.from_euler('yzx', [B, C, A], degrees=True), to
2e-6 (f32); positions in metres. It also shows that reading the same columns as 'xyz' (as the
reference code does) gives other directions. Exits 1 on any mismatch.
"""
import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation


def draw(rng, n):
    a = rng.uniform(-180, 180, n)
    b = rng.uniform(-90, 90, n)
    c = rng.uniform(-180, 180, n)
    b[::50] = 90.0
    b[25::50] = -90.0
    xyz = rng.uniform(-2000, 2000, (n, 3))
    # One stroke per 100 waypoints, in increasing id order.
    stroke = np.arange(n) // 100
    return xyz, a, b, c, stroke


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--knack", default="target/release/knack")
    p.add_argument("--seed", type=int, default=3)
    args = p.parse_args()
    rng = np.random.default_rng(args.seed)
    xyz, a, b, c, stroke = draw(rng, 2000)
    with tempfile.TemporaryDirectory() as tmp:
        txt = Path(tmp) / "trajectory.txt"
        rows = ["X;Y;Z;A;B;C;strokeId"] + [
            f"{x!r};{y!r};{z!r};{ai!r};{bi!r};{ci!r};{s}"
            for (x, y, z), ai, bi, ci, s in zip(xyz.tolist(), a.tolist(), b.tolist(), c.tolist(), stroke.tolist())
        ]
        txt.write_text("\n".join(rows) + "\n")
        csv = Path(tmp) / "path.csv"
        subprocess.run([args.knack, "import-maskplanner", str(txt), "--out", str(csv)], check=True,
                       stderr=subprocess.DEVNULL)
        got = np.loadtxt(csv, delimiter=",", skiprows=1)
    r = Rotation.from_euler("yzx", np.stack([b, c, a], 1), degrees=True).as_matrix()
    tool = Rotation.from_quat(got[:, [4, 5, 6, 3]]).as_matrix()  # knack: qw,qx,qy,qz
    spray, side, up = r[:, :, 0], r[:, :, 1], r[:, :, 2]
    errors = {
        "spray (tool +Z)": np.abs(tool[:, :, 2] - spray).max(),
        "tool +X": np.abs(tool[:, :, 0] - side).max(),
        "tool +Y": np.abs(tool[:, :, 1] - up).max(),
        "position (m)": np.abs(got[:, :3] - xyz / 1000.0).max(),
    }
    strokes = (got[:, 7] == stroke).all()
    xyz_reading = Rotation.from_euler("xyz", np.stack([a, b, c], 1), degrees=True).as_matrix()[:, :, 0]
    differs = np.linalg.norm(xyz_reading - spray, axis=1)
    for k, v in errors.items():
        print(f"check_maskplanner: {k}: largest difference from scipy {v:.2e}")
    print(f"check_maskplanner: the 'xyz' reading of the same columns points elsewhere for "
          f"{(differs > 1e-3).mean():.0%} of the waypoints (median {np.median(differs):.2f})")
    ok = all(v < 2e-6 for k, v in errors.items() if k != "position (m)") and errors["position (m)"] < 1e-6
    ok &= bool(strokes)
    print(f"check_maskplanner: {1 if ok else 0} passed, {0 if ok else 1} failed")
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
