"""The claims of Ch. 3 (IBVS line following, Secs. 3.3 and 3.4), as printed and as flown."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from controllers.ibvs import DEFAULT_GAINS as IBVS_GAINS
from controllers.ibvs import outer_closed_loop
from sim.io.metrics import ibvs_metrics
from sim.scenarios.ibvs import THESIS_BOUNDS, initial_placement_thesis, make_scenario
from sim.studies.reproduce import measures as ms
from sim.studies.reproduce.cache import RunData
from sim.studies.reproduce.claims_common import (
    Context,
    claim,
    no_value,
    threshold,
)
from sim.studies.reproduce.experiments import horizons
from sim.studies.reproduce.verdict import Claim, Measurement, Ref, Tolerance
from sim.vision.camera import Camera
from sim.vision.closed_loop import true_parameters
from sim.vision.features import EPSILON_LATERAL, desired_mu, true_features, virtual_lines_exact
from uam_pin.frames import R_from_euler_zyx

__all__ = ["CH3_CLAIMS"]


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
            return no_value(d)
        errs = [abs(a[f"est_D_{k}_hat"][-1] - a[f"D_{k}"][-1]) / abs(a[f"D_{k}"][-1])
                for k in ("h", "l")]  # fmt: skip
        out.append(max(errs))
        note = f"D_h_hat {a['est_D_h_hat'][-1]:.4f} vs {a['D_h'][-1]:.4f}, D_l_hat " \
               f"{a['est_D_l_hat'][-1]:.4f} vs {a['D_l'][-1]:.4f}"
    return Measurement(max(out), note=note, quick=ctx.quick)


def _ch3_v_tilde(ctx, profile):
    vals = []
    for d in _ch3_runs(profile, ctx):
        if d is None or d.status != "completed":
            return no_value(d)  # None: the run is missing
        a, t = d.arrays, d.arrays["t"]
        last = t >= t[-1] - 2.0
        vals.append(max(ms.wmax(a["v_h"] - a["est_v_h_hat"], last),
                        ms.wmax(a["v_l"] - a["est_v_l_hat"], last)))  # fmt: skip
    return Measurement(max(vals), quick=ctx.quick)


def _ch3_f_T(ctx, profile):
    vals, checks = [], []
    for d in _ch3_runs(profile, ctx):
        if d is None or d.status != "completed":
            return no_value(d)  # None: the run is missing
        a, t = d.arrays, d.arrays["t"]
        sat = float(np.max(a["f_T"][t <= 1.0]))
        checks.append(("f_T saturates at 1 on [0, 1] s", sat >= 0.999))
        vals.append(abs(a["f_T"][-1] - a["D_h"][-1]) / a["D_h"][-1])
    return Measurement(max(vals), tuple(checks), note=f"f_T(T)/D_h = {1 + vals[-1]:.4f} "
                       "(predicted 1/cos(atan D_l) = 1.0064)", quick=ctx.quick)


def _ch3_zero(ctx, profile):
    d = ctx.get("ch3.line.focal" if profile == "printed" else "ch3.line.flown")
    if d is None or d.status != "completed":
        return no_value(d)  # None: the run is missing
    f = d.arrays["features_true"][-1]
    errs = (abs(f[0]), abs(f[1] - 1.0), abs(f[2]))
    return Measurement(max(errs), note=f"final true |e_psi|, |e_h|, |e_l| = "
                       f"{', '.join(ms.fmt3(e) for e in errs)}", quick=ctx.quick)


def _ch3_rate(ctx, profile):
    d = _ch3_runs(profile, ctx)[0]
    if d is None or d.status != "completed":
        return no_value(d)  # None: the run is missing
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
    if d is None or d.status != "completed":
        return no_value(d)  # None: the run is missing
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
    if d is None or d.status != "completed":
        return no_value(d)  # None: the run is missing
    a, t = d.arrays, d.arrays["t"]
    peak = ms.wmax(a["features_true"][:, 0], t >= 5.0)
    final = abs(float(a["features_true"][-1, 0]))
    return Measurement(peak, (("|e_psi(T)| < 1e-4 [ours]", final < 1e-4),),
                       note=f"final |e_psi| = {ms.fmt3(final)}", quick=ctx.quick)


def _turn_el(ctx, profile):
    d = ctx.get(f"ch3.turn.{profile}")
    if d is None or d.status != "completed":
        return no_value(d)  # None: the run is missing
    a, t = d.arrays, d.arrays["t"]
    tc = _turn_corner(a)
    if not tc + 10.0 <= t[-1]:
        return Measurement(None, note=f"corner at {ms.fmt3(tc)} s; the run ends at {t[-1]:g} s")
    return Measurement(ms.wmax(a["features_true"][:, 2], t >= tc + 10.0),
                       note=f"corner passed at {tc:.1f} s; window [{tc + 10:.1f}, {t[-1]:g}] s",
                       quick=ctx.quick)  # fmt: skip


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
        claim(f"ch3.line.{cid}", "ch3", "Sec. 3.3", line, quote, tv, metric,
           Tolerance("<", bound, "m" if "m" in tv else "", False), _ch3_bound(key), _LINE,
           deviation=_ERR_CH3, cause=_CAUSE_33, kind="quantitative", figures=F)
        for cid, key, tv, quote, line, metric, bound in rows
    ]  # fmt: skip
    out.insert(3, claim(
        "ch3.line.p3_to_minus6", "ch3", "Sec. 3.3", 1276, _Q_33P, "p3 -> -6 m",
        "|p3(T) + 6| [m] (X3* = 6 m)", Tolerance("<", 0.02, "m", False,
                                                  "< 0.02 m (the printed height bound)"),
        _ch3_bound("ibvs_p3_final", lambda m: abs(m["ibvs_p3_final"] + 6.0)), _LINE,
        deviation=_ERR_CH3, cause=_CAUSE_33, kind="quantitative", figures=F))
    out += [
        claim("ch3.line.D_hat_to_truth", "ch3", "Sec. 3.3, Fig. 3.2c", 1274,
           "As expected from the theory, the unknown disturbance estimates D_h_hat and D_l_hat "
           "converge to their actual values in Figure 3.2c", "D_hat -> D",
           "max over h, l of |D_hat(T) - D| / D (D from the definitions)", threshold("D_rel", "<"),
           _ch3_D_hat, _LINE, deviation=_ERR_CH3, cause=_CAUSE_33, figures=F),
        claim("ch3.line.v_tilde_to_zero", "ch3", "Sec. 3.3, Fig. 3.2b", 1274,
           "the state estimation errors v_tilde_h and v_tilde_l converge to zero in Figure 3.2b",
           "v_tilde -> 0", "max |v - v_hat| over the last 2 s, h and l [1/s]",
           threshold("v_tilde", "<"), _ch3_v_tilde, _LINE, deviation=_ERR_CH3, cause=_CAUSE_33,
           figures=F),
        claim("ch3.line.f_T_saturates_then_D_h", "ch3", "Sec. 3.3, Fig. 3.2d", 1274,
           "The normalized thrust f_T saturates at 1 initially and eventually settles to the "
           "value of D_h once the desired height is achieved.", "f_T = 1, then f_T -> D_h",
           "|f_T(T) - D_h| / D_h, and max f_T on [0, 1] s = 1", threshold("f_T", "<"), _ch3_f_T,
           _LINE,
           deviation=_ERR_CH3, cause=_CAUSE_33, figures=F),
        claim("ch3.line.noise_free_to_zero", "ch3", "Sec. 3.3", 1274,
           "When no noise in the attitude is present, convergence to zero is obtained.",
           "-> 0 without noise", "max final |true feature error| (printed: the printed "
           "set-up without noise, i.e. the +20 % focal error alone)", threshold("zero", "<"),
           _ch3_zero, {"printed": ("ch3.line.focal",), "flown": ("ch3.line.flown",)},
           deviation=_ERR_CH3, cause="the focal error biases the true lateral feature "
           "(docs/errata/ch3.md)", figures=F),
        claim("ch3.line.exponential_convergence", "ch3", "Thm. 3.2.1, Ch. 6", 2787,
           "Computer simulations verify the theory and show exponential convergence of feature "
           "and estimation errors", "exponential, at the rate of eqs. 3.15/3.17",
           "|fitted slope of log|D_hat - D|| / slowest eigenvalue - 1| on (6, 14) s (h) and "
           "(9, 18) s (l)", threshold("rate", "<"), _ch3_rate,
           {"printed": ("ch3.line.printed.s0",), "flown": ("ch3.line.flown",)},
           deviation=_ERR_CH3, cause=_CAUSE_33, kind="quantitative", figures=F),
        claim("ch3.line.robust_to_focal_and_noise", "ch3", "Sec. 3.3, Fig. 3.2e", 1276,
           "The simulation results demonstrate accurate motion control in the face of the "
           "unmodelled uncertainty in focal length and attitude measurement noise and bias.",
           "every Sec. 3.3 bound with the noise and the focal error",
           "fraction of the seeds of the printed set-up on which every Sec. 3.3 bound holds",
           Tolerance(">=", 1.0, "", False, "= 1 (every seed)"), _ch3_robust,
           {"printed": _LINE["printed"] + ("ch3.line.focal", "ch3.line.noise",
                                           "ch3.line.psd.s0", "ch3.line.psd.s1")},
           cause=_ch3_decomposition, figures=("fig.ch3.line", "fig.ch3.printed")),
        claim("ch3.line.printed_parameters", "ch3", "Sec. 3.3", 1218,
           "D_h = 0.539, D_l = 0.0612, b_h = 2.725, b_l = 6.12 ... [s_psi0, s_h0, s_l0] = "
           "[0.35 pi, 0.82, 0.35] with rho_m = 770 pixels", "the printed numbers",
           "largest relative difference between a printed number and its definition",
           threshold("printed", "<"), _ch3_printed, {"printed": (), "flown": ()},
           deviation=_ERR_CH3_NUM, kind="static",
           labels=("printed numbers", "after the errata")),
        claim("ch3.turn.follows_the_turn", "ch3", "Sec. 3.4 (simulated surrogate)", 2789,
           "The performance of control is tested for a straight line as well as a line with a "
           "turn. The experiments show satisfactory performance in both cases.",
           "satisfactory (an experiment)", "largest of |psi(T) - 30 deg| / 1e-3 rad and the "
           "final |e_psi|, lateral and height errors over their Sec. 3.3 bounds",
           Tolerance("<", 1.0, "", True, "< 1 (every final error within its bound) [ours]"),
           _turn, {"printed": ("ch3.turn.printed",), "flown": ("ch3.turn.flown",)},
           deviation=_ERR_TURN, cause="with the printed noise the target is lost at once",
           figures=("fig.ch3.turn",)),
        claim("ch3.turn.e_psi_nonzero_during_turn", "ch3", "Sec. 3.4", 1330,
           "The plot of the yaw feature ... has intervals where the error is non-zero; this is "
           "when the UAV performs a change of direction", "e_psi != 0 in the turn, 0 after",
           "max |e_psi| (true) on [5 s, T], and |e_psi(T)|", threshold("turn_peak", ">"),
           _turn_peak,
           {"printed": ("ch3.turn.printed",), "flown": ("ch3.turn.flown",)},
           deviation=_ERR_TURN, cause="with the printed noise the target is lost at once",
           figures=("fig.ch3.turn",)),
        claim("ch3.turn.e_l_converges_like_fig3_2a", "ch3", "Sec. 3.4", 1330,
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


CH3_CLAIMS: list[Claim] = _ch3_claims()
