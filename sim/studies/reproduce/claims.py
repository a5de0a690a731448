"""The thesis's simulation claims (Chs. 3-5) and the nominal-plant results, one entry each.

Each :class:`~sim.studies.reproduce.verdict.Claim` quotes the thesis (line numbers of
``thesis/000_5514639e32d54e76.txt``), says what is measured on which runs of
``sim.studies.reproduce.experiments``, and how it passes. Thresholds the thesis does not
give are ours: they are collected in :data:`THRESHOLDS` (one table, printed in the
report) and marked ``[ours]`` next to every verdict that uses them.

The measure functions read a :class:`Context` (the runs by id, and whether the horizons
are the short ones of ``--quick``) and return a ``Measurement`` per profile, or None when
the profile does not apply to the claim.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from controllers.ibvs import DEFAULT_GAINS as IBVS_GAINS
from controllers.ibvs import outer_closed_loop
from sim.io.metrics import ibvs_metrics
from sim.scenarios.ibvs import THESIS_BOUNDS, initial_placement_thesis, make_scenario
from sim.studies.reproduce import measures as ms
from sim.studies.reproduce.cache import RunData
from sim.studies.reproduce.experiments import CMP_DESIGNS, horizons
from sim.studies.reproduce.setups import TOL, pe_measures
from sim.studies.reproduce.verdict import Claim, Measurement, Ref, Tolerance
from sim.vision.camera import Camera
from sim.vision.closed_loop import true_parameters
from sim.vision.features import EPSILON_LATERAL, desired_mu, true_features, virtual_lines_exact
from uam_pin.frames import R_from_euler_zyx

__all__ = ["Context", "CLAIMS", "THRESHOLDS", "claims_for", "cause_of"]


@dataclass
class Context:
    """What the measure functions read: the runs by id and the horizons' kind."""

    data: dict[str, RunData]
    quick: bool

    def get(self, rid: str) -> RunData | None:
        return self.data.get(rid)

    @property
    def scales(self) -> tuple[int, ...]:
        return horizons(self.quick).scales


#: Our thresholds, where the thesis gives none (name -> (value, unit, what it reads)).
THRESHOLDS: dict[str, tuple[float, str, str]] = {
    "small_bound": (0.05, "m", "'a small bound which is not noticeable' (< 2 % of the 3-m start)"),
    "small_osc": (0.10, "m", "'small oscillations close to zero' / 'closely tracks'"),
    "growth": (1.1, "", "'non-increasing': max over W2 <= 1.1 x max over W1"),
    "growth_udbsc": (1.2, "", "'remains in a bounded region': max over W2 <= 1.2 x max over W1"),
    "fast": (10.0, "s", "'fast convergence': within one period, |e| < 0.05 m and |e_psi| < 0.05"),
    "df_err": (0.03, "m/s^2", "'d_f estimates convergent': mean error over W2"),
    "drift": (0.02, "", "'converge to a constant bound': relative drift of a_hat over W2"),
    "att": (0.1, "rad", "'attitude errors bounded': max over [10 s, T]"),
    "dtau_mean": (0.05, "N m", "'oscillate around their true value': |mean error| over W2"),
    "J_growth": (1.5, "", "'bounded error': max ||J_hat - J||_F <= 1.5 x the initial one"),
    "df_box": (5.0, "m/s^2", "'bounded': max |d_f_hat_i|"),
    "hold": (0.05, "m", "'convergent' at the end of each hold of Table 4.4"),
    "grasp": (0.05, "m", "the cube reaches the gripper: its jump at the grasp"),
    "place": (0.15, "m", "the cube stays on the 0.4-m table"),
    "tv_bound": (0.5, "m", "'bounded ||p_tilde||' under eqs. 4.29/4.30: max over [10 s, T]"),
    "gain_step": (0.95, "", "'the bound decreases as the gains increase': each step by > 5 %"),
    "same": (1.25, "", "'no noticeable difference': ratio within [0.8, 1.25] or within 0.01 m"),
    "envelope": (1.5, "m", "'bigger than the whole flight envelope' (the 1.5-m extent)"),
    "D_rel": (0.02, "", "'estimates converge to their actual values': relative error at T"),
    "v_tilde": (1e-3, "1/s", "'state estimation errors converge to zero': max over the last 2 s"),
    "f_T": (0.01, "", "'f_T settles to D_h': relative error at T"),
    "zero": (1e-3, "", "'convergence to zero': final true feature errors"),
    "rate": (0.05, "", "'exponential convergence': fitted rate within 5 % of eqs. 3.15/3.17"),
    "printed": (0.01, "", "a printed number agrees with its definition"),
    "turn_peak": (0.003, "rad", "'non-zero during the turn': above the Sec. 3.3 bound"),
    "tol": (TOL, "m or rad", "'-> 0' of the nominal-plant proofs"),
}


def _t(name: str, op: str, ours: bool = True, label: str = "") -> Tolerance:
    value, unit, _ = THRESHOLDS[name]
    return Tolerance(op, value, unit, ours, label)


def _none(d: RunData | None, what: str = "") -> Measurement | None:
    """No value: the run is missing (None) or ended before the window."""
    if d is None:
        return None
    why = d.reason or d.status
    return Measurement(None, note=f"{d.status}{': ' + why if why != d.status else ''}"
                       + (f"; {what}" if what else ""))  # fmt: skip


def _rid(base: str, profile: str) -> str:
    return f"{base}.{profile}"


# ============================================================================ Ch. 3
_ERR_CH3 = Ref("docs/errata/ch3.md", "Findings of the reproduction",
               "no measurement noise and the exact focal length (lambda_hat = lambda), with the "
               "rotors' torque limits [3.3, 3.3, 0.3] N m")  # fmt: skip
_ERR_CH3_NUM = Ref("docs/errata/ch3.md", "Printed numbers of Sec. 3.3",
                   "D_l = 0.1135 (the printed 0.0612 drops 1/D_h); s_h0 = 5/6 and rho_m = 42 px "
                   "(the printed 0.82 and 770 px contradict p3 -> -6 m and s_l0 = 0.35)")
_ERR_TURN = Ref("docs/errata/ch3.md", "ibvs-line-turn",
                "our simulated surrogate of the Sec. 3.4 experiment, without noise and with "
                "the exact focal length")  # fmt: skip


def _ibvs_metrics(d: RunData) -> dict:
    a = d.arrays
    res = {**a, "status": d.status, "t_lost": d.info.get("t_lost") or math.nan}
    return ibvs_metrics(res, t_settle=ms.SETTLE)


def _ch3_runs(profile: str, ctx: Context) -> list[RunData | None]:
    if profile == "printed":
        return [ctx.get(f"ch3.line.printed.s{s}") for s in horizons(ctx.quick).seeds]
    return [ctx.get("ch3.line.flown")]


def _ch3_bound(key: str, value_of: Callable[[dict], float] | None = None):
    """Claims 1-6: a Sec. 3.3 metric after 10 s, worst over the runs (seeds)."""

    def measure(ctx: Context, profile: str):
        vals, notes = [], []
        for d in _ch3_runs(profile, ctx):
            if d is None:
                return None
            m = _ibvs_metrics(d)
            if key not in m:
                seed = d.config.get("seed", 0)
                return Measurement(None, note=f"seed {seed}: {d.reason or d.status}",
                                   quick=ctx.quick)
            vals.append(value_of(m) if value_of else m[key])
            notes.append(f"{ms.fmt3(vals[-1])}")
        note = f"worst of {len(vals)} seeds ({', '.join(notes)})" if len(vals) > 1 else ""
        return Measurement(max(vals), note=note, quick=ctx.quick)

    return measure


def _ch3_D_hat(ctx, profile):
    out = []
    for d in _ch3_runs(profile, ctx):
        if d is None:
            return None
        a = d.arrays
        if d.status != "completed":
            return _none(d)
        errs = [abs(a[f"est_D_{k}_hat"][-1] - a[f"D_{k}"][-1]) / abs(a[f"D_{k}"][-1])
                for k in ("h", "l")]  # fmt: skip
        out.append(max(errs))
        note = f"D_h_hat {a['est_D_h_hat'][-1]:.4f} vs {a['D_h'][-1]:.4f}, D_l_hat " \
               f"{a['est_D_l_hat'][-1]:.4f} vs {a['D_l'][-1]:.4f}"
    return Measurement(max(out), note=note, quick=ctx.quick)


