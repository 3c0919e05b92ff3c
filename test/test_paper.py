"""``car paper``: the statement checks on made-up metrics, a short real run, and (slow) the full one."""
from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from car_tools import cli
from car_tools.paper import PAPER_SCENARIOS
from car_tools.paper_statements import check_statements


def _tracking(t_conv, peak_y, max_v1, rel=(0.001, 0.001)):
    dev = {"since": t_conv + 1.0, "max_abs_v1_minus_feedforward": 0.001, "max_abs_v2_minus_feedforward": 0.01,
           "relative_v1": rel[0], "relative_v2": rel[1]}
    peak = {"value": 1.0, "time": 0.0}
    return {"kind": "trajectory", "time_to_converge": t_conv,
            "peak_error": {"x": peak, "y": {"value": peak_y, "time": 0.1}, "theta": peak, "phi": peak,
                           "cartesian": peak},
            "final_error": {k: 0.0 for k in ("x", "y", "theta", "phi", "cartesian")},
            "inputs": {"max_abs_v1": {"value": max_v1, "time": 0.0}, "max_abs_v2": {"value": 1.0, "time": 0.0}},
            "inputs_minus_feedforward_after_convergence": dev, "inputs_minus_feedforward_1s_after_convergence": dev}


def _goal(changes, settle, final=(0.0, 0.03, 0.001, 0.005), enter=17.0):
    fx, fy, fth, fph = final
    return {"kind": "goal",
            "final_error": {"x": fx, "y": fy, "theta": fth, "phi": fph, "cartesian": math.hypot(fx, fy)},
            "tolerances": [{"position_m": 0.05, "angle_rad": 0.02, "time_to_enter": enter}],
            "settle_times": {"0.01": dict(zip(("x", "y", "theta", "phi"), settle))},
            "v1_sign_changes": {"count": len(changes), "intervals": [[c - 1e-3, c + 1e-3] for c in changes]},
            "last_time_moving": enter, "run": {"control_period": 0.001}}


def _results(**metrics):
    return {name: {"ok": True, "metrics": m, "gains": {"omega": 1.0}} for name, m in metrics.items()}


def _by_figure(statements):
    out = {}
    for s in statements:
        out.setdefault(s.figure, []).append(s.result)
    return out


def test_statements_pass_on_chapter_like_metrics():
    two_pi = 2 * math.pi
    res = _results(fig05_approxlin_sinusoid=_tracking(2.2, 1.5, 36.0),
                   fig09_dynfl_chained_sinusoid=_tracking(1.9, 1.0, 4.7),
                   fig27_smooth_tv_eta4=_goal([], (None, None, None, None)),
                   fig34_nonsmooth_tv_I=_goal([two_pi, 2 * two_pi], (59.0, 22.0, 22.0, 23.0)),
                   fig41_nonsmooth_tv_II=_goal([3 * two_pi], (None, 14.0, 15.0, 15.0)))
    figs = _by_figure(check_statements(res))
    assert figs["Figs. 5-7"] == ["PASS", "PASS"]
    assert figs["Figs. 9-11"] == ["PASS", "PASS", "INFO"]
    assert figs["Figs. 27-33"] == ["PASS"]
    assert figs["Figs. 34-40"] == ["PASS", "PASS"]
    assert figs["Figs. 41-47"] == ["PASS", "PASS"]
    assert figs["Figs. 12-15"] == ["SKIP"]


def test_statements_fail_when_the_runs_disagree():
    res = _results(fig05_approxlin_sinusoid=_tracking(3.5, 1.5, 36.0, rel=(0.001, 0.05)),
                   fig09_dynfl_chained_sinusoid=_tracking(1.9, 1.4, 20.0),
                   fig27_smooth_tv_eta4=_goal([], (None,) * 4, final=(0.0, 0.03, 0.03, 0.0), enter=25.0),
                   fig34_nonsmooth_tv_I=_goal([3.0], (20.0, 22.0, 22.0, 23.0)),
                   fig41_nonsmooth_tv_II=_goal([], (10.0, None, 15.0, 15.0)))
    figs = _by_figure(check_statements(res))
    assert figs["Figs. 5-7"] == ["FAIL", "FAIL"]
    assert figs["Figs. 9-11"][:2] == ["FAIL", "FAIL"]
    assert figs["Figs. 27-33"] == ["FAIL"]
    assert figs["Figs. 34-40"] == ["FAIL", "FAIL"]
    assert figs["Figs. 41-47"] == ["PASS", "FAIL"]


def test_short_paper_run(tmp_path, capsys):
    out = tmp_path / "paper"
    code = cli.main(["paper", "--out", str(out), "--jobs", "2", "--set", "duration=3.5",
                     "--scenarios", "fig05_approxlin_sinusoid", "fig27_smooth_tv_eta4", "fig99_missing"])
    text = capsys.readouterr().out
    assert code == 0, text
    assert "skipping fig99_missing" in text and "total wall time" in text
    report = json.loads((out / "report.json").read_text())
    assert set(report["runs"]) == {"fig05_approxlin_sinusoid", "fig27_smooth_tv_eta4"}
    assert report["missing"] == ["fig99_missing"]
    for name in report["runs"]:
        for f in ("trajectory.csv", "metrics.json", "scenario.yaml", "motion.png", "inputs.png"):
            assert (out / name / f).is_file(), (name, f)
    md = (out / "report.md").read_text()
    assert "| Figs. 5-7 |" in md and "**PASS**" in md
    import re
    for line in md.splitlines():
        if line.startswith("| Figs."):  # 4 cells: pipes inside the text are escaped
            assert len(re.findall(r"(?<!\\)\|", line)) == 5, line
    first = next(s for s in report["statements"] if s["figure"] == "Figs. 5-7")
    assert first["result"] == "PASS"  # converges in ~2.15 s
    link = re.search(r"\[the README's table\]\(([^)#]+)#which-law-for-which-task\)", md)
    assert link and (out / link.group(1)).resolve() == (Path(__file__).resolve().parents[1] / "README.md")


def test_a_failing_run_gives_a_nonzero_exit_code(tmp_path, capsys):
    code = cli.main(["paper", "--out", str(tmp_path), "--jobs", "1", "--no-figures",
                     "--set", "strategy.gains.no_such_gain=1", "--scenarios", "fig05_approxlin_sinusoid"])
    assert code == 1
    assert "FAILED" in capsys.readouterr().out
    assert "no_such_gain" in (tmp_path / "report.md").read_text()


@pytest.mark.slow
def test_full_paper_run_reproduces_the_chapter(tmp_path):
    # No wall-time assertion (issue 9, finding 8): how long car paper takes is printed by
    # car paper itself ("total wall time") and measured by the benchmarks, not checked here.
    assert cli.main(["paper", "--out", str(tmp_path), "--jobs", "2"]) == 0
    report = json.loads((tmp_path / "report.json").read_text())
    assert set(report["runs"]) == set(PAPER_SCENARIOS)
    failed = [s for s in report["statements"] if s["result"] == "FAIL"]
    assert not failed, failed
