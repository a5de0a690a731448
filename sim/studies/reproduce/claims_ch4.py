"""The claims of Ch. 4 (IOABSC: Sec. 4.2.4 and the Sec. 4.4 scenarios) and its
nominal-plant results (Theorems 4.2.1 and 4.3.1, docs/tracking.md)."""

from __future__ import annotations

import math

import numpy as np

from sim.studies.reproduce import measures as ms
from sim.studies.reproduce.cache import RunData
from sim.studies.reproduce.claims_common import (
    NOM_LABELS,
    THRESHOLDS,
    claim,
    fig8_bound,
    no_value,
    on_run,
    pnp_holds,
    run_of,
    threshold,
    to_zero,
)
from sim.studies.reproduce.setups import TOL, pe_measures
from sim.studies.reproduce.verdict import Claim, Measurement, Ref, Tolerance

__all__ = ["CH4_CLAIMS"]


_ERR_CH4 = Ref("docs/errata/ch4.md", "Specification gaps",
               "IOABSC's robustness options (saturated errors, boxes on the estimates, tilt and "
               "rate limits of the command filter, the measured yaw in eq. 4.4) on the rotor "
               "limits of the thesis vehicle")  # fmt: skip


_ERR_TV = Ref("docs/errata/scenarios.md", "Errata",
              "eq. 4.29's d_f read as an acceleration applied as m(t) d_f(t); eq. 4.30 as a "
              "factor on the vehicle mass; the gains and the plant of Figs. 4.3/4.4 are ours "
              "(figure-8, arm fixed, (k1, k2) x 1, 2, 3 and (lambda, k_df) x 4)")  # fmt: skip


_ERR_PNP = Ref("docs/errata/scenarios.md", "Errata",
               "Table 4.4 with its errata (row 67 s 'Extended', one half-sine of h, the sigmoid "
               "made continuous) and our placement of the cube and the tables")  # fmt: skip


@on_run("ch4.fig8_fixed")
def _fast(ctx, d):
    a, t = d.arrays, d.arrays["t"]
    tp = ms.settle_time(t, ms.pos_error(a), 0.05)
    ty = ms.settle_time(t, ms.yaw_error(a), 0.05)
    return Measurement(max(tp, ty), note=f"|e| < 0.05 m from {ms.fmt3(tp)} s, |e_psi| < 0.05 "
                       f"rad from {ms.fmt3(ty)} s", quick=ctx.quick)  # fmt: skip


@on_run("ch4.fig8_fixed")
def _df_xy(ctx, d):
    a, t = d.arrays, d.arrays["t"]
    err = np.abs(a["est_d_f_hat"][:, :2] - a["truth_d_f"][:, :2])
    w1, w2 = ms.windows(t)
    e1, e2 = float(ms.wmean(err, w1).max()), float(ms.wmean(err, w2).max())
    return Measurement(e2, (("W2 error < W1 error", e2 < e1),),
                       note=f"mean |d_f_hat,i - d_f,i| (i = 1, 2) W1 {ms.fmt3(e1)}, W2 "
                       f"{ms.fmt3(e2)} m/s^2", quick=ctx.quick)  # fmt: skip


@on_run("ch4.fig8_fixed")
def _a_hat_settle(ctx, d):
    a, t = d.arrays, d.arrays["t"]
    _, w2 = ms.windows(t)
    i0 = int(np.argmax(w2))
    ah, df3 = a["est_a_hat"], a["est_d_f_hat"][:, 2]
    drift = abs(ah[-1] - ah[i0]) / abs(ah[i0])
    d3 = abs(df3[-1] - df3[i0])
    lim = THRESHOLDS["df_err"][0]
    finite = bool(np.all(np.isfinite(ah)) and np.all(np.isfinite(df3)))
    return Measurement(drift, ((f"|d_f3_hat drift| < {lim} m/s^2 [ours]", d3 < lim),
                               ("finite", finite)),
                       note=f"a_hat {ah[i0]:.4f} -> {ah[-1]:.4f} (1/m = "
                       f"{1 / a['truth_m'][-1]:.4f}), d_f3_hat {df3[i0]:.3f} -> "
                       f"{df3[-1]:.3f} over W2",
                       quick=ctx.quick)  # fmt: skip


