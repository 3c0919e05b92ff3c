"""The parameter vocabulary (car_common.parameters): one declaration gives the check, the valid-range
text, the --help line and the ROS descriptor; the check/apply pair (car_common.ros.params); the
strategies' parameter files generated from their gain declarations (car params)."""
from __future__ import annotations

import dataclasses
import math
from types import SimpleNamespace

import pytest
import yaml

from car_common import bounds
from car_common.bounds import bound_specs
from car_common.parameters import FLOAT_LIST, Spec, help_line, problem, valid_text, validate
from car_control import strategies as registry
from car_control.strategies.base import gain_specs, validate_gains
from car_tools import params_cmd


@pytest.mark.parametrize("spec,text", [
    (Spec("a", 1.0, "", "m", minimum=0.0, exclusive_minimum=True), "finite, > 0 m"),
    (Spec("a", 0.0, "", "rad", minimum=0.0, exclusive_minimum=True, maximum=math.pi / 2, exclusive_maximum=True,
          also=(0.0,)), "0 or in (0, pi/2) rad"),
    (Spec("a", -1.0, "", "s", minimum=0.0, also=(-1.0,)), "-1 or finite, >= 0 s"),
    (Spec("a", 1e-3, "", "s", minimum=1e-5, maximum=1.0), "in [1e-5, 1] s"),
    (Spec("a", 50.0, "", "m/s", minimum=0.0, exclusive_minimum=True, maximum=1e3), "in (0, 1e3] m/s"),
    (Spec("a", 1e4, "", maximum=1e4), "finite, <= 1e4"),
    (Spec("a", 4, "", minimum=1, maximum=1000), "an integer in [1, 1000]"),
    (Spec("a", 1, ""), "an integer"),
    (Spec("a", [0.0] * 3, "", length=3, nonzero=True), "a list of 3 numbers, each finite, nonzero"),
    (Spec("a", "x", "", choices=("x", "y")), "one of x, y"),
    (Spec("a", "x", "", nonempty=True), "a non-empty string"),
    (Spec("a", "", "", check=lambda v: "", check_text="a valid regular expression"), "a valid regular expression"),
])
def test_the_valid_range_text_comes_from_the_fields(spec, text):
    assert valid_text(spec) == text
    assert help_line(spec).endswith(f"Valid: {text}.")


def test_the_check_agrees_with_the_text_and_names_the_parameter():
    s = Spec("steering_angle_limit", 0.0, "", "rad", minimum=0.0, exclusive_minimum=True, maximum=math.pi / 2,
             exclusive_maximum=True, also=(0.0,))
    for ok in (0.0, 0, 1e-9, 1.5):
        assert validate(s, ok) == float(ok) and isinstance(validate(s, ok), float)
    for bad in (-0.1, math.pi / 2, 2.0, math.nan, math.inf, True, "1.0", None, [1.0]):
        assert problem(s, bad) == f"parameter 'steering_angle_limit' must be 0 or in (0, pi/2) rad, got {bad!r}" \
            or problem(s, bad).startswith("parameter 'steering_angle_limit' must be a number (0 or in (0, pi/2) rad)")
    integer = Spec("substeps", 4, "", minimum=1, maximum=1000)
    assert validate(integer, 3.0) == 3 and isinstance(validate(integer, 3.0), int)
    assert "an integer in [1, 1000], got 2.5" in problem(integer, 2.5)
    assert "got 0" in problem(integer, 0)
    lst = Spec("initial_state", [0.0] * 4, "", length=4)
    assert validate(lst, (1, 2, 3, 4)) == [1.0, 2.0, 3.0, 4.0]
    for bad in ([0.0, 1.0], [0.0, 0.0, 0.0, math.nan], "0000", 4.0):
        assert problem(lst, bad).startswith("parameter 'initial_state' must be a list of 4 numbers, each finite")
    custom = Spec("regex", "", "", check=lambda v: "" if v != "(" else "missing )",
                  check_text="a valid regular expression")
    assert problem(custom, "(") == "parameter 'regex' must be a valid regular expression, got '(' (missing ))"
    assert problem(Spec("topics", None, "", type="str_list", nonempty=True, optional=True), None) == ""


