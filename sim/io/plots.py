"""Plots of a run, in the style of the thesis figures (matplotlib, imported lazily)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from uam_pin.rotations import wrap_angles

__all__ = ["make_plots"]

_AXES = ("n1 (north)", "n2 (east)", "n3 (down)")


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path) -> None:
    tmp = path.with_name(f".{path.stem}.tmp.png")
    fig.savefig(tmp, dpi=110)
    tmp.replace(path)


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
    fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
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
    axes[1].set_ylabel("d_f [m/s^2]")
    axes[2].set_ylabel("d_tau [N m]")
    axes[1].legend(loc="upper right", fontsize="small")
    axes[2].legend(loc="upper right", fontsize="small")
    axes[2].set_xlabel("time [s]")
    axes[0].set_title(f"{title}: ground truth (dashed) and estimates (solid)")
    return fig


def make_plots(arrays: dict, out_dir: Path, title: str) -> list[Path]:
    """Write the run's PNGs into ``out_dir``; returns their paths."""
    plt = _plt()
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
        fig.tight_layout()
        path = out_dir / f"{name}.png"
        _save(fig, path)
        plt.close(fig)
        written.append(path)
    return written
