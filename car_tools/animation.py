"""An animation of a run: the car moving, drawn as in ``motion.png`` (pure: no ROS).

``car report RUN --animate`` (:mod:`car_tools.report_cmd`) calls :func:`write_animation`. Each frame
shows the reference (trajectory or path, dashed) or the goal, the driven trace up to that time, the
car outline with its steered front wheel (:func:`car_tools.figures.car_outline`) and, for a car
towing trailers, each trailer (:func:`car_tools.trailer_figures.trailer_outlines`), the reference
point at that time (the desired position of a trajectory, the nearest path point; the goal is
static) and the time. One Figure is built and drawn once; per frame the moving artists are updated
(``set_data``) and drawn over the saved background (blitting). The Agg canvas' RGB pixels are piped
to ffmpeg (``imageio_ffmpeg.write_frames``, MP4 H.264) or quantized to one palette and written by
Pillow (GIF).

Frames are picked in sim time (:func:`frame_indices`): the animation plays in real time at ``fps``
unless that gives more than :data:`MAX_FRAMES` frames, then it plays faster (a 60 s run at 1 kHz
becomes 300 frames, shown as 15 s at 20 fps); ``stride`` instead takes every ``stride``-th row.
"""
from __future__ import annotations

import math
import sys
import time
from pathlib import Path
from typing import Any, Callable, Iterator, Mapping

import numpy as np

FORMATS = ("mp4", "gif")
DEFAULT_FPS = 20.0
FPS_RANGE = (1.0, 60.0)
MAX_FRAMES = 300
MIN_FRAMES = 2
#: Pixel size of a frame (a multiple of 16 both ways: H.264 macro blocks, no rescaling).
WIDTH_PX, HEIGHT_PX, DPI = 640, 576, 100
TRACE_POINTS = 1600


# -- what to draw: frames and output ---------------------------------------------------------------
def check_fps(fps: float) -> float:
    """``fps`` (frames per second of playback) if finite and in :data:`FPS_RANGE`, else ValueError."""
    lo, hi = FPS_RANGE
    if not (isinstance(fps, (int, float)) and math.isfinite(fps) and lo <= fps <= hi):
        raise ValueError(f"--fps must be a number in [{lo:g}, {hi:g}] frames per second, got {fps}")
    return float(fps)


def frame_indices(t: np.ndarray, fps: float = DEFAULT_FPS, stride: int | None = None,
                  max_frames: int = MAX_FRAMES) -> np.ndarray:
    """Rows of the run drawn as frames (first and last included, increasing).

    ``stride``: every ``stride``-th row. Otherwise one row per ``max(1/fps, duration/max_frames)``
    seconds of sim time (real time at ``fps`` when that fits in ``max_frames``), so rows at
    uneven times (a realtime run) still give evenly timed frames."""
    check_fps(fps)
    t = np.asarray(t, dtype=float)
    n = t.size
    if stride is not None:
        if isinstance(stride, bool) or not isinstance(stride, (int, np.integer)) or stride < 1:
            raise ValueError(f"--stride must be an integer >= 1 (rows per frame), got {stride}")
        if n > 1 and stride >= n - 1:
            raise ValueError(f"--stride {stride} leaves only the first and last of the run's {n} rows: "
                             f"use a smaller --stride (below {n - 1})")
        idx = np.arange(0, n, int(stride))
    else:
        duration = float(t[-1] - t[0]) if n else 0.0
        step = max(1.0 / fps, duration / max(1, max_frames - 1))
        marks = t[0] + step * np.arange(int(math.floor(duration / step + 1e-9)) + 1) if n else np.array([])
        idx = np.searchsorted(t, marks - 1e-12).clip(0, max(0, n - 1))
    idx = np.unique(np.concatenate((idx, [n - 1]))) if n else idx
    if idx.size < MIN_FRAMES:
        hint = f"--stride {stride} of {n} rows" if stride is not None else f"a run of {n} rows"
        raise ValueError(f"{hint} gives {idx.size} frame(s); an animation needs at least {MIN_FRAMES}"
                         + (": use a smaller --stride" if stride is not None else ""))
    return idx


