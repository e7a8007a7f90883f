"""Bad scenario files: a one-line InputError naming the file, the key and the value; exit 2."""

from __future__ import annotations

from pathlib import Path

import pytest

from sbtwb_sim.cli import main
from sbtwb_sim.errors import InputError
from sbtwb_sim.sim.scenario import load_scenario

HEAD = '[scenario]\ncontrollers = ["paper_dpp4"]\n'

# (file text, the dotted key the error must name, the value it must show or None)
BAD: list[tuple[str, str, str | None]] = [
    ("[scenario]\n", "scenario.controllers", None),
    ("[scenario]\ncontrollers = []\n", "scenario.controllers", "[]"),
    ('[scenario]\ncontrollers = "paper_dpp4"\n', "scenario.controllers", "'paper_dpp4'"),
    ("[scenario]\ncontrollers = [4]\n", "scenario.controllers.0", "4"),
    ('[scenario]\ncontrollers = ["no/such.toml"]\n', "scenario.controllers.0", "'no/such.toml'"),
    (HEAD + 'colour = "red"\n', "scenario.colour", "'red'"),
    (HEAD + 'params = "missing.toml"\n', "scenario.params", "'missing.toml'"),
    (HEAD + "[simulaton]\nduration_s = 1.0\n", "simulaton", None),
    (HEAD + "[simulation]\nduration = 1.0\n", "simulation.duration", "1.0"),
    (HEAD + "[simulation]\nduration_s = -1.0\n", "simulation.duration_s", "-1.0"),
    (HEAD + "[simulation]\nduration_s = 0\n", "simulation.duration_s", "0"),
    (HEAD + '[simulation]\nduration_s = "5"\n', "simulation.duration_s", "'5'"),
    (HEAD + "[simulation]\nduration_s = nan\n", "simulation.duration_s", "nan"),
    (HEAD + "[simulation]\ntheta0_deg = true\n", "simulation.theta0_deg", "True"),
    (HEAD + "[simulation]\ntheta0_deg = 35.0\n", "simulation.theta0_deg", "35.0"),
    (
        HEAD + "[simulation]\ntheta0_deg = 10.0\nfall_limit_deg = 10.0\n",
        "simulation.theta0_deg",
        "10.0",
    ),
    (HEAD + "[simulation]\nloop_rate_hz = 0.5\n", "simulation.loop_rate_hz", "0.5"),
    (HEAD + '[simulation]\ndiscretization = "euler"\n', "simulation.discretization", "'euler'"),
    (HEAD + "[simulation]\nphysics_dt_s = 0.0003\n", "simulation.physics_dt_s", "0.0003"),
    (HEAD + "[simulation]\nphysics_dt_s = 0.002\n", "simulation.physics_dt_s", "0.002"),
    (HEAD + "[simulation]\ndelay_samples = 2\n", "simulation.delay_samples", "2"),
    (HEAD + "[simulation]\ndelay_samples = 1.0\n", "simulation.delay_samples", "1.0"),
    (HEAD + "[simulation]\nsupply_v = 0\n", "simulation.supply_v", "0"),
    (HEAD + "[simulation]\nsupply_v = -15.0\n", "simulation.supply_v", "-15.0"),
    (HEAD + '[simulation]\nsupply_v = "none"\n', "simulation.supply_v", "'none'"),
    (HEAD + "[simulation]\nsupply_v = -inf\n", "simulation.supply_v", "-inf"),
    (HEAD + "[simulation]\nfall_limit_deg = 90.0\n", "simulation.fall_limit_deg", "90.0"),
    (HEAD + "[simulation]\nsettle_band_deg = 0.0\n", "simulation.settle_band_deg", "0.0"),
    (HEAD + "[simulation]\nsettle_hold_s = 6.0\n", "simulation.settle_hold_s", "6.0"),
    (HEAD + "[simulation]\nseed = -1\n", "simulation.seed", "-1"),
    (HEAD + "[simulation]\nseed = 1.5\n", "simulation.seed", "1.5"),
    (HEAD + '[sensor]\nmodel = "lidar"\n', "sensor.model", "'lidar'"),
    (HEAD + "[sensor]\ngyro_noise_rad_s = -0.1\n", "sensor.gyro_noise_rad_s", "-0.1"),
    (HEAD + "[sensor]\nfilter_time_constant_s = 0\n", "sensor.filter_time_constant_s", "0"),
    (HEAD + "[sensor]\nencoder_ppr = 0\n", "sensor.encoder_ppr", "0"),
    (HEAD + "[sensor]\nencoder_ppr = 99.5\n", "sensor.encoder_ppr", "99.5"),
    (HEAD + "[sensor]\nnoise = 1\n", "sensor.noise", "1"),
    ("push = 3\n" + HEAD, "push", "3"),
    (HEAD + "[push]\ntime_s = 1.0\n", "push", None),
    (HEAD + "[[push]]\ntime_s = 1.0\nforce_n = 5.0\nduration_s = 0.1\n", "push.0.height_m", None),
    (
        HEAD + "[[push]]\ntime_s = 1.0\nforce_n = 5.0\nduration_s = 0.1\nheight_m = 0.4\nfoo = 1\n",
        "push.0.foo",
        "1",
    ),
    (
        HEAD + '[[push]]\ntime_s = 1.0\nforce_n = "ten"\nduration_s = 0.1\nheight_m = 0.4\n',
        "push.0.force_n",
        "'ten'",
    ),
    (
        HEAD + "[[push]]\ntime_s = 9.0\nforce_n = 5.0\nduration_s = 0.1\nheight_m = 0.4\n",
        "push.0.time_s",
        "9.0",
    ),
    (
        HEAD + "[[push]]\ntime_s = 1.0\nforce_n = 5.0\nduration_s = 0.0\nheight_m = 0.4\n",
        "push.0.duration_s",
        "0.0",
    ),
    (
        HEAD + "[[wind]]\nstart_s = 99.0\nstop_s = 100.0\nforce_n = 1.0\nheight_m = 0.3\n",
        "wind.0.start_s",
        "99.0",
    ),
    (
        HEAD + "[[load]]\nmass_kg = 1.0\nheight_m = 0.3\nadd_s = 99.0\n",
        "load.0.add_s",
        "99.0",
    ),
    (
        HEAD + "[[wind]]\nstart_s = 2.0\nstop_s = 1.0\nforce_n = 1.0\nheight_m = 0.3\n",
        "wind.0.stop_s",
        "1.0",
    ),
    (
        HEAD + "[[wind]]\nstart_s = 1.0\nstop_s = 2.0\nforce_n = 1.0\nheight_m = -0.3\n",
        "wind.0.height_m",
        "-0.3",
    ),
    (HEAD + "[[load]]\nmass_kg = 0.0\nheight_m = 0.4\nadd_s = 1.0\n", "load.0.mass_kg", "0.0"),
    (
        HEAD + "[[load]]\nmass_kg = 1.0\nheight_m = 0.4\nadd_s = 2.0\nremove_s = 1.0\n",
        "load.0.remove_s",
        "1.0",
    ),
    (
        HEAD + "[[load]]\nmass_kg = 1.0\nheight_m = 0.4\nadd_s = 2.0\noffset_m = 9.0\n",
        "load.0.offset_m",
        "9.0",
    ),
    (HEAD + '[sweep]\nkey = "push.0.force_n"\nvalues = [1.0]\n', "sweep.key", "'push.0.force_n'"),
    (
        HEAD + '[sweep]\nkey = "simulation.speed"\nvalues = [1.0]\n',
        "sweep.key",
        "'simulation.speed'",
    ),
    (HEAD + '[sweep]\nkey = "scenario.name"\nvalues = ["a"]\n', "sweep.key", "'scenario.name'"),
    (HEAD + '[sweep]\nkey = "simulation.theta0_deg"\nvalues = []\n', "sweep.values", "[]"),
    (HEAD + '[sweep]\nkey = "simulation.theta0_deg"\n', "sweep.values", None),
    (
        HEAD + '[sweep]\nkey = "simulation.theta0_deg"\nvalues = [1.0, 45.0]\n',
        "simulation.theta0_deg",
        "45.0",
    ),
    (
        HEAD + '[sweep]\nkey = "simulation.theta0_deg"\nvalues = [1.0]\nstep = 2\n',
        "sweep.step",
        "2",
    ),
]


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "bad.toml"
    path.write_text(text, encoding="utf-8")
    return path


