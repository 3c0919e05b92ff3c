"""car list -v / car list keys: every key --set accepts, with type, default, valid range and meaning."""
from __future__ import annotations

from car_tools import cli
from car_tools.list_cmd import key_rows
from car_tools.scenario import load_scenario
from car_tools.scenario_schema import SCHEMA, settable_keys


def test_rows_cover_every_settable_key():
    rows = key_rows()
    assert {r[0] for r in rows} == {k for k, _, _ in settable_keys()}
    by_key = {r[0]: r for r in rows}
    assert by_key["duration"][1:3] == ("float", "required")
    assert by_key["control_period"][1:3] == ("float", "0.001")
    assert by_key["vehicle.substeps"][1:3] == ("int", "4")
    assert by_key["initial_state"][1] == "list[4..9]"   # 4, or 4 + N with N trailers
    assert by_key["vehicle.trailers"][1] == "list[0..5]"
    assert by_key["vehicle.noise.seed"][2] == "-"  # optional, no value
    assert "rear_drive" in by_key["vehicle.model"][3]  # the choices are named
    assert "dynamic_feedback_linearization" in by_key["strategy.name"][3]
    assert all(r[4] for r in rows)  # every key has a meaning
    assert not any(SCHEMA.get(r[0]) is not None and SCHEMA[r[0]].kind == "mapping" for r in rows)


def test_listed_keys_are_accepted_by_set():
    load_scenario("default", ["control_period=0.002", "vehicle.substeps=2", "initial_state=[0,1,0,0]",
                              "vehicle.actuators.speed_limit=2.0"])


def test_cli_list_verbose_and_keys(capsys):
    assert cli.main(["list", "-v"]) == 0
    out = capsys.readouterr().out
    assert "strategies:" in out and "scenario keys" in out
    assert cli.main(["list", "keys"]) == 0
    lines = capsys.readouterr().out.splitlines()
    header = next(line for line in lines if line.strip().startswith("KEY"))
    assert header.split()[:3] == ["KEY", "TYPE", "DEFAULT"]
    duration = next(line for line in lines if line.split()[:1] == ["duration"])
    assert duration.split()[1:3] == ["float", "required"] and "run length in sim time" in duration
    assert "strategies:" not in "\n".join(lines)
