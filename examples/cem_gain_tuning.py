"""Tune the gains of absc-modified on uam-pin/Figure8-v0 by the cross-entropy method.

    python examples/cem_gain_tuning.py [--iterations 8] [--num-envs 256] [--out runs/cem]

Plain numpy, no learning library: the vector env (``sim.gym``) flies 256 figure-8
episodes at once as ONE batch of the engine, each with its own gain set (the residual
action mode with a zero residual: the controller alone flies, ``reset(options=
{"controller_gains": [...]})`` gives every sub-env its gains). The cross-entropy
method keeps a Gaussian over the log-gains, draws 64 gain sets an iteration, flies each
on 4 episode draws (256 sub-envs), scores each by its mean episode return
(``sim.gym.kernels``: 1 per step alive, minus the tracking errors; an episode that
diverges loses the rest) and refits the Gaussian to the best 10 %. Within an iteration
every gain set flies the same 4 random initial errors, initial estimates and
disturbances (common random numbers: the ranking compares gains, not luck; with one
draw only, the elite were gains that suit that draw, and the tuned gains lost on
held-out seeds); each iteration draws new ones. The gains before and after are then
compared on held-out seeds that the tuning never saw, one condition a sub-env. Prints the tracking
error before and after and plots the learning curve (``OUT/learning_curve.png``).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from controllers.absc_modified import DEFAULT_GAINS
from sim.gym import UamVectorEnv
from sim.gym.kernels import O_E_P

#: The tuned gains (Table 5.1's translational k1..k3, the attitude-level k_omega, the
#: yaw gains and the angular-rate gain k4, one value on the 3 axes).
TUNED = ("k1", "k2", "k3", "k_omega", "k_psi1", "k_psi2", "k4")
#: Seeds of the held-out evaluation (the tuning's seeds are 1000 i + j).
HELD_OUT_SEED = 900_000


def initial_gains() -> dict:
    """The defaults of absc-modified (Table 5.1 and k_omega = 2), as scalars."""
    return {k: float(np.asarray(DEFAULT_GAINS[k]).ravel()[0]) for k in TUNED}


def gains_of(values: dict) -> dict:
    """The controller's gain set of tuned values (k4 on the three axes)."""
    return {**values, "k4": [values["k4"]] * 3}


def from_log(log_gains: np.ndarray) -> dict:
    """The tuned values of a row of log-gains."""
    return {k: float(np.exp(x)) for k, x in zip(TUNED, log_gains, strict=True)}


def evaluate(envs: UamVectorEnv, gain_sets: list[dict], seed, steps: int) -> dict:
    """One episode per sub-env with its gains (``seed``: an int, sub-env i seeded seed + i,
    or a list of seeds): its return and RMS position error [m] over the steps it flew (an
    episode that ends early counts what it reached)."""
    n = envs.num_envs
    obs, _ = envs.reset(seed=seed, options={"controller_gains": gain_sets})
    zero = np.zeros(envs.action_space.shape, np.float32)
    ret, sq, flown = np.zeros(n), np.zeros(n), np.zeros(n)
    alive = np.ones(n, dtype=bool)
    for _ in range(steps):
        obs, reward, terminated, truncated, _ = envs.step(zero)
        e2 = np.sum(obs[:, O_E_P : O_E_P + 3].astype(float) ** 2, axis=1)
        ret += np.where(alive, reward, 0.0)
        sq += np.where(alive, e2, 0.0)
        flown += alive
        alive &= ~(terminated | truncated)
        if not alive.any():
            break
    return {"return": ret, "rms_error_m": np.sqrt(sq / np.maximum(flown, 1)),
            "diverged": int(np.sum(flown < steps))}  # fmt: skip