def _ch3_v_tilde(ctx, profile):
    vals = []
    for d in _ch3_runs(profile, ctx):
        if d is None:
            return None
        if d.status != "completed":
            return _none(d)
        a, t = d.arrays, d.arrays["t"]
        last = t >= t[-1] - 2.0
        vals.append(max(ms.wmax(a["v_h"] - a["est_v_h_hat"], last),
                        ms.wmax(a["v_l"] - a["est_v_l_hat"], last)))  # fmt: skip
    return Measurement(max(vals), quick=ctx.quick)


def _ch3_f_T(ctx, profile):
    vals, checks = [], []
    for d in _ch3_runs(profile, ctx):
        if d is None:
            return None
        if d.status != "completed":
            return _none(d)
        a, t = d.arrays, d.arrays["t"]
        sat = float(np.max(a["f_T"][t <= 1.0]))
        checks.append(("f_T saturates at 1 on [0, 1] s", sat >= 0.999))
        vals.append(abs(a["f_T"][-1] - a["D_h"][-1]) / a["D_h"][-1])
    return Measurement(max(vals), tuple(checks), note=f"f_T(T)/D_h = {1 + vals[-1]:.4f} "
                       "(predicted 1/cos(atan D_l) = 1.0064)", quick=ctx.quick)


def _ch3_zero(ctx, profile):
    d = ctx.get("ch3.line.focal" if profile == "printed" else "ch3.line.flown")
    if d is None:
        return None
    if d.status != "completed":
        return _none(d)
    f = d.arrays["features_true"][-1]
    errs = (abs(f[0]), abs(f[1] - 1.0), abs(f[2]))
    return Measurement(max(errs), note=f"final true |e_psi|, |e_h|, |e_l| = "
                       f"{', '.join(ms.fmt3(e) for e in errs)}", quick=ctx.quick)


def _ch3_rate(ctx, profile):
    d = _ch3_runs(profile, ctx)[0]
    if d is None:
        return None
    if d.status != "completed":
        return _none(d)
    a, t = d.arrays, d.arrays["t"]
    par = true_parameters(make_scenario("ibvs-line"))
    devs, notes = [], []
    for sub, b, window in (("h", par["b_h"], (6.0, 14.0)), ("l", par["b_l"], (9.0, 18.0))):
        if t[-1] < window[1] - 1e-9:
            notes.append(f"{sub}: needs {window[1]:g} s")
            continue
        err = np.abs(a[f"est_D_{sub}_hat"] - par[f"D_{sub}"])
        sel = (t > window[0]) & (t < window[1]) & (err > 0)
        rate = float(np.polyfit(t[sel], np.log(err[sel]), 1)[0])
        slowest = float(np.max(np.linalg.eigvals(outer_closed_loop(IBVS_GAINS, b, sub)).real))
        devs.append(abs(rate / slowest - 1.0))
        notes.append(f"{sub}: fitted {rate:.3f} 1/s, slowest eigenvalue {slowest:.3f}")
    return Measurement(max(devs) if devs else None, note="; ".join(notes), quick=ctx.quick)


def _ch3_all_bounds(m: dict) -> tuple[bool, list[str]]:
    bad = [k for k, b in THESIS_BOUNDS.items() if not m.get(k, math.inf) < b]
    if not abs(m.get("ibvs_p3_final", math.inf) + 6.0) < 0.02:
        bad.append("p3 -> -6")
    return not bad, bad


def _ch3_robust(ctx, profile):
    if profile != "printed":
        return None
    runs = _ch3_runs("printed", ctx)
    if any(d is None for d in runs):
        return None
    ok, notes = 0, []
    for d in runs:
        m = _ibvs_metrics(d)
        good, bad = _ch3_all_bounds(m) if "ibvs_abs_e_psi_max" in m else (False, ["lost"])
        ok += good
        notes.append(f"seed {d.config.get('seed', 0)}: {d.reason or ', '.join(bad) or 'ok'}")
    return Measurement(ok / len(runs), note="; ".join(notes), quick=ctx.quick)


def _ch3_decomposition(ctx: Context) -> str:
    """The cause of claim 12, measured: each printed condition alone."""
    parts = []
    for rid, what in (("ch3.line.focal", "the +20 % focal error alone"),
                      ("ch3.line.noise", "the Table 3.1 noise alone"),
                      ("ch3.line.psd.s0", "the table3.1-psd noise with the focal error, seed 0"),
                      ("ch3.line.psd.s1", "the same, seed 1")):  # fmt: skip
        d = ctx.get(rid)
        if d is None:
            continue
        m = _ibvs_metrics(d)
        if d.status != "completed":
            parts.append(f"{what}: {d.reason or d.status}")
        else:
            _, bad = _ch3_all_bounds(m)
            parts.append(f"{what}: lateral error {ms.fmt3(m['ibvs_lateral_error_max'])} m, height "
                         f"{ms.fmt3(m['ibvs_height_error_max'])} m, |e_l| "
                         f"{ms.fmt3(m['ibvs_abs_e_l_max'])}"
                         + (f" (fails {', '.join(bad)})" if bad else " (all bounds hold)"))
    return ("; ".join(parts) + ". sigma(e_l) = 0.1785 passes into the roll command as "
            "sigma(phi*) ~ 0.4 rad and a line leaves the 480-px image; the focal error biases "
            "the lateral error by X3 tan(beta) (docs/errata/ch3.md)")


def _printed_numbers():
    """(name, printed, ours) of Sec. 3.3's printed parameters and initial features."""
    sc = make_scenario("ibvs-line")
    par = true_parameters(sc)
    target = initial_placement_thesis()
    p0 = np.array([-0.3, 0.0, -5.0])
    cam = Camera(focal_px=415.0)
    mu = desired_mu(target, cam, 6.0)
    s, _ = true_features(target, cam, p0, R_from_euler_zyx(np.zeros(3)), mu, EPSILON_LATERAL)
    _, rho = virtual_lines_exact(target, 415.0, p0, 0.0)
    return [("D_h", 0.539, par["D_h"]), ("b_h", 2.725, par["b_h"]), ("b_l", 6.12, par["b_l"]),
            ("D_l", 0.0612, par["D_l"]), ("s_h0", 0.82, float(s[1])),
            ("rho_m [px]", 770.0, float(np.mean(rho)))]  # fmt: skip


def _ch3_printed(ctx, profile):
    rows = _printed_numbers()
    corrected = {"D_l", "s_h0", "rho_m [px]"}  # the errata's entries
    use = rows if profile == "printed" else [r for r in rows if r[0] not in corrected]
    errs = [(n, abs(p - o) / abs(o)) for n, p, o in use]
    worst = max(errs, key=lambda x: x[1])
    note = ", ".join(f"{n} {p:g} vs {o:.4g}" for n, p, o in use)
    if profile == "flown":
        note += "; D_l, s_h0 and rho_m replaced by their errata"
    return Measurement(worst[1], note=f"worst {worst[0]}; {note}")


def _turn(ctx, profile):
    d = ctx.get(f"ch3.turn.{profile}")
    if d is None:
        return None
    if d.status != "completed":
        return _none(d)
    a = d.arrays
    f = a["features_true"][-1]
    psi_err = abs(float(ms.wrap(a["eta"][-1, 2] - math.radians(30.0))))
    ratios = {"|psi(T) - 30 deg| / 1e-3": psi_err / 1e-3, "|e_psi(T)| / 0.003": abs(f[0]) / 0.003,
              "|lateral(T)| / 0.035": abs(a["lateral_error"][-1]) / 0.035,
              "|height(T)| / 0.02": abs(a["height_error"][-1]) / 0.02}  # fmt: skip
    worst = max(ratios, key=ratios.get)
    return Measurement(ratios[worst], note=f"largest: {worst}; "
                       + ", ".join(f"{k} = {ms.fmt3(v)}" for k, v in ratios.items()),
                       quick=ctx.quick)  # fmt: skip


def _turn_corner(a: dict) -> float:
    """When the vehicle passes the turn point (5 m north) [s]."""
    past = np.nonzero(a["p_ned"][:, 0] >= 5.0)[0]
    return float(a["t"][past[0]]) if past.size else math.nan


def _turn_peak(ctx, profile):
    d = ctx.get(f"ch3.turn.{profile}")
    if d is None:
        return None
    if d.status != "completed":
        return _none(d)
    a, t = d.arrays, d.arrays["t"]
    peak = ms.wmax(a["features_true"][:, 0], t >= 5.0)
    final = abs(float(a["features_true"][-1, 0]))
    return Measurement(peak, (("|e_psi(T)| < 1e-4 [ours]", final < 1e-4),),
                       note=f"final |e_psi| = {ms.fmt3(final)}", quick=ctx.quick)


