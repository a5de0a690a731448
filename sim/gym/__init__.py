"""Gymnasium environments on the batch engine: ``uam-pin/Hover-v0``, ``uam-pin/Figure8-v0``,
``uam-pin/PickPlace-v0`` (docs/gym.md).

Importing ``sim.gym`` registers them (or let Gymnasium import it:
``gymnasium.make("sim.gym:uam-pin/Hover-v0")``)::

    import gymnasium, sim.gym
    env = gymnasium.make("uam-pin/Figure8-v0", action_mode="residual")
    envs = gymnasium.make_vec("uam-pin/Figure8-v0", num_envs=256,
                              vectorization_mode="vector_entry_point")

Each id's ``entry_point`` is ``sim.gym.envs.UamEnv`` (one UAM) and its
``vector_entry_point`` ``sim.gym.envs.UamVectorEnv`` (N UAMs as ONE batch of the
engine). Modules: ``tasks`` (the three tasks; what each reset draws is ``sim.scenarios.randomize``),
``batch`` (``GymBatch``: the engine side), ``kernels`` (actions, observations, reward),
``envs`` (the Gymnasium classes), ``episode`` (an episode as a run folder).
"""

from __future__ import annotations

import gymnasium

from sim.gym.batch import GymBatch
from sim.gym.envs import UamEnv, UamVectorEnv
from sim.gym.tasks import TASKS

__all__ = ["UamEnv", "UamVectorEnv", "GymBatch", "ENV_IDS", "register_envs"]

#: The registered ids.
ENV_IDS = tuple(task.env_id for task in TASKS.values())


def register_envs() -> None:
    """Register every task's id (``max_episode_steps`` = its duration at the default
    10 ms env-step) with its single and vector entry points."""
    for name, task in TASKS.items():
        if task.env_id in gymnasium.registry:
            continue
        gymnasium.register(
            id=task.env_id,
            entry_point="sim.gym.envs:UamEnv",
            vector_entry_point="sim.gym.envs:UamVectorEnv",
            max_episode_steps=int(round(task.duration_s / 0.01)),
            kwargs={"task": name},
        )


register_envs()
