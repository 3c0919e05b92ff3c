"""The headless runner: a scenario's closed loop without ROS, as fast as Python allows.

This loop is the contract the ROS run (simulator + controller nodes in lockstep) mirrors exactly:
at step k, sim time ``t_k = k * period_ns * 1e-9`` s, the controller sees the measured state as the
odometry message carries it (heading through a quaternion, :func:`car_common.frames.through_quaternion`),
the controller's own :class:`car_control.command_policy.CommandPolicy` answers it (stamped
``k * period_ns``) with ``(v1, v2)`` from :meth:`Strategy.safe_command`, and the vehicle integrates that command,
held, over the following control period (zero-order hold). Row k of the trajectory is
``(t_k, x, y, theta, phi, v1, v2)``: the measured state and the command it produced.

A car towing N trailers (``vehicle.trailers``): the controller's state is
``(x, y, theta, phi, theta_1..theta_N)`` with ``theta_i`` decoded from the exact hitch angles as
the controller node decodes ``hitch_1..hitch_N`` of ``joint_states``
(:func:`car_common.trailer_geometry.trailer_headings_from_hitches` from the heading through the
quaternion), and the arrays gain ``theta_1..theta_N`` (unwrapped).
"""
from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from car_common.bounds import DEFAULT_BOUNDS
from car_common.frames import through_quaternion
from car_common.trailer_geometry import trailer_headings_from_hitches
from car_common.types import DriveCommand
from car_control.command_policy import CommandPolicy
from car_control.reference.kinds import ReferenceKind, build_reference_from_spec
from car_control.strategies import make_strategy
from car_sim.vehicle import Vehicle
from car_tools.scenario import controller_wheelbase


@dataclass
class RunResult:
    """What a headless run produced."""

    name: str
    out_dir: Path | None
    arrays: dict[str, np.ndarray]
    metrics: dict[str, Any]
    steps: int
    loop_seconds: float       # wall time of the closed loop, s
    total_seconds: float      # wall time including reference, metrics and outputs, s
    guards: dict[str, dict[str, float]] = field(default_factory=dict)
    final_diagnostics: dict[str, Any] = field(default_factory=dict)
    diagnostics: list[tuple[float, dict[str, Any]]] = field(default_factory=list)  # sampled (t, diagnostics)


#: Sim-time spacing of the strategy diagnostics kept in ``diagnostics.csv``, s.
DIAGNOSTICS_PERIOD = 0.01
#: The controller's ``reference_timeout`` of a run, s, here and in a ROS run
#: (``car_tools.ros_run.controller_args`` imports it): how long the first state may wait for the
#: latched reference (wall s; generous, so a loaded machine cannot change the run), and a trajectory
#: is stale (zero commands) once ``t > end + this`` (sim s), in both runners alike.
RUN_REFERENCE_TIMEOUT_S = 20.0


def _log_to_stderr(level: str, text: str) -> None:
    """The policy's notes (first state, first saturation, first strategy error); warnings only."""
    if level != "info":
        print(f"headless: {level}: {text}", file=sys.stderr)


