"""The Gymnasium environments: the checker, the vector env's contract, bitwise equality of
a vector env's sub-envs with single envs, options, episodes as run folders."""

from __future__ import annotations

import signal
import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode

import sim.gym
from sim.core.interrupt import STOP
from sim.gym import ENV_IDS, UamEnv, UamVectorEnv
from sim.gym.kernels import O_ARM, O_E_P, O_E_PSI, O_P
from sim.io.run_folder import load_run
from uam_pin.errors import ConfigError, InputError

#: Random actions that topple some vehicles (tilt bound 12 deg) and a short time limit,
#: so a rollout of 30 env-steps has terminations, truncations and autoresets.
ROLLOUT = {"max_tilt_deg": 12.0}
MAX_STEPS = 9
N = 4


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_check_env_passes_for_each_env(env_id):
    env = gymnasium.make(env_id)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*infinity.*")  # unbounded state: by design
        check_env(env.unwrapped, skip_render_check=True)
    env.close()


@pytest.mark.parametrize("mode", ["wrench", "rotor", "residual"])
def test_check_env_passes_in_every_action_mode(mode):
    env = gymnasium.make("uam-pin/Hover-v0", action_mode=mode, observe_estimates=mode == "residual")
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*infinity.*")
        check_env(env.unwrapped, skip_render_check=True)


def test_make_vec_returns_one_batch_with_the_declared_spaces():
    envs = gymnasium.make_vec("uam-pin/Figure8-v0", num_envs=3,
                              vectorization_mode="vector_entry_point")  # fmt: skip
    assert isinstance(envs, UamVectorEnv) and envs.batch.system.K == 3
    assert envs.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert envs.max_episode_steps == 1000  # 10 s at 10 ms
    single = gymnasium.make("uam-pin/Figure8-v0")
    assert envs.single_observation_space == single.observation_space
    assert envs.single_action_space == single.action_space
    assert envs.observation_space.shape == (3, *single.observation_space.shape)
    assert envs.action_space.shape == (3, 6)  # u, tau (3), two arm joints
    obs, info = envs.reset(seed=5)
    assert obs.shape == envs.observation_space.shape and obs.dtype == np.float32
    out = envs.step(envs.action_space.sample())
    assert out[0].shape == (3, single.observation_space.shape[0])
    assert [x.shape for x in out[1:4]] == [(3,)] * 3
    assert out[2].dtype == np.bool_ and out[3].dtype == np.bool_


def test_vector_reset_is_reproducible_per_seed():
    envs = UamVectorEnv(3, "Hover")
    a = envs.reset(seed=11)[0]
    envs.step(np.zeros(envs.action_space.shape, np.float32))
    b = envs.reset(seed=11)[0]
    c = envs.reset(seed=12)[0]
    assert np.array_equal(a, b)
    assert np.array_equal(a[1], c[0])  # sub-env i is seeded seed + i, as SyncVectorEnv
    assert not np.array_equal(a, c)


def test_the_start_obeys_the_randomization():
    env = UamEnv("Hover", randomize={"p_ned_m": [0.5, 0.5], "eta_rad": 0.0})
    obs, _ = env.reset(seed=0)
    assert obs[O_P : O_P + 3] == pytest.approx([0.5, 0.5, -0.5])  # the start [0, 0, -1] + 0.5
    assert obs[O_E_P : O_E_P + 3] == pytest.approx([0.5, 0.5, 0.5])
    env = UamEnv("Figure8", randomize={k: 0.0 for k in ("p_ned_m", "v_ned_m_s", "eta_rad",
                                                        "omega_frd_rad_s")})  # fmt: skip
    obs, _ = env.reset(seed=0)
    assert np.abs(obs[O_E_P : O_E_PSI + 1]).max() < 1e-6  # on the reference at t = 0
    assert np.abs(obs[O_ARM + 4 : O_ARM + 6]).max() < 1e-6  # the arm on its reference


def _options(mode):
    """A residual on a stabilizing law needs more authority and a tighter bound to topple."""
    extra = {"residual_scale": 3.0, "max_tilt_deg": 6.0} if mode == "residual" else {}
    return {**ROLLOUT, "action_mode": mode, **extra}


def _rollout_vector(mode, actions, seed):
    envs = UamVectorEnv(N, "Hover", max_episode_steps=MAX_STEPS, **_options(mode))
    out = [envs.reset(seed=seed)[0]]
    steps = []
    for a in actions:
        steps.append(envs.step(a)[:4])
    return out, steps


