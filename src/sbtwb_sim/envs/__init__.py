"""Gymnasium environments of the reaction-wheel bicycle: ``sbtwb/Balance-v0`` (``docs/envs.md``).

Importing this package registers the environment with Gymnasium, single
(:class:`~sbtwb_sim.envs.balance.BalanceEnv`) and native vector
(:class:`~sbtwb_sim.envs.vector.BalanceVectorEnv`, ``vectorization_mode="vector_entry_point"``)::

    import gymnasium
    import sbtwb_sim.envs  # noqa: F401  (or gymnasium.make("sbtwb_sim.envs:sbtwb/Balance-v0"))

    env = gymnasium.make("sbtwb/Balance-v0", model="wheels")
    vec = gymnasium.make_vec(
        "sbtwb/Balance-v0", num_envs=64, vectorization_mode="vector_entry_point"
    )
"""

from __future__ import annotations

import gymnasium as gym

from .balance import BalanceEnv
from .vector import BalanceVectorEnv
from .wrappers import RawVoltage, ResidualAction

__all__ = [
    "ENV_ID",
    "BalanceEnv",
    "BalanceVectorEnv",
    "RawVoltage",
    "ResidualAction",
    "register_envs",
]

ENV_ID = "sbtwb/Balance-v0"


def register_envs() -> None:
    """Register ``sbtwb/Balance-v0`` (once; the package's ``gymnasium.envs`` entry point)."""
    if ENV_ID not in gym.registry:
        gym.register(
            id=ENV_ID,
            entry_point="sbtwb_sim.envs.balance:BalanceEnv",
            vector_entry_point="sbtwb_sim.envs.vector:make_vector",
        )


register_envs()
