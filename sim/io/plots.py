"""Plots of a run, in the style of the thesis figures (matplotlib, imported lazily).

:func:`make_plots` draws a state-feedback run, :func:`plot_ibvs` Fig. 3.2 of an IBVS
run; :func:`pyplot` and :func:`save_figure` serve every plot of the project
(comparisons and sweep reports too).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from sim.io.run_folder import write_atomic
from uam_pin.rotations import wrap_angles

__all__ = ["pyplot", "save_figure", "make_plots", "plot_ibvs"]

_AXES = ("n1 (north)", "n2 (east)", "n3 (down)")


def pyplot():
    """``matplotlib.pyplot`` on the non-interactive Agg backend, imported on first use.

    matplotlib costs about 0.5 s to import; a run without plots never pays it.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, path: Path, dpi: int = 110) -> Path:
    """Write ``fig`` as a PNG at ``path`` atomically (``write_atomic``), then close it."""
    path = Path(path)
    try:
        # zlib level 1: as small within 10 %, and the encoding no longer a cost
        write_atomic(
            path,
            lambda fh: fig.savefig(fh, format="png", dpi=dpi, pil_kwargs={"compress_level": 1}),
        )
    finally:
        pyplot().close(fig)
    return path


def _pose(plt, a, title):
    fig, axes = plt.subplots(4, 1, figsize=(8, 9), sharex=True)
    for i in range(3):
        axes[i].plot(a["t"], a["p_ref_ned"][:, i], "k--", lw=1, label="desired")
        axes[i].plot(a["t"], a["p_ned"][:, i], lw=1.2, label="actual")
        axes[i].set_ylabel(f"p {_AXES[i]} [m]")
    axes[3].plot(a["t"], a["psi_ref"], "k--", lw=1, label="desired")
    axes[3].plot(a["t"], a["eta"][:, 2], lw=1.2, label="actual")
    axes[3].set_ylabel("yaw psi [rad]")
    axes[3].set_xlabel("time [s]")
    axes[0].legend(loc="upper right")
    axes[0].set_title(f"{title}: pose vs desired")
    return fig


def _errors(plt, a, title):
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    e = a["p_ned"] - a["p_ref_ned"]
    for i in range(3):
        axes[0].plot(a["t"], e[:, i], lw=1, label=f"e {_AXES[i]}")
    axes[0].plot(a["t"], np.linalg.norm(e, axis=1), "k", lw=1.2, label="|e|")
    axes[0].set_ylabel("position error [m]")
    axes[0].legend(loc="upper right")
    e_psi = wrap_angles(a["eta"][:, 2] - a["psi_ref"])
    axes[1].plot(a["t"], e_psi, lw=1)
    axes[1].set_ylabel("yaw error [rad]")
    axes[1].set_xlabel("time [s]")
    axes[0].set_title(f"{title}: tracking errors")
    return fig


def _inputs(plt, a, title):
    fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    axes[0].plot(a["t"], a["u_cmd"], "k--", lw=1, label="commanded")
    axes[0].plot(a["t"], a["u_real"], lw=1.2, label="realized")
    axes[0].set_ylabel("thrust u [N]")
    axes[0].legend(loc="upper right")
    for i in range(3):
        axes[1].plot(a["t"], a["tau_real_frd"][:, i], lw=1, label=f"tau_{i + 1}")
    axes[1].set_ylabel("torque (FRD) [N m]")
    axes[1].legend(loc="upper right")
    if "rotor_thrust" in a:
        for i in range(a["rotor_thrust"].shape[1]):
            axes[2].plot(a["t"], a["rotor_thrust"][:, i], lw=1, label=f"rotor {i + 1}")
        axes[2].legend(loc="upper right")
    axes[2].set_ylabel("rotor thrust [N]")
    axes[2].set_xlabel("time [s]")
    axes[0].set_title(f"{title}: inputs (saturation {100 * a['saturated'].mean():.1f} %)")
    return fig


def _path3d(plt, a, title):
    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    ref, p = a["p_ref_ned"], a["p_ned"]
    # drawn upright: height = -p_3 (NED down)
    ax.plot(ref[:, 0], ref[:, 1], -ref[:, 2], "k--", lw=1, label="desired")
    ax.plot(p[:, 0], p[:, 1], -p[:, 2], lw=1.2, label="actual")
    ax.set_xlabel("north [m]")
    ax.set_ylabel("east [m]")
    ax.set_zlabel("height [m]")
    ax.legend()
    ax.set_title(f"{title}: 3D path")
    return fig


