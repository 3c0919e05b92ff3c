"""Export bags: the run's trajectory (for the report and ``trajectory.csv``) and per-topic CSVs.

``trajectory_from_bag`` rebuilds the chapter's state and inputs at each state time t_k from
``odom`` (x, y of the rear-axle midpoint; theta from the quaternion, unwrapped), ``joint_states``
(steering angle phi) and ``drive_cmd`` (the inputs v1, v2 stamped with the state time they answer).
A car towing N trailers publishes ``hitch_1..hitch_N`` on ``joint_states``: the trajectory then gains
``theta_1..theta_N`` (unwrapped), decoded as the controller decodes them
(:func:`car_common.trailer_geometry.trailer_headings_from_hitches` behind odom's heading).
"""
from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any, Iterable

import numpy as np

from car_bag import reader
from car_bag.flatten import flatten_message
from car_common.contract import HITCH_JOINT_PREFIX
from car_common.frames import quaternion_to_yaw
from car_common.trailer_geometry import trailer_headings_from_hitches

TRAJECTORY_COLUMNS = ("t", "x", "y", "theta", "phi", "v1", "v2")


def _stamp_ns(header) -> int:
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


def find_topic(names: Iterable[str], relative: str, namespace: str = "") -> str | None:
    """The topic ``<namespace>/<relative>`` among ``names``; without a namespace, the only topic
    whose last component is ``relative`` (ValueError if several cars are in the bag)."""
    names = list(names)
    if namespace:
        wanted = "/" + "/".join(p for p in (namespace.strip("/"), relative) if p)
        return wanted if wanted in names else None
    matches = sorted(n for n in names if n.rsplit("/", 1)[-1] == relative)
    if len(matches) > 1:
        raise ValueError(f"several {relative} topics in the bag ({', '.join(matches)}): "
                         "give the namespace of the car")
    return matches[0] if matches else None


def _index_of(names, wanted: str, default: int) -> int:
    try:
        return list(names).index(wanted)
    except ValueError:
        return default


def trajectory_from_bag(path: str | Path, namespace: str = "", gaps: dict[str, int] | None = None
                        ) -> dict[str, np.ndarray]:
    """Arrays ``t, x, y, theta, phi, v1, v2`` (SI units), one entry per odometry message.

    ``t`` is the odometry header stamp (s). ``phi`` is the steering position of the joint state
    with the same stamp (linearly interpolated in time if that stamp is missing). ``v1, v2`` come
    from the ``drive_cmd`` stamped with that state time; a state no command answered holds the
    previous command (0 before the first), as the simulator does until its command timeout.
    Pass a dict as ``gaps`` to learn how many states had no joint state and no command.
    """
    topics = reader.topics(path)
    odom_topic = find_topic(topics, "odom", namespace)
    if odom_topic is None:
        raise ValueError(f"bag {path} has no odom topic (topics: {', '.join(sorted(topics))})")
    joints_topic = find_topic(topics, "joint_states", namespace)
    cmd_topic = find_topic(topics, "drive_cmd", namespace)
    wanted = [t for t in (odom_topic, joints_topic, cmd_topic) if t]
    odom_rows: list[tuple[int, float, float, float]] = []
    steering: dict[int, float] = {}
    hitches: dict[int, dict[int, float]] = {}   # stamp -> {i: beta_i}
    commands: dict[int, tuple[float, float]] = {}
    for message, msg in reader.read_messages(path, wanted):
        if message.topic == odom_topic:
            q = msg.pose.pose.orientation
            odom_rows.append((_stamp_ns(msg.header), msg.pose.pose.position.x,
                              msg.pose.pose.position.y, quaternion_to_yaw(q.x, q.y, q.z, q.w)))
        elif message.topic == joints_topic:
            i = _index_of(msg.name, "steering", 0)
            if i < len(msg.position) and math.isfinite(msg.position[i]):
                steering[_stamp_ns(msg.header)] = float(msg.position[i])
            betas = {int(name[len(HITCH_JOINT_PREFIX):]): float(msg.position[j]) for j, name in enumerate(msg.name)
                     if name.startswith(HITCH_JOINT_PREFIX) and name[len(HITCH_JOINT_PREFIX):].isdigit()
                     and j < len(msg.position)}
            if betas and all(math.isfinite(b) for b in betas.values()):   # as the controller: all or none
                hitches[_stamp_ns(msg.header)] = betas
        elif message.topic == cmd_topic:
            i_drive = _index_of(msg.name, "drive", 0)
            i_steer = _index_of(msg.name, "steering", 1)
            if len(msg.velocity) > max(i_drive, i_steer):
                v1, v2 = float(msg.velocity[i_drive]), float(msg.velocity[i_steer])
                if math.isfinite(v1) and math.isfinite(v2):
                    commands[_stamp_ns(msg.header)] = (v1, v2)
    odom_rows.sort(key=lambda row: row[0])
    # One row per state time (a duplicated stamp keeps the last state).
    unique: dict[int, tuple[int, float, float, float]] = {row[0]: row for row in odom_rows}
    rows = [unique[k] for k in sorted(unique)]
    n = len(rows)
    stamps = np.array([r[0] for r in rows], dtype=np.int64)
    out = {
        "t": stamps.astype(float) * 1e-9,
        "x": np.array([r[1] for r in rows], dtype=float),
        "y": np.array([r[2] for r in rows], dtype=float),
        "theta": np.unwrap(np.array([r[3] for r in rows], dtype=float)) if n else np.zeros(0),
    }
    if steering:
        keys = np.array(sorted(steering), dtype=np.int64)
        values = np.array([steering[k] for k in keys], dtype=float)
        phi = np.array([steering.get(int(s), np.nan) for s in stamps], dtype=float)
        missing = ~np.isfinite(phi)
        if missing.any():
            phi[missing] = np.interp(stamps[missing].astype(float), keys.astype(float), values)
        out["phi"] = phi
    else:
        out["phi"] = np.zeros(n)
    v1 = np.zeros(n)
    v2 = np.zeros(n)
    last = (0.0, 0.0)
    for i, s in enumerate(stamps):
        last = commands.get(int(s), last)
        v1[i], v2[i] = last
    out["v1"], out["v2"] = v1, v2
    out.update(_trailer_headings(rows, stamps, hitches))
    if gaps is not None:
        gaps["states"] = n
        gaps["without_joint_states"] = int(sum(1 for s in stamps if int(s) not in steering))
        gaps["without_command"] = int(sum(1 for s in stamps if int(s) not in commands))
    return out


