"""The ament_python layout: colcon builds the package and installs runnable executables."""
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
EXECUTABLES = ("simulator", "planner", "controller", "recorder", "car")


@pytest.mark.slow
def test_colcon_build_installs_executables_into_lib_package(tmp_path):
    colcon = Path(sys.executable).with_name("colcon")
    if not colcon.exists():
        pytest.fail("colcon is not installed in the test environment (requirements.txt lists it)")
    src = tmp_path / "ws" / "src" / "car_like_robot"
    shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns(
        ".venv", ".git", "build", "install", "log", "runs", "*.egg-info", "__pycache__", ".pytest_cache",
        ".hypothesis"))
    ws = tmp_path / "ws"
    env = dict(os.environ)
    build = subprocess.run([str(colcon), "build", "--base-paths", "src"], cwd=ws, env=env,
                           capture_output=True, text=True, timeout=300)
    assert build.returncode == 0, build.stdout + build.stderr
    lib = ws / "install" / "car_like_robot" / "lib" / "car_like_robot"
    for exe in EXECUTABLES:
        assert (lib / exe).is_file(), f"{exe} not installed in lib/car_like_robot"
    share = ws / "install" / "car_like_robot" / "share"
    assert (share / "ament_index" / "resource_index" / "packages" / "car_like_robot").is_file()
    assert (share / "car_like_robot" / "package.xml").is_file()
    # Run the installed executable the way `ros2 run car_like_robot simulator --help` does,
    # after sourcing the workspace (which puts its site-packages on PYTHONPATH).
    run = subprocess.run(["sh", "-c", f". ./install/local_setup.sh && {lib / 'simulator'} --help"],
                         cwd=ws, env=env, capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stdout + run.stderr
    assert "wheelbase" in run.stdout and "cmd_timeout" in run.stdout
    # It ran the installed copy, not the source tree.
    check = subprocess.run(["sh", "-c", ". ./install/local_setup.sh && cd / && python3 -c "
                            "'import car_sim; print(car_sim.__file__)'"], cwd=ws, env=env,
                           capture_output=True, text=True, timeout=60)
    assert str(ws / "install") in check.stdout, check.stdout + check.stderr
