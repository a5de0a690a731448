"""``uam bench``: the cost of the closed loop, as ratios to a bare ``pin.aba`` call (issue 7).

What it measures, each several times (median / min / max):

- ``aba_us``: one bare ``pin.aba(model, data, q, v, tau)`` call from Python [us],
  timed (CPU time, like the step) right before every closed-loop measurement of
  the same UAM, so that the ratio compares two numbers of the same process and
  moment (absolute times on shared machines drift by 20-40 % between processes);
- ``step_us``: one closed-loop step of the engine with K = 1 (``Setup.run``) [us] =
  CPU time / steps
  (``step_wall_us``: the same in wall time),
  with physics (RK4 or semi-implicit Euler), controller, arm PID, mixer and the
  recording at 200 Hz, on the ``figure8-moving-arm`` scenario (thesis start 3 m
  away, constant disturbances) at dt = control_dt = 1 ms;
- ``ratio_to_aba`` = step_us / aba_us of the same repetition, and the real-time
  factor at 1 kHz ``rtf_1khz = 1000 us / step_us``;
- ``batch``: K vehicles in one lockstep batch of the engine (``sim.plants.uam.run_cases``
  on K copies of the thesis UAM's ``figure8-moving-arm`` case: one model group, no
  model randomization), for K = 1, 16, 64, 256, 1024, ``absc-modified`` and
  ``geometric``: RK4 with and without the ground truth recorded, semi-implicit Euler
  without it (1 thread: ``per_vehicle_step_us`` = the process's CPU time over K x
  steps, ``time`` = "cpu"), and RK4 with 2 threads of Pinocchio's pool for K >= 64
  (``time`` = "wall": the wall time over K x steps, since CPU time counts both
  threads). ``ratio_to_aba`` divides by a bare ``pin.aba`` of the same repetition;
  K x steps is about 128 000 vehicle-steps a repetition (2000 steps up to K = 64);
- start-up: wall time of ``uam run hover --duration 1`` in a subprocess, with warm
  caches (after one discarded run) and from a clean cache (empty
  ``PYTHONPYCACHEPREFIX``, ``NUMBA_CACHE_DIR`` and ``UAM_CACHE_DIR``: all bytecode,
  every compiled kernel and the composed URDF are rebuilt).

For the default UAM (thesis quadrotor + 2-DOF arm, 8 DOF) and the so101 6-DOF arm
on the same vehicle (12 DOF), for every registered controller (an unavailable one
is skipped with a note).

- ``gym``: the learning environment's vector env (``sim.gym``), ``uam-pin/Figure8-v0``
  with N = 256 sub-envs as one batch, 10 physics steps of 1 ms per env-step (100 Hz),
  semi-implicit Euler, zero actions (autoresets included): ``env_steps_per_s`` = N x
  env-steps / CPU time of the process (one core: numba and a 1-thread ABA pool), and
  ``vehicle_step_us`` = CPU time / (N x env-steps x substeps). ``others`` has the same
  for RK4 and the other action modes.

The result goes to ``bench.json``.
"""

from __future__ import annotations

import dataclasses
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
import timeit
from pathlib import Path

import gymnasium
import numpy as np
import pinocchio as pin

from controllers import CONTROLLERS, controller_class
from sim.app.batch import build_case
from sim.app.run import resolve_config
from sim.gym import register_envs
from sim.io.run_folder import write_atomic
from sim.plants.uam import run_cases
from sim.scenarios.build import build, timing_of
from uam_pin.errors import ConfigError

__all__ = ["run_bench", "run_batch_bench", "measure_startup", "machine_info", "stats",
           "markdown_table", "batch_markdown_table", "write_bench", "BATCH_SIZES",
           "gym_throughput", "GYM_ENV"]  # fmt: skip

