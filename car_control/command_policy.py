"""The controller's answering rules (pure): which command answers which state, and why.

One :class:`CommandPolicy` is used by the controller node (:mod:`car_control.nodes.controller_node`)
and by the headless runner (:mod:`car_tools.headless`), so the two agree by construction. The law
is :meth:`car_control.strategies.base.Strategy.safe_command`, evaluated at ``t = stamp_ns * 1e-9`` s
(absolute sim time). Counter names are the keys of the controller's ``/diagnostics``.

Stepping:

- ``lockstep``: one strategy call per new state stamp. A state whose stamp equals the last answered
  one (the simulator re-publishes while it waits) gets the cached command again without calling the
  strategy (strategies have internal state; ``resent``). A stamp lower than the last one means a
  new run: the strategy is reset (counted as ``stamp_regressions``).
- ``realtime``: states are kept, not answered, by :meth:`CommandPolicy.on_state`;
  :meth:`CommandPolicy.answer_latest` answers the newest paired state (one strategy call per new
  state; after a backlog the older states are skipped). A state more than :data:`STAMP_RESTART_NS`
  older than the newest is a new run and replaces it. A state older than ``state_timeout_s`` (node
  clock, i.e. sim time; :meth:`CommandPolicy.on_tick`): a zero command stamped with the node's
  time (``stale_state``); no state yet: nothing.

References: a missing reference gives a zero command (v1 = 0, v2 = 0; ``no_reference``). In
lockstep the first state without a reference is held (not answered) for up to
``reference_timeout_s`` WALL seconds (the injected ``clock``), so a latched reference arriving a
moment after the simulator's first state does not change the run (deterministic start); after that,
zero commands. Our planner publishes a trajectory as its ``reference_spec`` (the whole reference,
rebuilt exactly as headless builds it) plus a bounded head on ``reference_trajectory``; while only
the head has arrived and a ``reference_spec`` publisher is on the graph (``spec_expected``), a
state is held the same way, so no state is answered from the head (whose end may lie before the
state's time); after ``reference_timeout_s`` the head is used (``answered_from_head``). A
trajectory is stale once ``t > end + reference_timeout_s``: zero command (``reference_stale``).

Guards (the input guard, design.md "Time and stepping", bounds of :mod:`car_common.bounds`):

- a malformed or non-finite state (``dropped_state``, ``zero_bad_state``) and a state beyond the
  bounds (outside the workspace, |phi| > max_steering_angle: ``dropped_state_<reason>``,
  ``zero_refused_state``) is dropped, counted, named in ``last_drop_reason``, answered with a zero
  command (lockstep never deadlocks) and the strategy is reset, so the next sane state is answered
  exactly as a fresh strategy answers it: a refused state can never poison a law's internal state;
- a command beyond max_speed / max_steering_rate is saturated (clipped to the bound) in
  :meth:`Strategy.safe_command`, the same function for ROS and headless, counted as
  ``saturated_commands`` / ``saturated_<bound>`` with ``last_saturation`` (a warning in the log
  at the first one);
- a strategy that raises (``strategy_error``, warned once) or returns a non-finite value
  (``non_finite_command``) gives a zero command. Nothing returned is non-finite or beyond the bounds.

``initialpose`` (:meth:`CommandPolicy.on_initial_pose`, the simulator's teleport): the strategy is
reset (``initialpose_resets``) and the next state is answered anew, not with the command cached for
the old pose; a pose the simulator refuses (non-finite, outside the workspace) is refused here too
(``dropped_initialpose_<reason>``).

Late join and restart (defined behaviour): a fresh policy (a controller that starts while a run is
under way, or restarts after a crash) answers the first state it receives (in lockstep the
simulator re-publishes the state it waits on every ``republish_period``) as soon as it holds the
latched reference, tracking the reference AT THE CURRENT SIM TIME ``t = stamp_ns * 1e-9``
(``first_state_ns``, noted in the log): the reference is indexed by absolute sim time, so the car
is asked to be where the reference is now, not where it was when the run began. A law started far
from its reference (or with a compensator that must catch up) may ask for more than the car can
do: those first commands are saturated at the bounds and reported; the law's own convergence then
takes over. Nothing is replayed from sim time 0.
"""
from __future__ import annotations

import math
import time
from collections import Counter
from typing import TYPE_CHECKING, Any, Callable, NamedTuple