@pytest.mark.parametrize("mode", ["wrench", "rotor", "residual"])
def test_a_vector_rollout_is_bitwise_n_single_envs(mode):
    seed = 3
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (30, N, 6)).astype(np.float32)
    actions[:, :, 0] = np.abs(actions[:, :, 0]) * 0.2  # keep them flying a while
    reset0, steps = _rollout_vector(mode, actions, seed)
    ended = sum(int(np.sum(s[2] | s[3])) for s in steps)
    assert ended >= N, "the rollout must exercise terminations and autoresets"
    assert any(np.any(s[2]) for s in steps) and any(np.any(s[3]) for s in steps)
    for i in range(N):
        env = gymnasium.make("uam-pin/Hover-v0", max_episode_steps=MAX_STEPS, **_options(mode))
        obs, _ = env.reset(seed=seed + i)
        assert np.array_equal(obs, reset0[0][i])
        done = False
        for t, (o, r, te, tr) in enumerate(steps):
            if done:  # NEXT_STEP: the vector env reset sub-env i here, ignoring its action
                obs, _ = env.reset()
                assert (r[i], te[i], tr[i]) == (0.0, False, False)
                assert np.array_equal(obs, o[i]), f"reset at step {t}"
                done = False
                continue
            obs, reward, term, trunc, _ = env.step(actions[t, i])
            assert np.array_equal(obs, o[i]), f"sub-env {i} step {t}"
            assert reward == r[i] and term == te[i] and trunc == tr[i]
            done = term or trunc


def test_next_step_autoreset_ignores_the_action_and_restarts_the_clock():
    envs = UamVectorEnv(2, "Hover", max_episode_steps=3)
    first, _ = envs.reset(seed=1)
    zero = np.zeros(envs.action_space.shape, np.float32)
    for _ in range(3):
        obs, r, te, tr, _ = envs.step(zero)
    assert tr.all() and not te.any()
    wild = np.ones(envs.action_space.shape, np.float32)  # ignored: both sub-envs reset
    obs, r, te, tr, _ = envs.step(wild)
    assert np.array_equal(r, [0.0, 0.0]) and not (te.any() or tr.any())
    assert (envs.batch.episode_steps == 0).all()
    fresh = UamVectorEnv(2, "Hover", max_episode_steps=3)
    fresh.reset(seed=1)
    [fresh.batch.reset_env(j, fresh.sub_env_rng(j)) for j in range(2)]  # the 2nd episodes
    fresh.batch.observe()
    assert np.array_equal(obs, fresh.batch.OBS.astype(np.float32))


def test_divergence_terminates_and_costs_the_penalty():
    env = UamEnv("Hover", action_mode="rotor", max_tilt_deg=20.0)
    env.reset(seed=0)
    tilt = np.array([1, -1, 1, -1, 0, 0], np.float32)  # two rotors full, two off
    for _ in range(100):
        obs, r, term, trunc, info = env.step(tilt)
        if term:
            break
    assert term and "tilted past 20 deg" in info["reason"]
    assert r < 1.0 - 10.0 + 1e-9  # alive - divergence (and the costs)
    assert np.all(np.isfinite(obs))


def test_residual_estimates_are_observed_and_drawn_per_episode():
    env = UamEnv("Figure8", action_mode="residual", observe_estimates=True)
    a_hat = []
    for seed in (0, 1):
        obs, _ = env.reset(seed=seed)
        a_hat.append(obs[O_ARM + 6 + 1])  # absc-modified's XC_A_HAT column
    m = env.batch.m_nominal
    names = env.batch.obs_names
    assert len(names) == env.observation_space.shape[0] and names[O_ARM + 7] == "xc.a_hat"
    assert a_hat[0] != a_hat[1]
    assert 1 / (1.3 * m) - 1e-6 <= min(a_hat) and max(a_hat) <= 1 / (0.7 * m) + 1e-6


def test_per_env_gains_reach_the_controller_rows():
    envs = UamVectorEnv(2, "Figure8", action_mode="residual")
    envs.reset(seed=0, options={"controller_gains": [{"k1": 0.4}, {"k1": 0.9}]})
    P = envs.batch.law.base.P
    assert P[0, 0] != P[1, 0]
    with pytest.raises(ConfigError, match="controller_gains"):
        envs.reset(options={"controller_gains": [{}]})


