"""Scenario files: the shipped ones parse into the experiments they describe; sweeps expand."""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest

from sbtwb_sim.paths import scenarios_dir
from sbtwb_sim.plant import BikeParameters
from sbtwb_sim.riding import RideSettings
from sbtwb_sim.sim.config import LoopSettings, SensorConfig, SimConfig
from sbtwb_sim.sim.scenario import KEYS, available, load_scenario
from sbtwb_sim.wheel_parameters import WheelParameters

SHIPPED = [
    "paper_initial_tilt",
    "initial_tilt_15v",
    "push",
    "side_wind",
    "load_change",
    "sensor_noise",
    "push_sweep",
]


def test_every_documented_scenario_is_shipped() -> None:
    assert set(SHIPPED) <= set(available())


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_scenarios_parse(name: str) -> None:
    scenario = load_scenario(name)
    assert scenario.name == name
    assert scenario.description
    assert scenario.controllers
    assert scenario.text == (scenarios_dir() / f"{name}.toml").read_text(encoding="utf-8")
    assert all(isinstance(v.config, SimConfig) for v in scenario.variants)


def test_paper_initial_tilt_is_the_papers_setting() -> None:
    cfg = load_scenario("paper_initial_tilt").config
    assert math.radians(cfg.theta0_deg) == pytest.approx(math.pi / 180, rel=1e-15)
    assert cfg.loop.supply_v is None  # "unlimited": the paper's ideal actuator
    assert cfg.loop.sensor.model == "ideal"
    assert not (cfg.pushes or cfg.winds or cfg.loads)


def test_15v_scenario_differs_only_by_the_supply() -> None:
    paper = load_scenario("paper_initial_tilt").config
    limited = load_scenario("initial_tilt_15v").config
    assert limited.loop.supply_v == 15.0
    assert limited == SimConfig(**{**paper.__dict__, "supply_v": 15.0})


def test_disturbance_scenarios_hold_their_disturbance() -> None:
    assert load_scenario("push").config.pushes[0].force_n == 5.0
    wind = load_scenario("side_wind").config.winds[0]
    assert (wind.start_s, wind.stop_s, wind.force_n) == (1.0, 4.0, 2.0)
    load = load_scenario("load_change").config.loads[0]
    assert (load.mass_kg, load.add_s, load.remove_s, load.offset_m) == (2.0, 1.0, 4.0, 0.02)
    assert load_scenario("sensor_noise").config.loop.sensor.model == "imu"


