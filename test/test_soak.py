"""A short soak (issue 9, item 8): ``benchmarks/soak.py`` on a 20 s run with every node and the
recorder. The ten-minute soak is the benchmark itself (``python benchmarks/soak.py``); here only
behaviour is checked: nothing lost, every process of the run under 200 MB resident. No wall time
is asserted."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]
ROOT = Path(__file__).resolve().parent.parent
MAX_RSS_MB = 200.0


def test_short_soak_loses_nothing_and_stays_small(ros_env, tmp_path):
    report_path = tmp_path / "soak.json"
    done = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "soak.py"), "--duration", "20",
                           "--warmup", "3", "--out", str(tmp_path / "run"), "--json", str(report_path)],
                          env=ros_env, cwd=ROOT, timeout=900, capture_output=True, text=True)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    report = json.loads(report_path.read_text())
    assert report["states"] == report["expected_states"] == 20_001
    assert report["states_without_joint_states"] == report["states_without_command"] == 0
    assert report["messages_lost"] == 0
    assert set(report["nodes"]) >= {"planner", "controller", "simulator", "recorder"}
    for name, row in report["nodes"].items():
        assert 0 < row["peak_mb"] < MAX_RSS_MB, (name, row)
