"""Benchmark the recorder's resident memory over a long run: does it grow with the messages?

A publisher process (test/bag_publisher.py) sends /clock, odom, joint_states and drive_cmd at
``--rate`` ticks per second (4 messages per tick) for ``--ticks`` ticks into one recorder
(``use_sim_time``, default chunking). The recorder's VmRSS is sampled every ``--every`` seconds;
the growth is reported from the sample after ``--warmup`` seconds to the last one, with the
messages recorded and lost (published minus in the bag).

    python benchmarks/bench_recorder_memory.py [--ticks 600000] [--rate 1000] [--every 10]

Run it alone on its ROS domain (ROS_DOMAIN_ID): another publisher on the domain is recorded too.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

from car_tools.processes import ProcessGroup, node_command, ros_environment

ROOT = Path(__file__).resolve().parents[1]
PUBLISHER = ROOT / "test" / "bag_publisher.py"


def rss_mb(pid: int) -> float:
    """Resident set size of process ``pid``, MB (MiB)."""
    with open(f"/proc/{pid}/status") as status:
        for line in status:
            if line.startswith("VmRSS"):
                return int(line.split()[1]) / 1024
    return float("nan")


def measure(tmp: Path, ticks: int, rate: float, every_s: float) -> tuple[list[tuple[float, float]], dict]:
    """``([(t s, RSS MB)], published counts)`` of one recording of ``ticks`` ticks."""
    env = ros_environment(int(os.environ["ROS_DOMAIN_ID"]) if os.environ.get("ROS_DOMAIN_ID") else None)
    samples: list[tuple[float, float]] = []
    with ProcessGroup(env, log_dir=tmp / "logs") as group:
        recorder = group.start("recorder", node_command(
            "recorder", ["-p", f"output:={tmp / 'bag'}", "-p", "use_sim_time:=true"]))
        publisher = group.start("publisher", [sys.executable, str(PUBLISHER), "--rate", str(rate),
                                              "--count", str(ticks), "--clock", "--linger", "1.0",
                                              "--out", str(tmp / "published.json")])
        started = time.monotonic()
        while publisher.poll() is None:
            samples.append((time.monotonic() - started, rss_mb(recorder.pid)))
            print(f"t {samples[-1][0]:7.1f} s  recorder RSS {samples[-1][1]:6.1f} MB", flush=True)
            time.sleep(every_s)
        if publisher.returncode != 0:
            raise RuntimeError(f"publisher failed ({publisher.returncode})")
        samples.append((time.monotonic() - started, rss_mb(recorder.pid)))
        if group.stop("recorder", timeout=60) != 0:
            raise RuntimeError("recorder did not close the bag cleanly")
    return samples, json.loads((tmp / "published.json").read_text())["counts"]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=600_000, help="ticks (4 messages each)")
    parser.add_argument("--rate", type=float, default=1000.0, help="ticks per second")
    parser.add_argument("--every", type=float, default=10.0, help="s between RSS samples")
    parser.add_argument("--warmup", type=float, default=60.0, help="s before the reference sample")
    args = parser.parse_args()
    from car_bag.info import bag_info

    with tempfile.TemporaryDirectory(prefix="bench_recorder_memory_") as tmp_name:
        tmp = Path(tmp_name)
        samples, published = measure(tmp, args.ticks, args.rate, args.every)
        info = bag_info(tmp / "bag")
    streams = {"/odom": "odom", "/joint_states": "joint_states", "/drive_cmd": "drive_cmd", "/clock": "/clock"}
    recorded = {t: info.topics[t].message_count if t in info.topics else 0 for t in streams}
    lost = {t: published[key] - recorded[t] for t, key in streams.items()}
    reference = next(((t, r) for t, r in samples if t >= args.warmup), samples[0])
    last = samples[-1]
    print(f"recorded {sum(recorded.values())} stream messages in {last[0]:.0f} s; lost per topic {lost}")
    print(f"recorder RSS: {samples[0][1]:.1f} MB at start, {reference[1]:.1f} MB at {reference[0]:.0f} s, "
          f"{last[1]:.1f} MB at the end ({last[0]:.0f} s): "
          f"{100 * (last[1] - reference[1]) / reference[1]:+.1f} % after warm-up")
    return 0


if __name__ == "__main__":
    sys.exit(main())
