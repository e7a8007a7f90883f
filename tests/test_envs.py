"""``sbtwb/Balance-v0``: Gymnasium's checker, the options' errors, the action box, the wrappers.

Expectations from Gymnasium's API conventions (``check_env`` without warnings) and from physics:
a bicycle left unpowered from a tilt falls (the upright is unstable), one under a designed
controller through ``ResidualAction`` with a zero residual does not.
"""

from __future__ import annotations

import os
import subprocess
import sys
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import sbtwb_sim.envs  # noqa: F401  (registers sbtwb/Balance-v0)
from sbtwb_sim.envs import BalanceEnv, RawVoltage, ResidualAction
from sbtwb_sim.errors import InputError

SRC = Path(__file__).resolve().parent.parent / "src"


@pytest.mark.parametrize("model", ["hinge", "wheels"])
def test_check_env_passes_without_warnings(model: str) -> None:
    env = gym.make("sbtwb/Balance-v0", model=model, episode_s=0.05)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped, skip_render_check=True)
    env.close()


@pytest.mark.slow
def test_check_env_with_its_render_modes_in_a_process_with_egl(tmp_path: Path) -> None:
    """The full check (render modes included) needs an OpenGL backend: EGL, in a fresh process
    (MUJOCO_GL is read when mujoco is imported)."""
    probe = (
        "import mujoco\n"
        "m = mujoco.MjModel.from_xml_string('<mujoco><worldbody/></mujoco>')\n"
        "mujoco.Renderer(m, 8, 8)\n"
    )
    env = {**os.environ, "MUJOCO_GL": "egl", "PYTHONPATH": str(SRC)}
    if subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True).returncode:
        pytest.skip("no EGL OpenGL backend for mujoco.Renderer on this machine")
    code = (
        "import warnings, gymnasium as gym, sbtwb_sim.envs\n"
        "from gymnasium.utils.env_checker import check_env\n"
        "env = gym.make('sbtwb/Balance-v0', episode_s=0.05)\n"
        "warnings.simplefilter('error')\n"
        "check_env(env.unwrapped)\n"
        "env = gym.make('sbtwb/Balance-v0', render_mode='rgb_array')\n"
        "env.reset(seed=0)\n"
        "frame = env.render()\n"
        "assert frame.shape == (360, 480, 3) and frame.dtype.name == 'uint8', frame.shape\n"
        "assert frame.std() > 0\n"
    )
    run = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         cwd=tmp_path, timeout=120)  # fmt: skip
    assert run.returncode == 0, run.stderr[-2000:]


@pytest.mark.parametrize(
    ("options", "key"),
    [
        ({"model": "bogus"}, "model"),
        ({"episode_s": -1.0}, "episode_s"),
        ({"scenario": "no_such_scenario"}, "scenario"),
        ({"campaign": "no_such_campaign"}, "campaign"),
        ({"params": "/no/such/file.toml"}, "params"),
        ({"initial_tilt_deg": (5.0, 1.0)}, "initial_tilt_deg"),
        ({"initial_tilt_deg": 40.0}, "initial_tilt_deg"),
        ({"loop": {"bogus": 1}}, "loop.bogus"),
        ({"loop": {"loop_rate_hz": -5.0}}, "loop.loop_rate_hz"),
        ({"colour": "red"}, "colour"),
    ],
)
def test_bad_options_name_the_option(options: dict, key: str) -> None:
    with pytest.raises(InputError) as info:
        BalanceEnv(**options)
    assert info.value.key == key
    assert key in str(info.value)


@pytest.mark.parametrize("action", [[1.5], [-1.0001], [np.nan], [0.0, 0.0]])
def test_an_action_outside_the_box_is_refused(action: list) -> None:
    env = BalanceEnv(episode_s=0.05)
    env.reset(seed=0)
    with pytest.raises(InputError) as info:
        env.step(np.array(action))
    assert info.value.key == "action"


def test_clip_action_wrapper_clips_instead() -> None:
    env = gym.wrappers.ClipAction(BalanceEnv(episode_s=0.05, initial_tilt_deg=0.0))
    env.reset(seed=0)
    obs, *_ = env.step(np.array([3.0]))
    assert obs[3] == pytest.approx(15.0)  # the applied voltage: the whole supply


def test_unpowered_bicycle_falls_and_terminates() -> None:
    env = BalanceEnv(initial_tilt_deg=5.0, episode_s=3.0)
    env.reset(seed=0)
    steps = 0
    for steps in range(1, 3001):  # noqa: B007 (the count is the result)
        obs, reward, terminated, truncated, _ = env.step(np.zeros(1))
        if terminated:
            break
    assert terminated and not truncated and reward == 0.0
    assert abs(obs[0]) > np.radians(30.0)  # past the default fall limit
    assert steps < 2000  # an inverted pendulum of ~0.2 m falls from 5 deg well within 2 s


def test_zero_residual_on_a_designed_controller_balances_to_truncation() -> None:
    env = ResidualAction(BalanceEnv(initial_tilt_deg=2.0, episode_s=0.5), controller="paper_dpp4")
    env.reset(seed=0)
    total = 0.0
    for _ in range(500):
        obs, reward, terminated, truncated, _ = env.step(np.zeros(1))
        total += reward
        assert not terminated
        if truncated:
            break
    assert truncated
    assert abs(obs[0]) < np.radians(2.0)


def test_raw_voltage_wrapper_takes_volts() -> None:
    env = RawVoltage(BalanceEnv(episode_s=0.05, initial_tilt_deg=0.0))
    assert env.action_space.high[0] == pytest.approx(15.0)
    env.reset(seed=0)
    obs, *_ = env.step(np.array([6.0]))
    assert obs[3] == pytest.approx(6.0)


def test_rerun_mode_writes_the_episodes(tmp_path: Path) -> None:
    path = tmp_path / "episodes.rrd"
    env = BalanceEnv(render_mode="rerun", rrd_path=str(path), episode_s=0.05)
    for seed in (0, 1):
        env.reset(seed=seed)
        for _ in range(20):
            env.step(np.zeros(1))
    env.close()
    assert path.is_file() and path.stat().st_size > 0
