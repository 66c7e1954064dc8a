#!/usr/bin/env python3
"""Python baseline for ``knack simulate`` with no rules: the knack-core control loop as scalar
numba code, the trajectory written with polars.

    simulate.py PATH_CSV OUT_CSV [--rate-hz 1000] [--max-seconds 3600]

Per tick, as knack-core does it (core/src/controller.rs, pursuit.rs, body.rs):
  * pure pursuit: the body's projection on the path, searched forward from the last nearest
    segment (at most 16 segments per tick); the lookahead point 20 mm of arc further on,
    searched forward from the last lookahead segment (at most 16 segments); the orientation
    there by nlerp of the segment's end orientations;
  * a PD wrench toward it: force (p_ref - p) kp_linear - v kd_linear in the world frame, torque
    rotvec(q^-1 q_ref) kp_angular - w kd_angular in the tool frame (kp 40 / 10, kd 0 / 0);
  * a rigid body (mass 5 kg, inertia diag(2, 2, 2), viscous damping 20 / 4, Euler's equations
    with the gyroscopic term) integrated by classic RK4 with the wrench held over the step,
    then the quaternion renormalised;
  * strokes: a transit from the body to each stroke's first waypoint, the stroke, and once the
    body is within 1 mm of the last stroke's end, a hold that reports done.
No rules (velocity scale 1, no tilt). float64 throughout, as a Python user would write it
(knack-core is f32).

Output: one row per tick from tick 0 (at rest on the first waypoint) to the first tick that
reports done, columns t,x,y,z,qw,qx,qy,qz,vx,vy,vz,speed,segment,stroke (the columns of knack's
trajectory CSV).

Timing goes to standard error: the jitted loop is first compiled by running it on a 3-waypoint
path, so the report separates "with compile" from "steady" (the loop alone).
"""

import time

T_PROCESS = time.perf_counter()  # before the heavy imports: numba alone takes a good part of a second

import argparse
import sys

import numpy as np
import polars as pl
from numba import njit

T_IMPORTED = time.perf_counter()

# knack-core's ControlParams::default() and RigidBody::default() (core/src/params.rs).
LOOKAHEAD = 0.020  # m
KP_LINEAR = 40.0  # N/m
KD_LINEAR = 0.0  # N s/m
KP_ANGULAR = 10.0  # N m/rad
KD_ANGULAR = 0.0  # N m s/rad
ARRIVAL_TOLERANCE = 0.001  # m
MASS = 5.0  # kg
INERTIA = (2.0, 2.0, 2.0)  # kg m^2, principal, tool frame
LINEAR_DAMPING = 20.0  # N s/m
ANGULAR_DAMPING = 4.0  # N m s/rad
MAX_SEARCH = 16  # segments a search may advance per tick

# Cursor phases (pursuit.rs `Phase`).
TRANSIT, STROKE, DONE = 0, 1, 2
# Segment codes in the output; -1 is "none" (in transit, and when done).
SEGMENT_NAMES = {-1: "none", 0: "straight", 1: "corner"}


# --------------------------------------------------------------------------------------------
# The jitted control loop. Everything is scalar float64: no small-array temporaries per tick.
# --------------------------------------------------------------------------------------------


@njit(cache=False, fastmath=False)
def _derivative(s, k, fx, fy, fz, tx, ty, tz, inv_m, cv, ix, iy, iz, c_w):
    """k = ds/dt for the packed state s = [p(3), v(3), q(4, w first), w_body(3)]."""
    vx, vy, vz = s[3], s[4], s[5]
    qw, qx, qy, qz = s[6], s[7], s[8], s[9]
    wx, wy, wz = s[10], s[11], s[12]
    lx, ly, lz = ix * wx, iy * wy, iz * wz  # angular momentum, tool frame
    hx, hy, hz = 0.5 * wx, 0.5 * wy, 0.5 * wz
    k[0] = vx
    k[1] = vy
    k[2] = vz
    k[3] = (fx - vx * cv) * inv_m
    k[4] = (fy - vy * cv) * inv_m
    k[5] = (fz - vz * cv) * inv_m
    # q' = 1/2 q (0, w)
    k[6] = -qx * hx - qy * hy - qz * hz
    k[7] = qw * hx + qy * hz - qz * hy
    k[8] = qw * hy + qz * hx - qx * hz
    k[9] = qw * hz + qx * hy - qy * hx
    # I w' = tau - c w - w x (I w)
    k[10] = (tx - wx * c_w - (wy * lz - wz * ly)) / ix
    k[11] = (ty - wy * c_w - (wz * lx - wx * lz)) / iy
    k[12] = (tz - wz * c_w - (wx * ly - wy * lx)) / iz


