"""The reproduction report of ``car paper``: ``report.md`` (statements, runs, figures) and ``report.json``."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Mapping, Sequence

from car_tools.paper_statements import Statement, lookup


def _cell(text: str) -> str:
    """Text safe inside a markdown table cell (``|v1|`` would split the cell)."""
    return str(text).replace("|", "\\|").replace("\n", " ")


def write_report(out_dir: Path, report: dict[str, Any], results: Mapping[str, Any],
                 statements: Sequence[Statement]) -> None:
    from car_tools.metrics import summary_line

    lines = ["# Reproduction of the chapter's simulations", "",
             "De Luca, Oriolo, Samson, *Feedback control of a nonholonomic car-like robot*: every simulation "
             "run headless (`car paper`), 1 control step = the scenario's control period, zero-order hold.", ""]
    if report["overrides"]:
        lines += [f"Overrides applied to every scenario: `{' '.join(report['overrides'])}`", ""]
    counts = {k: sum(s.result == k for s in statements) for k in ("PASS", "FAIL", "SKIP", "INFO")}
    lines += [f"Statements: {counts['PASS']} PASS, {counts['FAIL']} FAIL, {counts['SKIP']} SKIP "
              f"({counts['INFO']} informational). Wall time {report['wall_seconds']:.2f} s with {report['jobs']} "
              f"worker(s).", "", "## What the chapter states, and what the runs measured", "",
              "| figures | the chapter states | measured | result |", "|---|---|---|---|"]
    for s in statements:
        lines.append(f"| {_cell(s.figure)} | {_cell(s.chapter)} | {_cell(s.measured)} | **{s.result}** |")
    lines += ["", "## Runs", "", "| scenario | strategy | duration | steps | run time | summary |",
              "|---|---|---|---|---|---|"]
    for name, r in results.items():
        if r["ok"]:
            lines.append(f"| [{name}]({name}/) | {r['strategy']} | {r['duration']:g} s | {r['steps']} | "
                         f"{r['seconds']:.2f} s (loop {r['loop_seconds']:.2f} s) | "
                         f"{_cell(summary_line(r['metrics']))} |")
        else:
            lines.append(f"| {name} | | | | {r['seconds']:.2f} s | **FAILED**: {_cell(r['error'])} |")
    for name in report["missing"]:
        lines.append(f"| {name} | | | | | skipped: no scenario file |")
    for name, r in results.items():
        if not r["ok"]:
            lines += ["", f"### {name}: failed", "", "```", r.get("traceback", r["error"]).rstrip(), "```"]
            continue
        lines += ["", f"### {name}", "", r.get("description") or "", "",
                  f"Strategy `{r['strategy']}`, gains `{json.dumps(r['gains'])}`, wheelbase {r['wheelbase']:g} m, "
                  f"start (x, y, theta, phi) = ({', '.join(f'{v:.6g}' for v in r['initial_state'])}).", ""]
        guards = lookup(r["metrics"], "run", "guards")
        if guards:
            lines += ["Singularity guards: " + ", ".join(f"{g} x{v['count']} (first at {v['first_time']:.3f} s)"
                                                         for g, v in guards.items()), ""]
        files = r["metrics"].get("files", [])
        lines += [f"![{name} {f}]({name}/{f})" for f in files if f.endswith(".png")]
    (Path(out_dir) / "report.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    from car_tools.metrics import json_safe

    (Path(out_dir) / "report.json").write_text(json.dumps(json_safe(report), indent=2) + "\n", encoding="utf-8")
