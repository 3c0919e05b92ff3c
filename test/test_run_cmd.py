"""``car run`` as a user drives it: the command line, and Ctrl-C / SIGTERM leaving no orphans."""
import os
import signal
import subprocess
import sys
import time
import uuid
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros


def processes_with_marker(marker: str) -> list[int]:
    """PIDs whose environment holds ``marker`` (the run's processes inherit it)."""
    pids = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit() or int(entry.name) == os.getpid():
            continue
        try:
            if marker.encode() in (entry / "environ").read_bytes():
                pids.append(int(entry.name))
        except OSError:
            continue
    return pids


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_interrupting_a_run_stops_every_process(sig, tmp_path, ros_env):
    marker = f"CAR_TEST_MARKER={uuid.uuid4().hex}"
    env = dict(ros_env, CAR_TEST_MARKER=marker.split("=", 1)[1])
    proc = subprocess.Popen([sys.executable, "-m", "car_tools.cli", "run", "fig34_nonsmooth_tv_I", "--out",
                             str(tmp_path / "run"), "--quiet"], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        # Wait until the run is under way: the recorder has started its bag.
        deadline = time.monotonic() + 60
        while not list((tmp_path / "run" / "bag").glob("*.mcap")) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert len(processes_with_marker(marker)) >= 4  # recorder, planner, controller, simulator
        time.sleep(2.0)
        proc.send_signal(sig)
        out, _ = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, out
    assert "interrupted" in out
    time.sleep(0.5)
    assert processes_with_marker(marker) == []
    # The recorder was stopped cleanly: the bag is complete.
    assert (tmp_path / "run" / "bag" / "metadata.yaml").is_file()


def test_unknown_scenario_is_refused_with_the_known_ones():
    proc = subprocess.run([sys.executable, "-m", "car_tools.cli", "run", "no_such_scenario"], capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 2 and "fig05_approxlin_sinusoid" in proc.stderr


def test_bad_override_is_refused_naming_the_key(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "car_tools.cli", "run", "default", "--headless", "--out",
                           str(tmp_path), "--set", "duration=-1"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "duration" in proc.stderr