@njit(cache=False)
def run(
    px, py, pz, pqw, pqx, pqy, pqz, stroke, seg, arc, inv_len,
    dt, max_rows,
    lookahead, kp_l, kd_l, kp_a, kd_a, tol,
    mass, ix, iy, iz, c_v, c_w,
    o_x, o_y, o_z, o_qw, o_qx, o_qy, o_qz, o_vx, o_vy, o_vz, o_speed, o_seg, o_stroke,
):
    """Runs the path from rest on its first waypoint; fills the o_* arrays one row per tick
    (row 0 is the state at rest). Returns (rows written, done)."""
    n = px.shape[0]
    inv_m = 1.0 / mass

    # Body state, packed for RK4.
    s = np.zeros(13)
    s[0], s[1], s[2] = px[0], py[0], pz[0]
    s[6], s[7], s[8], s[9] = pqw[0], pqx[0], pqy[0], pqz[0]
    k1 = np.zeros(13)
    k2 = np.zeros(13)
    k3 = np.zeros(13)
    k4 = np.zeros(13)
    tmp = np.zeros(13)

    # Cursor: a new path starts with a transit from the body to waypoint 0.
    phase = TRANSIT
    from_x, from_y, from_z = s[0], s[1], s[2]
    to = 0
    near = 0
    ahead = 0
    hold_x = hold_y = hold_z = 0.0
    hold_qw = hold_qx = hold_qy = hold_qz = 0.0
    hold_stroke = 0

    # Row 0: at rest, no segment, stroke 0 (as knack's simulate writes it).
    o_x[0], o_y[0], o_z[0] = s[0], s[1], s[2]
    o_qw[0], o_qx[0], o_qy[0], o_qz[0] = s[6], s[7], s[8], s[9]
    o_vx[0] = o_vy[0] = o_vz[0] = o_speed[0] = 0.0
    o_seg[0] = -1
    o_stroke[0] = 0

    row = 1
    done = False
    while row < max_rows:
        bx, by, bz = s[0], s[1], s[2]

        # ---- lookahead (pursuit.rs Cursor::lookahead) ----
        has_gate = False
        gx = gy = gz = 0.0
        look_done = False
        if phase == TRANSIT:
            lx_ = px[to] - from_x
            ly_ = py[to] - from_y
            lz_ = pz[to] - from_z
            length = np.sqrt(lx_ * lx_ + ly_ * ly_ + lz_ * lz_)
            if length > 1e-9:
                t = ((bx - from_x) * lx_ + (by - from_y) * ly_ + (bz - from_z) * lz_) / (length * length)
                t = min(max(t, 0.0), 1.0)
                u = min(t + lookahead / length, 1.0)
            else:
                u = 1.0
            rx, ry, rz = from_x + lx_ * u, from_y + ly_ * u, from_z + lz_ * u
            rqw, rqx, rqy, rqz = pqw[to], pqx[to], pqy[to], pqz[to]
            look_seg = -1
            look_stroke = stroke[to]
            if u >= 1.0:
                has_gate = True
                gx, gy, gz = px[to], py[to], pz[to]
        elif phase == STROKE:
            # Nearest point: projection on segment `near` (or on waypoint `near` if none starts there).
            i = near
            if i + 1 < n and inv_len[i] != 0.0:
                cx, cy, cz = px[i + 1] - px[i], py[i + 1] - py[i], pz[i + 1] - pz[i]
                kk = inv_len[i] * inv_len[i]
                t = ((bx - px[i]) * cx + (by - py[i]) * cy + (bz - pz[i]) * cz) * kk
                t = min(max(t, 0.0), 1.0)
                fx_, fy_, fz_ = px[i] + cx * t, py[i] + cy * t, pz[i] + cz * t
                best_arc = arc[i] + t * (arc[i + 1] - arc[i])
                best_d2 = (bx - fx_) ** 2 + (by - fy_) ** 2 + (bz - fz_) ** 2
            else:
                best_arc = arc[i]
                best_d2 = (bx - px[i]) ** 2 + (by - py[i]) ** 2 + (bz - pz[i]) ** 2
            # ... searched forward while the next segment is no farther.
            for _ in range(MAX_SEARCH):
                j = near + 1
                if not (j + 1 < n and inv_len[j] != 0.0):
                    break
                cx, cy, cz = px[j + 1] - px[j], py[j + 1] - py[j], pz[j + 1] - pz[j]
                kk = inv_len[j] * inv_len[j]
                t = ((bx - px[j]) * cx + (by - py[j]) * cy + (bz - pz[j]) * cz) * kk
                t = min(max(t, 0.0), 1.0)
                fx_, fy_, fz_ = px[j] + cx * t, py[j] + cy * t, pz[j] + cz * t
                d2 = (bx - fx_) ** 2 + (by - fy_) ** 2 + (bz - fz_) ** 2
                if d2 > best_d2:
                    break
                near = j
                best_arc = arc[j] + t * (arc[j + 1] - arc[j])
                best_d2 = d2
            # Lookahead point: `lookahead` of arc further on, never past the stroke's end.
            target_arc = best_arc + lookahead
            if ahead < near:
                ahead = near
            for _ in range(MAX_SEARCH):
                j = ahead + 1
                if j + 1 < n and inv_len[j] != 0.0 and arc[j] <= target_arc:
                    ahead = j
                else:
                    break
            a = ahead
            if not (a + 1 < n and inv_len[a] != 0.0):
                # A stroke of one waypoint.
                rx, ry, rz = px[a], py[a], pz[a]
                rqw, rqx, rqy, rqz = pqw[a], pqx[a], pqy[a], pqz[a]
                look_seg = seg[a]
                look_stroke = stroke[a]
                has_gate = True
                gx, gy, gz = px[a], py[a], pz[a]
            else:
                b = a + 1
                u = (target_arc - arc[a]) * inv_len[a]
                u = min(max(u, 0.0), 1.0)
                rx = px[a] + (px[b] - px[a]) * u
                ry = py[a] + (py[b] - py[a]) * u
                rz = pz[a] + (pz[b] - pz[a]) * u
                # nlerp along the shorter arc
                aw, ax, ay, az = pqw[a], pqx[a], pqy[a], pqz[a]
                bw, bxq, byq, bzq = pqw[b], pqx[b], pqy[b], pqz[b]
                if aw * bw + ax * bxq + ay * byq + az * bzq < 0.0:
                    bw, bxq, byq, bzq = -bw, -bxq, -byq, -bzq
                rqw = aw * (1.0 - u) + bw * u
                rqx = ax * (1.0 - u) + bxq * u
                rqy = ay * (1.0 - u) + byq * u
                rqz = az * (1.0 - u) + bzq * u
                qn = np.sqrt(rqw * rqw + rqx * rqx + rqy * rqy + rqz * rqz)
                rqw, rqx, rqy, rqz = rqw / qn, rqx / qn, rqy / qn, rqz / qn
                look_seg = seg[a] if u < 0.5 else seg[b]
                look_stroke = stroke[a]
                if u >= 1.0 and inv_len[b] == 0.0:  # at the stroke's end
                    has_gate = True
                    gx, gy, gz = px[b], py[b], pz[b]
        else:  # DONE: hold the last stroke's end
            rx, ry, rz = hold_x, hold_y, hold_z
            rqw, rqx, rqy, rqz = hold_qw, hold_qx, hold_qy, hold_qz
            look_seg = -1
            look_stroke = hold_stroke
            look_done = True

        # ---- PD wrench (controller.rs Controller::wrench), effort scale 1 ----
        qw, qx, qy, qz = s[6], s[7], s[8], s[9]
        # error = conj(q) * q_ref (Hamilton product)
        ew = qw * rqw + qx * rqx + qy * rqy + qz * rqz
        ex = qw * rqx - qx * rqw - qy * rqz + qz * rqy
        ey = qw * rqy + qx * rqz - qy * rqw - qz * rqx
        ez = qw * rqz - qx * rqy + qy * rqx - qz * rqw
        # rotation vector of the shortest rotation
        if ew < 0.0:
            ew, ex, ey, ez = -ew, -ex, -ey, -ez
        vn = np.sqrt(ex * ex + ey * ey + ez * ez)
        if vn > 1e-6:
            scale = 2.0 * np.arctan2(vn, ew) / vn
        else:
            scale = 2.0 / max(ew, 0.5)
        fx = (rx - bx) * kp_l - s[3] * kd_l
        fy = (ry - by) * kp_l - s[4] * kd_l
        fz = (rz - bz) * kp_l - s[5] * kd_l
        tx = ex * scale * kp_a - s[10] * kd_a
        ty = ey * scale * kp_a - s[11] * kd_a
        tz = ez * scale * kp_a - s[12] * kd_a

        # ---- cursor advance (pursuit.rs Cursor::advance), on the pose before the step ----
        if has_gate:
            dx, dy, dz = bx - gx, by - gy, bz - gz
            if np.sqrt(dx * dx + dy * dy + dz * dz) < tol:
                if phase == TRANSIT:
                    near = to
                    ahead = to
                    phase = STROKE
                elif phase == STROKE:
                    last = ahead + 1 if (ahead + 1 < n and inv_len[ahead] != 0.0) else ahead
                    nxt = last + 1
                    if last < n and nxt < n:
                        phase = TRANSIT
                        from_x, from_y, from_z = px[last], py[last], pz[last]
                        to = nxt
                    elif last < n:
                        phase = DONE
                        hold_x, hold_y, hold_z = px[last], py[last], pz[last]
                        hold_qw, hold_qx, hold_qy, hold_qz = pqw[last], pqx[last], pqy[last], pqz[last]
                        hold_stroke = stroke[last]

        # ---- RK4, wrench held over the step (body.rs BodyState::advance) ----
        _derivative(s, k1, fx, fy, fz, tx, ty, tz, inv_m, c_v, ix, iy, iz, c_w)
        for m in range(13):
            tmp[m] = s[m] + k1[m] * (0.5 * dt)
        _derivative(tmp, k2, fx, fy, fz, tx, ty, tz, inv_m, c_v, ix, iy, iz, c_w)
        for m in range(13):
            tmp[m] = s[m] + k2[m] * (0.5 * dt)
        _derivative(tmp, k3, fx, fy, fz, tx, ty, tz, inv_m, c_v, ix, iy, iz, c_w)
        for m in range(13):
            tmp[m] = s[m] + k3[m] * dt
        _derivative(tmp, k4, fx, fy, fz, tx, ty, tz, inv_m, c_v, ix, iy, iz, c_w)
        h = dt / 6.0
        for m in range(13):
            s[m] += (k1[m] + 2.0 * (k2[m] + k3[m]) + k4[m]) * h
        qn = np.sqrt(s[6] * s[6] + s[7] * s[7] + s[8] * s[8] + s[9] * s[9])
        s[6] /= qn
        s[7] /= qn
        s[8] /= qn
        s[9] /= qn

        # ---- output row ----
        o_x[row], o_y[row], o_z[row] = s[0], s[1], s[2]
        o_qw[row], o_qx[row], o_qy[row], o_qz[row] = s[6], s[7], s[8], s[9]
        o_vx[row], o_vy[row], o_vz[row] = s[3], s[4], s[5]
        o_speed[row] = np.sqrt(s[3] * s[3] + s[4] * s[4] + s[5] * s[5])
        o_seg[row] = look_seg
        o_stroke[row] = look_stroke
        row += 1
        if look_done:
            done = True
            break
    return row, done


