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


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_interrupting_a_run_stops_every_process(sig, tmp_path, ros_env):
    marker = f"CAR_TEST_MARKER={uuid.uuid4().hex}"
    env = dict(ros_env, CAR_TEST_MARKER=marker.split("=", 1)[1])
    proc = subprocess.Popen([sys.executable, "-m", "car_tools.cli", "run", "fig34_nonsmooth_tv_I", "--out",
                             str(tmp_path / "run"), "--quiet", "--domain-check", "0"], env=env, stdout=subprocess.PIPE,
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


# -- issue 9: faults during a run, and another simulator on the domain --------------------------
def _pids_of(marker: str, module: str) -> list[int]:
    """PIDs of the run's processes (``marker`` in their environment) running ``python -m module``."""
    pids = []
    for pid in processes_with_marker(marker):
        try:
            cmdline = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if module.encode() in cmdline:
            pids.append(pid)
    return pids


def _bag_bytes(folder: Path) -> int:
    return sum(p.stat().st_size for p in folder.glob("*.mcap")) if folder.is_dir() else 0


def _run_and_kill(node_module: str, tmp_path, ros_env, fault=None) -> tuple[int, str, Path]:
    """Start ``car run fig34_nonsmooth_tv_I`` (600 s of sim time: the fault, not the run's end, must end
    it, also when the fault takes a loaded machine long to set up), SIGKILL one node once the bag has
    been growing for a few seconds (or call ``fault()`` instead); returns (exit code, output, run folder)."""
    marker = uuid.uuid4().hex
    env = dict(ros_env, CAR_TEST_MARKER=marker)
    out_dir = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "car_tools.cli", "run", "fig34_nonsmooth_tv_I", "--out",
                             str(out_dir), "--quiet", "--no-figures", "--domain-check", "0", "--set", "duration=600"],
                            env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    try:
        # Until the loop has been stepping for a while: some chunks of states are in the bag.
        deadline = time.monotonic() + 90
        while _bag_bytes(out_dir / "bag") < 256 * 1024 and time.monotonic() < deadline:
            time.sleep(0.1)
        time.sleep(2.0)
        if fault is not None:
            fault()
        else:
            victims = _pids_of(marker, node_module)
            assert victims, f"no {node_module} process found"
            for pid in victims:
                os.kill(pid, signal.SIGKILL)
        out, _ = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert processes_with_marker(marker) == []
    return proc.returncode, out, out_dir


@pytest.mark.slow
@pytest.mark.parametrize("node, module", [("controller", "car_control.nodes.controller_node"),
                                          ("recorder", "car_bag.recorder_node")])
def test_a_node_killed_during_a_run_leaves_its_outputs_marked_incomplete(node, module, tmp_path, ros_env):
    import json

    code, out, run = _run_and_kill(module, tmp_path, ros_env)
    assert code == 1, out
    assert "Traceback" not in out, out
    assert f"the {node} died (killed by SIGKILL)" in out, out
    metrics = json.loads((run / "metrics.json").read_text())
    died = metrics["run"]["died"]
    assert metrics["run"]["complete"] is False
    assert died["node"] == node and died["signal"] == "SIGKILL" and died["exit_code"] == -9
    assert Path(died["log"]) == run / "logs" / f"{node}.log" and Path(died["log"]).is_file()
    # What the bag holds is written (for a killed recorder: recovered first).
    rows = (run / "trajectory.csv").read_text().splitlines()
    assert rows[0].startswith("t,x,y,theta,phi,v1,v2,") and len(rows) > 2  # reference/error columns after
    assert metrics["run"]["states"] == len(rows) - 1 < metrics["run"]["expected_states"]
    if node == "recorder":
        assert "recovered" in metrics["run"]["bag"]
        assert (run / "bag" / "metadata.yaml").is_file()


@pytest.mark.slow
def test_a_second_simulator_on_the_domain_is_refused_before_the_run_starts(tmp_path, processes, ros_client, ros_env):
    processes.start_node("simulator", ["-p", "wheelbase:=1.0", "-p", "initial_state:=[0.0, 0.0, 0.0, 0.0]",
                                       "-p", "mode:=realtime", "-p", "control_period:=0.01"])
    names = lambda: [n for n, _ in ros_client.node.get_node_names_and_namespaces()]  # noqa: E731
    assert ros_client.spin_until(lambda: "simulator" in names(), timeout=60), "the simulator did not start"
    out_dir = tmp_path / "run"
    # A fresh process, as a user starts it (a second rclpy context in one process discovers the
    # graph more slowly, up to the 3 s DDS announcement period). This checks the refusal, not how
    # fast DDS discovers: a loaded machine may take longer than the default 3 s listen, so 15 s.
    proc = subprocess.run([sys.executable, "-m", "car_tools.cli", "run", "fig05_approxlin_sinusoid", "--set",
                           "duration=1", "--out", str(out_dir), "--quiet", "--no-figures", "--timeout", "60",
                           "--domain-check", "15"],
                          env=ros_env, capture_output=True, text=True, timeout=120)
    err = proc.stderr
    assert proc.returncode == 2, err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    assert "another simulator is on ROS_DOMAIN_ID" in err and "/simulator" in err and "--domain-id" in err
    assert not (out_dir / "logs").exists() and not (out_dir / "bag").exists()  # none of its nodes started


@pytest.mark.slow
def test_a_simulator_joining_during_a_run_ends_it_marked_incomplete(tmp_path, ros_env, processes):
    import json

    def start_intruder():
        processes.start_node("simulator", ["-p", "wheelbase:=1.0", "-p", "initial_state:=[5.0, 5.0, 0.0, 0.0]",
                                           "-p", "mode:=realtime", "-p", "control_period:=0.01"], name="intruder")

    code, out, run = _run_and_kill("", tmp_path, ros_env, fault=start_intruder)
    assert code == 1 and "Traceback" not in out, out
    assert "another simulator joined the domain during the run" in out, out
    metrics = json.loads((run / "metrics.json").read_text())
    assert metrics["run"]["complete"] is False and "/simulator" in metrics["run"]["died"]["joined"]


@pytest.mark.slow
def test_a_timeout_before_the_simulator_started_ends_the_run_marked_incomplete(tmp_path, ros_env):
    """Realtime starts the simulator only once the controller holds its reference; a --timeout that
    passes first (0.1 s: the nodes take longer than that to start) ended ``car run`` with a
    KeyError traceback (it stopped a simulator that was never started)."""
    import json

    out_dir = tmp_path / "run"
    done = subprocess.run([sys.executable, "-m", "car_tools.cli", "run", "default", "--mode", "realtime", "--out",
                           str(out_dir), "--quiet", "--no-figures", "--domain-check", "0", "--timeout", "0.1"],
                          env=ros_env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 1 and "Traceback" not in done.stdout + done.stderr, done.stdout + done.stderr
    assert "did not finish within 0.1 s of wall time (--timeout)" in done.stderr, done.stderr
    run = json.loads((out_dir / "metrics.json").read_text())["run"]
    assert run["complete"] is False and run["died"] == {"node": None, "timeout_s": 0.1}
    assert run["real_time_factor"] is None   # it never ran
    assert not (out_dir / "logs" / "simulator.log").exists()
