"""The output folder of a run: checked before any work starts, never mixed with an earlier run (pure).

A run writes :data:`RUN_OUTPUTS` (and the PNG figures) into its folder. A folder that already holds
anything is refused unless ``--force``; then only what a run writes is removed, so an earlier run's
figures cannot sit beside the new metrics, and unrelated files stay.
"""
from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

#: What a run writes into its folder (besides ``*.png``): folders and files.
RUN_OUTPUTS = ("bag", "logs", "trajectory.csv", "metrics.json", "scenario.yaml", "diagnostics.csv",
               "animation.mp4", "animation.gif")


def run_outputs_in(out_dir: Path) -> list[Path]:
    """The entries of ``out_dir`` that a run writes (:data:`RUN_OUTPUTS` and ``*.png``)."""
    out_dir = Path(out_dir)
    found = [out_dir / name for name in RUN_OUTPUTS if (out_dir / name).exists() or (out_dir / name).is_symlink()]
    return found + sorted(p for p in out_dir.glob("*.png") if p.is_file() or p.is_symlink())


def clear_run_outputs(out_dir: Path) -> list[Path]:
    """Remove what a run writes from ``out_dir`` (not other files); returns what was removed."""
    removed = run_outputs_in(out_dir)
    for path in removed:
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path)
        else:
            path.unlink()
    return removed


def prepare_out_dir(out_dir: Path, force: bool = False, option: str = "--out") -> Path:
    """Make ``out_dir`` ready for a run, or raise a one-line ValueError saying why it cannot be.

    Refused: a path that is not a folder, a folder that is not empty (unless ``force``: then the
    outputs of the earlier run are removed), and a folder that cannot be created or written.
    """
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ValueError(f"{option} {out} is a file, not a folder")
    if out.is_dir():
        try:
            entries = sorted(p.name for p in out.iterdir())
        except OSError as exc:
            raise ValueError(f"{option} {out}: cannot list the folder: {exc.strerror or exc}") from None
        if entries and not force:
            shown = ", ".join(entries[:5]) + (f" and {len(entries) - 5} more" if len(entries) > 5 else "")
            raise ValueError(f"{option} {out} is not empty (it holds {shown}): use --force to replace the run "
                             f"in it, or choose another {option}")
    try:
        out.mkdir(parents=True, exist_ok=True)
        if force:
            clear_run_outputs(out)
        fd, probe = tempfile.mkstemp(prefix=".car_write_check_", dir=out)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise ValueError(f"{option} {out} is not writable: {exc.strerror or exc}") from None
    return out