# --------------------------------------------------------------------------------------------
# Path preparation, the driver, I/O.
# --------------------------------------------------------------------------------------------


def prepare(df: pl.DataFrame):
    """Path columns as float64/int arrays, plus per-waypoint arc length from the start of its
    stroke and 1/length of the segment that starts there (0 at a stroke's end), as
    knack-core's Path::push computes them."""
    if "segment" not in df.columns:
        sys.exit("simulate.py: the path needs a segment column (run segment.py on it first)")
    x, y, z = (df[c].to_numpy().astype(np.float64) for c in ("x", "y", "z"))
    q = np.column_stack([df[c].to_numpy().astype(np.float64) for c in ("qw", "qx", "qy", "qz")])
    qnorm = np.linalg.norm(q, axis=1, keepdims=True)
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(x)) and np.all(np.isfinite(y)) and np.all(np.isfinite(z))):
        sys.exit("simulate.py: non-finite value in the path")
    if np.any(np.abs(qnorm - 1.0) > 1e-3):
        sys.exit("simulate.py: a quaternion's norm is off 1 by more than 1e-3")
    q /= qnorm
    stroke = df["stroke"].to_numpy().astype(np.int64)
    seg = (
        df["segment"]
        .replace_strict({"straight": 0, "corner": 1}, return_dtype=pl.Int8)
        .to_numpy()
    )
    n = x.shape[0]
    step = np.sqrt(np.diff(x) ** 2 + np.diff(y) ** 2 + np.diff(z) ** 2)
    same = stroke[1:] == stroke[:-1]  # segment i -> i+1 lies inside one stroke
    if np.any(stroke[1:] < stroke[:-1]):
        sys.exit("simulate.py: stroke ids must not decrease")
    if np.any(same & (step < 1e-6)):
        sys.exit("simulate.py: two consecutive waypoints of a stroke within 1 um")
    # arc: cumulative length, restarted at each stroke's first waypoint
    inc = np.concatenate([[0.0], np.where(same, step, 0.0)])
    total = np.cumsum(inc)
    first = np.concatenate([[True], ~same])
    arc = total - np.maximum.accumulate(np.where(first, total, 0.0))
    inv_len = np.zeros(n)
    inv_len[:-1] = np.where(same, 1.0 / np.where(same, step, 1.0), 0.0)
    return x, y, z, q[:, 0].copy(), q[:, 1].copy(), q[:, 2].copy(), q[:, 3].copy(), stroke, seg, arc, inv_len