def _trailer_headings(rows: list[tuple[int, float, float, float]], stamps: np.ndarray,
                      hitches: dict[int, dict[int, float]]) -> dict[str, np.ndarray]:
    """``theta_1..theta_N`` (unwrapped) of each state from its joint state's hitch angles; a state
    whose joint state is missing holds the previous hitch angles (none before the first: aligned)."""
    n = max((max(b) for b in hitches.values()), default=0)
    if n == 0:
        return {}
    headings = np.zeros((len(rows), n))
    last = (0.0,) * n
    for k, (row, stamp) in enumerate(zip(rows, stamps)):
        betas = hitches.get(int(stamp))
        if betas is not None and all(i in betas for i in range(1, n + 1)):
            last = tuple(betas[i] for i in range(1, n + 1))
        headings[k] = trailer_headings_from_hitches(row[3], last)
    return {f"theta_{i + 1}": np.unwrap(headings[:, i]) for i in range(n)}


def write_trajectory_csv(trajectory: dict[str, np.ndarray], path: str | Path) -> Path:
    """The trajectory rebuilt from a bag as ``trajectory.csv`` (the seven run columns, LF line ends)."""
    path = Path(path)
    with open(path, "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(TRAJECTORY_COLUMNS)
        for row in zip(*(trajectory[c] for c in TRAJECTORY_COLUMNS)):
            w.writerow([repr(float(v)) for v in row])
    return path


def topic_file_name(topic: str, table: str = "") -> str:
    """``/car1/odom`` -> ``car1__odom.csv``; the table of a message array field (``markers``) ->
    ``car1__markers.markers.csv`` (ROS names hold no dot, so the names cannot clash)."""
    stem = topic.strip("/").replace("/", "__")
    return f"{stem}.{table}.csv" if table else f"{stem}.csv"


def export_csv(path: str | Path, out_dir: str | Path, topics: Iterable[str] | None = None,
               namespace: str = "") -> list[Path]:
    """One CSV per topic (log_time_ns, publish_time_ns, the fields flattened into columns as
    :mod:`car_bag.flatten` says; a message array field gets a CSV of its own) and, if the bag has
    odometry, ``trajectory.csv``. LF line ends. Returns the files written.

    The bag is checked whole before anything is written (BagError, one line); if a damaged chunk
    is met while exporting, the CSVs written so far are removed and the BagError raised."""
    reader.bag_files(path)
    out_dir = Path(out_dir)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ValueError(f"--out {out_dir}: cannot create the folder ({exc.strerror or exc})") from None
    written: list[Path] = []
    try:
        _export_topics(path, out_dir, topics, written)
        try:
            trajectory = trajectory_from_bag(path, namespace)
        except reader.BagError:
            raise
        except ValueError:  # no odometry (or several cars and no namespace): no trajectory.csv
            trajectory = None
        if trajectory is not None:
            written.append(write_trajectory_csv(trajectory, out_dir / "trajectory.csv"))
    except reader.BagError:
        for file in written:
            file.unlink(missing_ok=True)
        raise
    return written


def _export_topics(path: str | Path, out_dir: Path, topics: Iterable[str] | None,
                   written: list[Path]) -> None:
    """Write one CSV per topic (and one per message array field, :mod:`car_bag.flatten`) into
    ``out_dir``, LF line ends, appending each file to ``written`` as it opens."""
    writers: dict[tuple[str, str], tuple[Any, csv.DictWriter]] = {}

    def write(topic: str, table: str, row: dict[str, Any]) -> None:
        entry = writers.get((topic, table))
        if entry is None:
            file_path = out_dir / topic_file_name(topic, table)
            handle = open(file_path, "w", newline="", encoding="utf-8")
            written.append(file_path)
            dict_writer = csv.DictWriter(handle, fieldnames=list(row), extrasaction="ignore", restval="",
                                         lineterminator="\n")
            dict_writer.writeheader()
            entry = writers[(topic, table)] = (handle, dict_writer)
        entry[1].writerow(row)

    try:
        for message, msg in reader.read_messages(path, topics):
            flat = flatten_message(msg)
            write(message.topic, "", {"log_time_ns": message.log_time_ns,
                                      "publish_time_ns": message.publish_time_ns, **flat.row})
            for table, rows in flat.children.items():
                for row in rows:
                    write(message.topic, table, {"log_time_ns": message.log_time_ns, **row})
    finally:
        for handle, _ in writers.values():
            handle.close()
