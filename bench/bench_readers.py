"""Reader throughput per format: imuchar's read_log against the per-message paths of rosbags
and of mcap's own decoders, on the same files.

Run:  python bench/bench_readers.py [--minutes 60] [--rate 200] [--repeat 3] [--keep DIR]
      [--formats mcap-none,mcap-lz4,mcap-zstd,bag-none,bag-lz4,bag-bz2,ros2-sqlite3,ros2-mcap]

One synthetic still log per format (made by `imuchar simulate`; an hour at 200 Hz is 720,000
sensor_msgs/Imu messages) is read by

- imuchar: `imuchar.read_log(path)` (decode, sort, time checks: the whole read), in one
  process (the library's default) and, as `imuchar x2`, with `processes=2` (MCAP and ROS 1
  bags are then read in two parts at once, one in a forked copy: what `imuchar allan` does on
  a machine with two CPUs; the peak is then that of the larger process, not their sum);
- rosbags: AnyReader + deserialize, message by message, gathering the six arrays;
- mcap: `make_reader(...).iter_decoded_messages()` with mcap-ros2-support's (CDR) decoder,
  for the MCAP files (pip install mcap-ros2-support).

Each read runs in a fresh process that imports what it needs first, so the time is the read
alone (best of --repeat for imuchar; the slow peers run once); peak memory is the process's
largest resident set.  The issue-6 targets: at least 2 M messages/s from MCAP and ROS 1 bags
(uncompressed, lz4, zstd), 0.8 M/s from ROS 2 sqlite3.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

FORMATS = {
    "mcap-none": ("mcap", ["--compression", "none"]),
    "mcap-lz4": ("mcap", ["--compression", "lz4"]),
    "mcap-zstd": ("mcap", ["--compression", "zstd"]),
    "bag-none": ("bag", ["--compression", "none"]),
    "bag-lz4": ("bag", ["--compression", "lz4"]),
    "bag-bz2": ("bag", ["--compression", "bz2"]),
    "ros2-sqlite3": ("ros2", ["--storage", "sqlite3"]),
    "ros2-mcap": ("ros2", ["--storage", "mcap"]),
}

IMUCHAR = r"""
import sys, time
import imuchar.io, imuchar.io.bags, imuchar.io.decode
import imuchar.io.mcap, imuchar.io.ros1, imuchar.io.ros2
t = time.perf_counter()
log = imuchar.io.read_log(sys.argv[1], processes=int(sys.argv[2]))
print(time.perf_counter() - t, log.gyro.data.shape[0])
"""

ROSBAGS = r"""
import sys, time
from pathlib import Path
import numpy as np
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore
store = get_typestore(Stores.ROS2_HUMBLE)
t = time.perf_counter()
gyro, accel = [], []
with AnyReader([Path(sys.argv[1])], default_typestore=store) as reader:
    for conn, _, raw in reader.messages():
        msg = reader.deserialize(raw, conn.msgtype)
        w, a = msg.angular_velocity, msg.linear_acceleration
        gyro.append((w.x, w.y, w.z))
        accel.append((a.x, a.y, a.z))
n = len(np.array(gyro)); np.array(accel)
print(time.perf_counter() - t, n)
"""

MCAP = r"""
import sys, time
import numpy as np
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
t = time.perf_counter()
gyro, accel = [], []
with open(sys.argv[1], "rb") as f:
    reader = make_reader(f, decoder_factories=[DecoderFactory()])
    for _, _, _, msg in reader.iter_decoded_messages():
        w, a = msg.angular_velocity, msg.linear_acceleration
        gyro.append((w.x, w.y, w.z))
        accel.append((a.x, a.y, a.z))
n = len(np.array(gyro)); np.array(accel)
print(time.perf_counter() - t, n)
"""


def _run(script: str, path: Path, *extra: str) -> tuple[float, int, float] | None:
    """(read seconds, messages, peak resident MB) of one read in a fresh process."""
    proc = subprocess.Popen(
        [sys.executable, "-c", script, str(path), *extra],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    _, status, usage = os.wait4(proc.pid, 0)
    out = proc.stdout.read() if proc.stdout else ""
    err = proc.stderr.read() if proc.stderr else ""
    if os.waitstatus_to_exitcode(status) != 0:
        print(f"  note: failed: {err.strip().splitlines()[-1] if err.strip() else '?'}")
        return None
    seconds, count = out.split()
    return float(seconds), int(count), usage.ru_maxrss / 1024.0


def _make(folder: Path, name: str, minutes: float, rate: float) -> Path:
    kind, extra = FORMATS[name]
    suffix = {"mcap": ".mcap", "bag": ".bag", "ros2": ""}[kind]
    path = folder / f"still_{rate:g}hz_{minutes:g}min_{name}{suffix}"
    if path.exists():
        return path
    cmd = ["imuchar", "simulate", str(path), "--rate", str(rate), "--duration", f"{minutes}m",
           "--seed", "1", "--format", kind, *extra]  # fmt: skip
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=60.0)
    parser.add_argument("--rate", type=float, default=200.0)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--keep", help="folder to keep (and reuse) the generated logs in")
    parser.add_argument("--formats", default=",".join(FORMATS))
    parser.add_argument("--no-peers", action="store_true", help="time imuchar only")
    args = parser.parse_args()
    folder = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="bench_readers_"))
    folder.mkdir(parents=True, exist_ok=True)
    try:
        print(f"{'format':<14}{'messages':>10}{'MB':>7}   {'path':<9}{'read s':>8}"
              f"{'M msg/s':>9}{'vs imuchar':>11}{'peak MB':>9}")  # fmt: skip
        for name in args.formats.split(","):
            path = _make(folder, name, args.minutes, args.rate)
            size = sum(p.stat().st_size for p in path.rglob("*")) if path.is_dir() else \
                path.stat().st_size  # fmt: skip
            runs, twos = [], []
            for _ in range(args.repeat):  # alternately, so that both meet the same machine
                runs.append(_run(IMUCHAR, path, "1"))
                if name != "ros2-sqlite3":  # a sqlite3 bag is read in one piece
                    twos.append(_run(IMUCHAR, path, "2"))
            runs = [r for r in runs if r]
            if not runs:
                continue
            best = min(runs)
            rows = [("imuchar", best)]
            if any(twos):
                rows.append(("imuchar x2", min(r for r in twos if r)))
            if not args.no_peers:
                peer = _run(ROSBAGS, path)
                if peer:
                    rows.append(("rosbags", peer))
                if name.startswith("mcap"):
                    peer = _run(MCAP, path)
                    if peer:
                        rows.append(("mcap", peer))
            for label, (seconds, count, peak) in rows:
                first = label == "imuchar"
                head = f"{name:<14}{count:>10}{size / 1e6:>7.0f}" if first else " " * 31
                print(f"{head}   {label:<9}{seconds:>8.3f}{count / seconds / 1e6:>9.2f}"
                      f"{seconds / best[0]:>10.1f}x{peak:>9.0f}")  # fmt: skip
    finally:
        if not args.keep:
            shutil.rmtree(folder, ignore_errors=True)


if __name__ == "__main__":
    main()