def simulate(path, rate_hz: int, max_rows: int):
    out = {
        name: np.empty(max_rows)
        for name in ("x", "y", "z", "qw", "qx", "qy", "qz", "vx", "vy", "vz", "speed")
    }
    o_seg = np.empty(max_rows, dtype=np.int8)
    o_stroke = np.empty(max_rows, dtype=np.int64)
    rows, done = run(
        *path,
        1.0 / rate_hz, max_rows,
        LOOKAHEAD, KP_LINEAR, KD_LINEAR, KP_ANGULAR, KD_ANGULAR, ARRIVAL_TOLERANCE,
        MASS, INERTIA[0], INERTIA[1], INERTIA[2], LINEAR_DAMPING, ANGULAR_DAMPING,
        out["x"], out["y"], out["z"], out["qw"], out["qx"], out["qy"], out["qz"],
        out["vx"], out["vy"], out["vz"], out["speed"], o_seg, o_stroke,
    )
    return rows, done, out, o_seg, o_stroke


def capacity(path, rate_hz: int, max_seconds: float) -> int:
    """Rows to preallocate: the path's length at the nominal speed, with a wide margin for the
    start-up, the arrivals and the transits, capped at max_seconds."""
    x, y, z = path[0], path[1], path[2]
    length = np.sum(np.sqrt(np.diff(x) ** 2 + np.diff(y) ** 2 + np.diff(z) ** 2))  # transits too
    nominal = KP_LINEAR * LOOKAHEAD / (LINEAR_DAMPING + KD_LINEAR)
    estimate = int(1.5 * length / nominal * rate_hz) + 10 * rate_hz
    return min(estimate, int(max_seconds * rate_hz)) + 1


