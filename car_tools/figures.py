"""Chapter-style figures of one run (matplotlib, Agg backend, PNG).

- ``motion.png``: cartesian motion of the rear axle midpoint with the reference, and stroboscopic
  car outlines (rear axle, body, steered front wheel) at a few instants (cf. Figs. 5, 9, 12, 16, 20,
  27, 34, 41);
- ``errors.png``: trajectory runs, errors x, y and theta, phi against time (x~ = x_d - x, Sect. 3);
  path runs, distance d to the path and theta_p, phi (path coordinates, Sect. 2.3);
- ``states.png`` (goal runs): x, y and theta, phi (in the goal's frame) against time;
- ``inputs.png``: v1 and v2 against time, with the feedforward (21), (24) when there is one.

:data:`KIND_FIGURES` is the figures' part of the table of reference kinds (the kind's own panel;
the motion and inputs figures are drawn for every run).

Figures are cheap: each series is decimated to at most :data:`MAX_POINTS` points (keeping each
bin's extremes), no ``tight_layout``; the Figure objects never touch pyplot's global state.
"""
from __future__ import annotations

import math
from pathlib import Path
from types import MappingProxyType
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from car_control.reference.kinds import ReferenceKind, reference_kind

MAX_POINTS = 1600
DPI = 100
SNAPSHOTS = 7


def _figure(rows: int, size: tuple[float, float] = (7.0, 5.0)) -> tuple[Any, Any]:
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, dpi=DPI)
    axes = fig.subplots(rows, 1, sharex=True, squeeze=False)[:, 0]
    fig.subplots_adjust(left=0.12, right=0.97, top=0.92, bottom=0.1, hspace=0.25)
    return fig, axes