def _att(base: str):
    @on_run(base)
    def measure(ctx, d):
        a, t = d.arrays, d.arrays["t"]
        e = ms.att_error(a)
        return Measurement(ms.wmax(e, t >= ms.SETTLE), note="max of |(phi, theta) - filtered "
                           "command| and |e_psi|", quick=ctx.quick)

    return measure


@on_run("ch4.fig8_fixed")
def _dtau_mean(ctx, d):
    a, t = d.arrays, d.arrays["t"]
    _, w2 = ms.windows(t)
    diff = ms.wmean(a["est_d_tau_hat"] - a["truth_d_tau"], w2)
    return Measurement(float(np.max(np.abs(diff))), note="mean (d_tau_hat - d_tau) over W2 = "
                       + ", ".join(ms.fmt3(x) for x in diff), quick=ctx.quick)


def _J_bounded(base: str):
    @on_run(base)
    def measure(ctx, d):
        e = ms.J_error(d.arrays)
        ratio = float(np.max(e) / e[0]) if e[0] > 0 else math.inf
        return Measurement(ratio, (("finite", bool(np.all(np.isfinite(e)))),),
                           note=f"||J_hat - J||_F from {ms.fmt3(e[0])} to {ms.fmt3(e[-1])}, "
                           f"max {ms.fmt3(np.max(e))} kg m^2", quick=ctx.quick)  # fmt: skip

    return measure


@on_run("ch4.fig8_moving")
def _df_bounded(ctx, d):
    a, t = d.arrays, d.arrays["t"]
    dfh = a["est_d_f_hat"]
    pc = a.get("est_projection_count", np.zeros(len(t)))
    grow = float(pc[-1] - ms.at(t, pc, ms.SETTLE))
    return Measurement(float(np.max(np.abs(dfh))), (("finite", bool(np.all(np.isfinite(dfh)))),
                       ("no projection after 10 s", grow == 0.0)),
                       note=f"projection steps after 10 s: {grow:g}", quick=ctx.quick)


@on_run("ch4.fig8_moving")
def _dtau2(ctx, d):
    a, t = d.arrays, d.arrays["t"]
    sd = a["truth_d_tau"][t >= ms.SETTLE].std(axis=0)
    return Measurement(float(sd[1] / max(sd[0], sd[2])),
                       note="std of the true d_tau over [10 s, T] = "
                       + ", ".join(ms.fmt3(x) for x in sd) + " N m", quick=ctx.quick)


@on_run("ch4.fig8_moving")
def _dtau_smooth(ctx, d):
    a, t = d.arrays, d.arrays["t"]
    sel = t >= ms.SETTLE
    est, tru = a["est_d_tau_hat"][sel], a["truth_d_tau"][sel]
    smoother = bool(np.all(est.std(axis=0) < tru.std(axis=0)))
    diff = np.abs(est.mean(axis=0) - tru.mean(axis=0))
    return Measurement(float(diff.max()), (("std(d_tau_hat,i) < std(d_tau,i) for every i",
                                            smoother),),
                       note="std estimate / truth = " + ", ".join(
                           f"{ms.fmt3(x)}/{ms.fmt3(y)}" for x, y in zip(
                               est.std(axis=0), tru.std(axis=0), strict=True)),
                       quick=ctx.quick)  # fmt: skip


def _fixed_vs_moving(ctx, profile):
    f, m = run_of(ctx, "ch4.fig8_fixed", profile), run_of(ctx, "ch4.fig8_moving", profile)
    if f is None or m is None:
        return None
    for d in (f, m):
        if d.status != "completed":
            return no_value(d)
    ef, em = ms.pos_error(f.arrays), ms.pos_error(m.arrays)
    tf, tm = f.arrays["t"], m.arrays["t"]
    mf, mm = ms.wmax(ef, tf >= ms.SETTLE), ms.wmax(em, tm >= ms.SETTLE)
    return Measurement(mf / mm, (("final |e| fixed < moving", ef[-1] < em[-1]),),
                       note=f"max after 10 s {ms.fmt3(mf)} vs {ms.fmt3(mm)} m, final "
                       f"{ms.fmt3(ef[-1])} vs {ms.fmt3(em[-1])} m", quick=ctx.quick)