def _write(tmp_path: Path, text: str, name: str = "s.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_defaults_fill_missing_keys(tmp_path: Path) -> None:
    path = _write(tmp_path, '[scenario]\ncontrollers = ["paper_dpp4"]\n')
    scenario = load_scenario(path)
    assert scenario.name == "s"
    assert scenario.config == SimConfig()
    assert scenario.params is None


def test_every_simconfig_key_is_reachable(tmp_path: Path) -> None:
    text = """
[scenario]
controllers = ["paper_dpp4"]
[simulation]
duration_s = 2.0
theta0_deg = -2.5
loop_rate_hz = 500
discretization = "zoh"
physics_dt_s = 0.001
delay_samples = 1
supply_v = 12
fall_limit_deg = 20.0
settle_band_deg = 0.2
settle_hold_s = 0.25
seed = 7
[sensor]
model = "imu"
gyro_noise_rad_s = 0.01
gyro_bias_rad_s = -0.003
accel_noise_m_s2 = 0.5
filter_time_constant_s = 0.2
encoder_ppr = 400
imu_height_m = 0.1
[[push]]
time_s = 0.5
force_n = -3.0
duration_s = 0.05
height_m = 0.45
[[wind]]
start_s = 0.2
stop_s = 9.0
force_n = 1.5
height_m = 0.3
[[load]]
mass_kg = 1.0
height_m = 0.5
add_s = 0.1
[[load]]
mass_kg = 0.5
height_m = 0.2
add_s = 0.3
remove_s = 1.5
offset_m = -0.01
"""
    cfg = load_scenario(_write(tmp_path, text)).config
    assert cfg.duration_s == 2.0 and cfg.theta0_deg == -2.5 and cfg.loop.loop_rate_hz == 500.0
    assert (
        cfg.loop.discretization == "zoh"
        and cfg.loop.physics_dt_s == 0.001
        and cfg.loop.delay_samples == 1
    )
    assert cfg.loop.supply_v == 12.0 and cfg.fall_limit_deg == 20.0 and cfg.settle_band_deg == 0.2
    assert cfg.settle_hold_s == 0.25 and cfg.seed == 7
    assert cfg.loop.sensor == SensorConfig("imu", 0.01, -0.003, 0.5, 0.2, 400, 0.1)
    assert cfg.pushes[0].height_m == 0.45 and cfg.winds[0].stop_s == 9.0
    assert cfg.loads[0].remove_s is None and cfg.loads[0].offset_m == 0.0
    assert cfg.loads[1].remove_s == 1.5 and cfg.loads[1].offset_m == -0.01
    # every field of SimConfig, LoopSettings and SensorConfig has its key in the format
    # (the loop's sensor is the [sensor] table, its current limit [bike] current_limit_a)
    tables = {"sensor", "wheels", "ride", "pushes", "winds", "loads", "faults", "battery"}
    sim_keys = {k.name for k in KEYS["simulation"]} | tables | {"current_limit_a"}
    fields = set(SimConfig.__dataclass_fields__) - {"loop"}
    assert sim_keys == fields | set(LoopSettings.__dataclass_fields__)
    assert {k.name for k in KEYS["sensor"]} == set(SensorConfig.__dataclass_fields__)
    assert {k.name for k in KEYS["wheels"]} == set(WheelParameters.__dataclass_fields__)
    assert {k.name for k in KEYS["ride"]} == set(RideSettings.__dataclass_fields__)


@pytest.mark.parametrize("written", ['"unlimited"', "inf", "+inf"])
def test_unlimited_supply_spellings(tmp_path: Path, written: str) -> None:
    path = _write(
        tmp_path, f'[scenario]\ncontrollers = ["x"]\n[simulation]\nsupply_v = {written}\n'
    )
    assert load_scenario(path).config.loop.supply_v is None


def test_sweep_expands_one_variant_per_value() -> None:
    scenario = load_scenario("push_sweep")
    forces = [v.config.pushes[0].force_n for v in scenario.variants]
    assert forces == [float(x) for x in scenario.sweep_values]
    assert all(v.sweep_key == "push.0.force_n" for v in scenario.variants)
    # nothing else changes between variants
    first = scenario.variants[0].config
    for v in scenario.variants[1:]:
        assert v.config.pushes[0].time_s == first.pushes[0].time_s
        assert v.config.duration_s == first.duration_s
    assert scenario.variants[2].label == f"push.0.force_n={scenario.sweep_values[2]}"


def test_sweep_over_a_simulation_key_with_unlimited(tmp_path: Path) -> None:
    text = (
        '[scenario]\ncontrollers = ["paper_dpp4"]\n'
        '[sweep]\nkey = "simulation.supply_v"\nvalues = [6.0, 15, "unlimited"]\n'
    )
    scenario = load_scenario(_write(tmp_path, text))
    assert [v.config.loop.supply_v for v in scenario.variants] == [6.0, 15.0, None]


def test_seed_override_and_seed_sweep(tmp_path: Path) -> None:
    scenario = load_scenario("sensor_noise")
    assert scenario.config.seed == 1
    assert scenario.with_seed(42).config.seed == 42
    assert scenario.with_seed(42).config.loop.sensor == scenario.config.loop.sensor
    text = '[scenario]\ncontrollers = ["x"]\n[sweep]\nkey = "simulation.seed"\nvalues = [3, 4]\n'
    swept = load_scenario(_write(tmp_path, text)).with_seed(99)
    assert [v.config.seed for v in swept.variants] == [3, 4]


def test_params_and_controller_paths_are_relative_to_the_file(tmp_path: Path) -> None:
    sub = tmp_path / "exp"
    sub.mkdir()
    (sub / "bike.toml").write_text("[bike]\nm1 = 12.0\n", encoding="utf-8")
    ctrl = (Path(__file__).parents[1] / "controllers" / "paper_dpp4.toml").read_text()
    (sub / "mine.toml").write_text(ctrl, encoding="utf-8")
    path = _write(
        sub,
        '[scenario]\ncontrollers = ["paper_r15", "mine.toml"]\nparams = "bike.toml"\n',
    )
    scenario = load_scenario(path)
    assert scenario.params == BikeParameters(m1=12.0)
    assert scenario.controllers[0] == "paper_r15"
    assert Path(scenario.controllers[1]) == sub / "mine.toml"


def test_readme_documents_every_key() -> None:
    readme = (scenarios_dir() / "README.md").read_text(encoding="utf-8")
    for table, keys in KEYS.items():
        assert re.search(rf"`\[+{table}\]+`", readme), table
        for key in keys:
            assert f"| `{key.name}` |" in readme, (table, key.name)
    for key in ("name", "description", "controllers", "params", "key", "values"):
        assert f"| `{key}` |" in readme
    assert '"unlimited"' in readme
    for name in SHIPPED:
        assert f"`{name}.toml`" in readme