def _turn_el(ctx, profile):
    d = ctx.get(f"ch3.turn.{profile}")
    if d is None:
        return None
    if d.status != "completed":
        return _none(d)
    a, t = d.arrays, d.arrays["t"]
    tc = _turn_corner(a)
    if not tc + 10.0 <= t[-1]:
        return Measurement(None, note=f"corner at {ms.fmt3(tc)} s; the run ends at {t[-1]:g} s")
    return Measurement(ms.wmax(a["features_true"][:, 2], t >= tc + 10.0),
                       note=f"corner passed at {tc:.1f} s; window [{tc + 10:.1f}, {t[-1]:g}] s",
                       quick=ctx.quick)  # fmt: skip


# ============================================================================ Ch. 4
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


def _run(ctx: Context, base: str, profile: str) -> RunData | None:
    return ctx.get(_rid(base, profile))


def _fig8_bound(base: str, window: str = "W2"):
    """Claims 17, 24, 40, 42: max |e| over W2 (or [10, T]) within a bound, not growing."""

    def measure(ctx, profile):
        d = _run(ctx, base, profile)
        if d is None:
            return None
        a, t = d.arrays, d.arrays["t"]
        if d.status != "completed":
            return _none(d)
        e = ms.pos_error(a)
        w1, w2 = ms.windows(t)
        m1, m2 = ms.wmax(e, w1), ms.wmax(e, w2)
        value = m2 if window == "W2" else ms.wmax(e, t >= ms.SETTLE)
        g = THRESHOLDS["growth"][0]
        return Measurement(value, ((f"max W2 <= {g} max W1 [ours]", m2 <= g * m1),),
                           note=f"max |e| W1 {ms.fmt3(m1)} m, W2 {ms.fmt3(m2)} m, final "
                           f"{ms.fmt3(e[-1])} m", quick=ctx.quick)  # fmt: skip

    return measure


def _fast(ctx, profile):
    d = _run(ctx, "ch4.fig8_fixed", profile)
    if d is None:
        return None
    if d.status != "completed":
        return _none(d)
    a, t = d.arrays, d.arrays["t"]
    tp = ms.settle_time(t, ms.pos_error(a), 0.05)
    ty = ms.settle_time(t, ms.yaw_error(a), 0.05)
    return Measurement(max(tp, ty), note=f"|e| < 0.05 m from {ms.fmt3(tp)} s, |e_psi| < 0.05 "
                       f"rad from {ms.fmt3(ty)} s", quick=ctx.quick)  # fmt: skip


def _df_xy(ctx, profile):
    d = _run(ctx, "ch4.fig8_fixed", profile)
    if d is None:
        return None
    if d.status != "completed":
        return _none(d)
    a, t = d.arrays, d.arrays["t"]
    err = np.abs(a["est_d_f_hat"][:, :2] - a["truth_d_f"][:, :2])
    w1, w2 = ms.windows(t)
    e1, e2 = float(ms.wmean(err, w1).max()), float(ms.wmean(err, w2).max())
    return Measurement(e2, (("W2 error < W1 error", e2 < e1),),
                       note=f"mean |d_f_hat,i - d_f,i| (i = 1, 2) W1 {ms.fmt3(e1)}, W2 "
                       f"{ms.fmt3(e2)} m/s^2", quick=ctx.quick)  # fmt: skip


def _a_hat_settle(ctx, profile):
    d = _run(ctx, "ch4.fig8_fixed", profile)
    if d is None:
        return None
    if d.status != "completed":
        return _none(d)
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
    def measure(ctx, profile):
        d = _run(ctx, base, profile)
        if d is None:
            return None
        if d.status != "completed":
            return _none(d)
        a, t = d.arrays, d.arrays["t"]
        e = ms.att_error(a)
        return Measurement(ms.wmax(e, t >= ms.SETTLE), note="max of |(phi, theta) - filtered "
                           "command| and |e_psi|", quick=ctx.quick)

    return measure


def _dtau_mean(ctx, profile):
    d = _run(ctx, "ch4.fig8_fixed", profile)
    if d is None:
        return None
    if d.status != "completed":
        return _none(d)
    a, t = d.arrays, d.arrays["t"]
    _, w2 = ms.windows(t)
    diff = ms.wmean(a["est_d_tau_hat"] - a["truth_d_tau"], w2)
    return Measurement(float(np.max(np.abs(diff))), note="mean (d_tau_hat - d_tau) over W2 = "
                       + ", ".join(ms.fmt3(x) for x in diff), quick=ctx.quick)


def _J_bounded(base: str):
    def measure(ctx, profile):
        d = _run(ctx, base, profile)
        if d is None:
            return None
        if d.status != "completed":
            return _none(d)
        e = ms.J_error(d.arrays)
        ratio = float(np.max(e) / e[0]) if e[0] > 0 else math.inf
        return Measurement(ratio, (("finite", bool(np.all(np.isfinite(e)))),),
                           note=f"||J_hat - J||_F from {ms.fmt3(e[0])} to {ms.fmt3(e[-1])}, "
                           f"max {ms.fmt3(np.max(e))} kg m^2", quick=ctx.quick)  # fmt: skip

    return measure


def _df_bounded(ctx, profile):
    d = _run(ctx, "ch4.fig8_moving", profile)
    if d is None:
        return None
    if d.status != "completed":
        return _none(d)
    a, t = d.arrays, d.arrays["t"]
    dfh = a["est_d_f_hat"]
    pc = a.get("est_projection_count", np.zeros(len(t)))
    grow = float(pc[-1] - ms.at(t, pc, ms.SETTLE))
    return Measurement(float(np.max(np.abs(dfh))), (("finite", bool(np.all(np.isfinite(dfh)))),
                       ("no projection after 10 s", grow == 0.0)),
                       note=f"projection steps after 10 s: {grow:g}", quick=ctx.quick)


def _dtau2(ctx, profile):
    d = _run(ctx, "ch4.fig8_moving", profile)
    if d is None:
        return None
    if d.status != "completed":
        return _none(d)
    a, t = d.arrays, d.arrays["t"]
    sd = a["truth_d_tau"][t >= ms.SETTLE].std(axis=0)
    return Measurement(float(sd[1] / max(sd[0], sd[2])),
                       note="std of the true d_tau over [10 s, T] = "
                       + ", ".join(ms.fmt3(x) for x in sd) + " N m", quick=ctx.quick)


def _dtau_smooth(ctx, profile):
    d = _run(ctx, "ch4.fig8_moving", profile)
    if d is None:
        return None
    if d.status != "completed":
        return _none(d)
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
    f, m = _run(ctx, "ch4.fig8_fixed", profile), _run(ctx, "ch4.fig8_moving", profile)
    if f is None or m is None:
        return None
    for d in (f, m):
        if d.status != "completed":
            return _none(d)
    ef, em = ms.pos_error(f.arrays), ms.pos_error(m.arrays)
    tf, tm = f.arrays["t"], m.arrays["t"]
    mf, mm = ms.wmax(ef, tf >= ms.SETTLE), ms.wmax(em, tm >= ms.SETTLE)
    return Measurement(mf / mm, (("final |e| fixed < moving", ef[-1] < em[-1]),),
                       note=f"max after 10 s {ms.fmt3(mf)} vs {ms.fmt3(mm)} m, final "
                       f"{ms.fmt3(ef[-1])} vs {ms.fmt3(em[-1])} m", quick=ctx.quick)


_HOLDS = (20.0, 27.0, 40.0, 60.0, 67.0, 80.0, 90.0)  # ends of the holds of Table 4.4 [s]


def _pnp_close(base: str):
    def measure(ctx, profile):
        d = _run(ctx, base, profile)
        if d is None:
            return None
        if d.status != "completed":
            return _none(d)
        a, t = d.arrays, d.arrays["t"]
        e = ms.pos_error(a)
        sel = (t >= ms.SETTLE) & (t < 80.0)
        i = int(np.argmax(np.where(sel, e, -1.0)))
        return Measurement(ms.wmax(e, sel), note=f"max on [10, {min(80.0, t[-1]):g}) s at "
                           f"t = {t[i]:.1f} s", quick=ctx.quick)  # fmt: skip

    return measure