def _pnp_close(base: str):
    @on_run(base)
    def measure(ctx, d):
        a, t = d.arrays, d.arrays["t"]
        e = ms.pos_error(a)
        sel = (t >= ms.SETTLE) & (t < 80.0)
        i = int(np.argmax(np.where(sel, e, -1.0)))
        return Measurement(ms.wmax(e, sel), note=f"max on [10, {min(80.0, t[-1]):g}) s at "
                           f"t = {t[i]:.1f} s", quick=ctx.quick)  # fmt: skip

    return measure


@on_run("ch4.pnp")
def _pnp_stable(ctx, d):
    a, t = d.arrays, d.arrays["t"]
    e = ms.pos_error(a)
    before = ms.at(t, e, 79.9)
    checks = ((f"|e(79.9 s)| < {THRESHOLDS['hold'][0]} m", before < 0.05),) if t[-1] >= 80 else ()
    return Measurement(float(e[-1]), checks, note=f"|e| at 79.9 s {ms.fmt3(before)} m, at the "
                       f"end ({t[-1]:g} s) {ms.fmt3(e[-1])} m", quick=ctx.quick)


@on_run("ch4.pnp")
def _cube(ctx, d):
    a, t = d.arrays, d.arrays["t"]
    pw, att = a["payload_world"], a["payload_attached"].astype(bool)
    on = np.nonzero(att)[0]
    if on.size == 0:
        return Measurement(None, note="the cube was never grasped")
    jump = float(np.linalg.norm(pw[on[0], :3] - pw[on[0] - 1, :3]))
    checks = []
    note = f"the cube jumped {ms.fmt3(jump)} m into the gripper at {t[on[0]]:.2f} s"
    tables = d.info.get("scene", {}).get("tables", [])
    if t[-1] > 70.5 and len(tables) == 2:
        centre = np.asarray(tables[1]["center_world"][:2])
        off = float(np.linalg.norm(pw[-1, :2] - centre))
        checks.append((f"cube within {THRESHOLDS['place'][0]} m of table 2's centre", off < 0.15))
        note += f"; placed {ms.fmt3(off)} m from table 2's centre"
    return Measurement(jump, tuple(checks), note=note, quick=ctx.quick)


def _tv_bound(name: str):
    """Claims 35, 37: bounded at every gain level."""

    def measure(ctx, profile):
        vals, checks, notes = [], [], []
        for s in ctx.scales:
            d = ctx.get(f"ch4.{name}.s{s}.{profile}")
            if d is None:
                return None
            if d.status != "completed":
                return no_value(d, f"gain scale {s}")
            a, t = d.arrays, d.arrays["t"]
            e = ms.pos_error(a)
            w1, w2 = ms.windows(t)
            vals.append(ms.wmax(e, t >= ms.SETTLE))
            checks.append((f"x{s}: max W2 <= 1.1 max W1 [ours]",
                           ms.wmax(e, w2) <= 1.1 * ms.wmax(e, w1)))  # fmt: skip
            notes.append(f"x{s}: {ms.fmt3(vals[-1])} m")
        return Measurement(max(vals), tuple(checks), note="max |e| after 10 s, " + ", ".join(notes),
                           quick=ctx.quick)  # fmt: skip

    return measure


def _bound_of(d: RunData) -> float:
    return ms.wmax(ms.pos_error(d.arrays), d.arrays["t"] >= ms.SETTLE)