@pytest.mark.parametrize(("text", "key", "value"), BAD)
def test_bad_file_names_file_key_and_value(
    tmp_path: Path, text: str, key: str, value: str | None
) -> None:
    path = _write(tmp_path, text)
    with pytest.raises(InputError) as info:
        load_scenario(path)
    err = info.value
    line = err.one_line()
    assert "\n" not in line
    assert err.file == str(path)
    assert err.key == key, line
    assert line.startswith(f"{path}: {key}")
    if value is not None:
        assert f"= {value}:" in line, line


def test_invalid_toml_names_the_file(tmp_path: Path) -> None:
    path = _write(tmp_path, "[scenario\n")
    with pytest.raises(InputError, match="not valid TOML") as info:
        load_scenario(path)
    assert info.value.file == str(path)


def test_unknown_scenario_name_lists_the_available_ones() -> None:
    with pytest.raises(InputError, match="paper_initial_tilt"):
        load_scenario("no_such_scenario")


@pytest.mark.parametrize(("text", "key", "value"), BAD[::6])
def test_cli_exits_2_with_one_line(
    tmp_path: Path, capsys, text: str, key: str, value: str | None
) -> None:
    path = _write(tmp_path, text)
    assert main(["run", str(path), "--json"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and key in lines[0] and str(path) in lines[0]


def test_cli_bad_controller_and_seed(tmp_path: Path, capsys) -> None:
    path = _write(tmp_path, '[scenario]\ncontrollers = ["paper_nope"]\n')
    assert main(["run", str(path)]) == 2
    err = capsys.readouterr().err
    assert "scenario.controllers.0 = 'paper_nope'" in err and str(path) in err
    assert main(["run", "push", "--controller", "nope"]) == 2
    assert "--controller = 'nope'" in capsys.readouterr().err
    assert main(["run", "push", "--seed", "-3"]) == 2
    assert "--seed = -3" in capsys.readouterr().err
    assert main(["run", "push", "--spawn"]) == 2
    assert "--spawn" in capsys.readouterr().err
