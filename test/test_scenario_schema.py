"""The scenario schema through ``car run``: typos, missing keys, wrong types, broken files and bad
``--out`` folders are refused before any work, on one line, with exit code 2 and no traceback."""
from __future__ import annotations

import copy

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from car_tools import cli
from car_tools import scenario_schema as S
from car_tools.scenario import apply_overrides, find_scenario, load_scenario, parse_scenario

BASE = yaml.safe_load(find_scenario("default").read_text())


@pytest.fixture
def no_work(monkeypatch):
    """Fail the test if a run starts: the checks must all come first."""
    import car_tools.headless as headless

    def refuse(*args, **kwargs):
        raise AssertionError("the run started before the checks refused it")

    monkeypatch.setattr(headless, "run_headless", refuse)
    monkeypatch.setattr(headless, "simulate", refuse)


def car(argv, capsys) -> tuple[int, str]:
    """``car ARGV`` in-process: (exit code, stderr)."""
    code = cli.main(argv)
    err = capsys.readouterr().err
    return code, err


def one_line_error(code: int, err: str) -> str:
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


def scenario_file(tmp_path, data, text: str | None = None):
    path = tmp_path / "s.yaml"
    path.write_text(text if text is not None else yaml.safe_dump(data))
    return path


def with_(**changes):
    """BASE with dotted keys set (None deletes)."""
    data = copy.deepcopy(BASE)
    for dotted, value in changes.items():
        *parents, leaf = dotted.split("__")
        node = data
        for p in parents:
            node = node[p]
        if value is None:
            node.pop(leaf)
        else:
            node[leaf] = value
    return data


@pytest.mark.parametrize("setting, expected", [
    ("durration=3", "did you mean 'duration'"),
    ("strategy.gain.k_a=1", "did you mean 'strategy.gains'"),
    ("reference.parms.size=2", "did you mean 'reference.params'"),
    ("strategy.gains.k_aa=1", "did you mean 'strategy.gains.k_a'"),
    ("reference.params.sise=2", "did you mean 'reference.params.size'"),
    ("vehicle.wheel_base=0.2", "did you mean 'vehicle.wheelbase'"),
    ("vehicle.actuators.speed_limt=2", "did you mean 'vehicle.actuators.speed_limit'"),
    ("duration.x=1", "duration is not a mapping"),
    ("duration=[", "not valid YAML"),
    ("=3", "key=value"),
])
def test_set_typos_are_refused_with_the_nearest_key(setting, expected, tmp_path, capsys, no_work):
    code, err = car(["run", "default", "--headless", "--out", str(tmp_path / "o"), "--set", setting], capsys)
    assert expected in one_line_error(code, err)
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("changes, expected", [
    ({"durration": 3}, "unknown key 'durration'; did you mean 'duration'"),
    ({"reference__curv": "eight"}, "did you mean 'reference.curve'"),
    ({"strategy__gain": {"k_a": 1}}, "did you mean 'strategy.gains'"),
    ({"vehicle__substep": 4}, "did you mean 'vehicle.substeps'"),
    ({"vehicle__actuators": {"command_dellay": 0.1}}, "did you mean 'vehicle.actuators.command_delay'"),
    ({"vehicle__noise": {"sed": 1}}, "did you mean 'vehicle.noise.seed'"),
])
def test_unknown_keys_in_a_file_are_refused_with_the_nearest_key(changes, expected, tmp_path, capsys, no_work):
    path = scenario_file(tmp_path, with_(**changes))
    code, err = car(["run", str(path), "--headless", "--out", str(tmp_path / "o")], capsys)
    assert expected in one_line_error(code, err)