def _arm(plt, a, title):
    n = a["alpha"].shape[1]
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for i in range(n):
        axes[0].plot(a["t"], a["alpha_ref"][:, i], "k--", lw=0.8)
        axes[0].plot(a["t"], a["alpha"][:, i], lw=1, label=f"alpha_{i + 1}")
        axes[1].plot(a["t"], a["tau_arm"][:, i], lw=1, label=f"tau_{i + 1}")
    axes[0].set_ylabel("joint angle [rad]")
    axes[1].set_ylabel("joint torque [N m]")
    axes[1].set_xlabel("time [s]")
    axes[0].legend(loc="upper right", fontsize="small")
    axes[0].set_title(f"{title}: arm (dashed: reference)")
    return fig


def _truth_and_estimates(plt, a, title):
    """The adaptive estimates (solid) against the ground truth (dashed) of eq. 2.50:
    a_hat vs 1/m, d_f_hat vs d_f, d_tau_hat vs d_tau and, for the designs that adapt the
    inertia, the diagonal of J_hat vs J (Figs. 4.8, 4.11, 4.12 and 5.4-5.7)."""
    with_J = "est_J_hat" in a and "truth_J" in a
    fig, axes = plt.subplots(4 if with_J else 3, 1, figsize=(8, 10.5 if with_J else 8),
                             sharex=True)
    t = a["t"]
    axes[0].plot(t, 1.0 / a["truth_m"], "k--", lw=1, label="true a = 1/m")
    if "est_a_hat" in a:
        axes[0].plot(t, a["est_a_hat"], lw=1.2, label="a_hat")
    axes[0].set_ylabel("a [1/kg]")
    axes[0].legend(loc="upper right")
    for i in range(3):
        line = axes[1].plot(t, a["truth_d_f"][:, i], "--", lw=1, label=f"d_f,{i + 1}")
        if "est_d_f_hat" in a:
            axes[1].plot(t, a["est_d_f_hat"][:, i], color=line[0].get_color(), lw=1.2)
        line = axes[2].plot(t, a["truth_d_tau"][:, i], "--", lw=1, label=f"d_tau,{i + 1}")
        if "est_d_tau_hat" in a:
            axes[2].plot(t, a["est_d_tau_hat"][:, i], color=line[0].get_color(), lw=1.2)
        if with_J:
            line = axes[3].plot(t, a["truth_J"][:, i, i], "--", lw=1, label=f"J_{i + 1}{i + 1}")
            axes[3].plot(t, a["est_J_hat"][:, i, i], color=line[0].get_color(), lw=1.2)
    axes[1].set_ylabel("d_f [m/s^2]")
    axes[2].set_ylabel("d_tau [N m]")
    axes[1].legend(loc="upper right", fontsize="small")
    axes[2].legend(loc="upper right", fontsize="small")
    if with_J:
        axes[3].set_ylabel("J (FRD) diagonal [kg m^2]")
        axes[3].legend(loc="upper right", fontsize="small")
    axes[-1].set_xlabel("time [s]")
    axes[0].set_title(f"{title}: ground truth (dashed) and estimates (solid)")
    return fig


def make_plots(arrays: dict, out_dir: Path, title: str) -> list[Path]:
    """Write the run's PNGs into ``out_dir``; returns their paths."""
    plt = pyplot()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    figures = {
        "pose": _pose,
        "position_errors": _errors,
        "inputs": _inputs,
        "path_3d": _path3d,
        "estimates_vs_truth": _truth_and_estimates,
    }
    if arrays["alpha"].shape[1]:
        figures["arm"] = _arm
    written = []
    for name, draw in figures.items():
        fig = draw(plt, arrays, title)
        # fixed margins, not tight_layout(): it draws each figure once more to measure
        # its text, about 1 s of the 2 s that the six figures of a 90 s run took
        if name != "path_3d":
            fig.subplots_adjust(left=0.12, right=0.97, bottom=0.07, top=0.94, hspace=0.15)
        written.append(save_figure(fig, out_dir / f"{name}.png"))
    return written