def output_path(out: Path | None, fmt: str | None, run_folder: Path) -> tuple[Path, str]:
    """(file, format) of the animation: ``--out FILE`` (its suffix gives the format when ``--format``
    is not given), ``--out FOLDER`` (an existing folder: ``animation.<format>`` in it), or
    ``run_folder/animation.<format>``; the format defaults to mp4. Mismatches are refused."""
    if fmt is not None and fmt not in FORMATS:
        raise ValueError(f"--format must be one of {', '.join(FORMATS)}, got {fmt!r}")
    if out is None or Path(out).is_dir():
        fmt = fmt or "mp4"
        return Path(out if out is not None else run_folder) / f"animation.{fmt}", fmt
    out = Path(out)
    suffix = out.suffix.lower().lstrip(".")
    if suffix not in FORMATS:
        raise ValueError(f"--out {out}: an animation file must end in .mp4 or .gif (or be an existing folder)")
    if fmt is not None and fmt != suffix:
        raise ValueError(f"--out {out} is a .{suffix} file but --format is {fmt}")
    if not out.parent.is_dir():
        raise ValueError(f"--out {out}: the folder {out.parent} does not exist")
    return out, suffix


# -- the scene: one Figure, artists updated per frame ------------------------------------------------
def _nearest_points(px: np.ndarray, py: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Index into the polyline points ``(px, py)`` nearest to each ``(x, y)``, in chunks (bounded memory)."""
    out = np.empty(x.size, dtype=int)
    for a in range(0, x.size, 64):
        dx = px[None, :] - x[a:a + 64, None]
        dy = py[None, :] - y[a:a + 64, None]
        out[a:a + 64] = np.argmin(dx * dx + dy * dy, axis=1)
    return out


def scene_inputs(arrays: Mapping[str, np.ndarray], scenario: Any, idx: np.ndarray) -> dict[str, Any]:
    """What the scene draws besides the car, from the scenario's reference built as the runs build it
    (:func:`car_tools.report.build_run_reference`), evaluated only where drawn (no metrics):
    ``wheelbase`` (m; 1 without a scenario, as ``car report``'s motion.png), ``line`` (x, y of the
    trajectory at up to :data:`TRACE_POINTS` run times, or the path's points), ``points`` (x, y, label
    of the reference point at each frame: the desired position of a trajectory, the nearest path
    point to the rear axle), ``goal`` (x, y, theta) and ``trailers`` (d_1..d_N, m, when the run has
    the columns theta_1..theta_N)."""
    if scenario is None:
        return {"wheelbase": 1.0, "line": None, "points": None, "goal": None, "trailers": ()}
    from car_control.reference.kinds import ReferenceKind, reference_kind
    from car_tools.metrics import path_xy, reference_states
    from car_tools.report import build_run_reference

    wheelbase = float(scenario.vehicle.wheelbase)
    reference = build_run_reference(scenario)
    kind = reference_kind(scenario.reference.kind)
    trailers = tuple(getattr(scenario.vehicle, "trailers", ()))
    if any(f"theta_{i}" not in arrays for i in range(1, len(trailers) + 1)):
        trailers = ()
    out: dict[str, Any] = {"wheelbase": wheelbase, "line": None, "points": None, "goal": None, "trailers": trailers}
    t = arrays["t"]
    if kind is ReferenceKind.TRAJECTORY:
        rows = np.unique(np.linspace(0, t.size - 1, min(t.size, TRACE_POINTS)).round().astype(int))
        line = reference_states(reference, t[rows], wheelbase)
        at = reference_states(reference, t[idx], wheelbase)
        out.update(line=(line["x"], line["y"]), points=(at["x"], at["y"], "reference point"))
    elif kind is ReferenceKind.PATH:
        xy = path_xy(reference)
        if xy is not None:
            px, py = (np.asarray(v, dtype=float) for v in xy)
            near = _nearest_points(px, py, arrays["x"][idx], arrays["y"][idx])
            out.update(line=(px, py), points=(px[near], py[near], "nearest path point"))
    else:
        pose = (reference.x, reference.y, reference.theta) if hasattr(reference, "theta") else tuple(reference)
        out["goal"] = tuple(float(v) for v in pose[:3])
    return out


class Scene:
    """The animation's Figure: static reference and goal, and the artists one frame moves."""

    PARTS = ("body", "axle", "rear_left", "rear_right", "front")

    def __init__(self, arrays: Mapping[str, np.ndarray], inputs: Mapping[str, Any], title: str,
                 idx: np.ndarray, speed: float) -> None:
        import matplotlib

        matplotlib.use("Agg", force=False)
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        from car_tools.figures import car_outline, decimate

        wheelbase = float(inputs["wheelbase"])
        self.arrays, self.wheelbase, self.idx = arrays, wheelbase, idx
        self._outline = car_outline
        x, y = arrays["x"], arrays["y"]
        self.fig = Figure(figsize=(WIDTH_PX / DPI, HEIGHT_PX / DPI), dpi=DPI)
        self.canvas = FigureCanvasAgg(self.fig)
        ax = self.ax = self.fig.add_subplot(1, 1, 1)
        self.fig.subplots_adjust(left=0.11, right=0.97, top=0.92, bottom=0.1)
        xs, ys = [x], [y]
        if inputs.get("trailers"):   # the frame holds the trailers too
            from car_tools.trailer_figures import last_axle_xy
            lx, ly = last_axle_xy(arrays, inputs["trailers"])
            xs.append(lx)
            ys.append(ly)
        if inputs["line"] is not None:
            rx, ry = (np.asarray(v, dtype=float) for v in inputs["line"])
            ridx = decimate(rx.size, rx, ry)
            ax.plot(rx[ridx], ry[ridx], "--", color="0.35", lw=1.0, label="reference", zorder=3)
            xs.append(rx)
            ys.append(ry)
        goal = inputs["goal"]
        if goal is not None:
            ax.plot([goal[0]], [goal[1]], marker="*", color="C3", ms=12, ls="none", label="goal")
            g = car_outline(float(goal[0]), float(goal[1]), float(goal[2]), 0.0, wheelbase)["body"]
            ax.plot(g[0], g[1], color="C3", lw=0.8, alpha=0.5)
        ax.plot([x[0]], [y[0]], "o", color="C2", ms=5, label="start")
        self._trace_rows = decimate(x.size, x, y, max_points=TRACE_POINTS)
        (self.trace,) = ax.plot([], [], color="C0", lw=1.4, label="rear axle midpoint")
        self.parts = {name: ax.plot([], [], color=color, lw=lw, solid_capstyle="butt", zorder=5)[0]
                      for name, color, lw in (("body", "0.25", 1.1), ("axle", "0.25", 1.1), ("rear_left", "k", 2.4),
                                              ("rear_right", "k", 2.4), ("front", "C3", 2.4))}
        self.parts["front"].set_label("steered wheel")
        self.trailers = tuple(inputs.get("trailers", ()))
        self.trailer_parts = [{name: ax.plot([], [], color=color, lw=lw, solid_capstyle="butt", zorder=5)[0]
                               for name, color, lw in (("body", "C4", 1.1), ("axle", "C4", 1.1), ("left", "k", 2.4),
                                                       ("right", "k", 2.4), ("drawbar", "0.2", 0.9))}
                              for _ in self.trailers]
        self.refs = inputs["points"]
        self.ref_dot = None
        if self.refs is not None:
            (self.ref_dot,) = ax.plot([], [], "o", mfc="none", mec="C1", mew=1.6, ms=8, ls="none",
                                      label=self.refs[2], zorder=6)
        self.text = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top", ha="left", fontsize=9,
                            family="monospace", bbox={"boxstyle": "round", "fc": "white", "alpha": 0.8})
        self.t0, self.t_end, self.speed = float(arrays["t"][0]), float(arrays["t"][-1]), speed
        self._limits(np.concatenate(xs), np.concatenate(ys))
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.grid(True, lw=0.4, alpha=0.6)
        ax.legend(loc="best", fontsize=7)
        ax.set_title(title, fontsize=10)
        dot = [self.ref_dot] if self.ref_dot is not None else []
        trailer_lines = [line for parts in self.trailer_parts for line in parts.values()]
        self.moving = [self.trace, *dot, *self.parts.values(), *trailer_lines, self.text]  # in drawing order
        self._background()

    def _limits(self, xs: np.ndarray, ys: np.ndarray) -> None:
        """Fixed limits holding everything drawn, the car included, widened to the axes' shape so that
        x and y have equal scales."""
        pad = 0.5 * self.wheelbase + 0.05 * max(float(np.ptp(xs)), float(np.ptp(ys)), self.wheelbase)
        x0, x1 = float(np.min(xs)) - pad, float(np.max(xs)) + pad
        y0, y1 = float(np.min(ys)) - pad, float(np.max(ys)) + pad
        box = self.ax.get_position()
        shape = (box.height * HEIGHT_PX) / (box.width * WIDTH_PX)  # axes height / width in pixels
        if (y1 - y0) < shape * (x1 - x0):
            grow = 0.5 * (shape * (x1 - x0) - (y1 - y0))
            y0, y1 = y0 - grow, y1 + grow
        else:
            grow = 0.5 * ((y1 - y0) / shape - (x1 - x0))
            x0, x1 = x0 - grow, x1 + grow
        self.ax.set_xlim(x0, x1)
        self.ax.set_ylim(y0, y1)
        self.ax.set_autoscale_on(False)

    def _background(self) -> None:
        """Draw everything but the moving artists once and keep the pixels (blitting)."""
        for artist in self.moving:
            artist.set_animated(True)
        self.canvas.draw()
        self.bg = self.canvas.copy_from_bbox(self.fig.bbox)

    def frame(self, k: int) -> bytes:
        """Draw frame ``k`` (row ``idx[k]``) and return its RGB pixels (HEIGHT_PX x WIDTH_PX x 3, row-major)."""
        a, i = self.arrays, int(self.idx[k])
        rows = self._trace_rows[: int(np.searchsorted(self._trace_rows, i, side="right"))]
        self.trace.set_data(np.append(a["x"][rows], a["x"][i]), np.append(a["y"][rows], a["y"][i]))
        parts = self._outline(float(a["x"][i]), float(a["y"][i]), float(a["theta"][i]), float(a["phi"][i]),
                              self.wheelbase)
        for name, line in self.parts.items():
            line.set_data(parts[name][0], parts[name][1])
        if self.trailers:
            from car_tools.trailer_figures import trailer_outlines
            headings = [float(a[f"theta_{j}"][i]) for j in range(1, len(self.trailers) + 1)]
            outlines = trailer_outlines(float(a["x"][i]), float(a["y"][i]), headings, self.trailers, self.wheelbase)
            for lines, outline in zip(self.trailer_parts, outlines):
                for name, line in lines.items():
                    line.set_data(outline[name][0], outline[name][1])
        if self.ref_dot is not None:
            self.ref_dot.set_data([self.refs[0][k]], [self.refs[1][k]])
        speed = f"  (x{self.speed:.3g})" if abs(self.speed - 1.0) > 1e-3 else ""
        self.text.set_text(f"t = {a['t'][i] - self.t0:6.2f} s / {self.t_end - self.t0:.2f} s{speed}\n"
                           f"v1 = {a['v1'][i]:+.3f} m/s  phi = {a['phi'][i]:+.3f} rad")
        self.canvas.restore_region(self.bg)
        for artist in self.moving:
            self.fig.draw_artist(artist)
        rgba = np.asarray(self.canvas.buffer_rgba())
        return np.ascontiguousarray(rgba[:, :, :3]).tobytes()