@pytest.mark.parametrize("changes, expected", [
    ({"duration": None}, "duration is required"),
    ({"initial_state": None}, "exactly one of initial_state"),
    ({"initial_chained": [0.0, 0.0, 0.0, 0.0]}, "exactly one of initial_state"),
    ({"reference": None}, "reference is required"),
    ({"reference__kind": None}, "reference.kind is required"),
    ({"reference__curve": None}, "reference.curve is required"),
    ({"strategy__name": None}, "strategy.name is required"),
    ({"vehicle__wheelbase": "0.1"}, "vehicle.wheelbase must be a number"),
    ({"vehicle__substeps": 2.5}, "vehicle.substeps must be an integer"),
    ({"vehicle__profile": "sporty"}, "vehicle.profile must be one of ideal, realistic"),
    ({"vehicle__actuators": {"speed_limit": -1}}, "vehicle.actuators.speed_limit must be > 0 m/s"),
    ({"duration": 1e9}, "duration must be in (0, 3600] s"),
    ({"duration": float("nan")}, "duration must be"),
    ({"duration": True}, "duration must be a number"),
    ({"duration": 3000.0, "control_period": 1e-5}, "1 to 1000000 steps"),
    ({"control_period": 0}, "control_period must be"),
    ({"initial_state": [0, 0, 0]}, "initial_state must be [x, y, theta, phi]"),
    ({"initial_state": [1e300, 0, 0, 0]}, "initial_state must be"),
    ({"initial_state": "origin"}, "initial_state must be"),
    ({"reference__goal": [0, 0, 0]}, "reference.goal is not used by a trajectory reference"),
    ({"reference__params": {"size": -1}}, "size must be > 0"),
    ({"reference__direction": "sideways"}, "reference.direction must be one of forward, backward"),
    ({"strategy__name": "pid"}, "strategy.name must be one of"),
    ({"strategy__gains": {"k_a": "fast"}}, "k_a must be a number"),
    ({"reference__kind": "goal"}, "not used by a goal reference"),
    ({"name": "../../etc"}, "name must be a file name"),
    ({"name": 7}, "name must be"),
    ({"vehicle": [1, 2]}, "vehicle must be a mapping"),
])
def test_bad_values_are_refused_naming_the_key_and_range(changes, expected, tmp_path, capsys, no_work):
    path = scenario_file(tmp_path, with_(**changes))
    code, err = car(["run", str(path), "--headless", "--out", str(tmp_path / "o")], capsys)
    assert expected in one_line_error(code, err)
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("text, expected", [
    ("- 1\n- 2\n", "must be a mapping"),
    ("name: [unclosed\n", "not valid YAML at line"),
    ("a: b: c\n", "not valid YAML"),
    ("", "is empty"),
    ("\x00\x01", "not valid YAML"),
    ("42\n", "must be a mapping"),
])
def test_broken_files_give_one_line(text, expected, tmp_path, capsys, no_work):
    path = scenario_file(tmp_path, None, text)
    code, err = car(["run", str(path), "--headless", "--out", str(tmp_path / "o")], capsys)
    assert expected in one_line_error(code, err)


def test_plain_exponents_are_numbers_and_quoted_numbers_are_not(tmp_path):
    text = find_scenario("default").read_text().replace("duration: 12.5", "duration: 1e1")
    assert load_scenario(scenario_file(tmp_path, None, text)).duration == 10.0
    assert load_scenario("default", ["control_period=2e-3"]).control_period == 0.002
    with pytest.raises(ValueError, match="must be a number"):
        load_scenario("default", ["duration='3'"])


def test_out_that_cannot_be_written_is_refused_before_the_run(capsys, no_work):
    code, err = car(["run", "default", "--headless", "--out", "/proc/nope"], capsys)
    assert "--out /proc/nope is not writable" in one_line_error(code, err)


def test_the_name_cannot_leave_the_output_folder(tmp_path, capsys, monkeypatch, no_work):
    monkeypatch.chdir(tmp_path)
    code, err = car(["run", str(scenario_file(tmp_path, with_(name="../../etc"))), "--headless"], capsys)
    assert "name must be a file name" in one_line_error(code, err)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.yaml"]


def test_a_non_empty_out_is_refused_unless_force_which_clears_only_run_outputs(tmp_path, capsys):
    out = tmp_path / "run"
    args = ["run", "default", "--headless", "--set", "duration=0.2", "--out", str(out)]
    assert cli.main(args + ["--no-figures"]) == 0
    (out / "old.png").write_bytes(b"an earlier run's figure")
    (out / "notes.txt").write_text("mine")
    (out / "bag").mkdir()
    capsys.readouterr()
    code, err = car(args, capsys)
    assert "is not empty" in one_line_error(code, err) and "--force" in err
    assert (out / "old.png").is_file()
    assert cli.main(args + ["--no-figures", "--force"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["diagnostics.csv", "metrics.json", "notes.txt",
                                                      "scenario.yaml", "trajectory.csv"]


def test_the_chapter_scenarios_still_load():
    from car_tools.scenario import scenario_names

    for name in scenario_names():
        s = load_scenario(name)
        assert s.steps >= 1 and s.name == name


def test_every_settable_key_is_listed(capsys):
    keys = {k for k, _, _ in S.settable_keys()}
    assert {"duration", "vehicle.wheelbase", "vehicle.actuators.speed_limit", "reference.params.size",
            "strategy.name"} <= keys
    assert cli.main(["list", "-v"]) == 0
    out = capsys.readouterr().out
    assert "vehicle.noise.seed" in out and "reference.params.angular_frequency" in out


# -- fuzzing --------------------------------------------------------------------------------------
_leaf_values = st.one_of(st.none(), st.booleans(), st.integers(-10 ** 12, 10 ** 12),
                         st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12),
                         st.lists(st.floats(-1e3, 1e3), max_size=5))
_values = st.recursive(_leaf_values, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=8), inner, max_size=4)), max_leaves=12)
_known_keys = st.sampled_from(sorted(getattr(S, "SCHEMA", {}))
                              + ["strategy.gains.k_a", "reference.params.size", "durration"])