def test_the_bounds_parameters_have_the_ranges_of_the_input_guard():
    specs = {s.name: s for s in bound_specs()}
    assert set(specs) == {f.name for f in dataclasses.fields(bounds.Bounds)}
    for name, s in specs.items():
        assert s.default == getattr(bounds.DEFAULT_BOUNDS, name) and s.read_only
        hi = {"max_speed": 1e3, "max_steering_rate": 1e4, "max_steering_angle": math.pi / 2, "workspace": 1e7}[name]
        for value in (-1.0, 0.0, 1e-9, 0.5 * hi, hi * (1 - 1e-12), hi, hi * (1 + 1e-12), math.inf, math.nan):
            expected = 0 < value < hi if name == "max_steering_angle" else 0 < value <= hi  # nan: False
            assert (problem(s, value) == "") == expected == bounds.bound_ok(name, value), (name, value)
    assert valid_text(specs["max_steering_angle"]) == "in (0, pi/2) rad"
    assert not bounds.bound_ok("max_speed", True)
    with pytest.raises(ValueError, match=r"max_speed must be in \(0, 1e3\] m/s, got -1"):
        bounds.Bounds(max_speed=-1.0).validate()


def test_gains_are_specs_validated_with_the_strategy_prefix():
    for name in registry.BUILTIN_STRATEGIES:
        cls = registry.strategy_class(name)
        specs = gain_specs(cls.Gains, name)
        assert [s.name for s in specs] == [f"{name}.{f}" for f in cls.Gains.__dataclass_fields__]
        defaults = validate_gains(name, cls.Gains, {s.name.split(".", 1)[1]: s.default for s in specs})
        assert defaults == cls.Gains()   # the declared defaults are valid and are the dataclass's
        for s in specs:
            assert not s.read_only and (s.kind != FLOAT_LIST or isinstance(s.default, list))
    with pytest.raises(ValueError, match=r"^approximate_linearization\.zeta must be finite, > 0, got -1\.0$"):
        validate_gains("approximate_linearization", registry.strategy_class("approximate_linearization").Gains,
                       {"zeta": -1.0})
    with pytest.raises(ValueError, match=r"k_a must be a number \(finite, > 0\), got 'fast'"):
        dfl = "dynamic_feedback_linearization"
        validate_gains(dfl, registry.strategy_class(dfl).Gains, {"k_a": "fast"})


def test_the_committed_strategy_files_are_the_generated_ones():
    assert params_cmd.stale_files(params_cmd.STRATEGY_PARAMS_DIR) == [], "run 'car params --write'"
    for name in registry.BUILTIN_STRATEGIES:
        data = yaml.safe_load((params_cmd.STRATEGY_PARAMS_DIR / f"{name}.yaml").read_text())
        values = data["controller"]["ros__parameters"]
        assert values.pop("strategy") == name
        assert values == {s.name: s.default for s in gain_specs(registry.strategy_class(name).Gains, name)}


def test_car_params_check_and_write(tmp_path, capsys):
    assert params_cmd.run(SimpleNamespace(write=True, check=False, dir=tmp_path)) == 0
    assert params_cmd.run(SimpleNamespace(write=False, check=True, dir=tmp_path)) == 0
    edited = tmp_path / "smooth_time_varying.yaml"
    edited.write_text(edited.read_text().replace("k_u1: 10.0", "k_u1: 11.0"))
    (tmp_path / "gone.yaml").write_text("{}\n")
    assert params_cmd.run(SimpleNamespace(write=False, check=True, dir=tmp_path)) == 1
    assert "smooth_time_varying.yaml, gone.yaml" in capsys.readouterr().out
    assert params_cmd.run(SimpleNamespace(write=False, check=False, dir=tmp_path)) == 0
    assert "--- smooth_time_varying.yaml\n" in capsys.readouterr().out


def test_every_node_parameter_default_is_valid_and_described():
    from car_bag.recorder_node import PARAMETERS as RECORDER
    from car_common.ros.params import descriptor
    from car_control.nodes.controller_params import controller_specs, discover_strategies
    from car_control.nodes.planner_node import parameter_table
    from car_sim.nodes.simulator_params import PARAMETERS as SIMULATOR

    for specs in (RECORDER, SIMULATOR, controller_specs(*discover_strategies()), parameter_table()):
        for s in specs:
            assert validate(s, s.default) == s.default, s.name
            d = descriptor(s)
            assert d.additional_constraints == valid_text(s) and d.description.endswith(f"Valid: {valid_text(s)}.")