def read_path(file: str) -> pl.DataFrame:
    """A path CSV with its column types fixed: a file whose first rows print a coordinate as
    "0" (as knack writes them) would otherwise be inferred as integers."""
    schema = {c: pl.Float64 for c in ("x", "y", "z", "qw", "qx", "qy", "qz")}
    schema.update(stroke=pl.Int64, segment=pl.String)
    return pl.read_csv(file, schema_overrides=schema)


def main() -> int:
    t_main = time.perf_counter()
    ap = argparse.ArgumentParser(description="knack simulate (no rules), in numba")
    ap.add_argument("path_csv")
    ap.add_argument("out_csv")
    ap.add_argument("--rate-hz", type=int, default=1000)
    ap.add_argument("--max-seconds", type=float, default=3600.0)
    args = ap.parse_args()

    df = read_path(args.path_csv)
    path = prepare(df)
    t_read = time.perf_counter()

    # Compile: run the jitted loop once on a 3-waypoint path (10 mm).
    tiny = prepare(
        pl.DataFrame(
            {
                "x": [0.0, 0.005, 0.01], "y": [0.0] * 3, "z": [0.0] * 3,
                "qw": [0.0] * 3, "qx": [1.0] * 3, "qy": [0.0] * 3, "qz": [0.0] * 3,
                "stroke": [0] * 3, "segment": ["straight"] * 3,
            }
        )
    )
    simulate(tiny, args.rate_hz, 100)
    t_compiled = time.perf_counter()

    rows, done, out, o_seg, o_stroke = simulate(path, args.rate_hz, capacity(path, args.rate_hz, args.max_seconds))
    max_rows = int(args.max_seconds * args.rate_hz) + 1
    if not done and rows < max_rows:  # the estimate was short: run again with the whole budget
        rows, done, out, o_seg, o_stroke = simulate(path, args.rate_hz, max_rows)
    t_loop = time.perf_counter()
    if not done:
        sys.exit(f"simulate.py: the path was not finished after {args.max_seconds} s of simulated time")

    ticks = rows - 1
    traj = pl.DataFrame(
        {
            "t": np.arange(rows) / args.rate_hz,
            **{c: out[c][:rows] for c in ("x", "y", "z", "qw", "qx", "qy", "qz", "vx", "vy", "vz", "speed")},
            "segment": pl.Series(o_seg[:rows]).replace_strict(SEGMENT_NAMES, return_dtype=pl.String),
            "stroke": o_stroke[:rows],
        }
    )
    traj.write_csv(args.out_csv)
    t_end = time.perf_counter()

    whole = t_end - t_main
    steady = t_loop - t_compiled
    print(
        f"simulate.py: {ticks} ticks, {rows} rows ({ticks / args.rate_hz:.3f} s simulated) -> {args.out_csv}\n"
        f"  imports      {T_IMPORTED - T_PROCESS:8.3f} s (module start to main, not in 'whole')\n"
        f"  read+prepare {t_read - t_main:8.3f} s\n"
        f"  compile      {t_compiled - t_read:8.3f} s (numba, on a 3-waypoint path)\n"
        f"  loop         {steady:8.3f} s\n"
        f"  frame+write  {t_end - t_loop:8.3f} s\n"
        f"  whole (main) {whole:8.3f} s  with compile: {whole / ticks * 1e6:.3f} us/tick\n"
        f"  with imports {t_end - T_PROCESS:8.3f} s  {(t_end - T_PROCESS) / ticks * 1e6:.3f} us/tick\n"
        f"  steady loop  {steady / ticks * 1e6:.3f} us/tick (compile, read and write excluded)",
        file=sys.stderr,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