def simulate(scenario: Any, reference: Any = None, progress: bool = False,
             diagnostics: list[tuple[float, dict[str, Any]]] | None = None, truth: bool = False
             ) -> tuple[dict[str, np.ndarray], dict[str, dict[str, float]], dict[str, Any], float]:
    """Run the closed loop of ``scenario``; returns (arrays, guards, last diagnostics, loop seconds).

    ``arrays`` holds the MEASURED state the controller answered (t, x, y, theta unwrapped, phi) and
    its command (v1, v2); with ``truth``, also the true state of the car at the same instants
    (``true_x``, ``true_y``, ``true_theta`` unwrapped, ``true_phi``; equal to the measured one
    without sensing noise, bias or quantisation).

    ``guards`` maps each singularity guard a strategy reported to its count and first time (s).
    If ``diagnostics`` is a list, ``(t, strategy diagnostics)`` is appended to it every
    :data:`DIAGNOSTICS_PERIOD` s of sim time.
    """
    wheelbase = controller_wheelbase(scenario)  # what the controller and planner believe (the car's by default)
    vehicle = Vehicle(scenario.vehicle, scenario.initial_state)
    trailers = tuple(getattr(scenario.vehicle, "trailers", ()))
    strategy = (make_strategy(scenario.strategy.name, wheelbase, scenario.strategy.gains, trailers=trailers)
                if trailers else make_strategy(scenario.strategy.name, wheelbase, scenario.strategy.gains))
    if reference is None:
        reference = build_reference_from_spec(scenario.reference, wheelbase, scenario.control_period,
                                              scenario.duration)
    kind = getattr(strategy.reference_kind, "value", strategy.reference_kind)
    if kind != scenario.reference.kind:
        raise ValueError(f"strategy {scenario.strategy.name} needs a {kind} reference, "
                         f"the scenario gives reference.kind {scenario.reference.kind}")
    steps = scenario.steps
    period = scenario.control_period
    period_ns = scenario.control_period_ns
    n = steps + 1
    ts = [0.0] * n
    xs = [0.0] * n
    ys = [0.0] * n
    ths = [0.0] * n
    phs = [0.0] * n
    v1s = [0.0] * n
    v2s = [0.0] * n
    headings: list[tuple[float, ...]] = [()] * n if trailers else []
    policy = CommandPolicy(strategy, DEFAULT_BOUNDS, RUN_REFERENCE_TIMEOUT_S, log=_log_to_stderr)
    policy.on_reference(ReferenceKind(kind), reference)
    measure = vehicle.measure
    step = vehicle.step
    answer = policy.on_state
    yaw = through_quaternion
    drive = DriveCommand
    report_every = max(1, n // 10)
    keep = diagnostics is not None
    diagnostics_every = max(1, int(round(DIAGNOSTICS_PERIOD / period)))
    last: dict[str, Any] = {}
    true_states: list[Any] = [None] * n if truth else []
    start = time.perf_counter()
    for k in range(n):
        stamp_ns = k * period_ns
        t = stamp_ns * 1e-9
        if truth:
            true_states[k] = vehicle.state
        m = measure()
        theta = yaw(m.theta)
        if trailers:
            # as the controller node decodes joint_states' hitch_1..hitch_N (exact) behind odom's heading
            trailer_headings = trailer_headings_from_hitches(theta, m.hitches)
            headings[k] = trailer_headings
            cmd = answer(stamp_ns, (m.x, m.y, theta, m.phi, *trailer_headings))
        else:
            cmd = answer(stamp_ns, (m.x, m.y, theta, m.phi))
        v1 = cmd.drive_velocity
        v2 = cmd.steering_rate
        ts[k] = t
        xs[k] = m.x
        ys[k] = m.y
        ths[k] = theta
        phs[k] = m.phi
        v1s[k] = v1
        v2s[k] = v2
        last = cmd.output.diagnostics if cmd.output is not None else {}
        if keep and k % diagnostics_every == 0:
            diagnostics.append((t, last))
        if k < steps:
            step(drive(v1, v2), period)
        if progress and k % report_every == 0:
            print(f"  {scenario.name}: t = {t:.1f} / {scenario.duration:g} s", file=sys.stderr, flush=True)
    loop_seconds = time.perf_counter() - start
    arrays = {"t": np.asarray(ts), "x": np.asarray(xs), "y": np.asarray(ys), "theta": np.unwrap(np.asarray(ths)),
              "phi": np.asarray(phs), "v1": np.asarray(v1s), "v2": np.asarray(v2s)}
    if trailers:
        h = np.asarray(headings, dtype=float).reshape(n, len(trailers))
        arrays.update({f"theta_{i + 1}": np.unwrap(h[:, i]) for i in range(len(trailers))})
    if truth:
        q = np.asarray(true_states, dtype=float).reshape(n, 4 + len(trailers))
        arrays.update(true_x=q[:, 0], true_y=q[:, 1], true_theta=np.unwrap(q[:, 2]), true_phi=q[:, 3])
    guards = {g: {"count": policy.guard_counts[g], "first_time": first * 1e-9}
              for g, first in policy.guard_first_ns.items()}
    if trailers:   # the simulator's own guards (jackknife: some |beta_i| >= pi/2 after a step), counted
        for g, count in sorted(vehicle.guards.items()):
            guards.setdefault(f"vehicle_{g}", {"count": count, "first_time": None})
    return arrays, guards, dict(last), loop_seconds


def run_headless(scenario: Any, out_dir: Path | None, figures: bool = True, progress: bool = False) -> RunResult:
    """Run ``scenario`` headless; write its outputs into ``out_dir`` (if given) and return them.

    Outputs (see :func:`car_tools.report.write_run_outputs`): ``trajectory.csv``, ``metrics.json``,
    ``scenario.yaml`` and, with ``figures``, the PNG figures.
    """
    from car_tools.metrics import json_safe
    from car_tools.report import analyse, write_run_outputs

    t0 = time.perf_counter()
    wheelbase = controller_wheelbase(scenario)  # the planner's l (the car's by default)
    reference = build_reference_from_spec(scenario.reference, wheelbase, scenario.control_period, scenario.duration)
    sampled: list[tuple[float, dict[str, Any]]] = []
    arrays, guards, diagnostics, loop_seconds = simulate(scenario, reference, progress, sampled)
    extra = {"runner": "headless", "scenario": scenario.name, "strategy": scenario.strategy.name,
             "steps": scenario.steps, "control_period": scenario.control_period,
             "loop_seconds": loop_seconds, "guards": guards, "final_diagnostics": json_safe(diagnostics)}
    if out_dir is not None:
        metrics = write_run_outputs(Path(out_dir), arrays, scenario, reference, figures=figures, extra=extra)
        write_diagnostics_csv(Path(out_dir) / "diagnostics.csv", sampled)
    else:
        metrics, _ = analyse(arrays, scenario, reference)
        metrics["run"] = json_safe(extra)
    total = time.perf_counter() - t0
    return RunResult(scenario.name, Path(out_dir) if out_dir is not None else None, arrays, metrics,
                     scenario.steps, loop_seconds, total, guards, diagnostics, sampled)


def write_diagnostics_csv(path: Path, rows: list[tuple[float, dict[str, Any]]]) -> Path:
    """The sampled numeric diagnostics of the strategy: column t, then every numeric key (sorted);
    a key missing from a row is left empty."""
    keys = sorted({k for _, d in rows for k, v in d.items() if isinstance(v, (int, float)) and not isinstance(v, bool)})
    lines = [",".join(["t", *keys])]
    for t, d in rows:
        cells = [repr(float(t))]
        for k in keys:
            v = d.get(k)
            cells.append(repr(float(v)) if isinstance(v, (int, float)) and not isinstance(v, bool) else "")
        lines.append(",".join(cells))
    Path(path).write_text("\n".join(lines) + "\n", encoding="utf-8")
    return Path(path)