def plot_ibvs(result: dict, out_dir, dpi: int = 110) -> list:
    """Figure 3.2 (a-f) as PNG files in ``out_dir``; returns the paths.

    (a) feature errors, (b) velocity estimation errors, (c) disturbance estimates,
    (d) outer-loop inputs phi*, theta*, psi*, f_T, (e) position, (f) top view.
    """
    plt = pyplot()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    t = result["t"]
    paths = []

    def save(fig, name):
        fig.tight_layout()
        paths.append(save_figure(fig, out_dir / name, dpi))

    fm, ft = result["features"], result["features_true"]
    fig, ax = plt.subplots(3, 1, sharex=True, figsize=(7, 6))
    for i, (lab, off) in enumerate(((r"$e_\psi$ [rad]", 0.0), ("$e_h$", 1.0), ("$e_l$", 0.0))):
        ax[i].plot(t, fm[:, i] - off, lw=0.6, alpha=0.6, label="measured")
        ax[i].plot(t, ft[:, i] - off, lw=1.2, label="true")
        ax[i].set_ylabel(lab)
        ax[i].grid(True)
    ax[0].legend()
    ax[-1].set_xlabel("t [s]")
    ax[0].set_title("Fig. 3.2a feature error")
    save(fig, "fig3_2a_features.png")

    fig, ax = plt.subplots(2, 1, sharex=True, figsize=(7, 4.5))
    ax[0].plot(t, result["v_h"] - result["est_v_h_hat"])
    ax[0].set_ylabel(r"$\tilde v_h$ [1/s]")
    ax[1].plot(t, result["v_l"] - result["est_v_l_hat"])
    ax[1].set_ylabel(r"$\tilde v_l$ [1/s]")
    for a in ax:
        a.grid(True)
    ax[-1].set_xlabel("t [s]")
    ax[0].set_title("Fig. 3.2b velocity estimation error")
    save(fig, "fig3_2b_velocity_error.png")

    fig, ax = plt.subplots(2, 1, sharex=True, figsize=(7, 4.5))
    for a, k in zip(ax, ("h", "l"), strict=True):
        a.plot(t, result[f"est_D_{k}_hat"], label=rf"$\hat D_{k}$")
        a.plot(t, result[f"D_{k}"], "--", label=rf"$D_{k}$")
        a.legend()
        a.grid(True)
    ax[-1].set_xlabel("t [s]")
    ax[0].set_title("Fig. 3.2c disturbance estimates")
    save(fig, "fig3_2c_disturbance.png")

    fig, ax = plt.subplots(4, 1, sharex=True, figsize=(7, 7))
    for a, k, lab in zip(ax, ("phi_ref", "theta_ref", "psi_ref", "f_T"),
                         (r"$\phi^*$ [rad]", r"$\theta^*$ [rad]", r"$\psi^*$ [rad]", "$f_T$"),
                         strict=True):  # fmt: skip
        a.plot(t, result[k])
        a.set_ylabel(lab)
        a.grid(True)
    ax[-1].set_xlabel("t [s]")
    ax[0].set_title("Fig. 3.2d outer-loop control inputs")
    save(fig, "fig3_2d_inputs.png")

    p = result["p_ned"]
    fig, ax = plt.subplots(3, 1, sharex=True, figsize=(7, 6))
    for i in range(3):
        ax[i].plot(t, p[:, i])
        ax[i].set_ylabel(f"$p^n_{i + 1}$ [m]")
        ax[i].grid(True)
    ax[-1].set_xlabel("t [s]")
    ax[0].set_title("Fig. 3.2e vehicle position")
    save(fig, "fig3_2e_position.png")

    fig, ax = plt.subplots(figsize=(6, 6))
    lines = result.get("target_lines_ned")
    if lines is not None:
        lo = np.min(p[:, :2], axis=0) - 2.0
        hi = np.max(p[:, :2], axis=0) + 2.0
        for ln in lines:
            ax.plot(ln[:, 1], ln[:, 0], "k-", lw=1)
        ax.set_xlim(lo[1], hi[1])
        ax.set_ylim(lo[0], hi[0])
    ax.plot(p[:, 1], p[:, 0], "C0", label="vehicle")
    ax.plot(p[0, 1], p[0, 0], "go", label="start")
    ax.set_xlabel("$p^n_2$ (east) [m]")
    ax.set_ylabel("$p^n_1$ (north) [m]")
    ax.set_aspect("equal")
    ax.legend()
    ax.grid(True)
    ax.set_title("Fig. 3.2f top view")
    save(fig, "fig3_2f_top_view.png")
    return paths
