"""``launch/car.launch.py`` starts the nodes ``car run default`` starts, with the same parameters.

``launch`` and ``launch_ros`` have no wheel here, so ``generate_launch_description()`` runs against
minimal stand-ins of both (:mod:`launch_standins`: the classes the file uses, in ``sys.modules``) that resolve
what it declares (launch arguments, substitutions, conditions, parameter files and dictionaries,
later entries winning) as ``ros2 launch`` would.
car run's side is captured from car run itself: ``car run default`` with its process group
replaced by one that records every node it starts and the ``--ros-args`` it gives, so nothing here
is a copy of car run's parameters. The shipped ``config/launch/default*.yaml`` must be what
:func:`car_tools.launch_params.launch_files` generates from that capture.

Regenerate the files after car run changes: ``python test/test_launch_file.py --write``.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from car_tools.launch_params import (
    LAUNCH_PARAMS_DIR,
    RUN_SPECIFIC,
    WRITE_COMMAND,
    launch_files,
    load_params_yaml,
    params_yaml,
    parse_ros_args,
)
from car_tools.processes import ProcessGroup
from launch_standins import LaunchResult, resolve_launch

ROOT = Path(__file__).resolve().parent.parent

LAUNCH_FILE = ROOT / "launch" / "car.launch.py"
PACKAGE = "car_like_robot"
SCENARIO = "default"


class _Started:
    """A node process that has already exited with code 0."""

    returncode = 0

    def poll(self) -> int:
        return 0


class _RecordingGroup(ProcessGroup):
    """car run's ProcessGroup, recording what it would start instead of starting it."""

    started: list[tuple[str, list[str]]] = []

    def start_node(self, node: str, ros_args: Any = (), name: str | None = None) -> _Started:
        _RecordingGroup.started.append((node, list(ros_args)))
        proc = _Started()
        self.procs.append((name or node, proc, None))
        return proc

    def stop(self, name: str, timeout: float = 5.0) -> int:
        return 0

    def stop_all(self, timeout: float = 5.0) -> dict[str, int]:
        return {}

    def placement_problems(self) -> list[str]:
        return []


def capture_car_run(scenario: str, out_dir: Path) -> dict[str, tuple[dict[str, Any], list[tuple[str, str]]]]:
    """node -> (parameters, remappings) that ``car run SCENARIO`` starts each node with (lockstep,
    the command's defaults), through ``car_tools.cli.main`` with the processes not started."""
    from car_tools import cli, ros_run

    _RecordingGroup.started = []
    argv = ["run", scenario, "--out", str(out_dir), "--domain-check", "0", "--quiet", "--no-figures"]
    if os.environ.get("CAR_TEST_DOMAIN_ID"):
        argv += ["--domain-id", os.environ["CAR_TEST_DOMAIN_ID"]]
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(ros_run, "ProcessGroup", _RecordingGroup)
        mp.setattr(ros_run, "_write_outputs", lambda *args, **kwargs: None)
        code = cli.main(argv)
    assert code == 0, f"car {' '.join(argv)} exited with {code}"
    nodes = [node for node, _ in _RecordingGroup.started]
    assert len(set(nodes)) == len(nodes), f"car run started a node twice: {nodes}"
    return {node: parse_ros_args(args) for node, args in _RecordingGroup.started}


@pytest.fixture(scope="module")
def car_run(tmp_path_factory) -> dict[str, tuple[dict[str, Any], list[tuple[str, str]]]]:
    return capture_car_run(SCENARIO, tmp_path_factory.mktemp("car_run") / "out")


def launch(arguments: dict[str, str] | None = None, share: Path = ROOT, launch_file: Path = LAUNCH_FILE
           ) -> LaunchResult:
    """What ``ros2 launch car_like_robot car.launch.py ARGS`` would start; the package's share
    folder is ``share`` (the source tree has its layout: config/launch/, config/strategies/)."""
    return resolve_launch(launch_file, arguments or {}, {PACKAGE: share})


def expected_params(car_run: dict, node: str) -> dict[str, Any]:
    """car run's parameters of ``node`` without those it sets per run (the bag folder)."""
    return {k: v for k, v in car_run[node][0].items() if k not in RUN_SPECIFIC.get(node, ())}


