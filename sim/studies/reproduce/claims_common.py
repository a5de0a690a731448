"""What the claims of every chapter share: the context they read, our thresholds, and the
measures more than one chapter uses (windowed bounds on a figure-8, the holds of Table 4.4,
the nominal plant's "-> 0").

Thresholds the thesis does not give are ours: they are collected in :data:`THRESHOLDS`
(one table, printed in the report) and marked ``[ours]`` next to every verdict that uses
them.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

from sim.studies.reproduce import measures as ms
from sim.studies.reproduce.cache import RunData
from sim.studies.reproduce.experiments import horizons
from sim.studies.reproduce.setups import TOL
from sim.studies.reproduce.verdict import Claim, Measurement, Tolerance

__all__ = ["Context", "THRESHOLDS", "threshold", "no_value", "rid", "run_of", "on_run",
           "fig8_bound", "HOLDS", "pnp_holds", "to_zero", "NOM_LABELS", "claim"]  # fmt: skip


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


def threshold(name: str, op: str, ours: bool = True, label: str = "") -> Tolerance:
    value, unit, _ = THRESHOLDS[name]
    return Tolerance(op, value, unit, ours, label)


def no_value(d: RunData | None, what: str = "") -> Measurement | None:
    """No value: the run is missing (None) or ended before the window."""
    if d is None:
        return None
    why = d.reason or d.status
    return Measurement(None, note=f"{d.status}{': ' + why if why != d.status else ''}"
                       + (f"; {what}" if what else ""))  # fmt: skip


def rid(base: str, profile: str) -> str:
    return f"{base}.{profile}"


def run_of(ctx: Context, base: str, profile: str) -> RunData | None:
    return ctx.get(rid(base, profile))


def on_run(base: str):
    """A claim's ``measure(ctx, profile)`` made of ``fn(ctx, d)``, which measures run
    ``base`` of the profile once it completed; otherwise :func:`no_value` (None: the
    run is missing; no value, with how it ended, for one that ended early)."""

    def wrap(fn):
        @functools.wraps(fn)
        def measure(ctx, profile):
            d = run_of(ctx, base, profile)
            if d is None or d.status != "completed":
                return no_value(d)
            return fn(ctx, d)

        return measure

    return wrap


def fig8_bound(base: str, window: str = "W2"):
    """Claims 17, 24, 40, 42: max |e| over W2 (or [10, T]) within a bound, not growing."""

    def measure(ctx, profile):
        d = run_of(ctx, base, profile)
        if d is None:
            return None
        a, t = d.arrays, d.arrays["t"]
        if d.status != "completed":
            return no_value(d)
        e = ms.pos_error(a)
        w1, w2 = ms.windows(t)
        m1, m2 = ms.wmax(e, w1), ms.wmax(e, w2)
        value = m2 if window == "W2" else ms.wmax(e, t >= ms.SETTLE)
        g = THRESHOLDS["growth"][0]
        return Measurement(value, ((f"max W2 <= {g} max W1 [ours]", m2 <= g * m1),),
                           note=f"max |e| W1 {ms.fmt3(m1)} m, W2 {ms.fmt3(m2)} m, final "
                           f"{ms.fmt3(e[-1])} m", quick=ctx.quick)  # fmt: skip

    return measure


HOLDS = (20.0, 27.0, 40.0, 60.0, 67.0, 80.0, 90.0)  # ends of the holds of Table 4.4 [s]


def pnp_holds(base: str):
    @on_run(base)
    def measure(ctx, d):
        a, t = d.arrays, d.arrays["t"]
        e = ms.pos_error(a)
        holds = [h for h in HOLDS if h <= t[-1] + 1e-9]
        vals = [float(ms.at(t, e, min(h - 0.1, t[-1]))) for h in holds]
        return Measurement(max(vals), note="|e| 0.1 s before " + ", ".join(
            f"{h:g} s: {ms.fmt3(v)}" for h, v in zip(holds, vals, strict=True)), quick=ctx.quick)

    return measure


def to_zero(rid: str, key: str = "e_p", alt: str | None = None):
    """Nominal '-> 0': the time from which |e| < 1e-3 holds to the end [s] (quick: predicted
    from the decay of the 10-s envelope when the short run does not get there)."""

    def measure(ctx, profile):
        r = rid if profile == "printed" else alt
        if r is None:
            return None
        d = ctx.get(r)
        if d is None or d.status != "completed":
            return no_value(d)  # None: the run is missing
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


NOM_LABELS = ("thesis set-up", "documented alternative")


def claim(*args, **kw) -> Claim:
    return Claim(*args, **kw)