def decimate(n: int, *series: np.ndarray, max_points: int = MAX_POINTS) -> np.ndarray:
    """Indices of at most ~``max_points`` rows out of ``n``, keeping each bin's min and max of every
    series (so spikes survive) plus the first and last rows."""
    if n <= max_points:
        return np.arange(n)
    # half the budget on a uniform grid (smooth curves), half on each bin's extremes (spikes)
    keep = [np.linspace(0, n - 1, max(2, max_points // 2)).round().astype(int), np.array([n - 1])]
    bins = max(1, max_points // (4 * max(1, len(series))))
    width = int(math.ceil(n / bins))
    usable = (n // width) * width
    offsets = np.arange(0, usable, width)
    for s in series:
        block = np.asarray(s[:usable]).reshape(-1, width)
        keep.append(offsets + np.argmin(block, axis=1))
        keep.append(offsets + np.argmax(block, axis=1))
        if usable < n:
            tail = np.asarray(s[usable:])
            keep.append(np.array([usable + int(np.argmin(tail)), usable + int(np.argmax(tail))]))
    return np.unique(np.concatenate(keep))


def snapshot_indices(x: np.ndarray, y: np.ndarray, count: int) -> np.ndarray:
    """Rows at ``count`` instants equally spaced in distance travelled (first and last included), so
    a parking manoeuvre is not drawn as a pile of cars at the goal; by time if the car does not move."""
    n = x.size
    travelled = np.concatenate(([0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))))
    if travelled[-1] <= 0:
        return np.unique(np.linspace(0, n - 1, max(2, count)).round().astype(int))
    marks = np.linspace(0.0, travelled[-1], max(2, count))
    idx = np.searchsorted(travelled, marks).clip(0, n - 1)
    idx[-1] = n - 1
    return np.unique(idx)


def car_outline(x: float, y: float, theta: float, phi: float, wheelbase: float
                ) -> dict[str, np.ndarray]:
    """Polylines (2 x k arrays) of a car drawn at rear-axle pose ``(x, y, theta)`` with steering ``phi``:
    body rectangle, rear axle with its wheels, and the steered front wheel."""
    ell = wheelbase
    width, overhang, wheel = 0.5 * ell, 0.2 * ell, 0.25 * ell
    c, s = math.cos(theta), math.sin(theta)

    def world(px: np.ndarray, py: np.ndarray) -> np.ndarray:
        return np.vstack((x + c * px - s * py, y + s * px + c * py))

    body = world(np.array([-overhang, ell + overhang, ell + overhang, -overhang, -overhang]),
                 np.array([-width / 2, -width / 2, width / 2, width / 2, -width / 2]))
    axle = world(np.array([0.0, 0.0]), np.array([-width / 2, width / 2]))
    rear_left = world(np.array([-wheel / 2, wheel / 2]), np.array([width / 2, width / 2]))
    rear_right = world(np.array([-wheel / 2, wheel / 2]), np.array([-width / 2, -width / 2]))
    cf, sf = math.cos(phi), math.sin(phi)
    front = world(np.array([ell - cf * wheel / 2, ell + cf * wheel / 2]), np.array([-sf * wheel / 2, sf * wheel / 2]))
    return {"body": body, "axle": axle, "rear_left": rear_left, "rear_right": rear_right, "front": front}


def plot_motion(path: Path, arrays: Mapping[str, np.ndarray], wheelbase: float, title: str = "",
                reference_xy: tuple[np.ndarray, np.ndarray] | None = None,
                goal: Sequence[float] | None = None, snapshots: int = SNAPSHOTS,
                trailers: Sequence[float] = ()) -> Path:
    """Cartesian motion with car outlines at ``snapshots`` instants (stroboscopic view); a car towing
    ``trailers`` (d_1..d_N, m; columns theta_1..theta_N) with its trailers and the last axle's path
    (:mod:`car_tools.trailer_figures`)."""
    fig, (ax,) = _figure(1, (6.5, 6.0))
    fig.subplots_adjust(left=0.12, right=0.97, top=0.92, bottom=0.1)
    x, y = arrays["x"], arrays["y"]
    n = x.size
    idx = decimate(n, x, y)
    if reference_xy is not None:
        rx, ry = reference_xy
        ridx = decimate(rx.size, rx, ry)
        ax.plot(rx[ridx], ry[ridx], "--", color="0.35", lw=1.0, label="reference", zorder=3)
    ax.plot(x[idx], y[idx], color="C0", lw=1.4, label="rear axle midpoint")
    if goal is not None:
        ax.plot([goal[0]], [goal[1]], marker="*", color="C3", ms=12, ls="none", label="goal")
    from matplotlib.collections import LineCollection

    picks = snapshot_indices(x, y, snapshots)
    bodies, body_colors, wheels, fronts = [], [], [], []
    for j, i in enumerate(picks):
        shade = 0.25 + 0.6 * (1 - j / max(1, len(picks) - 1))
        parts = car_outline(float(x[i]), float(y[i]), float(arrays["theta"][i]), float(arrays["phi"][i]), wheelbase)
        for name in ("body", "axle"):
            bodies.append(parts[name].T)
            body_colors.append((shade, shade, shade))
        wheels.extend((parts["rear_left"].T, parts["rear_right"].T))
        fronts.append(parts["front"].T)
    ax.add_collection(LineCollection(bodies, colors=body_colors, linewidths=0.9))
    ax.add_collection(LineCollection(wheels, colors="k", linewidths=2.2, capstyle="butt"))
    ax.add_collection(LineCollection(fronts, colors="C3", linewidths=2.2, capstyle="butt", label="steered wheel"))
    if trailers:
        from car_tools.trailer_figures import draw_trailers
        draw_trailers(ax, arrays, trailers, picks, wheelbase,
                      [1 - j / max(1, len(picks) - 1) for j in range(len(picks))])
    ax.plot([x[0]], [y[0]], "o", color="C2", ms=5, label="start")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, lw=0.4, alpha=0.6)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(title or "cartesian motion", fontsize=10)
    fig.savefig(path)
    return path


def _two_panel(path: Path, t: np.ndarray, top: Mapping[str, np.ndarray], bottom: Mapping[str, np.ndarray],
               top_label: str, bottom_label: str, title: str,
               dashed: Mapping[str, np.ndarray] | None = None) -> Path:
    fig, (a0, a1) = _figure(2)
    series = list(top.values()) + list(bottom.values()) + list((dashed or {}).values())
    idx = decimate(t.size, *series)
    td = t[idx]
    for ax, group, label in ((a0, top, top_label), (a1, bottom, bottom_label)):
        for j, (name, values) in enumerate(group.items()):
            ax.plot(td, values[idx], color=f"C{j}", lw=1.2, label=name)
            if dashed and name in dashed:
                ax.plot(td, dashed[name][idx], "--", color=f"C{j}", lw=1.0, alpha=0.7, label=f"{name} feedforward")
        ax.set_ylabel(label)
        ax.grid(True, lw=0.4, alpha=0.6)
        ax.axhline(0.0, color="0.3", lw=0.5)
        ax.legend(loc="upper right", fontsize=8)
    a1.set_xlabel("t [s]")
    a0.set_title(title, fontsize=10)
    fig.savefig(path)
    return path


def plot_errors(path: Path, t: np.ndarray, err: Mapping[str, np.ndarray], title: str = "") -> Path:
    """Errors x, y (m) and theta, phi (rad) against time."""
    return _two_panel(path, t, {"x error": err["x"], "y error": err["y"]},
                      {"theta error": err["theta"], "phi error": err["phi"]}, "[m]", "[rad]",
                      title or "tracking errors (reference - actual)")


def plot_states(path: Path, arrays: Mapping[str, np.ndarray], title: str = "",
                err: Mapping[str, np.ndarray] | None = None) -> Path:
    """x, y (m) and theta, phi (rad) against time (in the goal frame when ``err`` is given)."""
    src = err if err is not None else arrays
    return _two_panel(path, arrays["t"], {"x": src["x"], "y": src["y"]},
                      {"theta": src["theta"], "phi": src["phi"]}, "[m]", "[rad]", title or "state")


def plot_path_errors(path: Path, arrays: Mapping[str, np.ndarray], err: Mapping[str, np.ndarray],
                     title: str = "") -> Path:
    """Distance d to the path (m), and theta_p (heading relative to the tangent), phi (rad) against time."""
    return _two_panel(path, arrays["t"], {"distance d": err["d"]},
                      {"theta_p": err["theta_p"], "phi": arrays["phi"]}, "[m]", "[rad]", title or "path following")


def plot_inputs(path: Path, arrays: Mapping[str, np.ndarray], feedforward: Mapping[str, np.ndarray] | None = None,
                title: str = "") -> Path:
    """Inputs v1 (m/s) and v2 (rad/s) against time, with the feedforward dashed if given."""
    dashed = None
    if feedforward is not None:
        dashed = {"v1": feedforward["v1"], "v2": feedforward["v2"]}
    return _two_panel(path, arrays["t"], {"v1": arrays["v1"]}, {"v2": arrays["v2"]}, "v1 [m/s]", "v2 [rad/s]",
                      title or "inputs", dashed)


def _trajectory_panel(out_dir: Path, arrays: Mapping[str, np.ndarray], title: str,
                      err: Mapping[str, np.ndarray] | None) -> Path | None:
    if err is None:
        return None
    return plot_errors(out_dir / "errors.png", arrays["t"], err, f"{title}: errors (reference - actual)")


def _goal_panel(out_dir: Path, arrays: Mapping[str, np.ndarray], title: str,
                err: Mapping[str, np.ndarray] | None) -> Path | None:
    return plot_states(out_dir / "states.png", arrays, f"{title}: state (goal frame)", err)


def _path_panel(out_dir: Path, arrays: Mapping[str, np.ndarray], title: str,
                err: Mapping[str, np.ndarray] | None) -> Path | None:
    if err is None:
        return None
    return plot_path_errors(out_dir / "errors.png", arrays, err, f"{title}: path following (d, theta_p: Sect. 2.3)")


#: The figures' part of the table of reference kinds: the kind's own panel
#: ``(out_dir, arrays, title, err) -> file or None``.
KIND_FIGURES: Mapping[ReferenceKind, Callable[[Path, Mapping[str, np.ndarray], str,
                                               Mapping[str, np.ndarray] | None], Path | None]] = MappingProxyType({
    ReferenceKind.TRAJECTORY: _trajectory_panel,
    ReferenceKind.PATH: _path_panel,
    ReferenceKind.GOAL: _goal_panel,
})


def write_figures(out_dir: Path, arrays: Mapping[str, np.ndarray], kind: ReferenceKind | str, wheelbase: float,
                  title: str, ref_states: Mapping[str, np.ndarray] | None = None,
                  err: Mapping[str, np.ndarray] | None = None, goal: Sequence[float] | None = None,
                  path_xy: tuple[np.ndarray, np.ndarray] | None = None, trailers: Sequence[float] = ()) -> list[Path]:
    """All figures of a run into ``out_dir``: motion, the kind's panel (:data:`KIND_FIGURES`) and
    inputs (with the feedforward of ``ref_states`` when given); returns their paths."""
    out_dir = Path(out_dir)
    files = []
    ref_xy = (ref_states["x"], ref_states["y"]) if ref_states is not None else path_xy
    files.append(plot_motion(out_dir / "motion.png", arrays, wheelbase, f"{title}: cartesian motion", ref_xy, goal,
                             trailers=trailers))
    panel = KIND_FIGURES[reference_kind(kind)](out_dir, arrays, title, err)
    if panel is not None:
        files.append(panel)
    files.append(plot_inputs(out_dir / "inputs.png", arrays, ref_states, f"{title}: inputs"))
    return files
