"""The Gymnasium API over ``sim.gym.batch.GymBatch``: one env, and N as one batch.

- :class:`UamEnv` (``gymnasium.Env``): one UAM (a batch of one). ``gymnasium.make(id)``
  wraps it in a ``TimeLimit`` of the task's duration (the registered
  ``max_episode_steps``);
- :class:`UamVectorEnv` (``gymnasium.vector.VectorEnv``): N UAMs stepped as ONE batch
  of the engine, not a pool of single envs; the id's ``vector_entry_point``, so
  ``gymnasium.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point")``
  returns it. Its time limit is ``max_episode_steps`` (truncation), its autoreset
  ``AutoresetMode.NEXT_STEP`` (Gymnasium's default): the step after a sub-env
  terminates or truncates resets it, returns its first observation with reward 0 and
  ``terminated = truncated = False``, and ignores its action.

Both take the options of ``GymBatch`` as keyword arguments (``action_mode``,
``controller``, ``integrator``, ``randomize``, ``reward``, ...; docs/gym.md), and
``reset(seed=..., options=...)`` with the options

- ``randomize``: overrides of the randomization for this reset (``sim.scenarios.randomize``);
- ``controller_gains``, ``controller_options``: the residual controller's gains and
  options from this episode on (a vector env takes one dict for all, or a list of N).
"""

from __future__ import annotations

import gymnasium
import numpy as np
from gymnasium.spaces import Box
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from sim.gym.batch import GymBatch
from sim.gym.episode import write_episode
from sim.gym.tasks import task_of
from sim.viz.live import LiveView
from uam_pin.errors import ConfigError

__all__ = ["UamEnv", "UamVectorEnv", "RESET_OPTIONS"]

#: Keys of ``reset(options=...)``.
RESET_OPTIONS = ("randomize", "controller_gains", "controller_options")


def _spaces(batch: GymBatch) -> tuple[Box, Box]:
    action = Box(-1.0, 1.0, (batch.n_act,), np.float32)
    observation = Box(-np.inf, np.inf, (batch.n_obs,), np.float32)
    return action, observation


def _reset_options(options, n: int) -> tuple[dict | None, list, list]:
    """(randomize, gains per env, controller options per env) of ``reset(options=...)``."""
    options = dict(options or {})
    unknown = sorted(set(options) - set(RESET_OPTIONS))
    if unknown:
        raise ConfigError(f"reset options: unknown key(s) {unknown}; known: {RESET_OPTIONS}")

    def per_env(key):
        value = options.get(key)
        if value is None or isinstance(value, dict):
            return [value] * n
        if isinstance(value, (list, tuple)) and len(value) == n:
            return list(value)
        raise ConfigError(f"reset options: {key} is a dict or a list of {n} dicts")

    return options.get("randomize"), per_env("controller_gains"), per_env("controller_options")


class UamEnv(gymnasium.Env):
    """One UAM on a task (module docstring; docs/gym.md for spaces, reward and options).

    Args:
        task: ``"Hover"``, ``"Figure8"`` or ``"PickPlace"`` (``sim.gym.tasks``).
        render_mode: None or ``"human"`` (the live meshcat view, ``sim.viz.live``).
        record: keep the episode (one sample per env-step) for :meth:`save_episode`.
        **options: the options of ``sim.gym.batch.GymBatch``.
    """

    metadata = {"render_modes": ["human"], "render_fps": 100}

    def __init__(self, task: str = "Hover", render_mode: str | None = None, record: bool = False,
                 **options):  # fmt: skip
        if render_mode not in (None, "human"):
            raise ConfigError(f"render_mode: None or 'human', got {render_mode!r}")
        self.batch = GymBatch(task_of(task), 1, record=record, **options)
        self.action_space, self.observation_space = _spaces(self.batch)
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self.batch.env_dt)}
        self.record = bool(record)
        self._live = None
        self._seed = None

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None:
            self._seed = seed
        randomize, gains, ctrl = _reset_options(options, 1)
        b = self.batch
        b.reset_env(0, self.np_random, randomize, gains[0], ctrl[0])
        if self.record:
            b.system.recorder.restart()
        b.observe()
        if self.render_mode == "human":
            self.render()
        return b.OBS[0].astype(np.float32), self._info()

    def step(self, action):
        b = self.batch
        b.set_actions(action)
        b.advance()
        b.observe()
        terminated = bool(b.diverged()[0])
        if self.render_mode == "human":
            self.render()
        return b.OBS[0].astype(np.float32), float(b.R[0]), terminated, False, self._info()

    def _info(self) -> dict:
        b = self.batch
        return {"episode_time_s": b.episode_time(0), "reason": b.reason(0)}

    def render(self):
        """Draw vehicle 0 in the live meshcat view (``render_mode = "human"``)."""
        if self.render_mode != "human":
            return None
        if self._live is None:
            self._live = LiveView(self.batch.uam, scene=self.batch.setup.scene, realtime=True)
            print(f"live view: {self._live.url}", flush=True)
        s = self.batch.system
        self._live(self.batch.stepper.t, s.Q[0], s.live_extras())
        return None

    def save_episode(self, out_dir, *, replay: bool = True):
        """The episode so far as a run folder (``result.npz``, ``summary.json``,
        ``config.toml``, ``replay.html``); needs ``record=True``."""
        if not self.record:
            raise ConfigError("save_episode: make the env with record=True")
        env_id = self.spec.id if self.spec else self.batch.task.env_id
        return write_episode(self.batch, out_dir, env_id=env_id, seed=self._seed, replay=replay)

    def close(self):
        if self._live is not None:
            self._live.close()
            self._live = None
        super().close()


