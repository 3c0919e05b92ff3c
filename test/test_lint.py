"""Lint: ``ruff check`` with the repository's ``ruff.toml`` over the packages, tests, benchmarks and scripts.

ruff is pinned in requirements.txt (a new release may add rules); the configuration (pyflakes, pycodestyle,
import order, naming with the chapter's symbols allowed) is ``ruff.toml`` at the repository root.
"""
from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: what the lint covers: the five packages, the tests, the benchmarks, the scripts and setup.py
TARGETS = ("car_common", "car_bag", "car_sim", "car_control", "car_tools", "test", "benchmarks", "scripts",
           "setup.py")


def ruff(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    """``python -m ruff ARGS`` (the venv's ruff, not one on PATH); fails the test when ruff is missing."""
    try:
        import ruff as _ruff  # noqa: F401 - only to give a clear message below
    except ImportError:
        pytest.fail("ruff is not installed: run `bash scripts/setup.sh` (requirements.txt pins it)")
    return subprocess.run([sys.executable, "-m", "ruff", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=120)


def test_ruff_is_the_pinned_version():
    pin = re.search(r"^ruff==(\S+)", (ROOT / "requirements.txt").read_text(), re.MULTILINE)
    assert pin, "requirements.txt must pin ruff exactly (ruff==X.Y.Z)"
    out = ruff("--version")
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["ruff", pin.group(1)], f"{out.stdout.strip()}: run `bash scripts/setup.sh`"


def test_the_configuration_is_found_and_catches_each_family(tmp_path):
    """ruff run from the root resolves ruff.toml, and that configuration flags one breach of each selected
    family while allowing the chapter's symbols (so a configuration that ruff does not find, or that selects
    nothing, cannot let the check below pass)."""
    shown = ruff("check", "--show-settings", "test/test_lint.py")
    assert shown.returncode == 0, shown.stderr
    assert f'Settings path: "{ROOT / "ruff.toml"}"' in shown.stdout, shown.stdout[:300]
    config = str(ROOT / "ruff.toml")
    bad = tmp_path / "bad.py"
    bad.write_text("import sys\nimport os\n\n\ndef f(x):\n    l = x  \n    camelCase = l\n    return camelCase\n"
                   "# " + "x" * 130 + "\n")
    out = ruff("check", "--no-cache", "--config", config, "--output-format", "concise", str(bad))
    assert out.returncode == 1, out.stdout + out.stderr
    found = set(re.findall(r"\b([A-Z]+[0-9]+)\b", out.stdout))
    assert {"F401", "E741", "E501", "W291", "I001", "N806"} <= found, out.stdout
    maths = tmp_path / "maths.py"
    maths.write_text("def ref_A(K, T):\n    L = K * T\n    G2 = L\n    Nd = G2\n    return Nd\n")
    out = ruff("check", "--no-cache", "--config", config, "--output-format", "concise", str(maths))
    assert out.returncode == 0, out.stdout + out.stderr


def test_ruff_check_passes():
    out = ruff("check", "--no-cache", "--output-format", "concise", *TARGETS)
    assert out.returncode == 0, f"ruff check {' '.join(TARGETS)}:\n{out.stdout}{out.stderr}"