def tune(iterations: int = 8, num_envs: int = 256, episode_s: float = 10.0, seed: int = 0,
         elite_frac: float = 0.1, sigma0: float = 0.5, conditions: int = 4,
         log=print) -> dict:  # fmt: skip
    """The cross-entropy method (module docstring): num_envs / conditions gain sets an
    iteration, each scored by its mean return over the same ``conditions`` episode draws.
    Returns the initial and tuned gains, the learning curve and the held-out comparison."""
    rng = np.random.default_rng(seed)
    envs = UamVectorEnv(num_envs, "Figure8", action_mode="residual")
    steps = int(round(episode_s / envs.batch.env_dt))
    envs.max_episode_steps = steps
    g0 = initial_gains()
    mean = np.log([g0[k] for k in TUNED])
    std = np.full(len(TUNED), sigma0)
    n_sets = max(2, num_envs // conditions)  # gain sets an iteration, each on `conditions`
    n_elite = max(2, int(round(elite_frac * n_sets)))
    curve = []
    started = time.perf_counter()
    for it in range(iterations):
        samples = mean + std * rng.standard_normal((n_sets, len(TUNED)))
        samples[0] = mean  # the present mean is always among them
        # sub-env j: gain set j // conditions on condition j % conditions; every gain set
        # flies the same episode draws (common random numbers), several of them, so that
        # the ranking does not reward gains that suit one draw only
        draws = [1000 * (conditions * it + j % conditions) + seed for j in range(num_envs)]
        sets = [gains_of(from_log(samples[min(j // conditions, n_sets - 1)]))
                for j in range(num_envs)]  # fmt: skip
        res = evaluate(envs, sets, draws, steps)
        owner = np.minimum(np.arange(num_envs) // conditions, n_sets - 1)
        score = np.bincount(owner, res["return"], n_sets) / np.bincount(owner, None, n_sets)
        order = np.argsort(-score)
        elite = samples[order[:n_elite]]
        mean, std = elite.mean(axis=0), elite.std(axis=0) + 0.02
        curve.append({"iteration": it, "mean_return": float(score.mean()),
                      "elite_return": float(score[order[:n_elite]].mean()),
                      "mean_gains_return": float(score[0]),
                      "median_rms_error_m": float(np.median(res["rms_error_m"])),
                      "diverged": res["diverged"]})  # fmt: skip
        log(f"iteration {it}: return mean {curve[-1]['mean_return']:8.2f}, elite "
            f"{curve[-1]['elite_return']:8.2f}; median rms |e_p| "
            f"{curve[-1]['median_rms_error_m']:.4f} m; {res['diverged']} diverged "
            f"({time.perf_counter() - started:.0f} s)")
    tuned = from_log(mean)
    before = evaluate(envs, [gains_of(g0)] * num_envs, HELD_OUT_SEED + seed, steps)
    after = evaluate(envs, [gains_of(tuned)] * num_envs, HELD_OUT_SEED + seed, steps)
    envs.close()
    return {"initial_gains": g0, "tuned_gains": tuned,
            "curve": curve, "held_out": {"before": before, "after": after},
            "wall_time_s": time.perf_counter() - started}  # fmt: skip


def plot(result: dict, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    it = [c["iteration"] for c in result["curve"]]
    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(10, 3.8))
    ax0.plot(it, [c["mean_return"] for c in result["curve"]], "o-", label="all 256")
    ax0.plot(it, [c["elite_return"] for c in result["curve"]], "s-", label="elite 10 %")
    ax0.plot(it, [c["mean_gains_return"] for c in result["curve"]], "^-", label="mean gains")
    ax0.set(xlabel="iteration", ylabel="episode return", title="CEM on Figure8-v0")
    ax0.legend()
    ax1.plot(it, [c["median_rms_error_m"] for c in result["curve"]], "o-")
    ax1.set(xlabel="iteration", ylabel="median rms |e_p| [m]", title="tracking error")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=8)
    parser.add_argument("--num-envs", type=int, default=256)
    parser.add_argument("--episode-s", type=float, default=10.0, help="episode length [s]")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default="runs/cem")
    args = parser.parse_args(argv)
    result = tune(args.iterations, args.num_envs, args.episode_s, args.seed)
    before, after = result["held_out"]["before"], result["held_out"]["after"]
    print("gains before:", json.dumps(result["initial_gains"]))
    print("gains after: ", json.dumps({k: round(v, 3) for k, v in result["tuned_gains"].items()}))
    print(f"held-out seeds, {args.num_envs} episodes of {args.episode_s:g} s: rms position "
          f"error {np.median(before['rms_error_m']):.4f} m -> {np.median(after['rms_error_m']):.4f}"
          f" m (median), return {before['return'].mean():.1f} -> {after['return'].mean():.1f}, "
          f"diverged {before['diverged']} -> {after['diverged']}")
    out = plot(result, Path(args.out) / "learning_curve.png")
    print(f"-> {out} ({result['wall_time_s']:.0f} s)")
    return result


if __name__ == "__main__":
    main()
