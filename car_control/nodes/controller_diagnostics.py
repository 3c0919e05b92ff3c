"""The controller's ``/diagnostics`` status (name ``controller``), assembled from its
:class:`car_control.command_policy.CommandPolicy`: the reference state, the counters of every
answering rule and guard, and the law's latest output and diagnostics."""
from __future__ import annotations

from typing import Iterable

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from car_control.command_policy import CommandPolicy


def reference_status(policy: CommandPolicy, topic: str) -> tuple[str, int]:
    """The active reference in words (``topic``: where it comes from) and its diagnostic level."""
    if policy.references[policy.kind] is None:
        waited = policy.missing_for_s()
        late = waited >= policy.reference_timeout_s
        return (f"missing {topic}" + (f" for {waited:.1f} s" if late else ""),
                DiagnosticStatus.ERROR if late else DiagnosticStatus.WARN)
    if policy.zero_now == "reference_stale":
        return f"stale (trajectory ended at {policy.trajectory_end_s:.3f} s)", DiagnosticStatus.WARN
    return "ok", DiagnosticStatus.OK


def controller_diagnostics(policy: CommandPolicy, topic: str, mode: str, last_switch: str,
                           unavailable: Iterable[str]) -> DiagnosticArray:
    """The ``/diagnostics`` message of the controller, stamped with the newest state's stamp."""
    p = policy
    ref_text, level = reference_status(p, topic)
    if p.zero_now and level == DiagnosticStatus.OK:
        level = DiagnosticStatus.WARN
    if p.zero_now == "strategy_error":
        level = DiagnosticStatus.ERROR
    name = p.strategy.name
    status = DiagnosticStatus(name="controller", hardware_id="car_like_robot", level=level)
    status.message = f"{name}: reference {ref_text}" + (f"; zero command: {p.zero_now}" if p.zero_now else "")
    counts, b = p.counts, p.bounds
    kv: dict[str, str] = {
        "strategy": name,
        "reference_kind": p.kind.value,
        "reference": ref_text,
        "mode": mode,
        "last_switch": last_switch,
        **{k: str(counts[k]) for k in ("switches", "states", "commands", "resent", "strategy_calls",
                                       "strategy_errors", "stamp_regressions")},
        "zero_commands": str(sum(p.zero_reasons.values())),
        "dropped": str(sum(p.dropped.values())),
        "last_drop_reason": p.last_drop_reason,
        "last_zero_reason": p.last_zero_reason,
        "last_error": p.last_error,
        "guards": str(sum(p.guard_counts.values())),
        "last_guard": p.last_guard,
        "saturated_commands": str(counts["saturated_commands"]),
        "last_saturation": p.last_saturation,
        "initialpose_resets": str(counts["initialpose_resets"]),
        "first_state_time": "" if p.first_state_ns is None else f"{p.first_state_ns * 1e-9:.9f}",
        "bounds": (f"|v1| <= {b.max_speed:g} m/s, |v2| <= {b.max_steering_rate:g} rad/s, "
                   f"|phi| <= {b.max_steering_angle:g} rad, |x|, |y| <= {b.workspace:g} m"),
        "unavailable_strategies": ", ".join(unavailable),
    }
    kv.update({f"zero_{k}": str(v) for k, v in sorted(p.zero_reasons.items())})
    kv.update({f"dropped_{k}": str(v) for k, v in sorted(p.dropped.items())})
    kv.update({f"guard_{k}": str(v) for k, v in sorted(p.guard_counts.items())})
    kv.update({f"saturated_{k}": str(v) for k, v in sorted(p.saturations.items())})
    out = p.last_output
    if out is not None:
        kv["v1"] = f"{out.drive_velocity:.9g}"
        kv["v2"] = f"{out.steering_rate:.9g}"
        for k, v in out.diagnostics.items():
            kv[f"diag.{k}"] = v if isinstance(v, str) else f"{v:.9g}"
    status.values = [KeyValue(key=k, value=v) for k, v in kv.items()]
    msg = DiagnosticArray(status=[status])
    stamp = p.latest_stamp()
    if stamp is not None:
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 1_000_000_000)
    return msg