def _pnp_stable(ctx, profile):
    d = _run(ctx, "ch4.pnp", profile)
    if d is None:
        return None
    if d.status != "completed":
        return _none(d)
    a, t = d.arrays, d.arrays["t"]
    e = ms.pos_error(a)
    before = ms.at(t, e, 79.9)
    checks = ((f"|e(79.9 s)| < {THRESHOLDS['hold'][0]} m", before < 0.05),) if t[-1] >= 80 else ()
    return Measurement(float(e[-1]), checks, note=f"|e| at 79.9 s {ms.fmt3(before)} m, at the "
                       f"end ({t[-1]:g} s) {ms.fmt3(e[-1])} m", quick=ctx.quick)


def _pnp_holds(base: str):
    def measure(ctx, profile):
        d = _run(ctx, base, profile)
        if d is None:
            return None
        if d.status != "completed":
            return _none(d)
        a, t = d.arrays, d.arrays["t"]
        e = ms.pos_error(a)
        holds = [h for h in _HOLDS if h <= t[-1] + 1e-9]
        vals = [float(ms.at(t, e, min(h - 0.1, t[-1]))) for h in holds]
        return Measurement(max(vals), note="|e| 0.1 s before " + ", ".join(
            f"{h:g} s: {ms.fmt3(v)}" for h, v in zip(holds, vals, strict=True)), quick=ctx.quick)

    return measure


def _cube(ctx, profile):
    d = _run(ctx, "ch4.pnp", profile)
    if d is None:
        return None
    if d.status != "completed":
        return _none(d)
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
                return _none(d, f"gain scale {s}")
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


def _tv_gains(name: str, adapt: bool):
    """Claims 36, 38: the bound B(s) falls with the gain scale s (and with 4x adaptation)."""

    def measure(ctx, profile):
        runs = {s: ctx.get(f"ch4.{name}.s{s}.{profile}") for s in ctx.scales}
        if any(d is None for d in runs.values()):
            return None
        for s, d in runs.items():
            if d.status != "completed":
                return _none(d, f"gain scale {s}")
        B = {s: _bound_of(d) for s, d in runs.items()}
        s_sorted = sorted(B)
        ratios = [B[b] / B[a] for a, b in zip(s_sorted, s_sorted[1:], strict=False)]
        checks, note = (), "B = " + ", ".join(f"x{s}: {ms.fmt3(B[s])} m" for s in s_sorted)
        if adapt:
            dd = ctx.get(f"ch4.{name}.adapt.{profile}")
            if dd is None:
                return None
            if dd.status != "completed":
                return _none(dd, "(lambda, k_df) x 4")
            Ba = _bound_of(dd)
            checks = (("B((lambda, k_df) x 4) < B(x1)", Ba < B[s_sorted[0]]),)
            note += f", (lambda, k_df) x 4: {ms.fmt3(Ba)} m"
        return Measurement(max(ratios), checks, note=note, quick=ctx.quick)

    return measure


# ============================================================================ Ch. 5
_ERR_CH5 = Ref("docs/errata/ch5.md", "Full-simulator gains",
               "the full-simulator gains (lambda = 0.1; absc-modified also z_psi_max = 0.5) and "
               "the ch4 disturbance (0.2 instead of Sec. 5.5's 0.3 N m, which exceeds the yaw "
               "authority) on the rotor limits")  # fmt: skip
_ERR_CMP = Ref("docs/errata/compare.md", "Errata: the comparison of Sec. 5.6",
               "Table 5.1 for 'Table 3.3'; Fig. 5.21 read as |e1| + |e2| + |e3| over time")
_ERR_UDBSC = Ref("docs/compare.md", "Choices and why",
                 "UDBSC's 'time-varying disturbance' read as eq. 4.29's d_f (the arm moving)")
_DESIGN_KEY = {"absc": "absc", "absc-modified": "absc_modified"}


def _est_bounded(base: str):
    """Claims 41, 43: estimates finite, and the projections never acted."""

    def measure(ctx, profile):
        d = _run(ctx, base, profile)
        if d is None:
            return None
        if d.status != "completed":
            return _none(d)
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
    holds = _pnp_holds(base)

    def measure(ctx, profile):
        m = holds(ctx, profile)
        d = _run(ctx, base, profile)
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
                return _none(d, scen)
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
        return _none(d)
    s = np.abs(a["p_ned"] - a["p_ref_ned"]).sum(axis=1)
    e = ms.pos_error(a)
    return Measurement(ms.wmax(s, t >= ms.SETTLE), note=f"{d.status}; max |e| after 10 s "
                       f"{ms.fmt3(ms.wmax(e, t >= ms.SETTLE))} m", quick=ctx.quick)


def _udbsc_bounded(ctx, profile):
    d = ctx.get(f"ch5.cmp.{profile}.eq429.udbsc")
    if d is None:
        return None
    if d.status != "completed":
        return _none(d)
    a, t = d.arrays, d.arrays["t"]
    e = ms.pos_error(a)
    w1, w2 = ms.windows(t)
    return Measurement(ms.wmax(e, w2) / ms.wmax(e, w1),
                       (("finite", bool(np.all(np.isfinite(a["p_ned"])))),),
                       note=f"max |e| W1 {ms.fmt3(ms.wmax(e, w1))}, W2 {ms.fmt3(ms.wmax(e, w2))} m",
                       quick=ctx.quick)  # fmt: skip


def _absc_best(ctx, profile):
    dist = "ch5" if profile == "printed" else "ch4"
    runs = _cmp_runs(ctx, profile, dist, CMP_DESIGNS)
    if any(d is None for d in runs.values()):
        return None
    ints = {k: (ms.integral_sum(d.arrays) if d.status == "completed" else math.inf)
            for k, d in runs.items()}  # fmt: skip
    late = {k: (ms.integral_sum(d.arrays, ms.SETTLE) if d.status == "completed" else math.inf)
            for k, d in runs.items()}  # fmt: skip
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


# ============================================================================ nominal
_ERR_DIFF = Ref("docs/errata/ch4.md", "Specification gaps",
                "the third-order observer differentiator instead of the unspecified "
                "'numerical derivatives ... low-pass filter' of Sec. 4.3")  # fmt: skip
_ERR_PE = Ref("docs/errata/ch4.md", "Outer loop",
              "eq. 4.24 is sufficient for eq. 4.22 but not necessary; the eq. 4.22 measure, not "
              "eq. 4.24's, predicts the convergence rate")  # fmt: skip
_ERR_GAMMA = Ref("docs/tracking.md", "ABSC", "Gamma = 0.02 instead of Table 5.1's 0.001")
_NOM_LABELS = ("thesis set-up", "documented alternative")


def _to_zero(rid: str, key: str = "e_p", alt: str | None = None):
    """Nominal '-> 0': the time from which |e| < 1e-3 holds to the end [s] (quick: predicted
    from the decay of the 10-s envelope when the short run does not get there)."""

    def measure(ctx, profile):
        r = rid if profile == "printed" else alt
        if r is None:
            return None
        d = ctx.get(r)
        if d is None:
            return None
        if d.status != "completed":
            return _none(d)
        t, e = d.arrays["t"], d.arrays[key]
        tb = ms.settle_time(t, e, TOL)
        note = f"|e| at {t[-1]:g} s = {ms.fmt3(e[-1])}"
        if math.isfinite(tb):
            return Measurement(tb, note=f"below 1e-3 from {tb:.1f} s; {note}", quick=ctx.quick)
        if ctx.quick:
            tp, rate = ms.predicted_time(t, e, TOL)
            return Measurement(tp, note=f"quick: predicted from the envelope decay "
                               f"({ms.fmt3(rate)} 1/s); {note}", quick=True)
        _, env = ms.envelope_windows(t, e)
        return Measurement(math.nan, note=f"not within the run; {note}; last 10-s maxima "
                           + ", ".join(ms.fmt3(x) for x in env[-3:]))  # fmt: skip

    return measure


def _pe(ctx, profile):
    if profile != "printed":
        return None
    r10, r5, rh = (ctx.get(f"nom.ioabsc.pe.{k}") for k in ("T10", "T5", "hover"))
    if r10 is None or r5 is None or rh is None:
        return None
    for d in (r10, r5, rh):
        if d.status != "completed":
            return _none(d)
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
    if d is None:
        return None
    if d.status != "completed":
        return _none(d)
    t, e = d.arrays["t"], d.arrays["e_p"]
    return Measurement(ms.wmax(e, t >= 6.0), note="max |e| on [6, 12] s, exact frozen estimates")


# ============================================================================ the table
def _c(*args, **kw) -> Claim:
    return Claim(*args, **kw)


_Q_33 = ("In steady-state the absolute values of feature errors remain bounded i.e., "
         "|e_psi| < 0.003, |e_l| < 0.012 and |e_h| < 0.02 after 10 seconds.")
