"""The loop's settings: one object, its defaults, its checks, and the schema the documents share."""

from __future__ import annotations

import dataclasses
import math

import pytest

from sbtwb_sim.capture import capture_config
from sbtwb_sim.errors import InputError
from sbtwb_sim.plant import BIKE_KEYS, BikeParameters, read_bike
from sbtwb_sim.schema import Key, Reader, check_keys
from sbtwb_sim.settings import (
    ANTI_WINDUP,
    DEFAULT_ANTI_WINDUP,
    SUPPLY_V,
    LoopSettings,
    check_supply,
)
from sbtwb_sim.sim.config import SimConfig
from sbtwb_sim.sim.scenario import build_config, config_tables


def test_defaults_are_the_papers_loop() -> None:
    loop = LoopSettings()
    assert (loop.loop_rate_hz, loop.physics_dt_s, loop.discretization) == (1000.0, 5e-4, "tustin")
    assert loop.supply_v == SUPPLY_V == 15.0 and loop.current_limit_a is None
    assert loop.anti_windup == DEFAULT_ANTI_WINDUP == "conditioning" and loop.model == "hinge"
    assert DEFAULT_ANTI_WINDUP in ANTI_WINDUP and loop.sensor.model == "ideal"
    assert SimConfig().loop == loop


def test_loop_fields_by_name_replace_those_of_the_loop() -> None:
    config = SimConfig(duration_s=2.0, supply_v=None, anti_windup="none")
    assert config.loop == LoopSettings(supply_v=None, anti_windup="none")
    changed = dataclasses.replace(config, current_limit_a=20.0, theta0_deg=1.0)
    assert changed.loop.current_limit_a == 20.0 and changed.loop.supply_v is None
    assert changed.theta0_deg == 1.0 and changed.duration_s == 2.0
    with pytest.raises(TypeError):
        SimConfig(no_such_field=1)


@pytest.mark.parametrize(
    ("changes", "key"),
    [
        ({"supply_v": 0.0}, "simulation.supply_v"),
        ({"anti_windup": "clamp"}, "simulation.anti_windup"),
        ({"current_limit_a": -1.0}, "bike.current_limit_a"),
        ({"current_limit_a": "20"}, "bike.current_limit_a"),
        ({"physics_dt_s": 0.0003}, "simulation.physics_dt_s"),
    ],
)
def test_loop_settings_check_themselves(changes: dict[str, object], key: str) -> None:
    with pytest.raises(InputError) as info:
        LoopSettings(**changes)  # type: ignore[arg-type]
    assert info.value.key == key


def test_supply_check_maps_unlimited_and_rejects_the_rest() -> None:
    assert check_supply(12.0) == 12.0 and check_supply(None) is None
    assert check_supply(math.inf) is None
    for bad in (0.0, -1.0, math.nan, "15"):
        with pytest.raises(InputError):
            check_supply(bad)


def test_capture_config_carries_the_current_limit() -> None:
    config = capture_config(1.0, 12.0, 2.0, anti_windup="none", current_limit_a=10.0)
    assert config.loop == LoopSettings(supply_v=12.0, anti_windup="none", current_limit_a=10.0)
    assert (config.theta0_deg, config.duration_s) == (1.0, 2.0)


def test_config_tables_rebuild_the_same_config() -> None:
    config = SimConfig(duration_s=3.0, theta0_deg=0.5, supply_v=None, current_limit_a=20.0)
    assert build_config(config_tables(config), 20.0) == config


def test_bike_table_gives_parameters_and_the_current_limit() -> None:
    params, limit = read_bike({"m1": 11, "current_limit_a": 20.0}, file="f.toml", where="bike")
    assert params == dataclasses.replace(BikeParameters(), m1=11.0) and limit == 20.0
    assert isinstance(params.m1, float) and "current_limit_a" in BIKE_KEYS
    with pytest.raises(InputError) as info:
        read_bike({"m1": -1.0}, file="f.toml", where="bike")
    assert info.value.one_line() == "f.toml: bike.m1 = -1.0: must be finite and positive"


def test_schema_pieces_name_file_key_and_value() -> None:
    with pytest.raises(InputError) as info:
        check_keys({"a": 1, "b": 2}, ("a",), "f.toml", "t")
    assert info.value.one_line() == "f.toml: t.b = 2: unknown key (known in [t]: a)"
    key = Key("x", "float", 0.0, 1.0, lo_open=True)
    assert key.check(1, "t.x") == 1.0 and key.range_text() == "> 0 and <= 1"
    reader = Reader({"n": 0, "z": 1}, "f.toml", "t", " (see README)")
    with pytest.raises(InputError) as info:
        reader.integer("n", 1)
    assert info.value.one_line() == "f.toml: t.n = 0: must be an integer >= 1"
    with pytest.raises(InputError) as info:
        reader.done()
    assert info.value.one_line() == "f.toml: t.z = 1: unknown key (see README)"
