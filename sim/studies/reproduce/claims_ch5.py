"""The claims of Ch. 5 (ABSC and modified ABSC on the Sec. 5.5 scenarios, the Sec. 5.6
comparison) and its nominal-plant results (Theorems 5.3.1, 5.4.1, 5.4.2)."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from sim.studies.reproduce import measures as ms
from sim.studies.reproduce.claims_common import (
    NOM_LABELS,
    Context,
    claim,
    fig8_bound,
    no_value,
    on_run,
    pnp_holds,
    run_of,
    threshold,
    to_zero,
)
from sim.studies.reproduce.experiments import CMP_DESIGNS
from sim.studies.reproduce.verdict import Claim, Measurement, Ref, Tolerance

__all__ = ["CH5_CLAIMS"]


_ERR_CH5 = Ref("docs/errata/ch5.md", "Full-simulator gains",
               "the full-simulator gains (lambda = 0.1; absc-modified also z_psi_max = 0.5) and "
               "the ch4 disturbance (0.2 instead of Sec. 5.5's 0.3 N m, which exceeds the yaw "
               "authority) on the rotor limits")  # fmt: skip


_ERR_CMP = Ref("docs/errata/compare.md", "Errata: the comparison of Sec. 5.6",
               "Table 5.1 for 'Table 3.3'; Fig. 5.21 read as |e1| + |e2| + |e3| over time")


_ERR_UDBSC = Ref("docs/compare.md", "Choices and why",
                 "UDBSC's 'time-varying disturbance' read as eq. 4.29's d_f (the arm moving)")


_DESIGN_KEY = {"absc": "absc", "absc-modified": "absc_modified"}


_PROJ_NAMES = {"u": "the thrust ceiling (u <= 2 m g)", "a": "the box on a_hat",
               "d": "the box on d_hat"}  # fmt: skip


def _projections(a: dict) -> str:
    """When each projection of the run acted: its total time and first-last span [s]."""
    t, parts = a["t"], []
    for k in sorted(x for x in a if x.startswith("est_proj_")):
        on = np.nonzero(np.diff(a[k]) > 0)[0]
        name = _PROJ_NAMES.get(k[9:].removesuffix("_time"), k[9:])
        if on.size:
            parts.append(f"{name} {ms.fmt3(float(a[k][-1]))} s (between {t[on[0]]:.2f} and "
                         f"{t[on[-1] + 1]:.2f} s)")
    return ", ".join(parts) or "no projection"


def _per_profile(key: str, scen: str, text) -> Callable[[Context], str]:
    """A cause made of ``text(arrays)`` for each completed profile of run ch5.key.scen."""

    def cause(ctx) -> str:
        parts = []
        for prof in ("printed", "flown"):
            d = ctx.get(f"ch5.{key}.{scen}.{prof}")
            if d is not None and d.status == "completed":
                parts.append(f"as {prof}: {text(d.arrays)}")
        return "; ".join(parts)

    return cause


def _tracking_cause(key: str, scen: str):
    """The measured cause of a Ch. 5 tracking claim that fails: what the estimates, the
    projections and the rotors did (read from the runs)."""

    def text(a) -> str:
        a_err = abs(a["est_a_hat"][-1] * a["truth_m"][-1] - 1.0)
        return (f"|a_hat - a|/a = {ms.fmt3(a_err)} at the end, the rotors saturated "
                f"{100 * float(np.mean(a['saturated'])):.0f} % of the time; projections: "
                f"{_projections(a)}")

    measured = _per_profile(key, scen, text)
    if scen == "pnp":
        return measured

    def cause(ctx) -> str:
        return (measured(ctx) + ". The 3-m start loads the direction (a_hat, d_f3_hat) that "
                "the planar figure-8 hardly excites, which Table 5.1's adaptation unloads "
                "over minutes (docs/errata/ch5.md § Gaps in the arguments, persistence of "
                "excitation); as flown, lambda = 0.1 slows it further (§ Full-simulator gains)")

    return cause


def _projection_cause(key: str, scen: str):
    """Which projection kept the estimates bounded, and when (read from the runs)."""
    return _per_profile(key, scen, lambda a: _projections(a) + "; every estimate finite"
                        if all(np.all(np.isfinite(v)) for k, v in a.items()
                               if k.startswith("est_")) else _projections(a))  # fmt: skip


def _est_bounded(base: str):
    """Claims 41, 43: estimates finite, and the projections never acted."""

    @on_run(base)
    def measure(ctx, d):
        a = d.arrays
        est = [v for k, v in a.items() if k.startswith("est_") and not k.startswith("est_proj")]
        finite = all(bool(np.all(np.isfinite(v))) for v in est)
        proj = {k[9:]: float(a[k][-1]) for k in a if k.startswith("est_proj_")}
        total = sum(proj.values())
        return Measurement(total, (("every estimate finite", finite),),
                           note="projection active [s]: " + ", ".join(
                               f"{k} {ms.fmt3(v)}" for k, v in proj.items()), quick=ctx.quick)

    return measure


def _pnp_convergent(base: str):
    holds = pnp_holds(base)

    def measure(ctx, profile):
        m = holds(ctx, profile)
        d = run_of(ctx, base, profile)
        if m is None or m.value is None:
            return m
        final = float(ms.pos_error(d.arrays)[-1])
        return Measurement(max(m.value, final), note=f"{m.note}; final {ms.fmt3(final)}",
                           quick=ctx.quick)

    return measure


def _same(ctx, profile):
    ratios, notes = [], []
    for scen in ("fig8_fixed", "fig8_moving", "pnp"):
        a_ = ctx.get(f"ch5.absc.{scen}.{profile}")
        m_ = ctx.get(f"ch5.absc_modified.{scen}.{profile}")
        if a_ is None or m_ is None:
            return None
        for d in (a_, m_):
            if d.status != "completed":
                return no_value(d, scen)
        vals = []
        for d in (a_, m_):
            t, e = d.arrays["t"], ms.pos_error(d.arrays)
            sel = (t >= ms.SETTLE) & (t < 80.0)
            vals.append((ms.wmax(e, sel), float(e[-1])))
        for k, what in ((0, "max after 10 s"), (1, "final")):
            x, y = vals[0][k], vals[1][k]
            r = 1.0 if abs(x - y) <= 0.01 else max(x / y, y / x)
            ratios.append(r)
            notes.append(f"{scen} {what} {ms.fmt3(x)} vs {ms.fmt3(y)}")
    return Measurement(max(ratios), note="absc vs absc-modified: " + "; ".join(notes),
                       quick=ctx.quick)


def _cmp_runs(ctx, profile: str, dist: str, designs):
    pref = f"ch5.cmp.{profile}.{dist}."
    return {d: ctx.get(pref + d) for d in designs}


def _udbsc_envelope(ctx, profile):
    d = ctx.get(f"ch5.cmp.{profile}.eq429.udbsc")
    if d is None:
        return None
    a, t = d.arrays, d.arrays["t"]
    if not np.any(t >= ms.SETTLE):
        return no_value(d)
    s = np.abs(a["p_ned"] - a["p_ref_ned"]).sum(axis=1)
    e = ms.pos_error(a)
    return Measurement(ms.wmax(s, t >= ms.SETTLE), note=f"{d.status}; max |e| after 10 s "
                       f"{ms.fmt3(ms.wmax(e, t >= ms.SETTLE))} m", quick=ctx.quick)


def _udbsc_bounded(ctx, profile):
    d = ctx.get(f"ch5.cmp.{profile}.eq429.udbsc")
    if d is None or d.status != "completed":
        return no_value(d)  # None: the run is missing
    a, t = d.arrays, d.arrays["t"]
    e = ms.pos_error(a)
    w1, w2 = ms.windows(t)
    return Measurement(ms.wmax(e, w2) / ms.wmax(e, w1),
                       (("finite", bool(np.all(np.isfinite(a["p_ned"])))),),
                       note=f"max |e| W1 {ms.fmt3(ms.wmax(e, w1))}, W2 {ms.fmt3(ms.wmax(e, w2))} m",
                       quick=ctx.quick)  # fmt: skip


def _cmp_integrals(ctx, profile, since: float = 0.0) -> dict[str, float] | None:
    """int_since^T s dt [m s] of each Sec. 5.6 design (inf if it did not complete)."""
    dist = "ch5" if profile == "printed" else "ch4"
    runs = _cmp_runs(ctx, profile, dist, CMP_DESIGNS)
    if any(d is None for d in runs.values()):
        return None
    return {k: (ms.integral_sum(d.arrays, since) if d.status == "completed" else math.inf)
            for k, d in runs.items()}  # fmt: skip


def _absc_best(ctx, profile):
    ints, late = _cmp_integrals(ctx, profile), _cmp_integrals(ctx, profile, ms.SETTLE)
    if ints is None:
        return None
    unknown = ("udbsc", "dobsc", "ioabsc", "absc-modified")
    rank = 1 + sum(ints[k] < ints["absc-modified"] for k in unknown if k != "absc-modified")
    rank_all = 1 + sum(ints[k] < ints["absc-modified"] for k in ints if k != "absc-modified")
    order = sorted(ints, key=ints.get)
    return Measurement(float(rank), note=f"rank among the designs with unknowns {rank} (among "
                       f"all five {rank_all}); int s dt [m s]: " + ", ".join(
                           f"{k} {ms.fmt3(ints[k])}" for k in order)
                       + "; over [10 s, T]: " + ", ".join(f"{k} {ms.fmt3(late[k])}"
                                                          for k in order),
                       quick=ctx.quick)  # fmt: skip


def _absc_best_cause(ctx) -> str:
    """Which design has the smallest error integral in each profile (read from the runs)."""
    parts = []
    for prof in ("printed", "flown"):
        ints = _cmp_integrals(ctx, prof)
        if ints is not None:
            best = min(ints, key=ints.get)
            parts.append(f"as {prof} {best} has the smallest int s dt ({ms.fmt3(ints[best])} "
                         f"m s against absc-modified's {ms.fmt3(ints['absc-modified'])})")
    return ("; ".join(parts) + ". The Ch. 5 designs carry the slowly unloaded (a_hat, "
            "d_f3_hat) error of the 3-m start (docs/errata/ch5.md § Gaps in the arguments) "
            "and, as flown, lambda = 0.1 and the rotors' saturation (docs/compare.md)")


_ERR_GAMMA = Ref("docs/tracking.md", "ABSC", "Gamma = 0.02 instead of Table 5.1's 0.001")


def _ch5_claims() -> list[Claim]:
    out = []
    both = ("printed", "flown")
    out.append(claim(
        "ch5.absc_vs_modified.no_noticeable_difference", "ch5", "Sec. 5.5", 2621,
        "for the same UAM-V and arm trajectory, model parameters, initial conditions, and "
        "control gains, there is no noticeable difference between the simulation results of "
        "two approaches", "no noticeable difference",
        "largest ratio (>= 1) of absc's and absc-modified's max |e| after 10 s and final |e| "
        "(1 when within 0.01 m), over the three scenarios", threshold("same", "<="), _same,
        {p: tuple(f"ch5.{d}.{s}.{p}" for d in ("absc", "absc_modified")
                  for s in ("fig8_fixed", "fig8_moving", "pnp")) for p in both},
        deviation=_ERR_CH5, cause="the two designs converge differently: ABSC's slowly "
        "unloaded (a_hat, d_f3_hat) error against the modified design's position floor (the "
        "gap of Theorem 5.4.1, docs/errata/ch5.md); the ratios are in the note",
        figures=("fig.ch5.fig8_fixed", "fig.ch5.fig8_moving")))
    for key in _DESIGN_KEY.values():
        name = "modified ABSC (Sec. 5.4)" if key == "absc_modified" else "ABSC (Secs. 5.2-5.3)"
        fx = {p: (f"ch5.{key}.fig8_fixed.{p}",) for p in both}
        mv = {p: (f"ch5.{key}.fig8_moving.{p}",) for p in both}
        pp = {p: (f"ch5.{key}.pnp.{p}",) for p in both}
        kw = {"deviation": _ERR_CH5}
        fixed_cause = {"cause": _tracking_cause(key, "fig8_fixed")}
        moving_cause = {"cause": _tracking_cause(key, "fig8_moving")}
        pnp_cause = {"cause": _tracking_cause(key, "pnp")}
        out += [
            claim(f"ch5.{key}.fig8_fixed.pos_err_converges", "ch5", f"Sec. 5.5, {name}", 2623,
               "The position tracking errors shown in Figure 5.3 converge to a small "
               "neighbourhood around origin as time goes to infinity.", "a small neighbourhood",
               "max |p - p_d| over W2, not growing [m]", threshold("small_bound", "<="),
               fig8_bound(f"ch5.{key}.fig8_fixed"), fx,
               figures=("fig.ch5.fig8_fixed",), **kw, **fixed_cause),
            claim(f"ch5.{key}.fig8_fixed.estimates_bounded", "ch5", f"Sec. 5.5, {name}", 2623,
               "The estimates for UAM-V mass admittance a, force disturbance d_f, inertia J_v and "
               "torque disturbance d_tau ... are bounded predicted by theory.",
               "bounded by the theory", "time the projections of a_hat, u, d_hat acted [s] "
               "(0: bounded without them); every estimate finite",
               Tolerance("<=", 0.0, "s", True, "= 0 s (bounded without projection) [ours]"),
               _est_bounded(f"ch5.{key}.fig8_fixed"), fx, figures=("fig.ch5.fig8_fixed",),
               cause=_projection_cause(key, "fig8_fixed"), **kw),
            claim(f"ch5.{key}.fig8_moving.pos_err_small_oscillations", "ch5",
               f"Sec. 5.5, {name}", 2625,
               "The position errors shown in Figure 5.11 exhibit small oscillations close to "
               "origin.", "small oscillations", "max |p - p_d| on [10 s, T], not growing [m]",
               threshold("small_osc", "<="), fig8_bound(f"ch5.{key}.fig8_moving", "after"), mv,
               figures=("fig.ch5.fig8_moving",), **kw, **moving_cause),
            claim(f"ch5.{key}.fig8_moving.estimates_bounded", "ch5", f"Sec. 5.5, {name}", 2667,
               "The plots in Figures 5.12, 5.13 and 5.14 show that estimated parameters and "
               "disturbances are bounded.", "bounded",
               "time the projections acted [s]; every estimate finite",
               Tolerance("<=", 0.0, "s", True, "= 0 s (bounded without projection) [ours]"),
               _est_bounded(f"ch5.{key}.fig8_moving"), mv, figures=("fig.ch5.fig8_moving",),
               cause=_projection_cause(key, "fig8_moving"), **kw),
            claim(f"ch5.{key}.pnp.convergent", "ch5", f"Sec. 5.5, {name}", 2679,
               "It is evident that the tracking errors are convergent for the UAM-V tracking",
               "convergent", "max |e| 0.1 s before the end of each hold of Table 4.4 and at "
               "the end [m]", threshold("hold", "<"), _pnp_convergent(f"ch5.{key}.pnp"), pp,
               figures=("fig.ch5.pnp",), **kw, **pnp_cause),
        ]  # fmt: skip
    cmp_p = {"printed": tuple(f"ch5.cmp.printed.ch5.{d}" for d in CMP_DESIGNS),
             "flown": tuple(f"ch5.cmp.flown.ch4.{d}" for d in CMP_DESIGNS)}
    ud = {"printed": ("ch5.cmp.printed.eq429.udbsc",), "flown": ("ch5.cmp.flown.eq429.udbsc",)}
    Fc = ("fig.ch5.cmp.printed", "fig.ch5.cmp.flown")
    out += [
        claim("ch5.cmp.udbsc_beyond_envelope", "ch5", "Sec. 5.6, Figs. 5.20b, 5.21", 2725,
           "From Figure 5.21, although its absolute position error remains in a bounded region, "
           "the region is too large that it is even bigger than the whole flight envelope of the "
           "desired trajectory.", "bigger than the flight envelope",
           "max of |e1| + |e2| + |e3| on [10 s, T] for UDBSC under eq. 4.29 [m]",
           threshold("envelope", ">"), _udbsc_envelope, ud, reading=_ERR_UDBSC, figures=Fc),
        claim("ch5.cmp.udbsc_bounded", "ch5", "Sec. 5.6, Fig. 5.21", 2725,
           "its absolute position error remains in a bounded region", "bounded",
           "max |e| over W2 / over W1 for UDBSC under eq. 4.29", threshold("growth_udbsc", "<="),
           _udbsc_bounded, ud, reading=_ERR_UDBSC, figures=Fc),
        claim("ch5.cmp.absc_best", "ch5", "Sec. 5.6, Figs. 5.20, 5.21", 2730,
           "It is clear that ABSC performs better than the other approaches in the presence of "
           "parameter variation and time-varying forces and torques acting on the UAM-V due to "
           "arm motion.", "ABSC best", "rank of absc-modified by int_0^T (|e1| + |e2| + |e3|) "
           "dt among UDBSC, DOBSC, IOABSC and itself (1 = best)",
           Tolerance("<=", 1.0, "", False, "= 1 (best)"), _absc_best, cmp_p, reading=_ERR_CMP,
           deviation=Ref(_ERR_CMP.path, _ERR_CMP.section, _ERR_CMP.what + "; " + _ERR_CH5.what),
           cause=_absc_best_cause, figures=Fc),
        # ------------------------------------------------------------ nominal plant
        claim("nom.absc.pos_below_1e-3", "ch5", "Thm. 5.3.1 (nominal plant)", 2251,
           "[z1 ... z4, z_psi1] -> 0", "z_1 -> 0",
           "time from which |p - p_d| < 1e-3 m holds to the end [s]",
           Tolerance("<", math.inf, "s", True, "reached (|e| < 1e-3 m to the end) [ours]"),
           to_zero("nom.absc"), {"printed": ("nom.absc",)}, labels=NOM_LABELS,
           kind="quantitative", figures=("fig.nominal",)),
        claim("nom.absc.yaw_below_1e-3", "ch5", "Thm. 5.3.1 (nominal plant)", 2251,
           "[z1 ... z4, z_psi1] -> 0", "z_psi1 -> 0",
           "time from which |psi - psi_d| < 1e-3 rad holds to the end [s]",
           Tolerance("<", math.inf, "s", True, "reached (< 1e-3 rad to the end) [ours]"),
           to_zero("nom.absc", "e_psi"), {"printed": ("nom.absc",)},
           cause="the slow inertia adaptation (Gamma = 0.001 from J_v_hat(0) = 0.6 J_v) leaves a "
           "periodic z4 that the first-order yaw channel sees; with Gamma = 0.02 it passes "
           "(nom.absc_gamma.yaw_below_1e-3)", labels=NOM_LABELS, kind="quantitative",
           figures=("fig.nominal",)),
        claim("nom.absc_gamma.yaw_below_1e-3", "ch5", "Thm. 5.3.1 (diagnostic)", 2251,
           "[z1 ... z4, z_psi1] -> 0", "z_psi1 -> 0 (with a faster inertia adaptation)",
           "time from which |psi - psi_d| < 1e-3 rad holds to the end [s]",
           Tolerance("<", math.inf, "s", True, "reached (< 1e-3 rad to the end) [ours]"),
           to_zero("nom.absc_gamma", "e_psi"), {"printed": ("nom.absc_gamma",)},
           reading=_ERR_GAMMA, labels=NOM_LABELS, kind="diagnostic",
           figures=("fig.nominal",)),
        claim("nom.absc_modified.yaw_below_1e-3", "ch5", "Thms. 5.4.1, 5.4.2 (nominal plant)", 2738,
           "global asymptotic convergence of position errors at origin and local asymptotic "
           "convergence for yaw tracking error", "z_psi -> 0",
           "time from which |psi - psi_d| < 1e-3 rad holds to the end [s]",
           Tolerance("<", math.inf, "s", True, "reached (< 1e-3 rad to the end) [ours]"),
           to_zero("nom.absc_modified", "e_psi"), {"printed": ("nom.absc_modified",)},
           labels=NOM_LABELS, kind="quantitative", figures=("fig.nominal",)),
        claim("nom.absc_modified.pos_below_1e-3", "ch5", "Thms. 5.4.1, 5.4.2 (nominal plant)", 2738,
           "global asymptotic convergence of position errors at origin", "z_1 -> 0",
           "time from which |p - p_d| < 1e-3 m holds to the end [s]",
           Tolerance("<", math.inf, "s", True, "reached (|e| < 1e-3 m to the end) [ours]"),
           to_zero("nom.absc_modified"), {"printed": ("nom.absc_modified",)},
           cause="the gap of Theorem 5.4.1: the cross term of eq. 5.78 has no sign and no bound "
           "(docs/errata/ch5.md, Gaps in the arguments; docs/tracking.md)",
           labels=NOM_LABELS, kind="quantitative", figures=("fig.nominal",)),
    ]  # fmt: skip
    return out


CH5_CLAIMS: list[Claim] = _ch5_claims()
