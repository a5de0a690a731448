"""Long nominal-plant runs behind docs/tracking.md: when do |e_p| < 1e-3 m and |e_psi| < 1e-3 rad?

Usage: ``.venv/bin/python docs/tracking_runs.py [CASE ...]`` (default: every case). Each
case is cached in ``runs/tracking/CASE.npz`` (delete it to rerun); the script then
writes ``docs/img/tracking.png`` and prints the markdown table of docs/tracking.md.
The whole set takes ~40 CPU minutes (the long IOABSC cascade alone ~25).

Every case is the thesis figure-8 (Sec. 4.4, T = 10 s) on the nominal plant of
``sim.nominal_plant`` (the plant the proofs assume: rigid vehicle, exact constant
unknowns, no saturation, continuous RK4), with the thesis's gains and initial
estimates; the setups are those of the tests named in each case's ``test`` field.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "tests" / "controllers")]

import test_absc as ch5  # noqa: E402
from test_ioabsc_convergence import A_TRUE, D_F, D_TAU, J_TRUE, M_TRUE, P0  # noqa: E402

from controllers.absc import ABSC  # noqa: E402
from controllers.absc_modified import ABSCModified  # noqa: E402
from controllers.ioabsc import IOABSC  # noqa: E402
from sim.plants.rigid import RigidCase, run_rigid  # noqa: E402
from sim.references.vehicle import Figure8  # noqa: E402
from uam_pin.frames import euler_zyx_from_R  # noqa: E402
from uam_pin.types import VehicleState  # noqa: E402

CACHE = ROOT / "runs" / "tracking"
FIGURE = ROOT / "docs" / "img" / "tracking.png"
TOL = 1e-3


def _ioabsc(differentiator: str, t_final: float):
    ref = Figure8()
    ctl = IOABSC(M_TRUE, J_TRUE, thesis_exact=True, differentiator=differentiator)
    y0 = VehicleState(p=P0, v=np.zeros(3), R=np.eye(3), omega=np.zeros(3))
    out = run_rigid(
        RigidCase(ctl, ref, a=A_TRUE, J=J_TRUE, d_f=D_F, d_tau=D_TAU, p0=P0,
                  xc0=ctl.x0_for(0.0, y0, ref(0.0))),
        t_final=t_final, dt=1e-2, record_every=5, truth=False,
    )
    return ref, out


def _ioabsc_outer(t_final: float):
    ref = Figure8()
    ctl = IOABSC(M_TRUE, J_TRUE, thesis_exact=True)
    out = run_rigid(
        RigidCase(ctl, ref, a=A_TRUE, d_f=D_F, p0=P0, force_mode=True),
        t_final=t_final, dt=0.04, record_every=1, truth=False,
    )
    return ref, out


def _absc(gains, t_final: float):
    ref = Figure8()
    r0 = ref(0.0)
    c = ABSC(ch5.M, ch5.J_NOM, gains=gains)
    y0 = VehicleState(p=r0.p, v=r0.v, R=np.eye(3), omega=np.zeros(3))
    out = run_rigid(
        RigidCase(c, ref, a=1 / ch5.M, J=ch5.J_TRUE, d_f=np.zeros(3), d_tau=np.zeros(3), p0=r0.p,
                  v0=r0.v, xc0=c.x0_for(0.0, y0, r0)),
        t_final=t_final, dt=5e-3, record_every=4, truth=False,
    )
    return ref, out


def _absc_modified(t_final: float):
    ref = Figure8()
    r0 = ref(0.0)
    c = ABSCModified(ch5.M, ch5.J_NOM)
    out = run_rigid(
        RigidCase(c, ref, a=1 / ch5.M, J=ch5.J_TRUE, d_f=ch5.D_F, d_tau=ch5.D_TAU, p0=r0.p,
                  v0=r0.v),
        t_final=t_final, dt=5e-3, record_every=4, truth=False,
    )
    return ref, out


#: name -> (label, runner, test whose setup it extends)
CASES = {
    "ioabsc-observer": ("IOABSC cascade, observer differentiator",
                        lambda: _ioabsc("observer", 2500.0),
                        "test_ioabsc_tracking.py"),
    "ioabsc-lowpass": ("IOABSC cascade, 50 rad/s low-pass differentiator",
                       lambda: _ioabsc("lowpass", 300.0),
                       "test_ioabsc_convergence.py::test_figure8_full_cascade_..."),
    "ioabsc-outer": ("IOABSC outer loop, perfect inner loop",
                     lambda: _ioabsc_outer(2500.0),
                     "test_ioabsc_convergence.py::test_pe_measure_and_a_hat_convergence"),
    "absc": ("ABSC, Table 5.1", lambda: _absc(None, 200.0),
             "test_absc.py::test_figure8_position_tracking_below_1mm_after_20s"),
    "absc-gamma": ("ABSC, Table 5.1 with Gamma = 0.02", lambda: _absc({"Gamma": 0.02}, 60.0),
                   "test_absc.py::test_figure8_position_and_yaw_below_1e3_with_faster_..."),
    "absc-modified": ("modified ABSC, Table 5.1", lambda: _absc_modified(600.0),
                      "test_absc_modified.py::test_figure8_tracking_table_5_1"),
}


def errors(ref, out) -> dict[str, np.ndarray]:
    """t [s], |p - p_d| [m] and |psi - psi_d| [rad] (wrapped) along a run."""
    t = out["t"]
    e_p = np.linalg.norm(out["p"] - np.array([ref(s).p for s in t]), axis=1)
    psi = np.array([euler_zyx_from_R(R)[2] for R in out["R"]])
    e_psi = np.abs(np.angle(np.exp(1j * (psi - np.array([ref(s).psi for s in t])))))
    return {"t": t, "e_p": e_p, "e_psi": e_psi}


def time_below(t: np.ndarray, e: np.ndarray, tol: float = TOL) -> float | None:
    """First time after which e stays below tol to the end of the run (None if it ends above)."""
    above = np.nonzero(e >= tol)[0]
    if above.size == 0:
        return float(t[0])
    return None if above[-1] == len(t) - 1 else float(t[above[-1] + 1])


def envelope(t: np.ndarray, e: np.ndarray, period: float = 10.0):
    """(t_k, max of e over [t_k - period, t_k]) on 200 log-spaced t_k from 1 s (the plot)."""
    tk = np.geomspace(1.0, t[-1], 200)
    idx = np.searchsorted(t, tk, side="right")
    lo = np.searchsorted(t, tk - period, side="left")
    return tk, np.array([e[a:b].max() for a, b in zip(lo, idx, strict=True)])


def load(name: str) -> dict[str, np.ndarray]:
    path = CACHE / f"{name}.npz"
    if not path.exists():
        ref, out = CASES[name][1]()
        if out["status"] != "completed":
            raise RuntimeError(f"{name}: run ended {out['status']}")
        CACHE.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(path, **errors(ref, out))
    with np.load(path) as data:
        return {k: data[k] for k in data.files}


def _fmt(x: float | None) -> str:
    return "not within the run" if x is None else f"{x:.1f} s"


def main(names: list[str]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    runs = {n: load(n) for n in names}
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.2))
    print("| case | run | \\|e_p\\| < 1e-3 m from | \\|e_psi\\| < 1e-3 rad from | "
          "\\|e_p\\| at end | \\|e_psi\\| at end |")
    print("|---|---|---|---|---|---|")
    for k, (n, r) in enumerate(runs.items()):
        t, e_p, e_psi = r["t"], r["e_p"], r["e_psi"]
        label, color = CASES[n][0], f"C{k}"
        axes[0].loglog(*envelope(t, e_p), color=color, lw=1.2, label=label)
        if n != "ioabsc-outer":  # no attitude dynamics with a perfect inner loop
            axes[1].loglog(*envelope(t, e_psi), color=color, lw=1.2, label=label)
        psi_from = "—" if n == "ioabsc-outer" else _fmt(time_below(t, e_psi))
        psi_end = "—" if n == "ioabsc-outer" else f"{e_psi[-1]:.2e}"
        print(f"| {label} | {t[-1]:.0f} s | {_fmt(time_below(t, e_p))} | {psi_from} | "
              f"{e_p[-1]:.2e} m | {psi_end} |")
    for ax, what in zip(axes, ("|p - p_d| [m]", "|psi - psi_d| [rad]"), strict=True):
        ax.axhline(TOL, color="k", ls="--", lw=0.8)
        ax.set_xlabel("t [s]")
        ax.set_ylabel(f"max of {what} over the last period (10 s)")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle("Thesis figure-8 on the nominal plant, thesis gains (dashed: 1e-3)")
    fig.tight_layout()
    FIGURE.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(FIGURE, dpi=110)
    print(f"\nwrote {FIGURE.relative_to(ROOT)}")


if __name__ == "__main__":
    main(sys.argv[1:] or list(CASES))
