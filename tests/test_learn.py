"""``sbtwb learn``: the spec's errors, a tiny seeded search, the controller file it writes.

Expectations: the spec format of docs/envs.md; the learned controller must act in the loop as
the policy acted in the environment (the same voltage from the same measurement: U = supply M/s
y, clipped to the supply); a seeded search is repeatable.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sbtwb_sim import controllers
from sbtwb_sim.cli import main
from sbtwb_sim.envs import BalanceEnv
from sbtwb_sim.errors import InputError
from sbtwb_sim.learn import learn, load_spec, policy_controller

TINY = """
[learn]
name = "tiny"
seed = 3
iterations = 2
directions = 2
top_directions = 1
episodes = 1
time_budget_s = 60

[env]
episode_s = 0.1
initial_tilt_deg = [1.0, 2.0]
"""


def _spec(tmp_path: Path, text: str = TINY) -> Path:
    path = tmp_path / "tiny.toml"
    path.write_text(text, encoding="utf-8")
    return path


@pytest.mark.parametrize(
    ("edit", "key"),
    [
        (("iterations = 2", "iterations = 0"), "learn.iterations"),
        (("top_directions = 1", "top_directions = 5"), "learn.top_directions"),
        (("seed = 3", "seed = 3\nbogus = 1"), "learn.bogus"),
        (("[env]", "[envs]"), "envs"),
    ],
)
def test_spec_errors_name_file_and_key(tmp_path: Path, edit: tuple[str, str], key: str) -> None:
    path = _spec(tmp_path, TINY.replace(*edit))
    with pytest.raises(InputError) as info:
        load_spec(path)
    assert info.value.key == key and info.value.file == str(path)


def test_a_seeded_search_is_repeatable(tmp_path: Path) -> None:
    spec = load_spec(_spec(tmp_path))
    first, second = learn(spec), learn(spec)
    assert np.array_equal(first.gain, second.gain)
    assert np.any(first.gain != 0.0)  # it moved from zero
    assert len(first.returns) == 2


def test_the_controller_gives_the_policys_voltage(tmp_path: Path) -> None:
    spec = load_spec(_spec(tmp_path))
    gain, scale = np.array([0.4, 0.3, 0.1]), np.array(spec.observation_scale)
    system = policy_controller(gain, scale, 15.0)
    env = BalanceEnv(initial_tilt_deg=1.5, episode_s=0.1)
    obs, _ = env.reset(seed=0)
    action = float(np.clip(gain @ (obs[:3] / scale), -1.0, 1.0))
    obs, *_ = env.step(np.array([action]))
    expected = min(15.0, max(-15.0, 15.0 * action))
    assert obs[3] == pytest.approx(expected, abs=1e-12)
    d = np.asarray(system.D).ravel()
    assert d == pytest.approx(15.0 * gain / scale)


def test_learn_command_writes_a_controller_and_its_curve(tmp_path: Path) -> None:
    path = _spec(tmp_path, TINY.replace("iterations = 2", "iterations = 1"))
    out = tmp_path / "learned.toml"
    assert main(["learn", str(path), "--out", str(out)]) == 0
    spec = controllers.load_spec(str(out))
    assert tuple(spec.inputs) == ("tilt", "tilt_rate", "wheel_speed")
    assert (tmp_path / "learned_learning.png").stat().st_size > 0
