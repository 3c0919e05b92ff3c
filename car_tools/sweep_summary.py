"""``car sweep``'s ``summary.md`` and plots from the rows of ``runs.csv``: per task, strategies against
conditions (success rate, median and worst error), the winner of each condition, what the table
teaches (:func:`lessons`), a success heat map and the error distributions."""
from __future__ import annotations

import math
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from car_tools.sweep_spec import IDEAL, Sweep

SUMMARY_MD = "summary.md"


def _float(v: str) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def summarise(rows: Sequence[Mapping[str, str]]) -> dict[str, dict[tuple[str, str], dict[str, float]]]:
    """task -> (strategy, condition) -> {n, success_rate, median, worst} (error = the success metric)."""
    cells: dict[str, dict[tuple[str, str], list[tuple[bool, float]]]] = {}
    for r in rows:
        cond = IDEAL if r["nonideality"] == IDEAL else f"{r['nonideality']}={r['level']}"
        err = _float(r.get(r.get("success_metric", ""), ""))
        cells.setdefault(r["task"], {}).setdefault((r["strategy"], cond), []).append(
            (r.get("success") == "1", err if math.isfinite(err) else math.inf))
    out: dict[str, dict[tuple[str, str], dict[str, float]]] = {}
    for task, by in cells.items():
        out[task] = {}
        for key, vals in by.items():
            errs = np.asarray([e for _, e in vals])
            out[task][key] = {"n": len(vals), "success_rate": sum(s for s, _ in vals) / len(vals),
                              "median": float(np.median(errs)), "worst": float(np.max(errs))}
    return out


#: A strategy "breaks" under a condition when its success rate there falls below this, while it
#: succeeds at least this often in the ideal condition.
BREAK_RATE = 0.5


def lessons(cells: Mapping[tuple[str, str], Mapping[str, float]], strats: Sequence[str], conds: Sequence[str]
            ) -> list[str]:
    """What one task's table teaches, as sentences computed from its cells: the strategy to pick
    (highest success rate over all conditions, then lowest median error), the most robust one
    (highest worst-condition success rate), and for each strategy the conditions that break it."""
    def overall(s: str) -> tuple[float, float, float]:
        mine = [cells[(s, c)] for c in conds if (s, c) in cells]
        n = sum(m["n"] for m in mine)
        rate = sum(m["success_rate"] * m["n"] for m in mine) / n if n else 0.0
        worst = min((m["success_rate"] for m in mine), default=0.0)
        median = float(np.median([m["median"] for m in mine])) if mine else math.inf
        return rate, worst, median

    stats = {s: overall(s) for s in strats}
    if not stats:
        return []
    pick = min(strats, key=lambda s: (-stats[s][0], stats[s][2]))
    robust = min(strats, key=lambda s: (-stats[s][1], -stats[s][0], stats[s][2]))
    out = [f"- **Pick {pick}**: {100 * stats[pick][0]:.0f}% of all its runs succeed "
           f"(median error over the conditions {stats[pick][2]:.3g} m)."]
    if robust != pick:
        out.append(f"- **Most robust: {robust}**: at least {100 * stats[robust][1]:.0f}% success under every "
                   f"condition ({pick}: {100 * stats[pick][1]:.0f}%).")
    for s in strats:
        ideal = cells.get((s, IDEAL))
        if ideal is None:
            continue
        if ideal["success_rate"] < BREAK_RATE:
            out.append(f"- {s} fails already in the ideal condition ({100 * ideal['success_rate']:.0f}% success, "
                       f"median {ideal['median']:.3g} m): its gains or the run length do not suit this task.")
            continue
        broken = [(c, cells[(s, c)]) for c in conds if c != IDEAL and (s, c) in cells
                  and cells[(s, c)]["success_rate"] < BREAK_RATE]
        if broken:
            out.append(f"- {s} breaks under " + ", ".join(
                f"{c} ({100 * m['success_rate']:.0f}%, median {m['median']:.3g} m)" for c, m in broken) + ".")
        else:
            out.append(f"- {s} holds under every condition here (worst {100 * stats[s][1]:.0f}% success).")
    return out


def _order(items: Sequence[str]) -> list[str]:
    return list(dict.fromkeys(items))