from car_common.bounds import Bounds, pose_problem, state_problem
from car_common.frames import quaternion_to_yaw
from car_common.types import State
from car_control.reference.kinds import ReferenceKind

if TYPE_CHECKING:
    from car_control.strategies.base import Strategy, StrategyOutput

#: Realtime: a state this much older than the newest one is a new run, ns.
STAMP_RESTART_NS = 1_000_000_000

#: ``decode(payload) -> (state or None, reason)``: a state from what the transport carries.
Decode = Callable[[Any], tuple[State | None, str]]
#: ``log(level, text)``, level one of ``info``, ``warning``.
Log = Callable[[str, str], None]


class Command(NamedTuple):
    """A drive command answering the state at ``stamp_ns``."""

    stamp_ns: int            # stamp of the state it answers (``stale_state``: the node clock), ns
    drive_velocity: float    # v1, m/s
    steering_rate: float     # v2, rad/s
    reason: str = ""         # why it is a zero command; "" when the law gave it
    output: StrategyOutput | None = None   # the law's output (None for a zero command)


def _no_log(level: str, text: str) -> None:
    """The default ``log``: say nothing."""


class CommandPolicy:
    """The answering rules around one strategy (module docstring); counters for diagnostics.

    ``decode`` turns the payload handed to :meth:`on_state` into a state (None: the payload is the
    state ``(x, y, theta, phi)``); ``clock`` is the wall clock of the hold (s); ``log`` receives
    the notes (first state, first saturation, first strategy error).
    """

    def __init__(self, strategy: Strategy, bounds: Bounds, reference_timeout_s: float,
                 state_timeout_s: float = math.inf, lockstep: bool = True, decode: Decode | None = None,
                 clock: Callable[[], float] = time.monotonic, log: Log = _no_log) -> None:
        self.strategy = strategy
        self.kind = ReferenceKind(strategy.reference_kind)
        self.bounds = bounds
        self.reference_timeout_s = reference_timeout_s   # wall s (hold) and sim s (stale trajectory)
        self.state_timeout_s = state_timeout_s           # node-clock s (realtime stale state)
        self.lockstep = lockstep
        self._decode = decode
        self._clock = clock
        self._log = log
        self.references: dict[ReferenceKind, Any] = {k: None for k in ReferenceKind}
        self.trajectory_end_s = math.inf
        self.spec_expected = False     # a planner's head is in use and its reference_spec is coming
        self.last_stamp: int | None = None       # stamp of the cached answer, ns
        self.last_command: Command | None = None  # the cached answer
        self.latest: tuple[int, Any] | None = None   # realtime: the newest state (stamp, payload)
        self.held: tuple[int, Any] | None = None     # lockstep: a state waiting for its reference
        self.missing_since: float | None = None      # wall s, since the reference is missing
        self.first_state_ns: int | None = None
        self.last_output: StrategyOutput | None = None   # the law's latest output
        self.counts: Counter[str] = Counter()        # states, commands, resent, strategy_calls, ...
        self.zero_reasons: Counter[str] = Counter()
        self.dropped: Counter[str] = Counter()
        self.guard_counts: Counter[str] = Counter()
        self.guard_first_ns: dict[str, int] = {}     # stamp of each guard's first report
        self.saturations: Counter[str] = Counter()   # commands clipped to a bound, by bound
        self.last_saturation = ""
        self.last_drop_reason = ""
        self.last_guard = ""
        self.last_zero_reason = ""
        self.zero_now = ""    # why the latest answer was a zero command; "" when it came from the law
        self.last_error = ""

    # -- inputs -----------------------------------------------------------------------------------
    def on_state(self, stamp_ns: int, payload: Any) -> Command | None:
        """A paired state: the command to publish now (lockstep), or None (held; realtime: kept
        for :meth:`answer_latest`)."""
        self.counts["states"] += 1
        if not self.lockstep:
            latest = self.latest
            if latest is None or stamp_ns >= latest[0] or stamp_ns < latest[0] - STAMP_RESTART_NS:
                self.latest = (stamp_ns, payload)
            return None
        if stamp_ns == self.last_stamp:
            self.counts["resent"] += 1
            return self.last_command
        return self.answer(stamp_ns, payload, allow_hold=True)

    def on_reference(self, kind: ReferenceKind, reference: Any, spec_expected: bool = False) -> Command | None:
        """A new reference of ``kind`` (already checked); the answer to a held state, if any.
        ``spec_expected`` (trajectories): it is a planner's head and its spec is coming."""
        if kind is ReferenceKind.TRAJECTORY:
            self.spec_expected = spec_expected
            self.trajectory_end_s = reference.end_time_ns * 1e-9
        self.references[kind] = reference
        self.counts[f"received_{kind.value}"] += 1
        if kind != self.kind:
            return None
        self.missing_since = None
        return self._release(allow_hold=self._head_only(reference))

    def on_tick(self, now_ns: int | None = None) -> Command | None:
        """Housekeeping. Lockstep: a held state is answered (zero command) once the wall-clock
        wait is over. Realtime (``now_ns``: the node clock, sim time): a zero ``stale_state``
        command stamped ``now_ns`` when the newest state is older than ``state_timeout_s``; else
        the newest state if not answered yet. Before the first state: nothing."""
        if self.lockstep:
            if self.held is None or self.missing_since is None:
                return None
            if self._clock() - self.missing_since < self.reference_timeout_s:
                return None
            return self._release(allow_hold=False)
        latest = self.latest
        if latest is None or now_ns is None:
            return None
        if now_ns - latest[0] > self.state_timeout_s * 1e9:
            self.zero_reasons["stale_state"] += 1
            self.last_zero_reason = self.zero_now = "stale_state"
            self.counts["commands"] += 1
            return Command(now_ns, 0.0, 0.0, "stale_state")
        return self.answer_latest()

    def answer_latest(self) -> Command | None:
        """Realtime: the answer to the newest state, once (None if answered already)."""
        latest = self.latest
        if latest is not None and latest[0] != self.last_stamp:
            return self.answer(latest[0], latest[1], allow_hold=False)
        return None

    def switch(self, strategy: Strategy) -> Command | None:
        """Use ``strategy`` from now on (a fresh one); the answer to a held state, if any. A
        re-published state already answered keeps its cached command."""
        self.strategy, self.kind = strategy, ReferenceKind(strategy.reference_kind)
        self.missing_since = None
        return self._release(allow_hold=True)

    def reset(self) -> None:
        """A new start (the car was teleported): the strategy afresh, the next state answered anew."""
        self.strategy.reset()
        self.last_stamp = None
        self.counts["initialpose_resets"] += 1

    def on_initial_pose(self, x: float, y: float, qx: float, qy: float, qz: float, qw: float) -> str:
        """An ``initialpose`` (m, quaternion): :meth:`reset` unless the simulator refuses the pose
        too (non-finite, zero quaternion, outside the workspace); returns that refusal, or ""."""
        if not all(math.isfinite(v) for v in (x, y, qx, qy, qz, qw)) or qx == qy == qz == qw == 0.0:
            problem = "malformed"
        else:
            problem = pose_problem(self.bounds, x, y, quaternion_to_yaw(qx, qy, qz, qw))
        if problem:
            self.drop(f"initialpose_{problem}", f"initialpose: {problem} (x={x:g}, y={y:g})")
            return problem
        self.reset()
        return ""

    def drop(self, key: str, reason: str) -> None:
        """Count an input dropped before it reached the rules (``dropped_<key>``)."""
        self.dropped[key] += 1
        self.last_drop_reason = reason

    # -- queries ----------------------------------------------------------------------------------
    def latest_stamp(self) -> int | None:
        """The newest state's stamp (realtime) or the last answered one, ns."""
        return self.latest[0] if self.latest is not None else self.last_stamp

    def missing_for_s(self) -> float:
        """How long the active reference has been missing, wall s (0 if it is not)."""
        return 0.0 if self.missing_since is None else self._clock() - self.missing_since

    # -- the rules --------------------------------------------------------------------------------
    def _note(self, level: str, text: str) -> None:
        try:
            self._log(level, text)
        except Exception:  # noqa: BLE001 - a note must never stop the answering
            pass

    def _head_only(self, reference: Any) -> bool:
        return self.spec_expected and reference is not None and getattr(reference, "spec", None) is None

    def _release(self, allow_hold: bool) -> Command | None:
        held, self.held = self.held, None
        if held is not None and held[0] != self.last_stamp:
            return self.answer(held[0], held[1], allow_hold)
        return None

    def _zero(self, stamp_ns: int, reason: str) -> Command:
        self.zero_reasons[reason] += 1
        self.last_zero_reason = self.zero_now = reason
        return self._cache(Command(stamp_ns, 0.0, 0.0, reason))

    def _cache(self, command: Command) -> Command:
        self.last_stamp, self.last_command = command.stamp_ns, command
        self.counts["commands"] += 1
        return command

    def answer(self, stamp_ns: int, payload: Any, allow_hold: bool) -> Command | None:
        """The command answering the state at ``stamp_ns`` (cached), or None while it is held."""
        if self.first_state_ns is None:
            self.first_state_ns = stamp_ns
            self._note("info", f"first state at sim t={stamp_ns * 1e-9:.6f} s: tracking the reference at the "
                              f"current sim time (see 'Late join and restart')")
        try:
            state, reason = (payload, "") if self._decode is None else self._decode(payload)
            if state is None:
                self.drop("state", f"state at {stamp_ns} ns: {reason}")
                self.strategy.reset()
                return self._zero(stamp_ns, "bad_state")
            problem = state_problem(self.bounds, *state[:4])   # the car's four values
            if not problem and not all(math.isfinite(v) for v in state[4:]):
                problem = "non_finite"                          # a trailer heading
            if problem:   # beyond the physical bounds: never handed to the law, which starts afresh
                self.drop(f"state_{problem}", f"state at {stamp_ns} ns: {problem} (x={state[0]:g}, y={state[1]:g}, "
                                              f"phi={state[3]:g})")
                self.strategy.reset()
                return self._zero(stamp_ns, "refused_state")
            if self.last_stamp is not None and stamp_ns < self.last_stamp:
                self.counts["stamp_regressions"] += 1
                self.strategy.reset()
            strategy = self.strategy
            kind = self.kind
            reference = self.references[kind]
            t = stamp_ns * 1e-9
            # A planner's bounded head without its spec yet: wait for the spec as for a missing
            # reference, so no state is answered from the head's end.
            head_only = self.spec_expected and reference is not None and getattr(reference, "spec", None) is None
            if reference is None or head_only:
                now = self._clock()
                if self.missing_since is None:
                    self.missing_since = now
                if allow_hold and now - self.missing_since < self.reference_timeout_s:
                    self.held = (stamp_ns, payload)
                    return None
                if reference is None:
                    return self._zero(stamp_ns, "no_reference")
                self.counts["answered_from_head"] += 1   # the wait is over: the table it has
            if kind is ReferenceKind.TRAJECTORY and t > self.trajectory_end_s + self.reference_timeout_s:
                return self._zero(stamp_ns, "reference_stale")
            self.counts["strategy_calls"] += 1
            out = strategy.safe_command(t, state, reference, self.bounds)
            v1, v2 = out.drive_velocity, out.steering_rate
            if not (math.isfinite(v1) and math.isfinite(v2)):   # safe_command guarantees it; belt and braces
                return self._zero(stamp_ns, "non_finite_command")
            self.last_output = out
            self.zero_now = ""
            if out.guard:
                self._count_guards(stamp_ns, out.guard)
            if out.saturated:
                self._count_saturation(stamp_ns, out)
            command = self.last_command = Command(stamp_ns, v1, v2, "", out)
            self.last_stamp = stamp_ns
            self.counts["commands"] += 1
            return command
        except Exception as exc:  # noqa: BLE001 - a strategy error must not stop the loop
            self.counts["strategy_errors"] += 1
            if not self.last_error:
                self._note("warning", f"strategy error at t={stamp_ns * 1e-9:.6f} s: {type(exc).__name__}: {exc}; "
                                     f"zero commands while it lasts (strategy_errors on /diagnostics)")
            self.last_error = f"{type(exc).__name__}: {exc}"
            return self._zero(stamp_ns, "strategy_error")

    def _count_guards(self, stamp_ns: int, guard: str) -> None:
        first = self.guard_first_ns
        for g in guard.split():
            self.guard_counts[g] += 1
            if g not in first:
                first[g] = stamp_ns
        self.last_guard = guard

    def _count_saturation(self, stamp_ns: int, out: StrategyOutput) -> None:
        first = not self.saturations
        self.counts["saturated_commands"] += 1
        for what in out.saturated.split():
            self.saturations[what] += 1
        self.last_saturation = (f"t={stamp_ns * 1e-9:.6f} s: {out.saturated} -> v1={out.drive_velocity:g} m/s, "
                                f"v2={out.steering_rate:g} rad/s")
        if first:
            self._note("warning", f"command saturated at the bounds ({self.last_saturation}); counted on "
                                 f"/diagnostics as saturated_<bound>")
