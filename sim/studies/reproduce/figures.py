"""The report's figures, each the counterpart of thesis figures (matplotlib, imported lazily).

:data:`FIGURES` maps a figure id to its chapter, caption, the thesis figures it answers,
the runs it reads and the function that draws it from those runs (``draw(data, quick)
-> Figure``). Missing runs are skipped; a figure with none of its runs is not drawn.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from sim.io.plots import pyplot
from sim.studies.compare import error_sum
from sim.studies.reproduce import measures as ms
from sim.studies.reproduce.experiments import CMP_DESIGNS, CMP_FLOWN, GAIN_SCALES
from sim.studies.reproduce.setups import envelope

__all__ = ["Figure", "FIGURES", "figures_for"]

_PROFILE_STYLE = {"printed": {"color": "C0", "lw": 1.2}, "flown": {"color": "C3", "lw": 1.0}}


@dataclass(frozen=True)
class Figure:
    """One figure of the report (module docstring)."""

    id: str
    chapter: str
    title: str
    thesis: str  # the thesis figures it corresponds to
    runs: tuple[str, ...]
    draw: Callable
    caption: str = ""


def _completed_window(d):
    return d is not None and len(d.arrays.get("t", ())) > 1


# ------------------------------------------------------------------ Ch. 3
def _ch3_line(data, quick):
    plt = pyplot()
    fig, ax = plt.subplots(3, 2, figsize=(10, 8.5))
    labels = {"ch3.line.flown": "as flown (torque limits)", "ch3.line.default":
              "ibvs-line default (no limits)", "ch3.line.focal": "+20 % focal error alone"}
    runs = [(k, data.get(k), f"C{i}") for i, k in enumerate(labels)]
    runs = [(k, d, c) for k, d, c in runs if _completed_window(d)]
    bounds = (0.003, 0.02, 0.012)
    for i, (name, off) in enumerate((("e_psi", 0.0), ("e_h", 1.0), ("e_l", 0.0))):
        a_ = ax.flat[i]
        for k, d, c in runs:
            a = d.arrays
            a_.plot(a["t"], np.abs(a["features_true"][:, i] - off) + 1e-9, color=c, lw=1,
                    label=labels[k])
        a_.axhline(bounds[i], color="k", ls="--", lw=0.8)
        a_.set_yscale("log")
        a_.set_ylabel(f"|{name}| (true)")
        a_.axvline(10.0, color="0.6", lw=0.6)
    ax.flat[0].legend(fontsize=7)
    for _k, d, c in runs:
        a = d.arrays
        for sub, ls in (("h", "-"), ("l", ":")):
            ax.flat[3].plot(a["t"], a[f"est_D_{sub}_hat"], ls, color=c, lw=1)
        ax.flat[4].plot(a["t"], np.abs(a["lateral_error"]) + 1e-9, color=c, lw=1)
        ax.flat[4].plot(a["t"], np.abs(a["height_error"]) + 1e-9, ":", color=c, lw=1)
        ax.flat[5].plot(a["t"], a["f_T"], color=c, lw=1)
    if runs:
        a = runs[0][1].arrays
        for sub in ("h", "l"):
            ax.flat[3].plot(a["t"], a[f"D_{sub}"], "k--", lw=0.8)
        ax.flat[5].plot(a["t"], a["D_h"], "k--", lw=0.8)
    ax.flat[3].set_ylabel("D_h_hat (solid), D_l_hat (dotted); D dashed")
    ax.flat[4].axhline(0.035, color="k", ls="--", lw=0.8)
    ax.flat[4].axhline(0.02, color="k", ls=":", lw=0.8)
    ax.flat[4].set_yscale("log")
    ax.flat[4].set_ylabel("|lateral| (solid), |height| (dotted) [m]")
    ax.flat[5].set_ylabel("f_T, D_h (dashed)")
    for a_ in ax.flat:
        a_.set_xlabel("t [s]")
        a_.grid(alpha=0.3)
    fig.suptitle("Sec. 3.3 (cf. Fig. 3.2 a-d): true feature errors, D_hat, position errors, f_T")
    return fig


def _ch3_printed(data, quick):
    plt = pyplot()
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.8))
    for s in range(3):
        d = data.get(f"ch3.line.printed.s{s}")
        if not _completed_window(d):
            continue
        a = d.arrays
        ax[0].plot(a["t"], a["features"][:, 2], lw=0.8, label=f"measured e_l, seed {s}")
        ax[0].plot(a["t"], a["eta"][:, 0], lw=1.2, label=f"roll phi, seed {s}")
        ax[0].axvline(a["t"][-1], color="k", lw=0.6, ls=":")
    ax[0].set_xlabel("t [s] (dotted: target lost)")
    ax[0].set_title("as printed: until the target is lost")
    ax[0].legend(fontsize=7)
    for k, lab in (("ch3.line.focal", "focal error alone"), ("ch3.line.noise", "noise alone"),
                   ("ch3.line.psd.s0", "psd noise + focal, seed 0"),
                   ("ch3.line.flown", "as flown")):  # fmt: skip
        d = data.get(k)
        if _completed_window(d):
            ax[1].plot(d.arrays["t"], np.abs(d.arrays["lateral_error"]) + 1e-9, lw=1, label=lab)
    ax[1].axhline(0.035, color="k", ls="--", lw=0.8)
    ax[1].set_yscale("log")
    ax[1].set_xlabel("t [s]")
    ax[1].set_ylabel("|lateral error| [m]")
    ax[1].set_title("one printed condition at a time")
    ax[1].legend(fontsize=7)
    for a_ in ax:
        a_.grid(alpha=0.3)
    return fig


def _ch3_turn(data, quick):
    plt = pyplot()
    fig, ax = plt.subplots(1, 3, figsize=(12, 3.8))
    d = data.get("ch3.turn.flown")
    if _completed_window(d):
        a = d.arrays
        ax[0].plot(a["p_ned"][:, 1], a["p_ned"][:, 0], lw=1.2, label="vehicle")
        c30, s30 = math.cos(math.radians(30.0)), math.sin(math.radians(30.0))
        ax[0].plot([0.0, 0.0, 10.0 * s30], [-2.0, 5.0, 5.0 + 10.0 * c30], "k--", lw=0.8,
                   label="centre line")
        ax[0].set_xlabel("p2 (east) [m]")
        ax[0].set_ylabel("p1 (north) [m]")
        ax[0].set_aspect("equal", adjustable="datalim")
        ax[0].legend(fontsize=7)
        ax[1].plot(a["t"], a["features_true"][:, 0], lw=1)
        ax[1].set_ylabel("e_psi (true) [rad]")
        ax[2].plot(a["t"], np.abs(a["features_true"][:, 2]) + 1e-9, lw=1)
        ax[2].axhline(0.012, color="k", ls="--", lw=0.8)
        ax[2].set_yscale("log")
        ax[2].set_ylabel("|e_l| (true)")
    for a_ in ax[1:]:
        a_.set_xlabel("t [s]")
    for a_ in ax:
        a_.grid(alpha=0.3)
    fig.suptitle("Sec. 3.4 surrogate, as flown: path, yaw and lateral features")
    return fig


# ------------------------------------------------------------------ Chs. 4-5
def _err_panel(a_, runs, title, phases=False):
    for label, d, style in runs:
        if _completed_window(d):
            a = d.arrays
            a_.plot(a["t"], ms.pos_error(a) + 1e-9, label=label, **style)
    a_.set_yscale("log")
    a_.set_ylabel("|p - p_d| [m]")
    a_.set_xlabel("t [s]")
    if phases:
        for t0 in (20, 27, 29, 32, 40, 60, 67, 70, 73, 80):
            a_.axvline(t0, color="0.8", lw=0.6)
    a_.set_title(title, fontsize="medium")
    a_.legend(fontsize=7)
    a_.grid(alpha=0.3, which="both")


def _path_panel(a_, runs):
    ref_done = False
    for label, d, style in runs:
        if not _completed_window(d):
            continue
        a = d.arrays
        if not ref_done:
            a_.plot(a["p_ref_ned"][:, 0], a["p_ref_ned"][:, 1], "k--", lw=0.8, label="desired")
            ref_done = True
        a_.plot(a["p_ned"][:, 0], a["p_ned"][:, 1], label=label, **style)
    a_.set_xlabel("n1 [m]")
    a_.set_ylabel("n2 [m]")
    a_.set_aspect("equal", adjustable="datalim")
    a_.legend(fontsize=7)
    a_.grid(alpha=0.3)


def _estimates_panels(axes, d, label):
    """a_hat vs 1/m, d_f_hat vs d_f, d_tau_hat vs d_tau, J_hat vs J (diagonal): 4 axes."""
    if not _completed_window(d):
        return
    a = d.arrays
    t = a["t"]
    axes[0].plot(t, 1.0 / a["truth_m"], "k--", lw=0.8, label="1/m")
    axes[0].plot(t, a["est_a_hat"], lw=1.1, label="a_hat")
    axes[0].set_ylabel("a [1/kg]")
    for i in range(3):
        ln = axes[1].plot(t, a["truth_d_f"][:, i], "--", lw=0.7)
        axes[1].plot(t, a["est_d_f_hat"][:, i], color=ln[0].get_color(), lw=1.1,
                     label=f"d_f,{i + 1}")
        ln = axes[2].plot(t, a["truth_d_tau"][:, i], "--", lw=0.7)
        axes[2].plot(t, a["est_d_tau_hat"][:, i], color=ln[0].get_color(), lw=1.1,
                     label=f"d_tau,{i + 1}")
        if "est_J_hat" in a:
            ln = axes[3].plot(t, a["truth_J"][:, i, i], "--", lw=0.7)
            axes[3].plot(t, a["est_J_hat"][:, i, i], color=ln[0].get_color(), lw=1.1,
                         label=f"J_{i + 1}{i + 1}")
    late = t >= min(1.0, float(t[-1]))  # the limits leave out the start-up transient
    for ax_, key in ((axes[1], ("truth_d_f", "est_d_f_hat")),
                     (axes[2], ("truth_d_tau", "est_d_tau_hat"))):  # fmt: skip
        vals = np.concatenate([a[k][late].ravel() for k in key])
        lo, hi = np.percentile(vals, [0.5, 99.5])
        pad = 0.15 * max(hi - lo, 1e-3)
        ax_.set_ylim(lo - pad, hi + pad)
    axes[1].set_ylabel("d_f [m/s^2]")
    axes[2].set_ylabel("d_tau [N m]")
    axes[3].set_ylabel("J diagonal [kg m^2]")
    for a_ in axes:
        a_.legend(fontsize=7, loc="upper right")
        a_.grid(alpha=0.3)
        a_.set_xlabel("t [s]")
    axes[0].set_title(f"{label}: estimates (solid) vs the truth (dashed)", fontsize="medium")


def _scenario(base: str, title: str, thesis: str, phases: bool = False):
    def draw(data, quick):
        plt = pyplot()
        fig, ax = plt.subplots(3, 2, figsize=(10, 10))
        runs = [(p.replace("printed", "as printed").replace("flown", "as flown"),
                 data.get(f"{base}.{p}"), _PROFILE_STYLE[p]) for p in ("printed", "flown")]
        _err_panel(ax[0, 0], runs, "position error (log)", phases)
        _path_panel(ax[0, 1], runs)
        _estimates_panels([ax[1, 0], ax[1, 1], ax[2, 0], ax[2, 1]], data.get(f"{base}.printed"),
                          "as printed")
        fig.suptitle(f"{title} (cf. {thesis})")
        fig.tight_layout()
        return fig

    return draw


def _ch5_scenario(scen: str, title: str, phases: bool = False):
    def draw(data, quick):
        plt = pyplot()
        fig, ax = plt.subplots(1, 2, figsize=(10, 4.2))
        runs = []
        for i, design in enumerate(("absc", "absc_modified")):
            for p, ls in (("printed", "-"), ("flown", ":")):
                runs.append((f"{design}, {p}", data.get(f"ch5.{design}.{scen}.{p}"),
                             {"color": f"C{i}", "ls": ls, "lw": 1.1}))
        _err_panel(ax[0], runs, "position error (log)", phases)
        _path_panel(ax[1], runs)
        fig.suptitle(title)
        fig.tight_layout()
        return fig

    return draw


def _tv(name: str, title: str):
    def draw(data, quick):
        plt = pyplot()
        fig, ax = plt.subplots(1, 2, figsize=(10, 3.8), sharey=True)
        for a_, p in zip(ax, ("printed", "flown"), strict=True):
            keys = [(f"x{s}", f"ch4.{name}.s{s}.{p}") for s in GAIN_SCALES]
            if name == "eq429_430":
                keys.append(("(lambda, k_df) x4", f"ch4.{name}.adapt.{p}"))
            for i, (lab, k) in enumerate(keys):
                d = data.get(k)
                if _completed_window(d):
                    a_.plot(d.arrays["t"], ms.pos_error(d.arrays), lw=1, color=f"C{i}",
                            label=f"(k1, k2) {lab}" if lab.startswith("x") else lab)
            a_.set_title(f"as {p}", fontsize="medium")
            a_.set_xlabel("t [s]")
            a_.grid(alpha=0.3)
            a_.legend(fontsize=7)
        ax[0].set_ylabel("||p_tilde|| [m]")
        fig.suptitle(title)
        fig.tight_layout()
        return fig

    return draw


def _cmp(profile: str):
    dist = ("ch5", "eq429") if profile == "printed" else ("ch4", "eq429")
    designs = tuple(CMP_DESIGNS) if profile == "printed" else CMP_FLOWN

    def draw(data, quick):
        plt = pyplot()
        n = len(designs)
        fig, ax = plt.subplots(3, n, figsize=(2.6 * n, 8.2), squeeze=False)
        for j, design in enumerate(designs):
            for r, dn in enumerate(dist):
                d = data.get(f"ch5.cmp.{profile}.{dn}.{design}")
                a_ = ax[r, j]
                if _completed_window(d):
                    a = d.arrays
                    a_.plot(a["p_ref_ned"][:, 0], a["p_ref_ned"][:, 1], "k--", lw=0.7)
                    a_.plot(a["p_ned"][:, 0], a["p_ned"][:, 1], lw=0.9)
                    s, _ = error_sum(a)
                    ax[2, j].plot(a["t"], s + 1e-9, lw=0.9, label=dn)
                else:
                    a_.axis("off")
                    a_.text(0.5, 0.5, "not run" + (" (--quick)" if quick else ""),
                            ha="center", va="center", fontsize="small", transform=a_.transAxes)
                a_.set_title(f"{design}, {dn}", fontsize="small")
                a_.tick_params(labelsize=7)
            ax[2, j].set_yscale("log")
            ax[2, j].set_xlabel("t [s]", fontsize="small")
            ax[2, j].legend(fontsize=6)
            ax[2, j].tick_params(labelsize=7)
        ax[2, 0].set_ylabel("|e1|+|e2|+|e3| [m]")
        fig.suptitle(f"Sec. 5.6 as {profile}: 2-D paths (cf. Fig. 5.20) and the sum of the "
                     f"absolute errors (cf. Fig. 5.21)")
        fig.tight_layout()
        return fig

    return draw


def _nominal(data, quick):
    plt = pyplot()
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    cases = (("nom.ioabsc.observer", "IOABSC, observer differentiator"),
             ("nom.ioabsc.lowpass", "IOABSC, low-pass differentiator"),
             ("nom.ioabsc.outer", "IOABSC outer loop, perfect inner loop"),
             ("nom.absc", "ABSC, Table 5.1"), ("nom.absc_gamma", "ABSC, Gamma = 0.02"),
             ("nom.absc_modified", "modified ABSC, Table 5.1"))  # fmt: skip
    for i, (k, lab) in enumerate(cases):
        d = data.get(k)
        if not _completed_window(d):
            continue
        a = d.arrays
        ax[0].loglog(*envelope(a["t"], a["e_p"]), color=f"C{i}", lw=1.1, label=lab)
        if "e_psi" in a:
            ax[1].loglog(*envelope(a["t"], a["e_psi"]), color=f"C{i}", lw=1.1, label=lab)
    for a_, what in zip(ax, ("|p - p_d| [m]", "|psi - psi_d| [rad]"), strict=True):
        a_.axhline(1e-3, color="k", ls="--", lw=0.8)
        a_.set_xlabel("t [s]")
        a_.set_ylabel(f"max of {what} over the last 10 s")
        a_.grid(True, which="both", alpha=0.3)
    ax[0].legend(fontsize=7)
    fig.suptitle("Thesis figure-8 on the nominal plant, thesis gains (dashed: 1e-3)")
    fig.tight_layout()
    return fig


def _p(base):
    return (f"{base}.printed", f"{base}.flown")


FIGURES: dict[str, Figure] = {f.id: f for f in (
    Figure("fig.ch3.line", "ch3", "Sec. 3.3: features, estimates, position", "Fig. 3.2 a-e",
           ("ch3.line.flown", "ch3.line.default", "ch3.line.focal"), _ch3_line),
    Figure("fig.ch3.printed", "ch3", "Sec. 3.3 as printed, and each printed condition alone",
           "Fig. 3.2 a, e", ("ch3.line.printed.s0", "ch3.line.printed.s1",
                             "ch3.line.printed.s2", "ch3.line.focal", "ch3.line.noise",
                             "ch3.line.psd.s0", "ch3.line.flown"), _ch3_printed),
    Figure("fig.ch3.turn", "ch3", "Sec. 3.4 surrogate: the 30 deg turn", "Figs. 3.8-3.10",
           ("ch3.turn.flown",), _ch3_turn),
    Figure("fig.ch4.fig8_fixed", "ch4", "Figure-8, arm fixed (IOABSC)", "Figs. 4.7, 4.8, 4.11, "
           "4.12, 4.15", _p("ch4.fig8_fixed"),
           _scenario("ch4.fig8_fixed", "IOABSC, figure-8, arm fixed", "Figs. 4.7-4.15")),
    Figure("fig.ch4.fig8_moving", "ch4", "Figure-8, arm moving (IOABSC)", "Figs. 4.17, 4.18, "
           "4.21, 4.22, 4.25", _p("ch4.fig8_moving"),
           _scenario("ch4.fig8_moving", "IOABSC, figure-8, arm moving", "Figs. 4.17-4.25")),
    Figure("fig.ch4.pnp", "ch4", "Pick and place (IOABSC)", "Figs. 4.26, 4.27", _p("ch4.pnp"),
           _scenario("ch4.pnp", "IOABSC, pick and place (grey: rows of Table 4.4)",
                     "Figs. 4.26, 4.27", phases=True)),
    Figure("fig.ch4.eq429", "ch4", "Time-varying d_f of eq. 4.29", "Fig. 4.3",
           tuple(f"ch4.eq429.s{s}.{p}" for s in GAIN_SCALES for p in ("printed", "flown")),
           _tv("eq429", "||p_tilde|| under eq. 4.29 for three control-gain levels (cf. Fig. 4.3)")),
    Figure("fig.ch4.eq429_430", "ch4", "Time-varying d_f and mass, eqs. 4.29-4.30", "Fig. 4.4",
           tuple(f"ch4.eq429_430.{s}.{p}" for s in ("s1", "s2", "s3", "adapt")
                 for p in ("printed", "flown")),
           _tv("eq429_430", "||p_tilde|| under eqs. 4.29 + 4.30 (cf. Fig. 4.4)")),
    Figure("fig.nominal", "ch4", "Nominal plant: the 10-s envelope of the errors",
           "(Theorems 4.2.1, 4.3.1, 5.3.1, 5.4.1)",
           ("nom.ioabsc.observer", "nom.ioabsc.lowpass", "nom.ioabsc.outer", "nom.absc",
            "nom.absc_gamma", "nom.absc_modified"), _nominal),
    Figure("fig.ch5.fig8_fixed", "ch5", "Figure-8, arm fixed: ABSC and modified ABSC",
           "Figs. 5.2-5.9", tuple(f"ch5.{d}.fig8_fixed.{p}" for d in ("absc", "absc_modified")
                                  for p in ("printed", "flown")),
           _ch5_scenario("fig8_fixed", "ABSC and modified ABSC, figure-8, arm fixed "
                         "(cf. Figs. 5.3, 5.9)")),
    Figure("fig.ch5.fig8_moving", "ch5", "Figure-8, arm moving: ABSC and modified ABSC",
           "Figs. 5.10-5.17", tuple(f"ch5.{d}.fig8_moving.{p}" for d in ("absc", "absc_modified")
                                    for p in ("printed", "flown")),
           _ch5_scenario("fig8_moving", "ABSC and modified ABSC, figure-8, arm moving "
                         "(cf. Figs. 5.11, 5.17)")),
    Figure("fig.ch5.pnp", "ch5", "Pick and place: ABSC and modified ABSC", "Figs. 5.18, 5.19",
           tuple(f"ch5.{d}.pnp.{p}" for d in ("absc", "absc_modified")
                 for p in ("printed", "flown")),
           _ch5_scenario("pnp", "ABSC and modified ABSC, pick and place (cf. Figs. 5.18, 5.19)",
                         phases=True)),
    Figure("fig.ch5.cmp.printed", "ch5", "Sec. 5.6 as printed", "Figs. 5.20, 5.21",
           tuple(f"ch5.cmp.printed.{dn}.{d}" for dn in ("ch5", "eq429") for d in CMP_DESIGNS),
           _cmp("printed")),
    Figure("fig.ch5.cmp.flown", "ch5", "Sec. 5.6 as flown", "Figs. 5.20, 5.21",
           tuple(f"ch5.cmp.flown.{dn}.{d}" for dn in ("ch4", "eq429") for d in CMP_FLOWN),
           _cmp("flown")),
)}  # fmt: skip


def figures_for(chapters) -> list[Figure]:
    """The figures of the given chapters, in report order."""
    return [f for f in FIGURES.values() if f.chapter in set(chapters)]
