"""A knack run log read by a reader knack did not write.

Decodes RUN.mcap with the `mcap` and `mcap-ros2-support` packages (the ROS 2 schemas in the
file, CDR) and checks it against the telemetry CSV the host wrote during the same live run.
Invariants:
- the record on /knack/record is one start entry, its events, one end entry;
- /tool/pose has one geometry_msgs/msg/PoseStamped per core tick 1..ticks, stamped tick / rate
  and numbered by its tick; /tool/speed, /tool/tilt and /tool/segment have one message per
  tick too; /path and /trajectory decode as nav_msgs/msg/Path;
- every telemetry sample's position and orientation equal that tick's pose to the last bit of
  the float32 the controller computed (the log's float64 are exact widenings, and the CSV's
  decimal must round to exactly that float32).

usage: python -m knack_train.check_mcap RUN.mcap TELEMETRY.csv
"""

import csv
import json
import sys
from fractions import Fraction

import numpy as np
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

TICK_TOPICS = ("/tool/pose", "/tool/speed", "/tool/tilt", "/tool/segment")


def read_log(file):
    """The record's entries, and per tick topic {tick: decoded message}."""
    entries, ticks, types = [], {t: {} for t in TICK_TOPICS}, {}
    with open(file, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            types[channel.topic] = schema.name
            if channel.topic == "/knack/record":
                entries.append(json.loads(decoded.data))
            elif channel.topic in ticks:
                ticks[channel.topic][message.sequence] = (message.log_time, decoded)
    return entries, ticks, types


def rounds_to_f32(texts, values):
    """Whether each decimal text rounds to exactly the float32 `values` (given as float64)."""
    x = np.asarray(values, dtype=np.float64)
    x32 = x.astype(np.float32)
    assert (x32.astype(np.float64) == x).all(), "a pose float64 that is no float32"
    lo = np.nextafter(x32, np.float32(-np.inf)).astype(np.float64)
    hi = np.nextafter(x32, np.float32(np.inf)).astype(np.float64)
    # Midpoints between neighbouring float32 are exact in float64, and rounding a decimal to
    # float64 is monotonic: strictly inside in float64 means strictly inside exactly.
    below, above = (lo + x) / 2, (x + hi) / 2
    d = np.array([float(t) for t in texts])
    ok = (d > below) & (d < above)
    for i in np.flatnonzero(~ok & ((d == below) | (d == above))):
        exact = Fraction(texts[i])
        even = int(x32[i : i + 1].view(np.uint32)[0]) % 2 == 0
        ok[i] = Fraction(below[i]) < exact < Fraction(above[i]) or (
            even and Fraction(below[i]) <= exact <= Fraction(above[i])
        )
    return ok


def main(log_file, telemetry_file):
    entries, ticks, types = read_log(log_file)
    kinds = [e["kind"] for e in entries]
    assert kinds[0] == "start" and kinds[-1] == "end", kinds
    assert "start" not in kinds[1:] and "end" not in kinds[:-1], kinds
    rate, end = entries[0]["params"]["rate_hz"], entries[-1]["ticks"]
    assert types["/tool/pose"] == "geometry_msgs/msg/PoseStamped", types
    assert types["/path"] == types["/trajectory"] == "nav_msgs/msg/Path", types
    for topic in TICK_TOPICS:
        assert sorted(ticks[topic]) == list(range(1, end + 1)), f"{topic}: not every tick"
    for tick, (log_time, pose) in ticks["/tool/pose"].items():
        stamp = pose.header.stamp.sec * 10**9 + pose.header.stamp.nanosec
        assert stamp == log_time == tick * 10**9 // rate, (tick, stamp, log_time)
        assert pose.header.frame_id == "workpiece"
    segments = {m.data for _, m in ticks["/tool/segment"].values()}
    assert segments <= {"straight", "corner", "none"}, segments

    with open(telemetry_file, newline="") as f:
        rows = list(csv.DictReader(f))
    texts, values = [], []
    for row in rows:
        tick = round(float(row["t"]) * rate)
        _, m = ticks["/tool/pose"][tick]
        p, q = m.pose.position, m.pose.orientation
        for column, v in zip(
            ("x", "y", "z", "qw", "qx", "qy", "qz"), (p.x, p.y, p.z, q.w, q.x, q.y, q.z)
        ):
            texts.append(row[column])
            values.append(v)
    ok = rounds_to_f32(texts, values)
    bad = np.flatnonzero(~ok)
    assert len(rows) > 1000, f"only {len(rows)} telemetry rows"
    assert not bad.size, f"{bad.size} of {ok.size} values differ, first: row {bad[0] // 7}"
    print(
        f"check_mcap: {log_file}: {end} ticks on {len(types)} channels decoded by the mcap "
        f"packages; {len(rows)} telemetry samples equal their tick's pose to the bit"
    )


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])
