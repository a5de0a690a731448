"""What the semi-implicit Euler step costs in accuracy on the gym's tasks (docs/gym.md).

    python docs/gym_accuracy.py [--episodes 8]

Closed loop: the residual mode with a zero residual (absc-modified flies, at 1 kHz) on
each task, the same episodes (seeds 0..N-1: initial errors, estimates, disturbances)
with ``integrator="euler"`` and ``"rk4"``, both at dt = 1 ms; the difference is the
Euler error (RK4's own is O(dt^4), four orders smaller). Open loop: the wrench mode
with one fixed action sequence (hover thrust plus slow torque sinusoids) for 1 s.
Prints one markdown row per task.
"""

from __future__ import annotations

import argparse

import numpy as np

from sim.gym import UamVectorEnv
from sim.gym.kernels import O_E_P, O_P, O_R


def closed_loop(task: str, integrator: str, n: int) -> dict:
    envs = UamVectorEnv(n, task, action_mode="residual", integrator=integrator,
                        max_episode_steps=10**9)  # fmt: skip
    steps = int(round(envs.batch.task.duration_s / envs.batch.env_dt))
    obs, _ = envs.reset(seed=0)
    zero = np.zeros(envs.action_space.shape, np.float32)
    p, R, err, ret = [], [], [], np.zeros(n)
    for _ in range(steps):
        obs, r, term, trunc, _ = envs.step(zero)
        ret += r
        p.append(obs[:, O_P : O_P + 3].astype(float))
        R.append(obs[:, O_R : O_R + 9].astype(float))
        err.append(np.linalg.norm(obs[:, O_E_P : O_E_P + 3].astype(float), axis=1))
        assert not term.any(), f"{task} {integrator}: an episode diverged"
    return {"p": np.array(p), "R": np.array(R), "err": np.array(err), "return": ret}


def open_loop(integrator: str) -> np.ndarray:
    envs = UamVectorEnv(1, "Hover", action_mode="wrench", integrator=integrator,
                        randomize={k: 0.0 for k in ("p_ned_m", "v_ned_m_s", "eta_rad",
                                                    "omega_frd_rad_s", "f_ext_ned_n",
                                                    "tau_ext_frd_n_m")},
                        max_episode_steps=10**9, max_tilt_deg=89.0)  # fmt: skip
    envs.reset(seed=0)
    out = []
    for k in range(100):
        t = 0.01 * k
        a = np.array([[0.05, 0.05 * np.sin(2 * np.pi * t), 0.05 * np.cos(2 * np.pi * t), 0.1,
                       0.0, 0.0]], np.float32)  # fmt: skip
        obs, *_ = envs.step(a)
        out.append(obs[0, O_P : O_P + 3].astype(float))
    return np.array(out)


def angle_between(Ra: np.ndarray, Rb: np.ndarray) -> np.ndarray:
    """Rotation angle of Ra^T Rb [rad], along the last axis of row-major (..., 9)."""
    A, B = Ra.reshape(*Ra.shape[:-1], 3, 3), Rb.reshape(*Rb.shape[:-1], 3, 3)
    tr = np.einsum("...ji,...ji->...", A, B)
    return np.arccos(np.clip((tr - 1.0) / 2.0, -1.0, 1.0))


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=8)
    args = parser.parse_args(argv)
    print("| task | max \\|p_euler - p_rk4\\| [m] | max attitude difference [rad] | "
          "mean \\|e_p\\| Euler / RK4 [m] | return Euler / RK4 |")
    print("|---|---|---|---|---|")
    for task in ("Hover", "Figure8", "PickPlace"):
        e, r = closed_loop(task, "euler", args.episodes), closed_loop(task, "rk4", args.episodes)
        dp = np.max(np.linalg.norm(e["p"] - r["p"], axis=2))
        dR = np.max(angle_between(e["R"], r["R"]))
        print(f"| {task} | {dp:.2e} | {dR:.2e} | {e['err'].mean():.5f} / {r['err'].mean():.5f} | "
              f"{e['return'].mean():.3f} / {r['return'].mean():.3f} |", flush=True)
    pe, pr = open_loop("euler"), open_loop("rk4")
    print(f"\nopen loop (wrench mode, 1 s of fixed actions): |p_euler - p_rk4| after 1 s = "
          f"{np.linalg.norm(pe[-1] - pr[-1]):.2e} m (flown {np.linalg.norm(pr[-1] - pr[0]):.3f} m)")


if __name__ == "__main__":
    main()