def test_launch_starts_the_nodes_car_run_starts_with_its_parameters(car_run):
    result = launch()
    assert sorted(result.nodes) == sorted(car_run), (
        f"the launch file starts {sorted(result.nodes)}, car run {sorted(car_run)}: add a Node to "
        f"launch/car.launch.py and run '{WRITE_COMMAND}' (a new node's parameters land in the file)")
    for name, node in result.nodes.items():
        assert node.package == PACKAGE
        assert node.executable == name
        assert node.name == name  # as car run's: each node's own name
        params = {k: v for k, v in node.params.items() if k not in RUN_SPECIFIC.get(name, ())}
        expected = expected_params(car_run, name)
        wrong = {k: (params.get(k, "<missing>"), expected.get(k, "<not passed by car run>"))
                 for k in sorted(set(params) | set(expected)) if params.get(k, object()) != expected.get(k, object())
                 or type(params.get(k)) is not type(expected.get(k))}
        assert not wrong, f"{name}: (launch, car run) differ: {wrong}; regenerate with '{WRITE_COMMAND}'"
        assert node.remappings == car_run[name][1]
    assert result.nodes["recorder"].params["output"] == ""  # ./rosbag2_<date>: a fresh bag every launch


def test_shipped_parameter_files_are_the_generated_ones(car_run):
    expected = launch_files(SCENARIO, {node: params for node, (params, _) in car_run.items()})
    stale = [name for name, text in expected.items()
             if not (LAUNCH_PARAMS_DIR / name).is_file() or (LAUNCH_PARAMS_DIR / name).read_text() != text]
    assert not stale, f"config/launch/{', '.join(stale)} differ from what car run passes: run '{WRITE_COMMAND}'"


def test_launch_arguments_have_defaults_and_descriptions():
    result = launch()
    assert set(result.arguments) == {"params_file", "strategy_params_file", "use_sim_time", "record", "visualizer",
                                     "bag"}
    for name, argument in result.arguments.items():
        assert argument.description, name
        assert argument.default_value is not None, name
    assert result.configurations["use_sim_time"] == "true" and result.configurations["record"] == "true"
    assert Path(result.configurations["params_file"]) == LAUNCH_PARAMS_DIR / f"{SCENARIO}.yaml"
    assert Path(result.configurations["strategy_params_file"]) == LAUNCH_PARAMS_DIR / f"{SCENARIO}_strategy.yaml"
    with pytest.raises(ValueError, match="record"):
        launch({"record": "maybe"})


def test_record_false_starts_no_recorder_and_the_simulator_waits_for_the_others_only(car_run):
    result = launch({"record": "false"})
    assert sorted(result.nodes) == ["controller", "planner", "simulator", "visualizer"]
    assert result.nodes["simulator"].params["wait_for_subscribers"] == 2
    bare = launch({"record": "false", "visualizer": "false"})
    assert sorted(bare.nodes) == ["controller", "planner", "simulator"]
    assert bare.nodes["simulator"].params["wait_for_subscribers"] == 1
    assert launch().nodes["simulator"].params["wait_for_subscribers"] == 3 == \
        car_run["simulator"][0]["wait_for_subscribers"]


def test_use_sim_time_false_reaches_every_node_on_the_clock():
    result = launch({"use_sim_time": "false"})
    for name in ("planner", "controller", "recorder"):
        assert result.nodes[name].params["use_sim_time"] is False, name
    assert "use_sim_time" not in result.nodes["simulator"].params  # it publishes /clock


def test_a_strategy_file_replaces_the_strategy_and_keeps_the_rest(car_run):
    stanley = ROOT / "config" / "strategies" / "stanley.yaml"
    result = launch({"strategy_params_file": str(stanley)})
    params = result.nodes["controller"].params
    assert params["strategy"] == "stanley"
    assert any(k.startswith("stanley.") for k in params)
    for k in ("wheelbase", "mode", "control_period", "reference_timeout", "use_sim_time"):
        assert params[k] == car_run["controller"][0][k], k


def test_the_simulator_ends_the_launch_and_bag_sets_the_recorder_output(tmp_path):
    result = launch({"bag": str(tmp_path / "bag")})
    assert result.nodes["recorder"].params["output"] == str(tmp_path / "bag")
    on_exit = result.nodes["simulator"].on_exit
    assert type(on_exit).__name__ == "Shutdown", "the simulator's exit must shut the launch down"
    assert all(node.on_exit is None for name, node in result.nodes.items() if name != "simulator")


