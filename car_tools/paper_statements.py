"""What the chapter states about each of its simulations, checked against what ``car paper``'s runs measured.

:func:`check_statements` turns the runs' metrics (``metrics.json`` of each scenario of
:data:`car_tools.paper.PAPER_SCENARIOS`) into :class:`Statement` rows with PASS/FAIL for every checkable
statement (thresholds below, each quoting the chapter), INFO for the descriptive ones and SKIP when a
run is missing.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

# Thresholds of the checkable statements.
FIG05_CONVERGE_S = 3.0          # "converges in about 2.5 s": cartesian error < 1 cm within 3 s
FEEDFORWARD_RELATIVE = 0.02     # "then the inputs equal the feedforward": |v - v_d| <= 2 % of max |v_d|
#   (not 0: the 1 ms zero-order hold leaves a residual lag of ~v h/2, i.e. ~1 mm, hence |v2 - v_d2| ~ 1 %)
FIG09_PEAK_RATIO = 0.75         # "roughly halves the transient error peaks"
FIG09_V1_RATIO = 0.3            # "avoids the large initial v1"
FIG27_END_S = 20.0              # "ends about 17 s in"
FIG27_POSITION_M = 0.05         # "cartesian error of 3.35e-2 m (y only)"
FIG27_ANGLE_RAD = 0.02          # "theta = 2.5e-3 rad, phi = 5.5e-3 rad"
DECAY_BAND = 1e-2               # settle band for "x converges much more slowly than y, theta, phi"


@dataclass
class Statement:
    """One row of the report: what the chapter states about a figure, what the run measured, the verdict."""

    figure: str
    chapter: str
    measured: str
    result: str  # PASS | FAIL | SKIP | INFO


def lookup(d: Any, *keys: Any) -> Any:
    """``d[k1][k2]...`` through mappings and lists, or None where a key is missing."""
    for k in keys:
        if d is None:
            return None
        if isinstance(d, Mapping):
            d = d.get(k)
        else:
            d = d[k] if isinstance(d, list) and isinstance(k, int) and k < len(d) else None
    return d


def _fmt(v: Any, unit: str = "", digits: int = 3) -> str:
    if v is None:
        return "n/a"
    if isinstance(v, float):
        return f"{v:.{digits}g}{unit}"
    return f"{v}{unit}"


def _verdict(ok: bool | None) -> str:
    return "SKIP" if ok is None else ("PASS" if ok else "FAIL")


def _metrics(results: Mapping[str, Any], name: str) -> Mapping[str, Any] | None:
    r = results.get(name)
    return r["metrics"] if r and r.get("ok") else None


def _feedforward_statement(fig: str, m: Mapping[str, Any] | None) -> Statement:
    dev = lookup(m, "inputs_minus_feedforward_1s_after_convergence")
    if dev is None:
        if m is None:
            measured, ok = "not run", None
        elif m["time_to_converge"] is None:
            measured, ok = "never converged", False
        else:
            measured, ok = "the run ends less than 1 s after convergence", None
        return Statement(fig, "after convergence the inputs equal the feedforward (v_d1, v_d2) of (21), (24)",
                         measured, _verdict(ok))
    r1, r2 = dev.get("relative_v1"), dev.get("relative_v2")
    ok = r1 is not None and r2 is not None and r1 <= FEEDFORWARD_RELATIVE and r2 <= FEEDFORWARD_RELATIVE
    near = lookup(m, "inputs_minus_feedforward_after_convergence")
    return Statement(
        fig, "after convergence the inputs equal the feedforward (v_d1, v_d2) of (21), (24)",
        f"from {_fmt(dev['since'], ' s')} on: max |v1 - v_d1| = {_fmt(dev['max_abs_v1_minus_feedforward'], ' m/s')} "
        f"({_fmt(100 * r1 if r1 is not None else None, ' %')} of max |v_d1|), max |v2 - v_d2| = "
        f"{_fmt(dev['max_abs_v2_minus_feedforward'], ' rad/s')} ({_fmt(100 * r2 if r2 is not None else None, ' %')} "
        f"of max |v_d2|); from convergence itself: {_fmt(lookup(near, 'relative_v1'))}, "
        f"{_fmt(lookup(near, 'relative_v2'))} "
        f"(required <= {FEEDFORWARD_RELATIVE:g} from 1 s after convergence)", _verdict(ok))


def _tracking_info(fig: str, m: Mapping[str, Any] | None, what: str) -> Statement:
    if m is None:
        return Statement(fig, what, "not run", "SKIP")
    fe = m["final_error"]
    return Statement(fig, what,
                     f"converged below 1 cm at {_fmt(m['time_to_converge'], ' s')}; peak cartesian error "
                     f"{_fmt(m['peak_error']['cartesian']['value'], ' m')}; final errors x {_fmt(fe['x'], ' m')}, "
                     f"y {_fmt(fe['y'], ' m')}, theta {_fmt(fe['theta'], ' rad')}, phi {_fmt(fe['phi'], ' rad')}; "
                     f"max |v1| {_fmt(m['inputs']['max_abs_v1']['value'], ' m/s')}, max |v2| "
                     f"{_fmt(m['inputs']['max_abs_v2']['value'], ' rad/s')}", "INFO")


def _goal_info(fig: str, m: Mapping[str, Any] | None, what: str) -> Statement:
    if m is None:
        return Statement(fig, what, "not run", "SKIP")
    fe = m["final_error"]
    tol = m["tolerances"][0]
    return Statement(fig, what,
                     f"final errors x {_fmt(fe['x'], ' m')}, y {_fmt(fe['y'], ' m')}, "
                     f"theta {_fmt(fe['theta'], ' rad')}, "
                     f"phi {_fmt(fe['phi'], ' rad')}; within {tol['position_m']:g} m / {tol['angle_rad']:g} rad from "
                     f"{_fmt(tol['time_to_enter'], ' s')}; v1 changes sign {m['v1_sign_changes']['count']} times",
                     "INFO")


def _sign_switch_statement(fig: str, m: Mapping[str, Any] | None, gains: Mapping[str, Any], period: float) -> Statement:
    chapter = "u1 = k(X(t_h)) f(t) can change sign only at multiples of 2 pi / omega s (Sect. 4.2)"
    if m is None:
        return Statement(fig, chapter, "not run", "SKIP")
    omega = float(gains.get("omega", gains.get("angular_frequency", 1.0)) or 1.0)
    T = 2.0 * math.pi / omega
    tol = 1.5 * period
    intervals = m["v1_sign_changes"]["intervals"]
    bad = []
    for a, b in intervals:
        h = math.floor((a - tol) / T)
        ok = any(a - tol <= j * T <= b + tol for j in (h, h + 1, h + 2))
        if not ok:
            bad.append((a, b))
    times = ", ".join(f"{0.5 * (a + b):.3f}" for a, b in intervals[:12]) + (" ..." if len(intervals) > 12 else "")
    multiples = ", ".join(f"{0.5 * (a + b) / T:.4f}" for a, b in intervals[:12])
    measured = (f"{len(intervals)} sign change(s) of v1 at t = [{times}] s, i.e. [{multiples}] x {T:.4f} s"
                if intervals else "v1 never changes sign")
    if bad:
        measured += f"; {len(bad)} not at a multiple (first in [{bad[0][0]:.4f}, {bad[0][1]:.4f}] s)"
    return Statement(fig, chapter, measured, _verdict(not bad))


def _decay_statement(fig: str, m: Mapping[str, Any] | None) -> Statement:
    chapter = "x converges much more slowly than y, theta, phi"
    if m is None:
        return Statement(fig, chapter, "not run", "SKIP")
    st = m["settle_times"][f"{DECAY_BAND:g}"]
    fe = m["final_error"]
    others = [st["y"], st["theta"], st["phi"]]
    ok = all(v is not None for v in others) and (st["x"] is None or st["x"] > max(others))
    return Statement(fig, chapter,
                     f"time to stay within {DECAY_BAND:g} (m, rad): x {_fmt(st['x'], ' s')}, y {_fmt(st['y'], ' s')}, "
                     f"theta {_fmt(st['theta'], ' s')}, phi {_fmt(st['phi'], ' s')}; "
                     f"final |x| {_fmt(abs(fe['x']), ' m')}, |y| {_fmt(abs(fe['y']), ' m')}, "
                     f"|theta| {_fmt(abs(fe['theta']), ' rad')}, |phi| {_fmt(abs(fe['phi']), ' rad')}",
                     _verdict(ok))


def check_statements(results: Mapping[str, Mapping[str, Any]]) -> list[Statement]:
    """What the chapter states about each simulation, against what the runs measured."""
    out: list[Statement] = []
    m05 = _metrics(results, "fig05_approxlin_sinusoid")
    if m05 is not None:
        t = m05["time_to_converge"]
        out.append(Statement("Figs. 5-7", f"approximate linearisation (28)-(29) converges in about 2.5 s "
                             f"(cartesian error < 1 cm within {FIG05_CONVERGE_S:g} s)",
                             f"cartesian error stays below 1 cm from {_fmt(t, ' s')}",
                             _verdict(t is not None and t <= FIG05_CONVERGE_S)))
    else:
        out.append(Statement("Figs. 5-7", "approximate linearisation converges in about 2.5 s", "not run", "SKIP"))
    out.append(_feedforward_statement("Figs. 5-7", m05))

    m09 = _metrics(results, "fig09_dynfl_chained_sinusoid")
    if m05 is not None and m09 is not None:
        peaks = {k: (m09["peak_error"][k]["value"], m05["peak_error"][k]["value"]) for k in ("y", "theta", "phi")}
        ratios = {k: (a / b if b else None) for k, (a, b) in peaks.items()}
        out.append(Statement(
            "Figs. 9-11", f"dynamic feedback linearisation (42)-(43) roughly halves the transient error peaks "
            f"(peak |y error| <= {FIG09_PEAK_RATIO:g} x Fig. 6's)",
            f"peak |y error| {_fmt(peaks['y'][0], ' m')} (at {_fmt(m09['peak_error']['y']['time'], ' s')}) vs "
            f"{_fmt(peaks['y'][1], ' m')} (at {_fmt(m05['peak_error']['y']['time'], ' s')}): "
            f"ratio {_fmt(ratios['y'])}; "
            f"also theta {_fmt(peaks['theta'][0], ' rad')} vs {_fmt(peaks['theta'][1], ' rad')} (ratio "
            f"{_fmt(ratios['theta'])}), phi {_fmt(peaks['phi'][0], ' rad')} vs {_fmt(peaks['phi'][1], ' rad')} "
            f"(ratio {_fmt(ratios['phi'])}); both start with a 1 m y error",
            _verdict(ratios["y"] is not None and ratios["y"] <= FIG09_PEAK_RATIO)))
        a05, a09 = m05["inputs"]["max_abs_v1"]["value"], m09["inputs"]["max_abs_v1"]["value"]
        ratio = a09 / a05 if a05 else None
        out.append(Statement(
            "Figs. 9-11", f"dynamic feedback linearisation avoids the large initial v1 of approximate linearisation "
            f"(max |v1| <= {FIG09_V1_RATIO:g} x Fig. 7's)",
            f"max |v1| {_fmt(a09, ' m/s')} (at {_fmt(m09['inputs']['max_abs_v1']['time'], ' s')}) vs "
            f"{_fmt(a05, ' m/s')} (at {_fmt(m05['inputs']['max_abs_v1']['time'], ' s')}): ratio {_fmt(ratio)}",
            _verdict(ratio is not None and ratio <= FIG09_V1_RATIO)))
    else:
        out.append(Statement("Figs. 9-11", "dynamic FL roughly halves the transient error peaks and avoids the "
                             "large initial v1 (needs Figs. 5 and 9)", "not run", "SKIP"))
    if m09 is not None:
        out.append(_tracking_info("Figs. 9-11", m09, "dynamic FL on the chained form tracks the sinusoid"))
    out.append(_tracking_info("Figs. 12-15", _metrics(results, "fig12_dynfl_circle"),
                              "dynamic FL on the car model (51)-(52) tracks the circle (start and gains chosen here)"))
    out.append(_tracking_info("Figs. 16-19", _metrics(results, "fig16_dynfl_eight"),
                              "dynamic FL on the car model tracks the figure eight (start and gains chosen here)"))
    out.append(_goal_info("Figs. 20-26", _metrics(results, "fig20_smooth_tv_eta2"),
                          "smooth time-varying feedback with eta2 (71) stabilises the origin from (0, -5, 0, 0)"))

    m27 = _metrics(results, "fig27_smooth_tv_eta4")
    chapter27 = (f"with eta4 the motion ends about 17 s in, cartesian error 3.35e-2 m (y only), theta 2.5e-3 rad, "
                 f"phi 5.5e-3 rad (checked: within {FIG27_POSITION_M:g} m and {FIG27_ANGLE_RAD:g} rad by "
                 f"{FIG27_END_S:g} s and at the end)")
    if m27 is not None:
        tol = next((x for x in m27["tolerances"] if x["position_m"] == FIG27_POSITION_M
                    and x["angle_rad"] == FIG27_ANGLE_RAD), None)
        fe = m27["final_error"]
        t_in = tol["time_to_enter"] if tol else None
        ok = (t_in is not None and t_in <= FIG27_END_S and fe["cartesian"] <= FIG27_POSITION_M
              and abs(fe["theta"]) <= FIG27_ANGLE_RAD and abs(fe["phi"]) <= FIG27_ANGLE_RAD)
        out.append(Statement("Figs. 27-33", chapter27,
                             f"within tolerance from {_fmt(t_in, ' s')}; last |v1| > 1e-3 m/s at "
                             f"{_fmt(m27['last_time_moving'], ' s')}; final errors x {_fmt(fe['x'], ' m')}, "
                             f"y {_fmt(fe['y'], ' m')}, theta {_fmt(fe['theta'], ' rad')}, "
                             f"phi {_fmt(fe['phi'], ' rad')}",
                             _verdict(ok)))
    else:
        out.append(Statement("Figs. 27-33", chapter27, "not run", "SKIP"))

    for fig, name in (("Figs. 34-40", "fig34_nonsmooth_tv_I"), ("Figs. 41-47", "fig41_nonsmooth_tv_II")):
        r = results.get(name) or {}
        m = _metrics(results, name)
        period = float(lookup(m, "run", "control_period") or 0.001)
        out.append(_sign_switch_statement(fig, m, r.get("gains", {}), period))
        out.append(_decay_statement(fig, m))
    return out