def _assert_one_line_value_error(fn) -> None:
    try:
        fn()
    except ValueError as exc:
        text = str(exc)
        assert text and "\n" not in text and "\r" not in text, repr(text)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.dictionaries(_known_keys, _values, max_size=6))
def test_fuzz_changed_keys_of_a_real_scenario(changes):
    def parse():
        data = copy.deepcopy(BASE)
        for dotted, value in changes.items():
            node = data
            *parents, leaf = dotted.split(".")
            for p in parents:
                node = node.setdefault(p, {}) if isinstance(node, dict) else node
            if isinstance(node, dict):
                node[leaf] = value
        parse_scenario(data)
    _assert_one_line_value_error(parse)


@settings(max_examples=300, deadline=None)
@given(_values)
def test_fuzz_any_mapping(data):
    _assert_one_line_value_error(lambda: parse_scenario(data))


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(st.one_of(_known_keys, st.text(max_size=10)), st.text(max_size=20)), max_size=4))
def test_fuzz_set_overrides(items):
    _assert_one_line_value_error(lambda: parse_scenario(apply_overrides(BASE, [f"{k}={v}" for k, v in items])))


@settings(max_examples=300, deadline=None)
@given(st.text(max_size=200))
def test_fuzz_yaml_text(text):
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "fuzz.yaml"
        path.write_text(text, encoding="utf-8", errors="surrogatepass") if not any(
            0xD800 <= ord(c) <= 0xDFFF for c in text) else path.write_bytes(text.encode("utf-8", "replace"))
        _assert_one_line_value_error(lambda: load_scenario(path))


_DEFAULT_TEXT = find_scenario("default").read_text()


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(st.integers(0, len(_DEFAULT_TEXT)), st.integers(0, 8),
                          st.text(alphabet=":-[]{},.'\"#\n 0123456789eE_abcdnx", max_size=4)), min_size=1, max_size=4))
def test_fuzz_mutated_scenario_file(edits):
    # Cut and splice the real default.yaml: broken YAML, wrong types, half-deleted keys.
    text = _DEFAULT_TEXT
    for at, cut, insert in edits:
        text = text[:at] + insert + text[at + cut:]
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "mutated.yaml"
        path.write_text(text, encoding="utf-8")
        _assert_one_line_value_error(lambda: load_scenario(path))


@pytest.mark.parametrize("option", [["--domain-id", "500"], ["--domain-id", "-1"], ["--timeout", "-3"],
                                    ["--domain-check", "-1"]])
def test_ros_options_are_checked_before_the_run(option, tmp_path, capsys):
    code, err = car(["run", "default", "--out", str(tmp_path / "o"), *option], capsys)
    assert option[0] in one_line_error(code, err)
    assert not (tmp_path / "o").exists()


def test_set_of_one_start_replaces_the_other():
    """fig05 gives initial_chained; ``--set initial_state=...`` replaces it (before the schema, the
    file's initial_chained silently won over the --set)."""
    s = load_scenario("fig05_approxlin_sinusoid", ["initial_state=[0.0, 0.3, 0.0, 0.0]"])
    assert s.initial_state == (0.0, 0.3, 0.0, 0.0)
    back = load_scenario("fig34_nonsmooth_tv_I", ["initial_chained=[-2.0, 0.0, 3.141592653589793, -1.0]"])
    assert back.initial_state == load_scenario("fig05_approxlin_sinusoid").initial_state