_Q_33P = ("Here we observe that p_3^n converges to -6 m. ... The lateral position error at "
          "steady state is bounded to 0.035 m while the height error is bounded to 0.02 m.")
_LINE = {"printed": ("ch3.line.printed.s0", "ch3.line.printed.s1", "ch3.line.printed.s2"),
         "flown": ("ch3.line.flown",)}
_CAUSE_33 = ("with the printed noise the target is lost before 10 s; without it, the +20 % "
             "focal error biases the lateral feature (see ch3.line.robust_to_focal_and_noise)")


def _ch3_claims() -> list[Claim]:
    F = ("fig.ch3.line",)
    b = THESIS_BOUNDS
    rows = [
        ("e_psi_bound", "ibvs_abs_e_psi_max", "|e_psi| < 0.003", _Q_33, 1276,
         "max |e_psi| of the true features on [10 s, T]", b["ibvs_abs_e_psi_max"]),
        ("e_l_bound", "ibvs_abs_e_l_max", "|e_l| < 0.012", _Q_33, 1276,
         "max |e_l| of the true features on [10 s, T]", b["ibvs_abs_e_l_max"]),
        ("e_h_bound", "ibvs_abs_e_h_max", "|e_h| < 0.02", _Q_33, 1276,
         "max |e_h| of the true features on [10 s, T]", b["ibvs_abs_e_h_max"]),
        ("lateral_bound", "ibvs_lateral_error_max", "0.035 m", _Q_33P, 1276,
         "max |lateral error| to the centre line on [10 s, T] [m]", b["ibvs_lateral_error_max"]),
        ("height_bound", "ibvs_height_error_max", "0.02 m", _Q_33P, 1276,
         "max |height error| to X3* on [10 s, T] [m]", b["ibvs_height_error_max"]),
    ]
    out = [
        _c(f"ch3.line.{cid}", "ch3", "Sec. 3.3", line, quote, tv, metric,
           Tolerance("<", bound, "m" if "m" in tv else "", False), _ch3_bound(key), _LINE,
           deviation=_ERR_CH3, cause=_CAUSE_33, kind="quantitative", figures=F)
        for cid, key, tv, quote, line, metric, bound in rows
    ]  # fmt: skip
    out.insert(3, _c(
        "ch3.line.p3_to_minus6", "ch3", "Sec. 3.3", 1276, _Q_33P, "p3 -> -6 m",
        "|p3(T) + 6| [m] (X3* = 6 m)", Tolerance("<", 0.02, "m", False,
                                                  "< 0.02 m (the printed height bound)"),
        _ch3_bound("ibvs_p3_final", lambda m: abs(m["ibvs_p3_final"] + 6.0)), _LINE,
        deviation=_ERR_CH3, cause=_CAUSE_33, kind="quantitative", figures=F))
    out += [
        _c("ch3.line.D_hat_to_truth", "ch3", "Sec. 3.3, Fig. 3.2c", 1274,
           "As expected from the theory, the unknown disturbance estimates D_h_hat and D_l_hat "
           "converge to their actual values in Figure 3.2c", "D_hat -> D",
           "max over h, l of |D_hat(T) - D| / D (D from the definitions)", _t("D_rel", "<"),
           _ch3_D_hat, _LINE, deviation=_ERR_CH3, cause=_CAUSE_33, figures=F),
        _c("ch3.line.v_tilde_to_zero", "ch3", "Sec. 3.3, Fig. 3.2b", 1274,
           "the state estimation errors v_tilde_h and v_tilde_l converge to zero in Figure 3.2b",
           "v_tilde -> 0", "max |v - v_hat| over the last 2 s, h and l [1/s]",
           _t("v_tilde", "<"), _ch3_v_tilde, _LINE, deviation=_ERR_CH3, cause=_CAUSE_33,
           figures=F),
        _c("ch3.line.f_T_saturates_then_D_h", "ch3", "Sec. 3.3, Fig. 3.2d", 1274,
           "The normalized thrust f_T saturates at 1 initially and eventually settles to the "
           "value of D_h once the desired height is achieved.", "f_T = 1, then f_T -> D_h",
           "|f_T(T) - D_h| / D_h, and max f_T on [0, 1] s = 1", _t("f_T", "<"), _ch3_f_T, _LINE,
           deviation=_ERR_CH3, cause=_CAUSE_33, figures=F),
        _c("ch3.line.noise_free_to_zero", "ch3", "Sec. 3.3", 1274,
           "When no noise in the attitude is present, convergence to zero is obtained.",
           "-> 0 without noise", "max final |true feature error| (printed: the printed "
           "set-up without noise, i.e. the +20 % focal error alone)", _t("zero", "<"),
           _ch3_zero, {"printed": ("ch3.line.focal",), "flown": ("ch3.line.flown",)},
           deviation=_ERR_CH3, cause="the focal error biases the true lateral feature "
           "(docs/errata/ch3.md)", figures=F),
        _c("ch3.line.exponential_convergence", "ch3", "Thm. 3.2.1, Ch. 6", 2787,
           "Computer simulations verify the theory and show exponential convergence of feature "
           "and estimation errors", "exponential, at the rate of eqs. 3.15/3.17",
           "|fitted slope of log|D_hat - D|| / slowest eigenvalue - 1| on (6, 14) s (h) and "
           "(9, 18) s (l)", _t("rate", "<"), _ch3_rate,
           {"printed": ("ch3.line.printed.s0",), "flown": ("ch3.line.flown",)},
           deviation=_ERR_CH3, cause=_CAUSE_33, kind="quantitative", figures=F),
        _c("ch3.line.robust_to_focal_and_noise", "ch3", "Sec. 3.3, Fig. 3.2e", 1276,
           "The simulation results demonstrate accurate motion control in the face of the "
           "unmodelled uncertainty in focal length and attitude measurement noise and bias.",
           "every Sec. 3.3 bound with the noise and the focal error",
           "fraction of the seeds of the printed set-up on which every Sec. 3.3 bound holds",
           Tolerance(">=", 1.0, "", False, "= 1 (every seed)"), _ch3_robust,
           {"printed": _LINE["printed"] + ("ch3.line.focal", "ch3.line.noise",
                                           "ch3.line.psd.s0", "ch3.line.psd.s1")},
           cause=_ch3_decomposition, figures=("fig.ch3.line", "fig.ch3.printed")),
        _c("ch3.line.printed_parameters", "ch3", "Sec. 3.3", 1218,
           "D_h = 0.539, D_l = 0.0612, b_h = 2.725, b_l = 6.12 ... [s_psi0, s_h0, s_l0] = "
           "[0.35 pi, 0.82, 0.35] with rho_m = 770 pixels", "the printed numbers",
           "largest relative difference between a printed number and its definition",
           _t("printed", "<"), _ch3_printed, {"printed": (), "flown": ()},
           deviation=_ERR_CH3_NUM, kind="static",
           labels=("printed numbers", "after the errata")),
        _c("ch3.turn.follows_the_turn", "ch3", "Sec. 3.4 (simulated surrogate)", 2789,
           "The performance of control is tested for a straight line as well as a line with a "
           "turn. The experiments show satisfactory performance in both cases.",
           "satisfactory (an experiment)", "largest of |psi(T) - 30 deg| / 1e-3 rad and the "
           "final |e_psi|, lateral and height errors over their Sec. 3.3 bounds",
           Tolerance("<", 1.0, "", True, "< 1 (every final error within its bound) [ours]"),
           _turn, {"printed": ("ch3.turn.printed",), "flown": ("ch3.turn.flown",)},
           deviation=_ERR_TURN, cause="with the printed noise the target is lost at once",
           figures=("fig.ch3.turn",)),
        _c("ch3.turn.e_psi_nonzero_during_turn", "ch3", "Sec. 3.4", 1330,
           "The plot of the yaw feature ... has intervals where the error is non-zero; this is "
           "when the UAV performs a change of direction", "e_psi != 0 in the turn, 0 after",
           "max |e_psi| (true) on [5 s, T], and |e_psi(T)|", _t("turn_peak", ">"), _turn_peak,
           {"printed": ("ch3.turn.printed",), "flown": ("ch3.turn.flown",)},
           deviation=_ERR_TURN, cause="with the printed noise the target is lost at once",
           figures=("fig.ch3.turn",)),
        _c("ch3.turn.e_l_converges_like_fig3_2a", "ch3", "Sec. 3.4", 1330,
           "the initial lateral feature error when the IBVS is engaged is about e_l = 2 and "
           "convergence to the origin is similar to that in simulation in Figure 3.2a",
           "e_l -> 0 after the turn", "max |e_l| (true) from 10 s after passing the corner "
           "(our surrogate starts at e_l ~ 0.07, not 2: the experiment's set-up is not printed)",
           Tolerance("<", 0.012, "", True, "< 0.012 (the Sec. 3.3 bound) [ours]"), _turn_el,
           {"printed": ("ch3.turn.printed",), "flown": ("ch3.turn.flown",)},
           deviation=_ERR_TURN, cause="with the printed noise the target is lost at once",
           figures=("fig.ch3.turn",)),
    ]  # fmt: skip
    return out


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
        _c("ch4.fig8_fixed.pos_err_small_bound", "ch4", "Sec. 4.4, Fig. 4.7", 1807,
           "Although the position errors appear to be convergent towards zero as time goes to "
           "infinity, in fact they are reaching a small bound which is not noticeable in the "
           "plots", "a small bound", "max |p - p_d| over W2, and not growing from W1 [m]",
           _t("small_bound", "<="), _fig8_bound("ch4.fig8_fixed"), fx,
           figures=FX, **kw),
        _c("ch4.fig8_fixed.fast_convergence", "ch4", "Sec. 4.5, Ch. 6", 1954,
           "The simulation results show fast convergence of both inner and outer loop tracking "
           "errors in the presence of constant unknown parameters and disturbances",
           "fast convergence", "time after which |e| < 0.05 m and |e_psi| < 0.05 rad hold [s]",
           _t("fast", "<="), _fast, fx, figures=FX, **kw),
        _c("ch4.fig8_fixed.df_hat_xy_converge", "ch4", "Sec. 4.4, Fig. 4.8", 1809,
           "first two components of d_f_hat are convergent towards their actual values",
           "d_f_hat,1-2 -> d_f,1-2", "mean |d_f_hat,i - d_f,i| over W2 (i = 1, 2), below W1's "
           "[m/s^2] (truth: eq. 2.50 on the multibody plant)", _t("df_err", "<"), _df_xy, fx,
           figures=FX, **kw),
        _c("ch4.fig8_fixed.a_hat_df3_settle", "ch4", "Sec. 4.4, Fig. 4.8", 1809,
           "while d_f3_hat and a_hat converge to a constant bound", "a_hat, d_f3_hat settle",
           "relative drift of a_hat over W2; drift of d_f3_hat", _t("drift", "<"),
           _a_hat_settle, fx, figures=FX, **kw),
        _c("ch4.fig8_fixed.att_err_bounded", "ch4", "Sec. 4.4, Fig. 4.10", 1809,
           "The inner-loop tracking errors i.e., the attitude tracking errors shown in Figure "
           "4.10 are bounded as well.", "bounded", "max attitude error on [10 s, T] [rad]",
           _t("att", "<"), _att("ch4.fig8_fixed"), fx, figures=FX, **kw),
        _c("ch4.fig8_fixed.dtau_hat_around_truth", "ch4", "Sec. 4.4, Fig. 4.11", 1809,
           "torque disturbance estimates ... are bounded and appear to oscillate around their "
           "true value", "around the truth", "max_i |mean over W2 of (d_tau_hat,i - d_tau,i)| "
           "[N m]", _t("dtau_mean", "<"), _dtau_mean, fx, figures=FX, **kw),
        _c("ch4.fig8_fixed.J_hat_bounded_error", "ch4", "Sec. 4.4, Fig. 4.12", 1809,
           "The inertia estimates ... have a bounded error in relation to their true values.",
           "bounded error", "max ||J_hat - J||_F / its initial value", _t("J_growth", "<="),
           _J_bounded("ch4.fig8_fixed"), fx, figures=FX, **kw),
        _c("ch4.fig8_moving.pos_err_small_oscillations", "ch4", "Sec. 4.4, Fig. 4.17", 1818,
           "The position errors exhibit small oscillations close to zero and show the "
           "robustness of the controller in the presence of time-varying disturbances",
           "small oscillations", "max |p - p_d| on [10 s, T], not growing [m]",
           _t("small_osc", "<="), _fig8_bound("ch4.fig8_moving", "after"), mv,
           figures=MV, **kw),
        _c("ch4.fig8_moving.df_hat_bounded", "ch4", "Sec. 4.4, Fig. 4.18", 1865,
           "The plots for force disturbance and its estimate are shown in Figure 4.18, which "
           "are bounded.", "bounded", "max |d_f_hat,i| [m/s^2]; no projection after 10 s",
           _t("df_box", "<"), _df_bounded, mv, figures=MV, **kw),
        _c("ch4.fig8_moving.att_err_bounded_region", "ch4", "Sec. 4.4, Fig. 4.20", 1865,
           "The inner-loop tracking errors ... show convergence of attitude error to a bounded "
           "region around the origin.", "a bounded region",
           "max attitude error on [10 s, T] [rad]", _t("att", "<"), _att("ch4.fig8_moving"), mv,
           figures=MV, **kw),
        _c("ch4.fig8_moving.dtau2_largest_variation", "ch4", "Sec. 4.4, Fig. 4.21", 1865,
           "Since axis of rotation of arm joints is parallel to b_2, a relatively larger "
           "variation can be seen in d_tau2 as compared to other two components.",
           "d_tau2 varies most", "std of the true d_tau,2 over [10 s, T] / the larger of the "
           "other two", Tolerance(">", 1.0, "", False), _dtau2, mv, figures=MV, **kw),
        _c("ch4.fig8_moving.dtau_hat_smoother_same_mean", "ch4", "Sec. 4.4, Fig. 4.21", 1865,
           "The disturbance estimate is less oscillatory than its true value but have similar "
           "mean as the true value.", "smoother, same mean",
           "max_i |mean(d_tau_hat,i) - mean(d_tau,i)| on [10 s, T] [N m]; std smaller",
           _t("dtau_mean", "<"), _dtau_smooth, mv, figures=MV, **kw),
        _c("ch4.fig8_moving.J_hat_bounded_difference", "ch4", "Sec. 4.4, Fig. 4.22", 1865,
           "There is a bounded difference between the estimated and true values of inertia.",
           "bounded difference", "max ||J_hat - J||_F / its initial value", _t("J_growth", "<="),
           _J_bounded("ch4.fig8_moving"), mv, figures=MV, **kw),
        _c("ch4.fixed_vs_moving.convergent_vs_bounded", "ch4", "Ch. 6", 2803,
           "the tracking error is convergent in the case of figure-8 trajectory with fixed arm "
           "and the pick and place application, while it is bounded in case of figure-8 "
           "trajectory with moving arm", "fixed < moving",
           "max |e| after 10 s, fixed / moving; final |e| fixed < moving",
           Tolerance("<", 1.0, "", False), _fixed_vs_moving,
           {p: fx[p] + mv[p] for p in fx}, figures=FX + MV, **kw),
        _c("ch4.pnp.closely_tracks", "ch4", "Sec. 4.4, Table 4.4, Fig. 4.27", 1936,
           "It is evident that the UAM-V closely tracks the desired references for position.",
           "closely tracks", "max |p - p_d| on [10, 80) s (between the set-point steps) [m]",
           _t("small_osc", "<="), _pnp_close("ch4.pnp"), pp, reading=None, figures=PP, **kw),
        _c("ch4.pnp.setpoint_changes_stable", "ch4", "Sec. 4.4, Fig. 4.27", 1936,
           "Clearly, the system behavior remains convergent and the large set point changes do "
           "not lead to instability.", "stable through the steps",
           "|e| at the end, and just before the 2.6-m step at 80 s [m]", _t("hold", "<"),
           _pnp_stable, pp, figures=PP, **kw),
        _c("ch4.pnp.convergent", "ch4", "Ch. 6", 2803,
           "the tracking error is convergent in the case of ... the pick and place application",
           "convergent", "max |e| 0.1 s before the end of each hold of Table 4.4 [m]",
           _t("hold", "<"), _pnp_holds("ch4.pnp"), pp, figures=PP, **kw),
        _c("ch4.pnp.cube_picked_and_placed", "ch4", "Sec. 4.4", 1867,
           "a Quadrotor flies to a target, extends its arm, picks up the mass and then flies to "
           "another location and places a mass on the other location", "picked and placed",
           "the cube's jump into the gripper at the grasp [m]; its distance from table 2's "
           "centre after the release", _t("grasp", "<"), _cube, pp, figures=PP,
           deviation=Ref(_ERR_CH4.path, _ERR_CH4.section, _ERR_CH4.what + "; "
                         + _ERR_PNP.what)),
        _c("ch4.eq429.bounded", "ch4", "Sec. 4.2.4, Fig. 4.3", 1624,
           "Bounded ||p_tilde|| in the presence of time-varying d_f", "bounded",
           "max |e| on [10 s, T] at every gain level [m]", _t("tv_bound", "<"),
           _tv_bound("eq429"), tv("eq429"), reading=_ERR_TV, figures=("fig.ch4.eq429",), **kw),
        _c("ch4.eq429.bound_decreases_with_gains", "ch4", "Sec. 4.2.4, Fig. 4.3", 1619,
           "It can be seen that the bound on the position error decreases as the gains are "
           "increased.", "decreases with the gains",
           "largest ratio B(s+1)/B(s) of the bounds B = max |e| after 10 s", _t("gain_step", "<"),
           _tv_gains("eq429", False), tv("eq429"), reading=_ERR_TV,
           figures=("fig.ch4.eq429",), **kw),
        _c("ch4.eq429_430.bounded", "ch4", "Sec. 4.2.4, Fig. 4.4", 1630,
           "the vehicle position error is bounded when both mass and the force disturbance are "
           "considered time-varying", "bounded", "max |e| on [10 s, T] at every gain level [m]",
           _t("tv_bound", "<"), _tv_bound("eq429_430"), tv("eq429_430"), reading=_ERR_TV,
           figures=("fig.ch4.eq429_430",), **kw),
        _c("ch4.eq429_430.bound_smaller_with_gains", "ch4", "Sec. 4.2.4, Fig. 4.4", 1630,
           "Further, the bound can be made smaller by selecting appropriate values of gains in "
           "control and adaptation laws.", "smaller with the gains",
           "largest ratio B(s+1)/B(s); and B with (lambda, k_df) x 4 below B(x1)",
           _t("gain_step", "<"), _tv_gains("eq429_430", True), tv("eq429_430"),
           reading=_ERR_TV, figures=("fig.ch4.eq429_430",), **kw),
        # ------------------------------------------------------------ nominal plant
        _c("nom.ioabsc_observer.pos_below_1e-3", "ch4", "Thms. 4.2.1, 4.3.1 (nominal plant)",
           1523, "the tracking error z_1 = p - p_d is asymptotically stable at origin",
           "z_1 -> 0", "time from which |p - p_d| < 1e-3 m holds to the end [s]",
           Tolerance("<", math.inf, "s", True, "reached (|e| < 1e-3 m to the end) [ours]"),
           _to_zero("nom.ioabsc.lowpass", alt="nom.ioabsc.observer"), nom_io,
           deviation=_ERR_DIFF, cause="the 40-ms lag of the low-pass differentiator "
           "(nom.ioabsc.differentiator_lag_floor)", labels=_NOM_LABELS, kind="quantitative",
           figures=("fig.nominal",)),
        _c("nom.ioabsc.yaw_below_1e-3", "ch4", "Thm. 4.3.1 (nominal plant)", 1751,
           "the attitude tracking error z_eta is asymptotically stable at the origin",
           "z_psi -> 0", "time from which |psi - psi_d| < 1e-3 rad holds to the end [s]",
           Tolerance("<", math.inf, "s", True, "reached (< 1e-3 rad to the end) [ours]"),
           _to_zero("nom.ioabsc.lowpass", "e_psi", alt="nom.ioabsc.observer"), nom_io,
           deviation=_ERR_DIFF, labels=_NOM_LABELS, kind="quantitative",
           figures=("fig.nominal",)),
        _c("nom.ioabsc_lowpass.pos_floor", "ch4", "Thm. 4.3.1 with Sec. 4.3's filter", 1755,
           "numerical derivatives ... low-pass filter (the differentiator of the attitude "
           "command)", "z_1 -> 0 with the low-pass differentiator",
           "time from which |p - p_d| < 1e-3 m holds to the end [s]",
           Tolerance("<", math.inf, "s", True, "reached (|e| < 1e-3 m to the end) [ours]"),
           _to_zero("nom.ioabsc.lowpass"), {"printed": ("nom.ioabsc.lowpass",)},
           cause="the 40-ms lag of the 50 rad/s low-pass differentiator leaves a floor of about "
           "1e-2 m (nom.ioabsc.differentiator_lag_floor)", labels=_NOM_LABELS,
           kind="quantitative", figures=("fig.nominal",)),
        _c("nom.ioabsc_outer.pos_below_1e-3", "ch4", "Thm. 4.2.1 (perfect inner loop)", 1523,
           "the tracking error z_1 = p - p_d is asymptotically stable at origin while the "
           "estimates a_hat and d_f_hat are bounded", "z_1 -> 0",
           "time from which |p - p_d| < 1e-3 m holds to the end [s]",
           Tolerance("<", math.inf, "s", True, "reached (|e| < 1e-3 m to the end) [ours]"),
           _to_zero("nom.ioabsc.outer"), {"printed": ("nom.ioabsc.outer",)},
           labels=_NOM_LABELS, kind="quantitative", figures=("fig.nominal",)),
        _c("nom.ioabsc.pe_measure", "ch4", "Sec. 4.2.3, eqs. 4.22/4.24", 1579,
           "From the definition of mu(t) the PE condition reduces to int F F^T >= beta I_3",
           "PE by eq. 4.24 -> a_hat -> a", "eq. 4.24's lambda_min(int F F' dt) over 10 s of "
           "the thesis figure-8 [N^2 s]; a_hat converges", Tolerance(">", 0.0, "N^2 s", False),
           _pe, {"printed": ("nom.ioabsc.pe.T10", "nom.ioabsc.pe.T5", "nom.ioabsc.pe.hover")},
           reading=_ERR_PE, labels=_NOM_LABELS, kind="analysis"),
        _c("nom.ioabsc.differentiator_lag_floor", "ch4", "Sec. 4.3 (diagnostic)", 1755,
           "numerical derivatives ... low-pass filter", "(not printed: what the unspecified "
           "differentiator leaves)", "max |e| on [6, 12] s with exact, frozen estimates [m]",
           Tolerance("<", TOL, "m", True, "< 1e-3 m [ours]"), _floor,
           {"printed": ("nom.ioabsc.floor.lowpass",), "flown": ("nom.ioabsc.floor.observer",)},
           deviation=_ERR_DIFF, labels=("low-pass", "observer"), kind="diagnostic"),
    ]  # fmt: skip


