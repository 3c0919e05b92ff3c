"""The simulator's realtime mode (design.md, "Time and stepping"): its deadlines, overruns and
tick statistics (:class:`RealtimeTicks`), and the loop that steps once per tick period of wall
time (:func:`run_realtime`, on :func:`car_common.ros.loops.spin_ticks`)."""
from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING

from car_common.ros.loops import SubscriptionPoller, spin_ticks
from car_sim.stepper import TickClock, TickStats, WakeMargin

if TYPE_CHECKING:
    from car_sim.nodes.simulator_node import SimulatorNode

#: Timers and services (the executor) are served this often, in the slack between ticks (wall s)...
SERVICE_PERIOD = 0.02
#: ...and at the latest this long after they were due, even when no tick leaves them room (wall s).
SERVICE_MAX_DELAY = 0.5
#: At most one overrun warning per this many wall seconds (all are counted).
OVERRUN_LOG_PERIOD = 1.0


class RealtimeTicks:
    """Deadlines and overruns (:class:`car_sim.stepper.TickClock`), tick statistics in bounded
    memory (:class:`car_sim.stepper.TickStats`) and CPU use of the realtime loop; wall s."""

    def __init__(self, period_s: float, logger):
        self.period_s = period_s
        self.clock = TickClock(period_s, 0.0)
        self.stats = TickStats(period_s)
        self._logger = logger
        self._loop_start: tuple[float, float] | None = None   # (wall s, process CPU s) at t=0
        self._last_overrun_log = -math.inf

    def start(self, now_s: float) -> None:
        """The first tick one period after ``now_s`` (the state at t=0 is published now)."""
        self.clock = TickClock(self.period_s, now_s + self.period_s)
        self._loop_start = (now_s, time.process_time())

    def tick(self, now_s: float, sim_time_s: float) -> None:
        """The due tick came at ``now_s``: count it, and warn (rate-limited) when it was late."""
        late = self.clock.ticked(now_s)
        self.stats.add(now_s)
        if late > self.period_s and now_s - self._last_overrun_log >= OVERRUN_LOG_PERIOD:
            self._last_overrun_log = now_s
            self._logger.warning(
                f"realtime overrun: a tick came {late * 1e3:.1f} ms late at t={sim_time_s:.3f} s; "
                f"missed ticks are skipped, not caught up ({self.clock.overruns} overruns, "
                f"{self.clock.skipped_ticks} ticks skipped so far)")

    def values(self, command_time_ns: int | None) -> dict[str, str]:
        """The realtime entries of the simulator's ``/diagnostics``."""
        last = "" if command_time_ns is None else f"{command_time_ns * 1e-9:.9f}"
        return {"realtime_skipped_ticks": str(self.clock.skipped_ticks),
                "realtime_max_late_ms": f"{self.clock.max_late_s * 1e3:.3f}",
                "last_command_sim_time": last}

    def summary(self) -> str:
        """Rate, period jitter, overruns and CPU of the realtime loop so far (one line)."""
        st, clock = self.stats, self.clock
        cpu = ""
        if self._loop_start is not None:
            wall = time.monotonic() - self._loop_start[0]
            used = time.process_time() - self._loop_start[1]
            cpu = f", CPU {100 * used / wall:.1f} % of one core ({used:.2f} s in {wall:.2f} s)" if wall > 0 else ""
        return (f"realtime: {st.count} ticks, rate {st.rate_hz():.3f} Hz, period jitter p99 "
                f"{st.quantile_s(0.99) * 1e3:.3f} ms, max {st.max_error_s * 1e3:.3f} ms, overruns {clock.overruns} "
                f"({clock.skipped_ticks} ticks skipped){cpu} (statistics after the first second)")


def run_realtime(node: SimulatorNode, executor, inputs: SubscriptionPoller) -> None:
    """The realtime loop: one step per tick period of wall time, at every period and rate.

    Before each step every command already queued (drive_cmd, cmd_vel, initialpose) is taken, so
    a tick uses all that arrived before it. Between ticks the loop blocks on those inputs (a
    wait set, handling each as it comes) until a margin before the deadline and spins on the
    clock only for that margin: the measured 90th percentile of how late a wait wakes
    (:class:`car_sim.stepper.WakeMargin`; ~0.1-0.3 ms here with Fast DDS). Timers and services (the executor) run every
    ``SERVICE_PERIOD`` where the slack before the next tick holds their measured cost, and at
    the latest ``SERVICE_MAX_DELAY`` after they were due. A tick period shorter than a step
    takes is an overrun every tick: the loop then steps as fast as it can, still taking inputs
    before each step.
    """
    while not node.started:  # wait_for_subscribers, as in lockstep (0: start at once)
        if node.subscribers_ready():
            node.start_realtime(time.monotonic())
            break
        executor.spin_once(timeout_sec=0.05)
    if node.p["wait_for_subscribers"] > 0:
        _wait_for_first_command(node, inputs)
    spin_ticks(executor, inputs, node.ticks.clock, WakeMargin(), node.on_realtime_tick,
               lambda: node.context.ok() and not node.finished, SERVICE_PERIOD, SERVICE_MAX_DELAY)


def _wait_for_first_command(node: SimulatorNode, inputs: SubscriptionPoller, timeout_s: float = 10.0) -> None:
    """Realtime with ``wait_for_subscribers``: the clock starts once a command has answered the
    state at t=0 (re-published every ``republish_period``), so the first step uses it: the first
    deliveries between new DDS endpoints can take tens of ms, which would otherwise start the
    car late. After ``timeout_s`` of wall time the clock starts anyway (the watchdog holds the car)."""
    start = last_publish = time.monotonic()
    while node.context.ok() and node.core.accepted == 0:
        inputs.poll(0.01)
        now = time.monotonic()
        if now - start >= timeout_s:
            node.get_logger().warning(f"realtime: no command within {timeout_s:.0f} s; starting the clock anyway")
            break
        if now - last_publish >= node.p["republish_period"]:
            node.publish_state()
            last_publish = now
    node.ticks.clock.next_s = time.monotonic()  # the first step now, with the command for t=0