@pytest.mark.parametrize(
    "kwargs, key",
    [
        ({"action_mode": "joystick"}, "action_mode"),
        ({"integrator": "rk45"}, "integrator"),
        ({"controller": "ibvs"}, "controller"),
        ({"randomize": {"wind": 1.0}}, "wind"),
        ({"randomize": {"p_ned_m": [1.0, -1.0]}}, "randomize.p_ned_m"),
        ({"randomize": {"payload_mass_kg": -0.1}}, "randomize.payload_mass_kg"),
        ({"reward": {"speed": 1.0}}, "speed"),
        ({"substeps": 0}, "substeps"),
        ({"observe_estimates": True}, "observe_estimates"),
    ],
)
def test_bad_options_name_the_key(kwargs, key):
    with pytest.raises(ConfigError, match=key):
        UamEnv("Hover", **kwargs)


def test_a_held_payload_mass_changes_the_dynamics():
    obs = []
    for mass in (None, 0.3):
        env = UamEnv("Hover", randomize={"payload_mass_kg": mass})
        env.reset(seed=0)
        for _ in range(20):
            o, *_ = env.step(np.zeros(6, np.float32))  # hover thrust of the nominal UAM
        obs.append(o)
    assert obs[1][O_P + 2] > obs[0][O_P + 2] + 0.01  # heavier: sinks (NED z grows)


def test_an_episode_is_a_run_folder_with_a_replay(tmp_path):
    env = gymnasium.make("uam-pin/Hover-v0", record=True)
    env.reset(seed=2)
    for _ in range(30):
        env.step(np.zeros(6, np.float32))
    out = env.unwrapped.save_episode(tmp_path / "episode")
    _, arrays, summary, config = load_run(out, with_uam=False)
    assert len(arrays["t"]) == 30 and arrays["t"][1] == pytest.approx(0.01)
    assert summary["gym"]["env_id"] == "uam-pin/Hover-v0" and summary["gym"]["seed"] == 2
    assert (out / "replay.html").is_file() and config["scenario"] == "hover"


def test_pick_and_place_grasps_on_each_vehicles_own_clock():
    zero = np.zeros((2, 6), np.float32)
    envs = UamVectorEnv(2, "PickPlace", action_mode="residual")
    envs.reset(seed=0)
    for _ in range(1000):  # 10 s, then restart sub-env 1: its grasp comes 10 s later
        envs.step(zero)
    envs.batch.system.active[1] = False
    envs.batch.reset_env(1, envs.sub_env_rng(1))
    for _ in range(2000):  # t = 30 s for sub-env 0, 20 s for sub-env 1
        envs.step(zero)
    log = envs.batch.system.events_log()
    assert [e["event"] for e in log[0]] == ["grasp"] and log[0][0]["t"] == pytest.approx(29.0)
    assert log[1] == []
    assert sim.gym.GymBatch is not None


def test_a_stop_request_left_by_an_earlier_run_does_not_freeze_an_env():
    """A run interrupted in this process leaves STOP set (the CLI reads its signum);
    an env built afterwards must still fly."""
    def rollout():
        envs = UamVectorEnv(1, "Hover")
        envs.reset(seed=3)
        zero = np.zeros(envs.action_space.shape, np.float32)
        for _ in range(5):
            obs, *_ = envs.step(zero)
        return obs

    clean = rollout()
    STOP.request(signal.SIGINT)
    try:
        after_stop = rollout()
    finally:
        STOP.clear()
    np.testing.assert_array_equal(after_stop, clean)
    assert not np.array_equal(clean[0, O_P], np.zeros(3))


def test_an_action_of_the_wrong_size_names_the_space():
    """Before: numpy's 'cannot reshape array of size 3 into shape (1,6)'."""
    env = UamEnv("Hover")
    env.reset(seed=0)
    wrench = r"expected 6 numbers per env .*shape \(6,\).*'wrench'\), got shape \(3,\)"
    with pytest.raises(InputError, match=wrench):
        env.step(np.zeros(3))
    vec = UamVectorEnv(3, "Hover", action_mode="rotor")
    vec.reset(seed=0)
    n = vec.single_action_space.shape[0]
    with pytest.raises(InputError, match=rf"shape \(3, {n}\).*'rotor'\), got shape \(3, {n + 1}\)"):
        vec.step(np.zeros((3, n + 1)))