def write_summary(out: Path, rows: Sequence[Mapping[str, str]], sweep: Sweep, wall_s: float | None = None
                  ) -> list[Path]:
    """``summary.md`` and ``success_<task>.png`` from the rows."""
    out = Path(out)
    table = summarise(rows)
    strat_order = _order([r.strategy for r in sweep.runs])
    cond_order = _order([r.condition for r in sweep.runs])
    metric = {r.task: (r.success.metric, r.success.threshold) for r in sweep.runs}
    lines = ["# car sweep summary", "", " ".join(sweep.description.split()), "",
             f"{len(rows)} of {len(sweep.runs)} runs finished"
             + (f" (this call: {wall_s:.1f} s wall)" if wall_s is not None else "") + ".", "",
             "Cell: success rate, median / worst error (m) of the task's success metric at the strategy's "
             "steered point. Winner: highest success rate, then lowest median error.", ""]
    paths = []
    for task in _order([r.task for r in sweep.runs]):
        cells = table.get(task, {})
        if not cells:
            continue
        m, thr = metric[task]
        strats = [s for s in strat_order if any(k[0] == s for k in cells)]
        conds = [c for c in cond_order if any(k[1] == c for k in cells)]
        lines += [f"## {task} (success: {m} < {thr:g} m)", "",
                  "| strategy | " + " | ".join(conds) + " |", "|---|" + "---|" * len(conds)]
        for s in strats:
            lines.append(f"| {s} | " + " | ".join(
                f"{100 * cells[(s, c)]['success_rate']:.0f}%, {cells[(s, c)]['median']:.3g} / "
                f"{cells[(s, c)]['worst']:.3g}" if (s, c) in cells else "" for c in conds) + " |")
        winners = []
        for c in conds:
            cand = [(-cells[(s, c)]["success_rate"], cells[(s, c)]["median"], s) for s in strats if (s, c) in cells]
            winners.append(min(cand)[2] if cand else "")
        lines += ["| **winner** | " + " | ".join(winners) + " |", "", "What it teaches:", "",
                  *lessons(cells, strats, conds), ""]
        paths.append(_heat_map(out / f"success_{task}.png", task, strats, conds, cells))
        errors = {st: [_float(r.get(m, "")) for r in rows if r["task"] == task and r["strategy"] == st]
                  for st in strats}
        paths.append(_error_plot(out / f"errors_{task}.png", task, m, thr, errors))
    md = out / SUMMARY_MD
    md.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return [md, *paths]


def _heat_map(path: Path, task: str, strats: list[str], conds: list[str],
              cells: Mapping[tuple[str, str], Mapping[str, float]]) -> Path:
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    grid = np.full((len(strats), len(conds)), np.nan)
    for i, s in enumerate(strats):
        for j, c in enumerate(conds):
            if (s, c) in cells:
                grid[i, j] = cells[(s, c)]["success_rate"]
    fig = Figure(figsize=(max(5.0, 1.2 + 0.9 * len(conds)), 1.6 + 0.45 * len(strats)), dpi=100)
    ax = fig.subplots()
    im = ax.imshow(grid, vmin=0.0, vmax=1.0, cmap="RdYlGn", aspect="auto")
    ax.set_xticks(range(len(conds)), conds, rotation=45, ha="right", fontsize=7)
    ax.set_yticks(range(len(strats)), strats, fontsize=7)
    for i in range(len(strats)):
        for j in range(len(conds)):
            if np.isfinite(grid[i, j]):
                ax.text(j, i, f"{100 * grid[i, j]:.0f}", ha="center", va="center", fontsize=7)
    fig.colorbar(im, ax=ax, label="success rate")
    ax.set_title(f"{task}: success rate")
    fig.tight_layout()
    fig.savefig(path)
    return path


def _error_plot(path: Path, task: str, metric: str, threshold: float, errors: Mapping[str, list[float]]) -> Path:
    """The distribution of the success metric per strategy (all conditions and seeds; a failed or
    non-finite run is drawn at the top), log scale, with the success threshold."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    names = list(errors)
    finite = [e for v in errors.values() for e in v if math.isfinite(e) and e > 0]
    top = max(finite) * 2 if finite else 1.0
    data = [np.clip([e if math.isfinite(e) else top for e in errors[s]] or [top], 1e-12, top) for s in names]
    fig = Figure(figsize=(max(5.0, 1.5 + 0.8 * len(names)), 4.0), dpi=100)
    ax = fig.subplots()
    ax.boxplot(data, whis=(0, 100))
    ax.set_xticks(range(1, len(names) + 1), names, rotation=30, ha="right", fontsize=7)
    ax.set_yscale("log")
    ax.axhline(threshold, color="k", ls=":", lw=0.8, label=f"success threshold {threshold:g} m")
    ax.set_ylabel(f"{metric} (m)")
    ax.set_title(f"{task}: {metric} over all conditions and seeds")
    ax.legend(fontsize=7)
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    return path