# -- writers ---------------------------------------------------------------------------------------
def _write_mp4(path: Path, frames: Iterator[bytes], fps: float) -> None:
    import imageio_ffmpeg

    writer = imageio_ffmpeg.write_frames(str(path), (WIDTH_PX, HEIGHT_PX), fps=fps, codec="libx264",
                                         pix_fmt_out="yuv420p", quality=7, macro_block_size=16,
                                         ffmpeg_log_level="error")
    writer.send(None)
    try:
        for frame in frames:
            writer.send(frame)
    finally:
        writer.close()


def _write_gif(path: Path, frames: Iterator[bytes], fps: float) -> None:
    from PIL import Image

    images: list[Any] = []
    palette = None
    for frame in frames:
        rgb = Image.frombytes("RGB", (WIDTH_PX, HEIGHT_PX), frame)
        if palette is None:
            palette = rgb.quantize(colors=128, method=Image.Quantize.MEDIANCUT)
        images.append(rgb.quantize(palette=palette, dither=Image.Dither.NONE))
    images[0].save(path, save_all=True, append_images=images[1:], duration=int(round(1000.0 / fps)),
                   loop=0, optimize=False, disposal=1)


WRITERS: Mapping[str, Callable[[Path, Iterator[bytes], float], None]] = {"mp4": _write_mp4, "gif": _write_gif}


