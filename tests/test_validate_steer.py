"""``sbtwb validate-model --model steer``: the front end, against a stand-in for the MuJoCo side.

The stand-in is the benchmark itself evaluated at a scaled speed (``eigenvalues(b, k v)``, in a
shuffled order): its weave and capsize speeds are then exactly the benchmark's divided by ``k``
(Meijaard et al. 2007, Table 2(a): 4.29238253634111 and 6.02426201538837 m/s), whatever this code
computes, and a scale of 0.3 % passes the 2 % acceptance while 5 % fails it.
"""

from __future__ import annotations

import json
import sys
import types

import numpy as np
import pytest

from sbtwb_sim.bicycle import eigenvalues, load_bicycle
from sbtwb_sim.bicycle.benchmark import benchmark_path
from sbtwb_sim.cli import main
from sbtwb_sim.validation.steer_report import (
    DEFAULT_SPEEDS_M_S,
    compare_steer,
    match_eigenvalues,
    pair_error,
)

WEAVE = 4.29238253634111  # Meijaard et al. 2007, Table 2(a)
CAPSIZE = 6.02426201538837  # Meijaard et al. 2007, Table 2(a)


def _stand_in(scale: float):
    def mujoco_eigenvalues(bicycle, speed_m_s: float) -> np.ndarray:
        return eigenvalues(bicycle, scale * speed_m_s)[[2, 0, 3, 1]]

    return mujoco_eigenvalues


@pytest.fixture
def fake_mujoco(monkeypatch):
    """Install ``sbtwb_sim.validation.steer`` as a stand-in with a settable speed scale."""
    module = types.ModuleType("sbtwb_sim.validation.steer")
    module.scale = 1.003
    module.calls = []

    def mujoco_eigenvalues(bicycle, speed_m_s):
        module.calls.append(speed_m_s)
        return _stand_in(module.scale)(bicycle, speed_m_s)

    module.mujoco_eigenvalues = mujoco_eigenvalues
    monkeypatch.setitem(sys.modules, "sbtwb_sim.validation.steer", module)
    return module


def test_default_speeds_every_half_metre_per_second() -> None:
    assert DEFAULT_SPEEDS_M_S == tuple(0.5 * i for i in range(21))
    assert DEFAULT_SPEEDS_M_S[-1] == 10.0


def test_matching_undoes_any_order() -> None:
    ref = np.array([-5.0, -1.0 - 3.0j, -1.0 + 3.0j, 0.2])
    got = ref[[3, 1, 0, 2]] * 1.001
    np.testing.assert_array_equal(match_eigenvalues(got, ref), ref * 1.001)
    assert pair_error(0.01, 0.0) == pytest.approx(0.01)  # near zero: judged absolutely
    assert pair_error(10.2, 10.0) == pytest.approx(0.02)


def test_scaled_speed_passes_and_finds_the_scaled_crossings() -> None:
    bike = load_bicycle()
    result = compare_steer(bike, (0.0, 3.0, 5.0, 7.0), mujoco_eigenvalues=_stand_in(1.003))
    assert result["ok"]
    assert result["weave_speed_m_s"]["benchmark"] == pytest.approx(WEAVE, abs=1e-8)
    assert result["capsize_speed_m_s"]["benchmark"] == pytest.approx(CAPSIZE, abs=1e-8)
    assert result["weave_speed_m_s"]["mujoco"] == pytest.approx(WEAVE / 1.003, abs=1e-4)
    assert result["capsize_speed_m_s"]["mujoco"] == pytest.approx(CAPSIZE / 1.003, abs=1e-4)
    five = result["speeds"][2]
    assert five["speed_m_s"] == 5.0
    # paired with its partner despite the shuffle: the castering root beside -14.078... (Table 2)
    assert five["benchmark_eigenvalues"][0] == pytest.approx([-14.07838969279822, 0.0], abs=1e-10)
    assert five["mujoco_eigenvalues"][0][0] < -14.0


def test_five_percent_off_fails() -> None:
    result = compare_steer(load_bicycle(), (2.0, 6.0), mujoco_eigenvalues=_stand_in(1.05))
    assert not result["ok"]
    assert not result["weave_speed_m_s"]["ok"] and not result["capsize_speed_m_s"]["ok"]
    assert result["weave_speed_m_s"]["rel_error"] == pytest.approx(1 - 1 / 1.05, abs=1e-4)