#: (label, arm) pairs: the default 8-DOF UAM and a 6-DOF arm on the same vehicle.
ARMS = (("thesis-8dof", "thesis"), ("so101-12dof", "so101"))
SCENARIO = "figure8-moving-arm"
#: Registered controllers that are not state feedback on ``VehicleState`` (own loop).
NOT_STATE_FEEDBACK = {
    "ibvs": "image-feature feedback: flies the IBVS vehicle with its camera "
    "(sim.plants.ibvs), not this scenario",
}
#: Batch sizes and laws of the ``batch`` list (issue 12).
BATCH_SIZES = (1, 16, 64, 256, 1024)
BATCH_CONTROLLERS = ("absc-modified", "geometric")
#: Vehicle-steps of one batch repetition, and the most steps a repetition takes.
BATCH_VEHICLE_STEPS, BATCH_MAX_STEPS = 128_000, 2000
#: (integrator, truth recorded, threads) of the batch measurements; threads > 1 only
#: from ``BATCH_THREADS_FROM`` vehicles on.
BATCH_VARIANTS = (("rk4", False, 1), ("rk4", True, 1), ("euler", False, 1), ("rk4", False, 2))
BATCH_THREADS_FROM = 64
STARTUP_ARGS = ("run", "hover", "--duration", "1", "--no-plots", "--no-replay", "--quiet")
#: The environment of the ``gym`` entry, its batch and its env-step.
GYM_ENV, GYM_NUM_ENVS, GYM_SUBSTEPS = "uam-pin/Figure8-v0", 256, 10
#: (integrator, action mode) of the ``gym`` entry's ``others``.
GYM_OTHERS = (("rk4", "wrench"), ("euler", "residual"), ("euler", "rotor"))


def stats(values) -> dict:
    """{"median", "min", "max", "n"} of a list of numbers."""
    values = [float(x) for x in values]
    return {
        "median": statistics.median(values),
        "min": min(values),
        "max": max(values),
        "n": len(values),
    }


def machine_info() -> dict:
    """CPU model, core count and the versions that matter for the figures."""
    cpu = platform.processor() or platform.machine()
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, timeout=10).stdout
        for line in out.splitlines():
            if line.lower().startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
    except (OSError, subprocess.SubprocessError):
        pass
    info = {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "pinocchio": pin.__version__,
        "platform": platform.platform(),
    }
    try:
        info["load_average"] = list(os.getloadavg())
    except OSError:
        pass
    return info


def _bare_aba_us(setup, number: int) -> float:
    """Cost of one bare pin.aba call [us] on the setup's model at its initial state."""
    model = setup.uam.model
    data = model.createData()
    q, v = setup.q0, setup.v0
    tau = np.zeros(model.nv)
    timer = time.process_time  # CPU time: robust to other processes on a shared machine
    best = min(
        timeit.repeat(lambda: pin.aba(model, data, q, v, tau), number=number, repeat=3, timer=timer)
    )
    return best / number * 1e6


def _setup(arm: str, controller: str, integrator: str, duration: float):
    cfg = resolve_config(
        SCENARIO,
        {"controller": controller, "arm": arm, "integrator": integrator, "duration": duration},
        None,
    )
    return build(cfg)


def _closed_loop(arm, controller, integrator, steps, repeat, aba_number) -> dict:
    """Time ``repeat`` runs of ``steps`` closed-loop steps; ratios to aba of the same moment."""
    duration = steps * 1e-3
    setup = _setup(arm, controller, integrator, duration)
    warm = dataclasses.replace(setup, timing=dataclasses.replace(
        setup.timing, n_steps=min(setup.timing.n_steps, 50)))  # fmt: skip
    warm.run()  # warm-up: lazy imports, first calls, kernels from numba's cache
    step_us, wall_us, aba_us, ratios, statuses = [], [], [], [], set()
    for _ in range(repeat):
        aba = _bare_aba_us(setup, aba_number)
        cpu0 = time.process_time()
        result = setup.run()
        cpu = time.process_time() - cpu0
        n = max(result.steps, 1)
        step_us.append(cpu / n * 1e6)
        wall_us.append(result.wall_time_s / n * 1e6)
        aba_us.append(aba)
        ratios.append(step_us[-1] / aba)
        statuses.add(f"{result.status} after {result.steps} steps")
    return {
        "nv": setup.uam.nv,
        "step_us": stats(step_us),
        "step_wall_us": stats(wall_us),
        "aba_us": stats(aba_us),
        "ratio_to_aba": stats(ratios),
        "rtf_1khz": stats([1000.0 / s for s in step_us]),
        "status": sorted(statuses),
    }


