"""Run a batch: 32 hover cases with random initial errors, estimates and disturbances.

    python examples/run_batch.py [--cases 32] [--duration 10] [--seed 7]

``sim.run_batch`` (``sim.app.batch``) steps every config that can share a time grid in ONE
lockstep batch (K vehicles, one loop; different gains, states, disturbances and
initial estimates are per-vehicle rows). Each case is bitwise what it gives alone.
"""

from __future__ import annotations

import argparse

import numpy as np

from sim import run_batch
from sim.app.run import resolve_config


def main(argv=None) -> list[dict]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=32)
    parser.add_argument("--duration", type=float, default=10.0, help="simulated time [s]")
    parser.add_argument("--seed", type=int, default=7)
    args = parser.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    configs = []
    for i in range(args.cases):
        configs.append(resolve_config("hover", {
            "controller": "absc-modified", "duration": args.duration, "seed": i,
            "initial": {"p_ned": (np.array([0.0, 0.0, -1.0]) + rng.uniform(-0.5, 0.5, 3)).tolist(),
                        "eta": rng.uniform(-0.2, 0.2, 3).tolist()},
            "controller_options": {"mass_factor0": float(rng.uniform(0.6, 1.4))},
            "disturbance": str(rng.choice(["none", "ch4"])),
        }, None))  # fmt: skip
    batch = run_batch(configs, record_truth=False)
    rows = []
    print(f"{len(configs)} cases in {len(batch.sub_batches)} lockstep batch(es), "
          f"{batch.wall_time_s:.1f} s of wall time")
    print(" case  disturbance  a_hat(0) factor  status     final |e| [m]")
    for cfg, case in zip(configs, batch.cases, strict=True):
        e = np.linalg.norm(case.arrays["p_ned"][-1] - case.arrays["p_ref_ned"][-1])
        rows.append({"status": case.status, "final_error_m": float(e)})
        print(f" {cfg['seed']:4d}  {cfg['disturbance']:<11s}  "
              f"{cfg['controller_options']['mass_factor0']:15.2f}  {case.status:<9s}  {e:12.4f}")
    return rows


if __name__ == "__main__":
    main()
