"""Benchmark the recorder: highest sustained recording rate with zero loss (msg/s), beside the
raw mcap writer's rate (and BagWriter's) on the same messages, in the same run.

A publisher process (test/bag_publisher.py) sends /clock, odom, joint_states and drive_cmd at
increasing tick rates (4 messages per tick); a fresh recorder records each level. A level is
sustained if every published message is in the bag. Then the messages of the last bag are
written again with ``mcap.writer.Writer`` directly and with ``BagWriter``.

    python benchmarks/bench_recorder.py [--ticks-per-level 4000] [--rates 1000 2000 4000 8000]
"""
from __future__ import annotations

import argparse
import json
import os
import random
import sys
import tempfile
import time
from pathlib import Path

from car_tools.processes import ProcessGroup, node_command, ros_environment

ROOT = Path(__file__).resolve().parents[1]
PUBLISHER = ROOT / "test" / "bag_publisher.py"


def record_level(tmp: Path, env: dict, rate: float, ticks: int) -> dict:
    bag = tmp / f"level_{int(rate)}"
    summary_path = tmp / f"level_{int(rate)}.json"
    with ProcessGroup(env, log_dir=tmp / "logs") as group:
        group.start("recorder", node_command("recorder", ["-p", f"output:={bag}"]))
        pub = group.start("publisher", [sys.executable, str(PUBLISHER), "--rate", str(rate),
                                        "--count", str(ticks), "--clock", "--linger", "0.5",
                                        "--out", str(summary_path)])
        if pub.wait(120) != 0:
            raise RuntimeError("publisher failed")
        group.stop("recorder")
    from car_bag.info import bag_info
    published = json.loads(summary_path.read_text())
    info = bag_info(bag)
    counts = {t: info.topics[t].message_count if t in info.topics else 0
              for t in ("/clock", "/odom", "/joint_states", "/drive_cmd")}
    sent = sum(published["counts"].values())
    got = sum(counts.values())
    return {"tick_rate": rate, "published": sent, "recorded": got, "lost": sent - got,
            "achieved_msg_per_s": sent / published["elapsed_s"], "bag": bag}


def writer_rates(bag: Path, repeats: int = 3) -> tuple[float, float, int]:
    """Best of ``repeats`` (alternating) msg/s of the raw mcap Writer and of BagWriter, writing
    the bag's stream messages to a real file."""
    from mcap.writer import Writer

    from car_bag import reader, schemas
    from car_bag.writer import BagWriter

    messages = list(reader.iter_messages(bag, ["/clock", "/odom", "/joint_states", "/drive_cmd"]))
    types = {m.topic: m.type for m in messages}

    def raw_once(tmp: Path) -> float:
        with open(tmp / "raw.mcap", "wb") as stream:
            start = time.perf_counter()
            w = Writer(stream, chunk_size=1 << 20)  # the recorder's default chunk size
            w.start(profile="ros2", library="bench")
            ids = {}
            for topic, type_name in types.items():
                sid = w.register_schema(type_name, "ros2msg", schemas.message_definition(type_name).encode())
                ids[topic] = w.register_channel(topic, "cdr", sid)
            for m in messages:
                w.add_message(ids[m.topic], m.log_time_ns, m.data, m.publish_time_ns)
            w.finish()
            return len(messages) / (time.perf_counter() - start)

    def ours_once(tmp: Path) -> float:
        start = time.perf_counter()
        bw = BagWriter(tmp / "bag", max_chunk_interval=0.25)
        for topic, type_name in types.items():
            bw.add_topic(topic, type_name, [])
        for m in messages:
            bw.write(m.topic, m.data, m.log_time_ns, m.publish_time_ns)
        bw.close()
        return len(messages) / (time.perf_counter() - start)

    raw = ours = 0.0
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as a, tempfile.TemporaryDirectory() as b:
            raw = max(raw, raw_once(Path(a)))
            ours = max(ours, ours_once(Path(b)))
    return raw, ours, len(messages)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rates", type=float, nargs="+", default=[1000, 2000, 4000, 8000],
                        help="publisher tick rates, Hz (4 messages per tick)")
    parser.add_argument("--ticks-per-level", type=int, default=4000)
    parser.add_argument("--domain", type=int, default=None, help="ROS_DOMAIN_ID (default: random)")
    args = parser.parse_args(argv)
    domain = args.domain if args.domain is not None else int(
        os.environ.get("ROS_DOMAIN_ID") or random.randint(1, 100))
    env = ros_environment(domain)
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        best = None
        last = None
        print(f"{'tick Hz':>8} {'published':>10} {'recorded':>9} {'lost':>6} {'msg/s offered':>14}")
        for rate in args.rates:
            level = record_level(tmp, env, rate, args.ticks_per_level)
            last = level
            print(f"{rate:8.0f} {level['published']:10d} {level['recorded']:9d} {level['lost']:6d} "
                  f"{level['achieved_msg_per_s']:14.0f}")
            if level["lost"] == 0:
                best = level if best is None or level["achieved_msg_per_s"] > best["achieved_msg_per_s"] else best
            else:
                break
        raw, ours, n = writer_rates(best["bag"] if best else last["bag"])
        sustained = best["achieved_msg_per_s"] if best else 0.0
        print(f"highest sustained recording rate (zero loss): {sustained:.0f} msg/s"
              + ("  (limited by the Python publisher, not by the recorder)"
                 if best is last and best is not None else ""))
        print(f"raw mcap writer on the same {n} messages:   {raw:.0f} msg/s (best of 3)")
        print(f"BagWriter on the same messages:             {ours:.0f} msg/s (best of 3)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
