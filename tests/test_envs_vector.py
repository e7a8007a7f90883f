"""The native vector environment against single environments: same seeds, same actions.

Expectation (Gymnasium's vector API): sub-environment i of a vector environment reset with seed
s behaves as a single environment reset with seed s + i, with NEXT_STEP autoreset (the step
after a done episode returns the reset observation with reward 0 and ignores the action).
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import sbtwb_sim.envs  # noqa: F401  (registers sbtwb/Balance-v0)
from sbtwb_sim.envs import BalanceEnv, BalanceVectorEnv

CAMPAIGN = """
[campaign]
name = "env_test"
scenario = "base.toml"
controllers = ["paper_dpp4"]
samples = 4
seed = 1

[distributions]
"bike.m1" = { dist = "uniform", low = 9.0, high = 11.0 }
"bike.h1" = { dist = "uniform", low = 0.13, high = 0.17 }
"""

BASE = """
[scenario]
name = "base"
controllers = ["paper_dpp4"]

[simulation]
duration_s = 1.0
supply_v = 15.0
"""


def _campaign(tmp_path: Path) -> str:
    (tmp_path / "base.toml").write_text(BASE, encoding="utf-8")
    path = tmp_path / "env_test.toml"
    path.write_text(CAMPAIGN, encoding="utf-8")
    return str(path)


def _compare(size: int, steps: int, options: dict, seed: int = 7) -> int:
    """Step ``size`` single envs and one vector env with the same actions; the resets seen."""
    vec = BalanceVectorEnv(num_envs=size, **options)
    singles = [BalanceEnv(**options) for _ in range(size)]
    obs_v, _ = vec.reset(seed=seed)
    obs_s = np.array([env.reset(seed=seed + i)[0] for i, env in enumerate(singles)])
    np.testing.assert_allclose(obs_v, obs_s, rtol=0, atol=1e-12)
    rng = np.random.default_rng(0)
    done = np.zeros(size, dtype=bool)
    resets = 0
    for _ in range(steps):
        actions = rng.uniform(-1.0, 1.0, size=(size, 1))
        obs_v, rew_v, term_v, trunc_v, _ = vec.step(actions)
        for i, env in enumerate(singles):
            if done[i]:  # NEXT_STEP: this step resets the sub-environment
                obs, _ = env.reset()
                reward, term, trunc = 0.0, False, False
                resets += 1
            else:
                obs, reward, term, trunc, _ = env.step(actions[i])
            np.testing.assert_allclose(obs_v[i], obs, rtol=0, atol=1e-12)
            assert abs(rew_v[i] - reward) <= 1e-12
            assert (term_v[i], trunc_v[i]) == (term, trunc)
        done = term_v | trunc_v
    return resets


def test_vector_env_matches_single_envs_across_resets(tmp_path: Path) -> None:
    options = {
        "episode_s": 0.15,
        "initial_tilt_deg": (-25.0, 25.0),
        "fall_limit_deg": 27.0,
        "campaign": _campaign(tmp_path),
    }
    resets = _compare(6, 250, options)
    assert resets >= 6  # truncations and falls both happened and were reset


def test_vector_env_without_randomisation_restarts_in_place() -> None:
    """No campaign: a reset restarts its bicycles in the batch's model (no rebuild), and the
    batch is rebuilt only when its sample counter runs out; still equal to single envs."""
    options = {"episode_s": 0.04, "initial_tilt_deg": (-25.0, 25.0), "fall_limit_deg": 27.0}
    assert _compare(5, 200, options) >= 10


def test_vector_env_wheels_matches_single_envs() -> None:
    options = {"model": "wheels", "episode_s": 0.05, "initial_tilt_deg": (-3.0, 3.0)}
    assert _compare(3, 120, options) >= 3


@pytest.mark.slow
def test_256_wide_vector_env_matches_256_single_envs(tmp_path: Path) -> None:
    options = {
        "episode_s": 0.1,
        "initial_tilt_deg": (-25.0, 25.0),
        "fall_limit_deg": 27.0,
        "campaign": _campaign(tmp_path),
    }
    assert _compare(256, 300, options) >= 256


def test_make_vec_builds_the_native_vector_env() -> None:
    vec = gym.make_vec("sbtwb/Balance-v0", num_envs=4, vectorization_mode="vector_entry_point")
    assert isinstance(vec.unwrapped, BalanceVectorEnv)
    assert vec.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP
    obs, _ = vec.reset(seed=3)
    assert obs.shape == (4, 4)
    obs, reward, term, trunc, _ = vec.step(np.zeros((4, 1)))
    assert reward.shape == (4,) and term.dtype == bool and trunc.dtype == bool