def test_the_planner_ranges_are_the_ones_its_checks_accepted():
    """The planner's table (once hand-written ranges beside separate checks): each spec accepts
    exactly what the old check did, and refuses naming the parameter and its range."""
    from car_control.curves import curve_names
    from car_control.nodes.planner_node import parameter_table

    specs = {s.name: s for s in parameter_table()}
    assert all(not s.read_only for s in specs.values())
    cases = {
        "start_time": ([0.0, 0, 1e9], [-1e-12, math.nan, math.inf, True, "0"], "finite, >= 0 s"),
        "duration": ([1e-12, 10, 1e9], [0.0, -1.0, math.nan, math.inf], "finite, > 0 s"),
        "sample_period": ([1e-6, 0.001, 1.0, 1], [1e-6 * (1 - 1e-12), 0.0, 1.0 + 1e-12, math.nan], "in [1e-6, 1] s"),
        "wheelbase": ([1e-9, 1.0, 3], [0.0, -1.0, math.inf], "finite, > 0 m"),
        "reference_kind": (["trajectory", "path", "goal"], ["wish", "", 1.0], "one of trajectory, path, goal"),
        "direction": (["forward", "backward"], ["sideways", None], "one of forward, backward"),
        "curve": (curve_names(), ["spiral", ""], "one of " + ", ".join(curve_names())),
        "curve_params": (["", "{}", "{radius: 2.0}", '{"amplitude": 1}', "~"], ["{radius: 1", "[1, 2]", "3", 3.0],
                         "a YAML/JSON mapping name -> value"),
        "goal": ([[1.0, 2.0, 0.0], (1000, -1000, 7.0), [0, 0, 0]],
                 [[1.0, math.nan, 0.0], [1000.0 + 1e-9, 0.0, 0.0], [0.0, 0.0], [0.0] * 4, "000", [0.0, 0.0, math.inf]],
                 "a list of 3 numbers, each finite, |x|, |y| <= 1000 m (the workspace)"),
    }
    assert set(cases) == set(specs)
    for name, (good, bad, text) in cases.items():
        assert valid_text(specs[name]) == text, name
        for value in good:
            assert problem(specs[name], value) == "", (name, value)
        for value in bad:
            reason = problem(specs[name], value)
            assert reason.startswith(f"parameter '{name}' must be ") and text in reason, (name, value, reason)
    assert "(expected ',' or '}'" in problem(specs["curve_params"], "{radius: 1")   # YAML's reason, one line
    assert "workspace_bound" in problem(specs["goal"], [0.0, 1e300, 0.0])


class _Node:
    """Just what ParameterUpdates needs of a node: its two callbacks."""

    def add_on_set_parameters_callback(self, callback):
        self.on_set = callback

    def add_post_set_parameters_callback(self, callback):
        self.post_set = callback


def _param(name, value):
    return SimpleNamespace(name=name, value=value)


def test_on_set_checks_without_side_effects_and_post_set_applies():
    from car_common.ros.params import ParameterUpdates

    specs = [Spec("mode", "a", "", choices=("a", "b")), Spec("gain", 1.0, "", minimum=0.0, read_only=False),
             Spec("limit", 2.0, "", read_only=False)]
    applied = []

    def check(values, changed):
        if values["gain"] > values["limit"]:
            raise ValueError("parameters 'gain' and 'limit': gain must not exceed limit")
        return f"prepared {sorted(changed)}"

    node, refusals = _Node(), []
    updates = ParameterUpdates(node, specs, {"mode": "a", "gain": 1.0, "limit": 2.0}, check,
                               lambda values, changed, prepared: applied.append((values, prepared)), refusals.append)
    result = node.on_set([_param("mode", "b")])
    assert not result.successful and result.reason == "parameter 'mode' can only be set at start-up"
    result = node.on_set([_param("gain", -1)])
    assert not result.successful and result.reason == "parameter 'gain' must be finite, >= 0, got -1"
    result = node.on_set([_param("gain", 3)])
    assert not result.successful and "gain must not exceed limit" in result.reason
    node.post_set([_param("gain", 3)])    # rclpy never calls it after a refusal; nothing applies anyway
    assert applied == [] and updates.values["gain"] == 1.0
    assert node.on_set([_param("gain", 2), _param("use_sim_time", True)]).successful
    assert applied == [] and updates.values["gain"] == 1.0   # on-set changed nothing
    node.post_set([_param("gain", 2)])
    assert applied == [({"mode": "a", "gain": 2.0, "limit": 2.0}, "prepared ['gain']")]
    assert updates.values["gain"] == 2.0 and isinstance(updates.values["gain"], float)
    assert node.on_set([_param("use_sim_time", True)]).successful   # not ours: left to rclpy
    node.post_set([_param("use_sim_time", True)])
    assert len(applied) == 1
    assert refusals == ["parameter 'mode' can only be set at start-up", "parameter 'gain' must be finite, >= 0, got -1",
                        "parameters 'gain' and 'limit': gain must not exceed limit"]