def _ch5_claims() -> list[Claim]:
    out = []
    both = ("printed", "flown")
    out.append(_c(
        "ch5.absc_vs_modified.no_noticeable_difference", "ch5", "Sec. 5.5", 2621,
        "for the same UAM-V and arm trajectory, model parameters, initial conditions, and "
        "control gains, there is no noticeable difference between the simulation results of "
        "two approaches", "no noticeable difference",
        "largest ratio (>= 1) of absc's and absc-modified's max |e| after 10 s and final |e| "
        "(1 when within 0.01 m), over the three scenarios", _t("same", "<="), _same,
        {p: tuple(f"ch5.{d}.{s}.{p}" for d in ("absc", "absc_modified")
                  for s in ("fig8_fixed", "fig8_moving", "pnp")) for p in both},
        deviation=_ERR_CH5, figures=("fig.ch5.fig8_fixed", "fig.ch5.fig8_moving")))
    for key in _DESIGN_KEY.values():
        name = "modified ABSC (Sec. 5.4)" if key == "absc_modified" else "ABSC (Secs. 5.2-5.3)"
        fx = {p: (f"ch5.{key}.fig8_fixed.{p}",) for p in both}
        mv = {p: (f"ch5.{key}.fig8_moving.{p}",) for p in both}
        pp = {p: (f"ch5.{key}.pnp.{p}",) for p in both}
        kw = {"deviation": _ERR_CH5}
        out += [
            _c(f"ch5.{key}.fig8_fixed.pos_err_converges", "ch5", f"Sec. 5.5, {name}", 2623,
               "The position tracking errors shown in Figure 5.3 converge to a small "
               "neighbourhood around origin as time goes to infinity.", "a small neighbourhood",
               "max |p - p_d| over W2, not growing [m]", _t("small_bound", "<="),
               _fig8_bound(f"ch5.{key}.fig8_fixed"), fx,
               figures=("fig.ch5.fig8_fixed",), **kw),
            _c(f"ch5.{key}.fig8_fixed.estimates_bounded", "ch5", f"Sec. 5.5, {name}", 2623,
               "The estimates for UAM-V mass admittance a, force disturbance d_f, inertia J_v and "
               "torque disturbance d_tau ... are bounded predicted by theory.",
               "bounded by the theory", "time the projections of a_hat, u, d_hat acted [s] "
               "(0: bounded without them); every estimate finite",
               Tolerance("<=", 0.0, "s", True, "= 0 s (bounded without projection) [ours]"),
               _est_bounded(f"ch5.{key}.fig8_fixed"), fx, figures=("fig.ch5.fig8_fixed",),
               **kw),
            _c(f"ch5.{key}.fig8_moving.pos_err_small_oscillations", "ch5",
               f"Sec. 5.5, {name}", 2625,
               "The position errors shown in Figure 5.11 exhibit small oscillations close to "
               "origin.", "small oscillations", "max |p - p_d| on [10 s, T], not growing [m]",
               _t("small_osc", "<="), _fig8_bound(f"ch5.{key}.fig8_moving", "after"), mv,
               figures=("fig.ch5.fig8_moving",), **kw),
            _c(f"ch5.{key}.fig8_moving.estimates_bounded", "ch5", f"Sec. 5.5, {name}", 2667,
               "The plots in Figures 5.12, 5.13 and 5.14 show that estimated parameters and "
               "disturbances are bounded.", "bounded",
               "time the projections acted [s]; every estimate finite",
               Tolerance("<=", 0.0, "s", True, "= 0 s (bounded without projection) [ours]"),
               _est_bounded(f"ch5.{key}.fig8_moving"), mv, figures=("fig.ch5.fig8_moving",),
               **kw),
            _c(f"ch5.{key}.pnp.convergent", "ch5", f"Sec. 5.5, {name}", 2679,
               "It is evident that the tracking errors are convergent for the UAM-V tracking",
               "convergent", "max |e| 0.1 s before the end of each hold of Table 4.4 and at "
               "the end [m]", _t("hold", "<"), _pnp_convergent(f"ch5.{key}.pnp"), pp,
               figures=("fig.ch5.pnp",), **kw),
        ]  # fmt: skip
    cmp_p = {"printed": tuple(f"ch5.cmp.printed.ch5.{d}" for d in CMP_DESIGNS),
             "flown": tuple(f"ch5.cmp.flown.ch4.{d}" for d in CMP_DESIGNS)}
    ud = {"printed": ("ch5.cmp.printed.eq429.udbsc",), "flown": ("ch5.cmp.flown.eq429.udbsc",)}
    Fc = ("fig.ch5.cmp.printed", "fig.ch5.cmp.flown")
    out += [
        _c("ch5.cmp.udbsc_beyond_envelope", "ch5", "Sec. 5.6, Figs. 5.20b, 5.21", 2725,
           "From Figure 5.21, although its absolute position error remains in a bounded region, "
           "the region is too large that it is even bigger than the whole flight envelope of the "
           "desired trajectory.", "bigger than the flight envelope",
           "max of |e1| + |e2| + |e3| on [10 s, T] for UDBSC under eq. 4.29 [m]",
           _t("envelope", ">"), _udbsc_envelope, ud, reading=_ERR_UDBSC, figures=Fc),
        _c("ch5.cmp.udbsc_bounded", "ch5", "Sec. 5.6, Fig. 5.21", 2725,
           "its absolute position error remains in a bounded region", "bounded",
           "max |e| over W2 / over W1 for UDBSC under eq. 4.29", _t("growth_udbsc", "<="),
           _udbsc_bounded, ud, reading=_ERR_UDBSC, figures=Fc),
        _c("ch5.cmp.absc_best", "ch5", "Sec. 5.6, Figs. 5.20, 5.21", 2730,
           "It is clear that ABSC performs better than the other approaches in the presence of "
           "parameter variation and time-varying forces and torques acting on the UAM-V due to "
           "arm motion.", "ABSC best", "rank of absc-modified by int_0^T (|e1| + |e2| + |e3|) "
           "dt among UDBSC, DOBSC, IOABSC and itself (1 = best)",
           Tolerance("<=", 1.0, "", False, "= 1 (best)"), _absc_best, cmp_p, reading=_ERR_CMP,
           deviation=Ref(_ERR_CMP.path, _ERR_CMP.section, _ERR_CMP.what + "; " + _ERR_CH5.what),
           cause="Table 5.1's lambda = 3 and the saturating torques of the Ch. 5 designs "
           "(docs/errata/ch5.md)", figures=Fc),
        # ------------------------------------------------------------ nominal plant
        _c("nom.absc.pos_below_1e-3", "ch5", "Thm. 5.3.1 (nominal plant)", 2251,
           "[z1 ... z4, z_psi1] -> 0", "z_1 -> 0",
           "time from which |p - p_d| < 1e-3 m holds to the end [s]",
           Tolerance("<", math.inf, "s", True, "reached (|e| < 1e-3 m to the end) [ours]"),
           _to_zero("nom.absc"), {"printed": ("nom.absc",)}, labels=_NOM_LABELS,
           kind="quantitative", figures=("fig.nominal",)),
        _c("nom.absc.yaw_below_1e-3", "ch5", "Thm. 5.3.1 (nominal plant)", 2251,
           "[z1 ... z4, z_psi1] -> 0", "z_psi1 -> 0",
           "time from which |psi - psi_d| < 1e-3 rad holds to the end [s]",
           Tolerance("<", math.inf, "s", True, "reached (< 1e-3 rad to the end) [ours]"),
           _to_zero("nom.absc", "e_psi"), {"printed": ("nom.absc",)},
           cause="the slow inertia adaptation (Gamma = 0.001 from J_v_hat(0) = 0.6 J_v) leaves a "
           "periodic z4 that the first-order yaw channel sees; with Gamma = 0.02 it passes "
           "(nom.absc_gamma.yaw_below_1e-3)", labels=_NOM_LABELS, kind="quantitative",
           figures=("fig.nominal",)),
        _c("nom.absc_gamma.yaw_below_1e-3", "ch5", "Thm. 5.3.1 (diagnostic)", 2251,
           "[z1 ... z4, z_psi1] -> 0", "z_psi1 -> 0 (with a faster inertia adaptation)",
           "time from which |psi - psi_d| < 1e-3 rad holds to the end [s]",
           Tolerance("<", math.inf, "s", True, "reached (< 1e-3 rad to the end) [ours]"),
           _to_zero("nom.absc_gamma", "e_psi"), {"printed": ("nom.absc_gamma",)},
           reading=_ERR_GAMMA, labels=_NOM_LABELS, kind="diagnostic",
           figures=("fig.nominal",)),
        _c("nom.absc_modified.yaw_below_1e-3", "ch5", "Thms. 5.4.1, 5.4.2 (nominal plant)", 2738,
           "global asymptotic convergence of position errors at origin and local asymptotic "
           "convergence for yaw tracking error", "z_psi -> 0",
           "time from which |psi - psi_d| < 1e-3 rad holds to the end [s]",
           Tolerance("<", math.inf, "s", True, "reached (< 1e-3 rad to the end) [ours]"),
           _to_zero("nom.absc_modified", "e_psi"), {"printed": ("nom.absc_modified",)},
           labels=_NOM_LABELS, kind="quantitative", figures=("fig.nominal",)),
        _c("nom.absc_modified.pos_below_1e-3", "ch5", "Thms. 5.4.1, 5.4.2 (nominal plant)", 2738,
           "global asymptotic convergence of position errors at origin", "z_1 -> 0",
           "time from which |p - p_d| < 1e-3 m holds to the end [s]",
           Tolerance("<", math.inf, "s", True, "reached (|e| < 1e-3 m to the end) [ours]"),
           _to_zero("nom.absc_modified"), {"printed": ("nom.absc_modified",)},
           cause="the gap of Theorem 5.4.1: the cross term of eq. 5.78 has no sign and no bound "
           "(docs/errata/ch5.md, Gaps in the arguments; docs/tracking.md)",
           labels=_NOM_LABELS, kind="quantitative", figures=("fig.nominal",)),
    ]  # fmt: skip
    return out


CLAIMS: list[Claim] = [*_ch3_claims(), *_ch4_claims(), *_ch5_claims()]


def claims_for(chapters) -> list[Claim]:
    """The claims of the given chapters (``ch3``, ``ch4``, ``ch5``), in report order."""
    return [c for c in CLAIMS if c.chapter in set(chapters)]


def cause_of(claim: Claim, ctx: Context) -> str:
    """The claim's cause text (a callable cause is evaluated on the runs)."""
    return claim.cause(ctx) if callable(claim.cause) else claim.cause
