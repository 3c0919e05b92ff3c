"""``car report PATH [--out DIR]``: metrics and figures of a run, from its output folder or a bag.

PATH is a run folder (``trajectory.csv`` and ``scenario.yaml``), a bag folder or a ``.mcap`` file.
For a bag the trajectory comes from :func:`car_bag.export.trajectory_from_bag` (rclpy's
deserialization: this module is on the ROS side), and the reference from a ``scenario.yaml``
beside the bag folder (a run folder holds both). The outputs are written by the pure
:func:`car_tools.report.write_run_outputs`, as the runs write them. With ``--animate`` only an
animation is written instead (:func:`car_tools.animation.write_animation`, MP4 or GIF).
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np

from car_tools.report import (
    METRICS_JSON,
    SCENARIO_YAML,
    TRAJECTORY_CSV,
    load_run_scenario,
    read_trajectory_csv,
    write_run_outputs,
)


def _bag_scenario(bag: Path) -> Path | None:
    """A scenario.yaml in the bag folder or beside it."""
    folder = bag.parent if bag.suffix == ".mcap" else bag
    for candidate in (folder / SCENARIO_YAML, folder.parent / SCENARIO_YAML):
        if candidate.is_file():
            return candidate
    return None


def load_run(path: Path) -> tuple[dict[str, np.ndarray], Any, Path]:
    """(arrays, scenario or None, default output folder) of a run folder, bag folder or .mcap file."""
    path = Path(path)
    if path.is_dir() and (path / TRAJECTORY_CSV).is_file():
        scenario_file = path / SCENARIO_YAML
        scenario = load_run_scenario(scenario_file) if scenario_file.is_file() else None
        return read_trajectory_csv(path / TRAJECTORY_CSV), scenario, path
    if path.suffix == ".mcap" or (path.is_dir() and (any(path.glob("*.mcap")) or (path / "metadata.yaml").is_file())):
        from car_bag.export import trajectory_from_bag

        try:
            arrays = {k: np.asarray(v, dtype=float) for k, v in trajectory_from_bag(path).items()}
        except ValueError:
            raise
        except Exception as exc:  # noqa: BLE001 - a damaged bag: one line, not the reader's traceback
            raise ValueError(f"{path}: cannot read the bag ({type(exc).__name__}: {' '.join(str(exc).split())}); "
                             "if its recorder was killed, try car bag recover") from None
        scenario_file = _bag_scenario(path)
        scenario = load_run_scenario(scenario_file) if scenario_file else None
        folder = path.parent if path.suffix == ".mcap" else path
        return arrays, scenario, folder.parent
    raise ValueError(f"{path}: not a run folder (trajectory.csv), a bag folder or an .mcap file")


def _previous_metrics(path: Path) -> dict[str, Any]:
    """The metrics.json already in the output folder (what ``car report`` must not drop), or {}."""
    if not path.is_file():
        return {}
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        print(f"car report: warning: {path} is unreadable ({exc}); writing it anew")
        return {}
    return data if isinstance(data, dict) else {}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("path", type=Path, help="run folder, bag folder or .mcap file")
    parser.add_argument("--out", type=Path, default=None,
                        help="output folder (default: the run folder, or the folder holding the bag); "
                             "with --animate, the animation file (.mp4 or .gif) or a folder for it")
    parser.add_argument("--no-figures", action="store_true", help="metrics only")
    anim = parser.add_argument_group("animation (instead of the metrics and figures)")
    anim.add_argument("--animate", action="store_true",
                      help="write an animation of the car moving (default OUT: animation.mp4 in the run folder)")
    anim.add_argument("--fps", type=float, default=None, help="frames per second of playback, 1 to 60 (default 20)")
    anim.add_argument("--stride", type=int, default=None,
                      help="draw every STRIDE-th row (default: real time at --fps, at most 300 frames)")
    anim.add_argument("--format", choices=("mp4", "gif"), default=None,
                      help="animation format (default: from the --out suffix, else mp4)")
    anim.add_argument("--no-progress", action="store_true", help="no progress bar")


def _animate(args: argparse.Namespace) -> int:
    from car_tools import animation

    fps = animation.check_fps(animation.DEFAULT_FPS if args.fps is None else args.fps)
    if args.stride is not None and args.stride < 1:
        raise ValueError(f"--stride must be an integer >= 1 (rows per frame), got {args.stride}")
    arrays, scenario, default_out = load_run(args.path)
    out, fmt = animation.output_path(args.out, args.format, default_out)
    if scenario is None:
        print(f"car report: no scenario.yaml found for {args.path}: animating the motion only")
    done = animation.write_animation(out, arrays, scenario, fmt=fmt, fps=fps, stride=args.stride,
                                       progress=not args.no_progress)
    print(f"car report: wrote {out} ({done['frames']} frames at {done['fps']:g} fps, "
          f"x{done['speed']:.3g} real time, {done['wall_seconds']:.1f} s)")
    return 0


def run(args: argparse.Namespace) -> int:
    from car_tools.metrics import summary_line

    if args.animate:
        return _animate(args)
    if any(v is not None for v in (args.fps, args.stride, args.format)):
        raise ValueError("--fps, --stride and --format need --animate")
    arrays, scenario, default_out = load_run(args.path)
    out = args.out or default_out
    from_csv = Path(args.path).is_dir() and (Path(args.path) / TRAJECTORY_CSV).is_file()
    same_folder = from_csv and Path(out).resolve() == Path(args.path).resolve()
    if scenario is None:
        print(f"car report: no scenario.yaml found for {args.path}: reporting the inputs only")
    previous = _previous_metrics(Path(out) / METRICS_JSON)
    metrics = write_run_outputs(out, arrays, scenario, figures=not args.no_figures, write_csv=not same_folder,
                                keep=previous)
    print(f"car report: wrote {', '.join(metrics['files'])} to {out}")
    print(f"  {summary_line(metrics)}")
    return 0