def _tv_cause(ctx) -> str:
    """Why eqs. 4.29 + 4.30 leave a larger bound than eq. 4.29 alone (read from the runs)."""
    parts = []
    for prof in ("printed", "flown"):
        alone, both = ctx.get(f"ch4.eq429.s1.{prof}"), ctx.get(f"ch4.eq429_430.s1.{prof}")
        fast = ctx.get(f"ch4.eq429_430.adapt.{prof}")
        if not all(d is not None and d.status == "completed" for d in (alone, both, fast)):
            continue
        m = both.arrays["truth_m"]
        swing = 0.5 * (float(np.max(m)) - float(np.min(m))) / float(np.mean(m))
        parts.append(f"as {prof}, max |e| after 10 s is {ms.fmt3(_bound_of(alone))} m under "
                     f"eq. 4.29 alone and {ms.fmt3(_bound_of(both))} m once eq. 4.30 makes the "
                     f"mass swing by +-{100 * swing:.0f} %; the adaptation (lambda, k_df) x 4 "
                     f"brings it to {ms.fmt3(_bound_of(fast))} m")  # fmt: skip
    return "; ".join(parts)


def _tv_gains(name: str, adapt: bool):
    """Claims 36, 38: the bound B(s) falls with the gain scale s (and with 4x adaptation)."""

    def measure(ctx, profile):
        runs = {s: ctx.get(f"ch4.{name}.s{s}.{profile}") for s in ctx.scales}
        if any(d is None for d in runs.values()):
            return None
        for s, d in runs.items():
            if d.status != "completed":
                return no_value(d, f"gain scale {s}")
        B = {s: _bound_of(d) for s, d in runs.items()}
        s_sorted = sorted(B)
        ratios = [B[b] / B[a] for a, b in zip(s_sorted, s_sorted[1:], strict=False)]
        checks, note = (), "B = " + ", ".join(f"x{s}: {ms.fmt3(B[s])} m" for s in s_sorted)
        if adapt:
            dd = ctx.get(f"ch4.{name}.adapt.{profile}")
            if dd is None:
                return None
            if dd.status != "completed":
                return no_value(dd, "(lambda, k_df) x 4")
            Ba = _bound_of(dd)
            checks = (("B((lambda, k_df) x 4) < B(x1)", Ba < B[s_sorted[0]]),)
            note += f", (lambda, k_df) x 4: {ms.fmt3(Ba)} m"
        return Measurement(max(ratios), checks, note=note, quick=ctx.quick)

    return measure


_ERR_DIFF = Ref("docs/errata/ch4.md", "Specification gaps",
                "the third-order observer differentiator instead of the unspecified "
                "'numerical derivatives ... low-pass filter' of Sec. 4.3")  # fmt: skip


_ERR_PE = Ref("docs/errata/ch4.md", "Outer loop",
              "eq. 4.24 is sufficient for eq. 4.22 but not necessary; the eq. 4.22 measure, not "
              "eq. 4.24's, predicts the convergence rate")  # fmt: skip


def _pe(ctx, profile):
    if profile != "printed":
        return None
    r10, r5, rh = (ctx.get(f"nom.ioabsc.pe.{k}") for k in ("T10", "T5", "hover"))
    if r10 is None or r5 is None or rh is None:
        return None
    for d in (r10, r5, rh):
        if d.status != "completed":
            return no_value(d)
    m10 = pe_measures(r10.arrays["t"], r10.arrays["F"], 30.0, 10.0)
    m5 = pe_measures(r5.arrays["t"], r5.arrays["F"], 140.0, 10.0)
    mh = pe_measures(rh.arrays["t"], rh.arrays["F"], 15.0, 10.0)
    rate10 = ms.decay_rate(r10.arrays["t"], r10.arrays["a_err"], 15.0, 40.0)
    rate5 = ms.decay_rate(r5.arrays["t"], r5.arrays["a_err"], 40.0, float(r5.arrays["t"][-1]))
    V = r10.arrays["V"]
    checks = (("a_hat converges on the thesis figure-8 (decay rate < 0)", rate10 < 0),
              ("V_2 non-increasing (Theorem 4.2.1)", bool(np.max(np.diff(V)) <= 1e-8 * V[0])))
    return Measurement(m10[0], checks, note=(
        f"eq. 4.24 / eq. 4.22 measures per 10 s: figure-8 T = 10 s {ms.fmt3(m10[0])} / "
        f"{ms.fmt3(m10[1])}, T = 5 s {ms.fmt3(m5[0])} / {ms.fmt3(m5[1])}, hover "
        f"{ms.fmt3(mh[0])} / {ms.fmt3(mh[1])}; |a_hat - a|/a decays at {ms.fmt3(rate10)} 1/s "
        f"(T = 10 s, time constant {ms.fmt3(-1 / rate10)} s) and {ms.fmt3(rate5)} 1/s (T = 5 s): "
        f"{ms.fmt3(rate5 / rate10)} x faster"))