def test_values_survive_the_parameter_file_with_their_types():
    values = [1e-05, 0.001, 12.5, -0.2, 1e+20, float("inf"), 4, 0, True, False, "lockstep", "1.0",
              '{"size": 1.0}', "", [-0.2, 0.0], ["odom", "/clock"]]
    text = params_yaml({"node": {f"p{i}": v for i, v in enumerate(values)}})
    back = load_params_yaml(text)["node"]["ros__parameters"]
    assert [back[f"p{i}"] for i in range(len(values))] == values
    assert [type(back[f"p{i}"]) for i in range(len(values))] == [type(v) for v in values]
    assert parse_ros_args(["-p", "a:=1e-05", "-p", "b:=4", "-p", 'c:="x y"', "-r", "odom:=odom2"]) == (
        {"a": 1e-05, "b": 4, "c": "x y"}, [("odom", "odom2")])
    with pytest.raises(ValueError, match="--params-file"):
        parse_ros_args(["--params-file", "x.yaml"])


def setup_data_files() -> list[tuple[str, list[str]]]:
    """The data_files setup.py gives setuptools (setup() replaced by a capture)."""
    import setuptools

    captured: dict[str, Any] = {}
    cwd = os.getcwd()
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(setuptools, "setup", lambda **kwargs: captured.update(kwargs))
        os.chdir(ROOT)
        try:
            exec(compile((ROOT / "setup.py").read_text(), "setup.py", "exec"), {"__name__": "__main__"})
        finally:
            os.chdir(cwd)
    return [(folder, list(files)) for folder, files in captured["data_files"]]


def test_setup_installs_the_launch_file_and_its_parameter_files():
    installed = {f"{folder}/{Path(f).name}" for folder, files in setup_data_files() for f in files}
    share = f"share/{PACKAGE}"
    assert f"{share}/launch/car.launch.py" in installed
    for name in (f"{SCENARIO}.yaml", f"{SCENARIO}_strategy.yaml"):
        assert f"{share}/config/launch/{name}" in installed
    assert f"{share}/config/strategies/stanley.yaml" in installed


@pytest.mark.slow
def test_colcon_build_installs_a_launch_file_that_resolves_in_the_install_space(tmp_path, car_run):
    """``colcon build``, then the installed launch file with the installed share folder, as
    ``ros2 launch car_like_robot car.launch.py`` finds them after sourcing the workspace."""
    colcon = Path(sys.executable).with_name("colcon")
    if not colcon.exists():
        pytest.fail("colcon is not installed in the test environment (requirements.txt lists it)")
    src = tmp_path / "ws" / "src" / PACKAGE
    shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns(
        ".venv", ".git", "build", "install", "log", "runs", "*.egg-info", "__pycache__", ".pytest_cache",
        ".hypothesis"))
    ws = tmp_path / "ws"
    build = subprocess.run([str(colcon), "build", "--base-paths", "src"], cwd=ws, capture_output=True, text=True,
                           timeout=300)
    assert build.returncode == 0, build.stdout + build.stderr
    share = ws / "install" / PACKAGE / "share" / PACKAGE
    installed_launch = share / "launch" / "car.launch.py"
    assert installed_launch.is_file()
    result = launch(share=share, launch_file=installed_launch)
    assert Path(result.configurations["params_file"]).is_relative_to(share)
    for name, node in result.nodes.items():
        assert (ws / "install" / PACKAGE / "lib" / PACKAGE / node.executable).is_file(), name
        params = {k: v for k, v in node.params.items() if k not in RUN_SPECIFIC.get(name, ())}
        assert params == expected_params(car_run, name), name


def main(argv: list[str]) -> int:
    """``--write``: (re)write config/launch/<scenario>*.yaml from what ``car run SCENARIO`` passes
    (default scenario: default); without it, print them."""
    import tempfile

    write = "--write" in argv
    names = [a for a in argv if not a.startswith("-")] or [SCENARIO]
    for scenario in names:
        with tempfile.TemporaryDirectory() as tmp:
            captured = capture_car_run(scenario, Path(tmp) / "out")
        files = launch_files(scenario, {node: params for node, (params, _) in captured.items()})
        for name, text in files.items():
            if write:
                LAUNCH_PARAMS_DIR.mkdir(parents=True, exist_ok=True)
                (LAUNCH_PARAMS_DIR / name).write_text(text, encoding="utf-8")
                print(f"wrote {LAUNCH_PARAMS_DIR / name}")
            else:
                print(f"--- {name}\n{text}", end="")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
