"""Run one scenario and plot it: the Sec. 4.4 figure-8 with the arm moving, ABSC (Sec. 5.4).

    python examples/run_scenario.py [--controller geometric] [--duration 30] [--out runs/example]

What ``uam run`` does, in a few calls of the Python API: a ``RunConfig`` from a named
scenario, ``build`` (the vehicle, controllers, references, disturbance), ``Setup.run``
(the batch engine with one vehicle), then the arrays of ``result.npz``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from sim.app.run import resolve_config
from sim.scenarios.build import build


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--controller", default="absc-modified")
    parser.add_argument("--duration", type=float, default=20.0, help="simulated time [s]")
    parser.add_argument("--out", default="runs/example-scenario", help="folder of the plot")
    args = parser.parse_args(argv)
    cfg = resolve_config("figure8-moving-arm",
                         {"controller": args.controller, "duration": args.duration}, None)
    result = build(cfg).run()  # K = 1 on the engine: RK4 at 1 kHz, recorded at 200 Hz
    a = result.arrays
    error = np.linalg.norm(a["p_ned"] - a["p_ref_ned"], axis=1)
    print(f"{cfg['controller']} on {cfg['scenario']}: {result.status} after {result.t_end:.1f} s, "
          f"final position error {error[-1]:.3f} m, max after 10 s "
          f"{error[a['t'] >= 10.0].max() if a['t'][-1] >= 10.0 else float('nan'):.3f} m "
          f"({result.wall_time_s:.1f} s of wall time)")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(11, 4.2))
    ax0.plot(a["p_ref_ned"][:, 0], a["p_ref_ned"][:, 1], "k--", lw=1, label="reference")
    ax0.plot(a["p_ned"][:, 0], a["p_ned"][:, 1], lw=1.2, label=cfg["controller"])
    ax0.set(xlabel="n1 [m]", ylabel="n2 [m]", title="path (NED)")
    ax0.legend()
    ax1.semilogy(a["t"], np.maximum(error, 1e-6))
    ax1.set(xlabel="t [s]", ylabel="|p - p_d| [m]", title="position error")
    fig.tight_layout()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    fig.savefig(out / "figure8.png", dpi=110)
    plt.close(fig)
    print(f"-> {out / 'figure8.png'}")
    return {"status": result.status, "error": error, "png": out / "figure8.png"}


if __name__ == "__main__":
    main()