def test_command_json_has_the_issue_keys(fake_mujoco, capsys, tmp_path) -> None:
    png = tmp_path / "locus.png"
    code = main(
        ["validate-model", "--model", "steer", "--speeds", "1,4.5,8", "--json", "--png", str(png)]
    )
    out = json.loads(capsys.readouterr().out)
    assert code == 0
    assert [row["speed_m_s"] for row in out["speeds"]] == [1.0, 4.5, 8.0]
    for row in out["speeds"]:
        assert len(row["mujoco_eigenvalues"]) == len(row["benchmark_eigenvalues"]) == 4
        assert all(len(pair) == 2 for pair in row["mujoco_eigenvalues"])
    for key in ("weave_speed_m_s", "capsize_speed_m_s"):
        assert set(out[key]) >= {"mujoco", "benchmark"}
    assert png.read_bytes().startswith(b"\x89PNG")


def test_command_exits_1_when_off(fake_mujoco, capsys) -> None:
    fake_mujoco.scale = 1.05
    assert main(["validate-model", "--model", "steer", "--speeds", "3,6"]) == 1
    assert "FAIL" in capsys.readouterr().out


def test_command_default_speeds_and_table(fake_mujoco, capsys) -> None:
    assert main(["validate-model", "--model", "steer"]) == 0
    out = capsys.readouterr().out
    assert "PASS" in out and "weave speed" in out
    assert set(DEFAULT_SPEEDS_M_S) <= set(fake_mujoco.calls)


def _bad_file(tmp_path, old: str, new: str):
    path = tmp_path / "bad.toml"
    path.write_text(benchmark_path().read_text().replace(old, new))
    return path


@pytest.mark.parametrize(
    "old,new,shown",
    [
        ("mB = 85.0", "mB = -85.0", "mB = -85.0"),
        ("IBxz = 2.4", "IBxz = 6.0", "IBxz = 6.0"),
        ("lam = 0.3141592653589793", "lam = 1.6", "lam = 1.6"),
        ("c = 0.08", "c = -1.2", "c = -1.2"),
    ],
    ids=["negative mass", "not positive definite", "tilt", "trail"],
)
def test_bad_parameter_file_exits_2_with_one_line(
    fake_mujoco, capsys, tmp_path, old, new, shown
) -> None:
    path = _bad_file(tmp_path, old, new)
    assert main(["validate-model", "--model", "steer", "--params", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"{path}: {shown}: " in err[0], err
    assert fake_mujoco.calls == []


@pytest.mark.parametrize(
    "argv,shown",
    [
        (["--model", "steer", "--speeds", "1,fast"], "--speeds = '1,fast'"),
        (["--model", "steer", "--speeds", "-1"], "--speeds = '-1'"),
        (["--model", "steer", "--speeds", "nan"], "--speeds = 'nan'"),
        (["--speeds", "1,2"], "--speeds = '1,2'"),
        (["--speeds", ""], "--speeds = ''"),
        (["--model", "steer", "--speeds", ""], "--speeds = ''"),
        (["--model", "wheels", "--png", "x.png"], "--png = 'x.png'"),
        (["--model", "steer", "--write-model"], "--write-model"),
    ],
)
def test_bad_options_exit_2(fake_mujoco, capsys, argv, shown) -> None:
    assert main(["validate-model", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and shown in err[0], err
    assert fake_mujoco.calls == []


@pytest.mark.slow
def test_the_real_steer_model_passes(capsys) -> None:
    """The whole acceptance on the MuJoCo ``steer`` model (once it is there): the default 21
    speeds within 2 % of Table 2's benchmark, weave and capsize speeds within 2 %."""
    pytest.importorskip("sbtwb_sim.validation.steer")
    assert main(["validate-model", "--model", "steer", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert [row["speed_m_s"] for row in out["speeds"]] == list(DEFAULT_SPEEDS_M_S)
    assert out["weave_speed_m_s"]["mujoco"] == pytest.approx(WEAVE, rel=0.02)
    assert out["capsize_speed_m_s"]["mujoco"] == pytest.approx(CAPSIZE, rel=0.02)