def _floor(ctx, profile):
    d = ctx.get("nom.ioabsc.floor." + ("lowpass" if profile == "printed" else "observer"))
    if d is None or d.status != "completed":
        return no_value(d)  # None: the run is missing
    t, e = d.arrays["t"], d.arrays["e_p"]
    return Measurement(ms.wmax(e, t >= 6.0), note="max |e| on [6, 12] s, exact frozen estimates")


def _ch4_claims() -> list[Claim]:
    fx = {p: (f"ch4.fig8_fixed.{p}",) for p in ("printed", "flown")}
    mv = {p: (f"ch4.fig8_moving.{p}",) for p in ("printed", "flown")}
    pp = {p: (f"ch4.pnp.{p}",) for p in ("printed", "flown")}
    FX, MV, PP = ("fig.ch4.fig8_fixed",), ("fig.ch4.fig8_moving",), ("fig.ch4.pnp",)
    kw = {"deviation": _ERR_CH4}

    def tv(name):
        return {p: tuple(f"ch4.{name}.s{s}.{p}" for s in (1, 2, 3))
                + ((f"ch4.{name}.adapt.{p}",) if name == "eq429_430" else ())
                for p in ("printed", "flown")}  # fmt: skip

    nom_io = {"printed": ("nom.ioabsc.lowpass",), "flown": ("nom.ioabsc.observer",)}
    return [
        claim("ch4.fig8_fixed.pos_err_small_bound", "ch4", "Sec. 4.4, Fig. 4.7", 1807,
           "Although the position errors appear to be convergent towards zero as time goes to "
           "infinity, in fact they are reaching a small bound which is not noticeable in the "
           "plots", "a small bound", "max |p - p_d| over W2, and not growing from W1 [m]",
           threshold("small_bound", "<="), fig8_bound("ch4.fig8_fixed"), fx,
           figures=FX, **kw),
        claim("ch4.fig8_fixed.fast_convergence", "ch4", "Sec. 4.5, Ch. 6", 1954,
           "The simulation results show fast convergence of both inner and outer loop tracking "
           "errors in the presence of constant unknown parameters and disturbances",
           "fast convergence", "time after which |e| < 0.05 m and |e_psi| < 0.05 rad hold [s]",
           threshold("fast", "<="), _fast, fx, figures=FX, **kw),
        claim("ch4.fig8_fixed.df_hat_xy_converge", "ch4", "Sec. 4.4, Fig. 4.8", 1809,
           "first two components of d_f_hat are convergent towards their actual values",
           "d_f_hat,1-2 -> d_f,1-2", "mean |d_f_hat,i - d_f,i| over W2 (i = 1, 2), below W1's "
           "[m/s^2] (truth: eq. 2.50 on the multibody plant)", threshold("df_err", "<"), _df_xy, fx,
           figures=FX, **kw),
        claim("ch4.fig8_fixed.a_hat_df3_settle", "ch4", "Sec. 4.4, Fig. 4.8", 1809,
           "while d_f3_hat and a_hat converge to a constant bound", "a_hat, d_f3_hat settle",
           "relative drift of a_hat over W2; drift of d_f3_hat", threshold("drift", "<"),
           _a_hat_settle, fx, figures=FX, **kw),
        claim("ch4.fig8_fixed.att_err_bounded", "ch4", "Sec. 4.4, Fig. 4.10", 1809,
           "The inner-loop tracking errors i.e., the attitude tracking errors shown in Figure "
           "4.10 are bounded as well.", "bounded", "max attitude error on [10 s, T] [rad]",
           threshold("att", "<"), _att("ch4.fig8_fixed"), fx, figures=FX, **kw),
        claim("ch4.fig8_fixed.dtau_hat_around_truth", "ch4", "Sec. 4.4, Fig. 4.11", 1809,
           "torque disturbance estimates ... are bounded and appear to oscillate around their "
           "true value", "around the truth", "max_i |mean over W2 of (d_tau_hat,i - d_tau,i)| "
           "[N m]", threshold("dtau_mean", "<"), _dtau_mean, fx, figures=FX, **kw),
        claim("ch4.fig8_fixed.J_hat_bounded_error", "ch4", "Sec. 4.4, Fig. 4.12", 1809,
           "The inertia estimates ... have a bounded error in relation to their true values.",
           "bounded error", "max ||J_hat - J||_F / its initial value", threshold("J_growth", "<="),
           _J_bounded("ch4.fig8_fixed"), fx, figures=FX, **kw),
        claim("ch4.fig8_moving.pos_err_small_oscillations", "ch4", "Sec. 4.4, Fig. 4.17", 1818,
           "The position errors exhibit small oscillations close to zero and show the "
           "robustness of the controller in the presence of time-varying disturbances",
           "small oscillations", "max |p - p_d| on [10 s, T], not growing [m]",
           threshold("small_osc", "<="), fig8_bound("ch4.fig8_moving", "after"), mv,
           figures=MV, **kw),
        claim("ch4.fig8_moving.df_hat_bounded", "ch4", "Sec. 4.4, Fig. 4.18", 1865,
           "The plots for force disturbance and its estimate are shown in Figure 4.18, which "
           "are bounded.", "bounded", "max |d_f_hat,i| [m/s^2]; no projection after 10 s",
           threshold("df_box", "<"), _df_bounded, mv, figures=MV, **kw),
        claim("ch4.fig8_moving.att_err_bounded_region", "ch4", "Sec. 4.4, Fig. 4.20", 1865,
           "The inner-loop tracking errors ... show convergence of attitude error to a bounded "
           "region around the origin.", "a bounded region",
           "max attitude error on [10 s, T] [rad]", threshold("att", "<"), _att("ch4.fig8_moving"),
           mv,
           figures=MV, **kw),
        claim("ch4.fig8_moving.dtau2_largest_variation", "ch4", "Sec. 4.4, Fig. 4.21", 1865,
           "Since axis of rotation of arm joints is parallel to b_2, a relatively larger "
           "variation can be seen in d_tau2 as compared to other two components.",
           "d_tau2 varies most", "std of the true d_tau,2 over [10 s, T] / the larger of the "
           "other two", Tolerance(">", 1.0, "", False), _dtau2, mv, figures=MV, **kw),
        claim("ch4.fig8_moving.dtau_hat_smoother_same_mean", "ch4", "Sec. 4.4, Fig. 4.21", 1865,
           "The disturbance estimate is less oscillatory than its true value but have similar "
           "mean as the true value.", "smoother, same mean",
           "max_i |mean(d_tau_hat,i) - mean(d_tau,i)| on [10 s, T] [N m]; std smaller",
           threshold("dtau_mean", "<"), _dtau_smooth, mv, figures=MV, **kw),
        claim("ch4.fig8_moving.J_hat_bounded_difference", "ch4", "Sec. 4.4, Fig. 4.22", 1865,
           "There is a bounded difference between the estimated and true values of inertia.",
           "bounded difference", "max ||J_hat - J||_F / its initial value",
           threshold("J_growth", "<="),
           _J_bounded("ch4.fig8_moving"), mv, figures=MV, **kw),
        claim("ch4.fixed_vs_moving.convergent_vs_bounded", "ch4", "Ch. 6", 2803,
           "the tracking error is convergent in the case of figure-8 trajectory with fixed arm "
           "and the pick and place application, while it is bounded in case of figure-8 "
           "trajectory with moving arm", "fixed < moving",
           "max |e| after 10 s, fixed / moving; final |e| fixed < moving",
           Tolerance("<", 1.0, "", False), _fixed_vs_moving,
           {p: fx[p] + mv[p] for p in fx}, figures=FX + MV, **kw),
        claim("ch4.pnp.closely_tracks", "ch4", "Sec. 4.4, Table 4.4, Fig. 4.27", 1936,
           "It is evident that the UAM-V closely tracks the desired references for position.",
           "closely tracks", "max |p - p_d| on [10, 80) s (between the set-point steps) [m]",
           threshold("small_osc", "<="), _pnp_close("ch4.pnp"), pp, reading=None, figures=PP, **kw),
        claim("ch4.pnp.setpoint_changes_stable", "ch4", "Sec. 4.4, Fig. 4.27", 1936,
           "Clearly, the system behavior remains convergent and the large set point changes do "
           "not lead to instability.", "stable through the steps",
           "|e| at the end, and just before the 2.6-m step at 80 s [m]", threshold("hold", "<"),
           _pnp_stable, pp, figures=PP, **kw),
        claim("ch4.pnp.convergent", "ch4", "Ch. 6", 2803,
           "the tracking error is convergent in the case of ... the pick and place application",
           "convergent", "max |e| 0.1 s before the end of each hold of Table 4.4 [m]",
           threshold("hold", "<"), pnp_holds("ch4.pnp"), pp, figures=PP, **kw),
        claim("ch4.pnp.cube_picked_and_placed", "ch4", "Sec. 4.4", 1867,
           "a Quadrotor flies to a target, extends its arm, picks up the mass and then flies to "
           "another location and places a mass on the other location", "picked and placed",
           "the cube's jump into the gripper at the grasp [m]; its distance from table 2's "
           "centre after the release", threshold("grasp", "<"), _cube, pp, figures=PP,
           deviation=Ref(_ERR_CH4.path, _ERR_CH4.section, _ERR_CH4.what + "; "
                         + _ERR_PNP.what)),
        claim("ch4.eq429.bounded", "ch4", "Sec. 4.2.4, Fig. 4.3", 1624,
           "Bounded ||p_tilde|| in the presence of time-varying d_f", "bounded",
           "max |e| on [10 s, T] at every gain level [m]", threshold("tv_bound", "<"),
           _tv_bound("eq429"), tv("eq429"), reading=_ERR_TV, figures=("fig.ch4.eq429",), **kw),
        claim("ch4.eq429.bound_decreases_with_gains", "ch4", "Sec. 4.2.4, Fig. 4.3", 1619,
           "It can be seen that the bound on the position error decreases as the gains are "
           "increased.", "decreases with the gains",
           "largest ratio B(s+1)/B(s) of the bounds B = max |e| after 10 s",
           threshold("gain_step", "<"),
           _tv_gains("eq429", False), tv("eq429"), reading=_ERR_TV,
           figures=("fig.ch4.eq429",), **kw),
        claim("ch4.eq429_430.bounded", "ch4", "Sec. 4.2.4, Fig. 4.4", 1630,
           "the vehicle position error is bounded when both mass and the force disturbance are "
           "considered time-varying", "bounded", "max |e| on [10 s, T] at every gain level [m]",
           threshold("tv_bound", "<"), _tv_bound("eq429_430"), tv("eq429_430"), reading=_ERR_TV,
           cause=_tv_cause, figures=("fig.ch4.eq429_430",), **kw),
        claim("ch4.eq429_430.bound_smaller_with_gains", "ch4", "Sec. 4.2.4, Fig. 4.4", 1630,
           "Further, the bound can be made smaller by selecting appropriate values of gains in "
           "control and adaptation laws.", "smaller with the gains",
           "largest ratio B(s+1)/B(s); and B with (lambda, k_df) x 4 below B(x1)",
           threshold("gain_step", "<"), _tv_gains("eq429_430", True), tv("eq429_430"),
           reading=_ERR_TV, figures=("fig.ch4.eq429_430",), **kw),
        # ------------------------------------------------------------ nominal plant
        claim("nom.ioabsc_observer.pos_below_1e-3", "ch4", "Thms. 4.2.1, 4.3.1 (nominal plant)",
           1523, "the tracking error z_1 = p - p_d is asymptotically stable at origin",
           "z_1 -> 0", "time from which |p - p_d| < 1e-3 m holds to the end [s]",
           Tolerance("<", math.inf, "s", True, "reached (|e| < 1e-3 m to the end) [ours]"),
           to_zero("nom.ioabsc.lowpass", alt="nom.ioabsc.observer"), nom_io,
           deviation=_ERR_DIFF, cause="the 40-ms lag of the low-pass differentiator "
           "(nom.ioabsc.differentiator_lag_floor)", labels=NOM_LABELS, kind="quantitative",
           figures=("fig.nominal",)),
        claim("nom.ioabsc.yaw_below_1e-3", "ch4", "Thm. 4.3.1 (nominal plant)", 1751,
           "the attitude tracking error z_eta is asymptotically stable at the origin",
           "z_psi -> 0", "time from which |psi - psi_d| < 1e-3 rad holds to the end [s]",
           Tolerance("<", math.inf, "s", True, "reached (< 1e-3 rad to the end) [ours]"),
           to_zero("nom.ioabsc.lowpass", "e_psi", alt="nom.ioabsc.observer"), nom_io,
           deviation=_ERR_DIFF, labels=NOM_LABELS, kind="quantitative",
           figures=("fig.nominal",)),
        claim("nom.ioabsc_lowpass.pos_floor", "ch4", "Thm. 4.3.1 with Sec. 4.3's filter", 1755,
           "numerical derivatives ... low-pass filter (the differentiator of the attitude "
           "command)", "z_1 -> 0 with the low-pass differentiator",
           "time from which |p - p_d| < 1e-3 m holds to the end [s]",
           Tolerance("<", math.inf, "s", True, "reached (|e| < 1e-3 m to the end) [ours]"),
           to_zero("nom.ioabsc.lowpass"), {"printed": ("nom.ioabsc.lowpass",)},
           cause="the 40-ms lag of the 50 rad/s low-pass differentiator leaves a floor of about "
           "1e-2 m (nom.ioabsc.differentiator_lag_floor)", labels=NOM_LABELS,
           kind="quantitative", figures=("fig.nominal",)),
        claim("nom.ioabsc_outer.pos_below_1e-3", "ch4", "Thm. 4.2.1 (perfect inner loop)", 1523,
           "the tracking error z_1 = p - p_d is asymptotically stable at origin while the "
           "estimates a_hat and d_f_hat are bounded", "z_1 -> 0",
           "time from which |p - p_d| < 1e-3 m holds to the end [s]",
           Tolerance("<", math.inf, "s", True, "reached (|e| < 1e-3 m to the end) [ours]"),
           to_zero("nom.ioabsc.outer"), {"printed": ("nom.ioabsc.outer",)},
           labels=NOM_LABELS, kind="quantitative", figures=("fig.nominal",)),
        claim("nom.ioabsc.pe_measure", "ch4", "Sec. 4.2.3, eqs. 4.22/4.24", 1579,
           "From the definition of mu(t) the PE condition reduces to int F F^T >= beta I_3",
           "PE by eq. 4.24 -> a_hat -> a", "eq. 4.24's lambda_min(int F F' dt) over 10 s of "
           "the thesis figure-8 [N^2 s]; a_hat converges", Tolerance(">", 0.0, "N^2 s", False),
           _pe, {"printed": ("nom.ioabsc.pe.T10", "nom.ioabsc.pe.T5", "nom.ioabsc.pe.hover")},
           reading=_ERR_PE, labels=NOM_LABELS, kind="analysis"),
        claim("nom.ioabsc.differentiator_lag_floor", "ch4", "Sec. 4.3 (diagnostic)", 1755,
           "numerical derivatives ... low-pass filter", "(not printed: what the unspecified "
           "differentiator leaves)", "max |e| on [6, 12] s with exact, frozen estimates [m]",
           Tolerance("<", TOL, "m", True, "< 1e-3 m [ours]"), _floor,
           {"printed": ("nom.ioabsc.floor.lowpass",), "flown": ("nom.ioabsc.floor.observer",)},
           deviation=_ERR_DIFF, labels=("low-pass", "observer"), kind="diagnostic"),
    ]  # fmt: skip


CH4_CLAIMS: list[Claim] = _ch4_claims()