def _batch_steps(K: int, quick: bool) -> int:
    if quick:
        return 50
    return max(50, min(BATCH_MAX_STEPS, BATCH_VEHICLE_STEPS // K))


def _batch_cases(controller: str, integrator: str, K: int, steps: int) -> tuple:
    """K copies of the thesis UAM's bench case and the time grid of ``steps`` steps."""
    cfg = resolve_config(
        SCENARIO,
        {"controller": controller, "arm": "thesis", "integrator": integrator,
         "duration": steps * 1e-3},
    None)  # fmt: skip
    return [build_case(cfg) for _ in range(K)], timing_of(cfg), cfg


def _batch_row(cases, timing, cfg, truth: bool, threads: int, repeat: int,
               aba_number: int) -> dict:  # fmt: skip
    """Time ``repeat`` runs of one batch; per vehicle-step [us] and ratio to a bare aba."""
    K = len(cases)
    kw = dict(mode=cfg["mode"], integrator=cfg["integrator"], record_truth=truth,
              n_threads=threads, sink=lambda j, case: None)  # fmt: skip
    warm = dataclasses.replace(timing, n_steps=min(timing.n_steps, 20))
    run_cases(cases[: min(K, 2)], warm, **kw)  # kernels from numba's cache, first binds
    setup = build(cfg)  # the bare aba's model and state
    per_step, aba_us, ratios = [], [], []
    for _ in range(repeat):
        aba = _bare_aba_us(setup, aba_number)
        cpu0, wall0 = time.process_time(), time.perf_counter()
        run_cases(cases, timing, **kw)
        cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
        us = (cpu if threads == 1 else wall) / (K * timing.n_steps) * 1e6
        per_step.append(us)
        aba_us.append(aba)
        ratios.append(us / aba)
    return {
        "uam": ARMS[0][0],
        "arm": "thesis",
        "controller": cfg["controller"],
        "integrator": cfg["integrator"],
        "batch_size": K,
        "threads": threads,
        "truth": truth,
        "time": "cpu" if threads == 1 else "wall",
        "steps": timing.n_steps,
        "per_vehicle_step_us": stats(per_step),
        "aba_us": stats(aba_us),
        "ratio_to_aba": stats(ratios),
    }


def run_batch_bench(*, quick: bool = False, batch_sizes=BATCH_SIZES,
                    controllers=BATCH_CONTROLLERS, variants=BATCH_VARIANTS,
                    echo=print) -> list[dict]:  # fmt: skip
    """The ``batch`` list of bench.json (module docstring); quick: 50 steps, 2 repeats."""
    repeat = 2 if quick else 3
    aba_number = 2000 if quick else 20000
    rows = []
    for name in controllers:
        for integrator in dict.fromkeys(v[0] for v in variants):
            K_max = max(batch_sizes)
            built, _, cfg = _batch_cases(name, integrator, K_max, BATCH_MAX_STEPS)
            for K in batch_sizes:
                steps = _batch_steps(K, quick)
                timing = dataclasses.replace(timing_of(cfg), n_steps=steps)
                for integ, truth, threads in variants:
                    if integ != integrator or (threads > 1 and K < BATCH_THREADS_FROM
                                               and not quick):  # fmt: skip
                        continue
                    row = _batch_row(built[:K], timing, cfg, truth, threads, repeat, aba_number)
                    rows.append(row)
                    echo(_batch_line(row))
    return rows


def run_bench(
    *,
    quick: bool = False,
    controllers=None,
    arms=ARMS,
    integrators=("rk4", "euler"),
    startup: bool = True,
    batch: bool = True,
    batch_sizes=BATCH_SIZES,
    gym: bool = True,
    echo=print,
) -> dict:
    """All closed-loop measurements (and the batches unless ``batch=False``, start-up
    unless ``startup=False``, the vector env unless ``gym=False``) as a dict."""
    steps = 200 if quick else 2000
    repeat = 3 if quick else 5
    aba_number = 2000 if quick else 20000
    names = list(CONTROLLERS) if controllers is None else list(controllers)
    out: dict = {
        "machine": machine_info(),
        "settings": {
            "scenario": SCENARIO,
            "dt_s": 1e-3,
            "control_dt_s": 1e-3,
            "output_rate_hz": 200.0,
            "steps_per_run": steps,
            "repeat": repeat,
            "quick": quick,
        },
        "closed_loop": [],
        "batch": [],
        "skipped": [],
    }
    for name in names:
        if name in NOT_STATE_FEEDBACK:
            out["skipped"].append({"controller": name, "reason": NOT_STATE_FEEDBACK[name]})
            echo(f"skip {name}: {NOT_STATE_FEEDBACK[name]}")
            continue
        try:
            controller_class(name)
        except ConfigError as exc:
            out["skipped"].append({"controller": name, "reason": str(exc)})
            echo(f"skip {name}: {exc}")
    available = [n for n in names if n not in {s["controller"] for s in out["skipped"]}]
    for label, arm in arms:
        for integrator in integrators:
            for name in available:
                try:
                    row = _closed_loop(arm, name, integrator, steps, repeat, aba_number)
                except Exception as exc:  # noqa: BLE001 - one broken controller must not stop it
                    out["skipped"].append(
                        {
                            "controller": name,
                            "uam": label,
                            "integrator": integrator,
                            "reason": f"{type(exc).__name__}: {exc}",
                        }
                    )
                    echo(f"skip {name} on {label} ({integrator}): {type(exc).__name__}: {exc}")
                    continue
                row = {
                    "uam": label,
                    "arm": arm,
                    "controller": name,
                    "integrator": integrator,
                    **row,
                }
                out["closed_loop"].append(row)
                echo(_row_line(row))
    if batch:
        laws = [n for n in BATCH_CONTROLLERS if n in available]
        out["batch"] = run_batch_bench(quick=quick, batch_sizes=batch_sizes, controllers=laws,
                                       echo=echo)  # fmt: skip
    if gym:
        kw = {"steps": 20, "repeat": 2} if quick else {}
        out["gym"] = gym_throughput(**kw)
        out["gym"]["others"] = [gym_throughput(integrator=i, action_mode=m, **kw)
                                for i, m in GYM_OTHERS]  # fmt: skip
        for row in (out["gym"], *out["gym"]["others"]):
            echo(_gym_line(row))
    if startup:
        out["startup"] = measure_startup(repeat=2 if quick else 3, cold=True)
        for key in ("warm_s", "cold_s"):
            if key in out["startup"]:
                echo(
                    f"start-up {key[:-2]:<5s} {_fmt(out['startup'][key], '.2f')} s "
                    f"(uam {' '.join(STARTUP_ARGS)})"
                )
    return out


def gym_throughput(env_id: str = GYM_ENV, *, num_envs: int = GYM_NUM_ENVS,
                   substeps: int = GYM_SUBSTEPS, integrator: str = "euler",
                   action_mode: str = "wrench", steps: int = 200,
                   repeat: int = 5) -> dict:  # fmt: skip
    """Env-steps per CPU second of the vector env (module docstring), ``repeat`` times
    ``steps`` env-steps after a warm-up of 20."""
    register_envs()
    envs = gymnasium.make_vec(env_id, num_envs=num_envs, vectorization_mode="vector_entry_point",
                              substeps=substeps, integrator=integrator, action_mode=action_mode,
                              n_threads=1)  # fmt: skip
    envs.reset(seed=0)
    zero = np.zeros(envs.action_space.shape, np.float32)
    for _ in range(20):
        envs.step(zero)
    rates, us, ended = [], [], 0
    for _ in range(repeat):
        cpu0 = time.process_time()
        for _ in range(steps):
            _, _, terminated, truncated, _ = envs.step(zero)
            ended += int(terminated.sum() + truncated.sum())
        cpu = time.process_time() - cpu0
        rates.append(num_envs * steps / cpu)
        us.append(cpu / (num_envs * steps * substeps) * 1e6)
    envs.close()
    return {"env_id": env_id, "num_envs": num_envs, "substeps": substeps,
            "integrator": integrator, "action_mode": action_mode,
            "env_steps_per_s": stats(rates), "vehicle_step_us": stats(us),
            "episodes_ended": ended, "env_steps_timed": num_envs * steps * repeat}  # fmt: skip


def measure_startup(repeat: int = 3, cold: bool = True) -> dict:
    """Wall time [s] of ``uam run hover --duration 1`` in fresh interpreters.

    Warm: after one discarded run (bytecode, numba and composed-URDF caches
    present). Cold: with an empty ``PYTHONPYCACHEPREFIX``, ``NUMBA_CACHE_DIR`` and
    ``UAM_CACHE_DIR`` (everything recompiled and recomposed), once.
    """
    env = dict(os.environ)
    script = Path(sys.executable).with_name("uam")  # the installed entry point, if any
    cmd = [str(script)] if script.exists() else [sys.executable, "-m", "sim.cli"]
    cmd += list(STARTUP_ARGS)
    with tempfile.TemporaryDirectory(prefix="uam-bench-") as tmp:

        def once(extra_env: dict, tag: str) -> float:
            run_env = {**env, **extra_env}
            out_dir = Path(tmp) / f"run-{tag}"
            started = time.perf_counter()
            proc = subprocess.run(
                [*cmd, "--out", str(out_dir)],
                env=run_env,
                capture_output=True,
                text=True,
                timeout=600,
            )
            wall = time.perf_counter() - started
            if proc.returncode != 0:
                raise RuntimeError(f"start-up run failed: {proc.stderr.strip()[-400:]}")
            return wall

        once({}, "discard")
        result = {
            "command": "uam " + " ".join(STARTUP_ARGS),
            "warm_s": stats([once({}, f"warm{i}") for i in range(repeat)]),
        }
        if cold:
            cache = Path(tmp) / "cold-cache"
            result["cold_s"] = stats(
                [
                    once(
                        {
                            "PYTHONPYCACHEPREFIX": str(cache / "pyc"),
                            "NUMBA_CACHE_DIR": str(cache / "numba"),
                            "UAM_CACHE_DIR": str(cache / "uam"),
                        },
                        "cold",
                    )
                ]
            )
    return result


def _fmt(s: dict, spec: str) -> str:
    return f"{s['median']:{spec}} [{s['min']:{spec}}, {s['max']:{spec}}]"


def _gym_line(row: dict) -> str:
    return (
        f"gym {row['env_id']} N={row['num_envs']} {row['integrator']:<5s} "
        f"{row['action_mode']:<8s} {_fmt(row['env_steps_per_s'], '8.0f')} env-steps/s "
        f"({row['vehicle_step_us']['median']:.2f} us per vehicle-step, CPU, one core)"
    )


def _row_line(row: dict) -> str:
    return (
        f"{row['uam']:<12s} {row['integrator']:<5s} {row['controller']:<14s} "
        f"step {_fmt(row['step_us'], '7.1f')} us  aba {_fmt(row['aba_us'], '4.2f')} us  "
        f"ratio {_fmt(row['ratio_to_aba'], '6.1f')}  rtf@1kHz {row['rtf_1khz']['median']:5.2f}"
    )


def _batch_line(row: dict) -> str:
    return (
        f"batch K={row['batch_size']:<5d} {row['integrator']:<5s} {row['controller']:<14s} "
        f"truth={'on ' if row['truth'] else 'off'} threads={row['threads']} "
        f"{_fmt(row['per_vehicle_step_us'], '6.2f')} us/vehicle-step ({row['time']})  "
        f"aba {_fmt(row['aba_us'], '4.2f')} us  ratio {_fmt(row['ratio_to_aba'], '5.2f')}"
    )


def batch_markdown_table(result: dict) -> str:
    """The batch rows as a markdown table (median [min, max])."""
    lines = [
        "| controller | integrator | truth | threads | K | per vehicle-step [us] | "
        "bare aba [us] | per vehicle-step / aba |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for row in result.get("batch", []):
        time_kind = "" if row["time"] == "cpu" else " (wall)"
        lines.append(
            f"| {row['controller']} | {row['integrator']} | {'on' if row['truth'] else 'off'} "
            f"| {row['threads']}{time_kind} | {row['batch_size']} | "
            f"{_fmt(row['per_vehicle_step_us'], '.2f')} | {_fmt(row['aba_us'], '.2f')} | "
            f"{_fmt(row['ratio_to_aba'], '.2f')} |"
        )
    return "\n".join(lines)


def markdown_table(result: dict) -> str:
    """The closed-loop rows as a markdown table (median [min, max])."""
    lines = [
        "| UAM | integrator | controller | step [us] | bare aba [us] | step / aba | RTF @ 1 kHz |",
        "|---|---|---|---|---|---|---|",
    ]
    for row in result["closed_loop"]:
        lines.append(
            f"| {row['uam']} | {row['integrator']} | {row['controller']} | "
            f"{_fmt(row['step_us'], '.0f')} | {_fmt(row['aba_us'], '.2f')} | "
            f"{_fmt(row['ratio_to_aba'], '.0f')} | {row['rtf_1khz']['median']:.2f} |"
        )
    return "\n".join(lines)


def write_bench(result: dict, path: str | Path) -> Path:
    """Write a :func:`run_bench` result as ``bench.json`` (atomically)."""
    return write_atomic(path, json.dumps(result, indent=2) + "\n")