class UamVectorEnv(gymnasium.vector.VectorEnv):
    """N UAMs on a task as ONE batch of the engine (module docstring).

    Args:
        num_envs: N.
        task: as :class:`UamEnv`.
        max_episode_steps: the time limit in env-steps (default: the task's duration).
        **options: the options of ``sim.gym.batch.GymBatch``.
    """

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int, task: str = "Hover", max_episode_steps: int | None = None,
                 render_mode: str | None = None, **options):  # fmt: skip
        if render_mode is not None:
            raise ConfigError("render_mode: the vector env does not render; use UamEnv")
        self.batch = b = GymBatch(task_of(task), num_envs, **options)
        self.num_envs = b.num_envs
        self.single_action_space, self.single_observation_space = _spaces(b)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        steps = max_episode_steps or int(round(b.task.duration_s / b.env_dt))
        if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 1:
            raise ConfigError(f"max_episode_steps: a whole number >= 1, got {max_episode_steps!r}")
        self.max_episode_steps = int(steps)
        self._rngs: list[np.random.Generator | None] = [None] * self.num_envs
        self._autoreset = np.zeros(self.num_envs, dtype=np.bool_)
        self._randomize = None

    def reset(self, *, seed=None, options: dict | None = None):
        """Reset every sub-env: ``seed`` an int (sub-env i gets seed + i, as
        ``SyncVectorEnv``), a list of N seeds, or None (each continues its generator)."""
        if seed is None:
            seeds = [None] * self.num_envs
        elif isinstance(seed, (int, np.integer)):
            super().reset(seed=int(seed))
            seeds = [int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ConfigError(f"seed: an int or a list of {self.num_envs} seeds")
        randomize, gains, ctrl = _reset_options(options, self.num_envs)
        self._randomize = randomize
        b = self.batch
        for j, s in enumerate(seeds):
            if s is not None or self._rngs[j] is None:
                self._rngs[j], _ = seeding.np_random(s)
            b.reset_env(j, self._rngs[j], randomize, gains[j], ctrl[j])
        self._autoreset[:] = False
        b.observe()
        return b.OBS.astype(np.float32), {}

    def step(self, actions):
        b = self.batch
        done = self._autoreset
        b.system.active[done] = False  # a finished sub-env does not step; it resets below
        b.set_actions(actions)
        b.advance()
        for j in np.flatnonzero(done).tolist():
            b.reset_env(j, self._rngs[j], self._randomize)
        b.observe()
        reward = b.R.copy()
        reward[done] = 0.0
        terminated = b.diverged() & ~done
        truncated = (b.episode_steps >= self.max_episode_steps) & ~done  # as TimeLimit
        self._autoreset = terminated | truncated
        return b.OBS.astype(np.float32), reward, terminated, truncated, {}

    def sub_env_rng(self, j: int) -> np.random.Generator | None:
        """Sub-env j's generator (what ``UamEnv.np_random`` is for a single env)."""
        return self._rngs[j]