def write_animation(path: Path, arrays: Mapping[str, Any], scenario: Any, *,
                    fmt: str = "mp4", fps: float = DEFAULT_FPS, stride: int | None = None,
                    max_frames: int = MAX_FRAMES, progress: bool = True) -> dict[str, Any]:
    """Write the animation of a run to ``path`` (``fmt`` mp4 or gif); returns what was written
    (file, format, frames, fps, speed: sim seconds per playback second, rows, wall seconds).
    ``scenario`` None draws the motion only (no reference)."""
    if fmt not in WRITERS:
        raise ValueError(f"--format must be one of {', '.join(FORMATS)}, got {fmt!r}")
    fps = check_fps(fps)
    start = time.perf_counter()
    arrays = {c: np.asarray(arrays[c], dtype=float) for c in ("t", "x", "y", "theta", "phi", "v1", "v2")}
    if len({v.size for v in arrays.values()}) != 1 or arrays["t"].size == 0:
        raise ValueError("trajectory arrays must be non-empty and of equal length")
    arrays["theta"] = np.unwrap(arrays["theta"])
    idx = frame_indices(arrays["t"], fps, stride, max_frames)
    t = arrays["t"]
    speed = float(t[idx[-1]] - t[idx[0]]) / max(1e-12, (idx.size - 1) / fps)
    name = getattr(scenario, "name", None) or Path(path).parent.name
    scene = Scene(arrays, scene_inputs(arrays, scenario, idx), f"{name}: animation", idx, speed)
    frames: Iterator[bytes] = (scene.frame(k) for k in range(idx.size))
    if progress:
        from tqdm import tqdm

        frames = iter(tqdm(frames, total=idx.size, unit="frame", desc=f"car report: {Path(path).name}",
                           file=sys.stderr, dynamic_ncols=True, leave=False,
                           bar_format="{l_bar}{bar}| {n_fmt}/{total_fmt} [{elapsed}<{remaining} left, {rate_fmt}]"))
    tmp = Path(path).with_name(f".{Path(path).stem}.partial.{fmt}")
    try:
        WRITERS[fmt](tmp, frames, fps)
        tmp.replace(path)
    finally:
        tmp.unlink(missing_ok=True)
    return {"file": str(path), "format": fmt, "frames": int(idx.size), "fps": fps, "speed": speed,
            "rows": int(t.size), "wall_seconds": time.perf_counter() - start}
