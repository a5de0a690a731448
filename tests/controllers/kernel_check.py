"""Seeded batch inputs of the Ch. 5 designs, for the tests of their kernels (not a test module).

``ch5_batch(case, K, seed)`` builds seeded batch inputs of one Ch. 5 design (K vehicles,
each with its own gains and options, hence its own parameter row), and
``run_batch_law(case, inputs)`` runs its three kernels on them (in process, or in the
compiled and plain-Python subprocesses of ``kernel_subprocess``).
"""

from __future__ import annotations

from importlib import import_module

import numpy as np

M_NOM = 1.8
J_NOM = np.diag([0.03, 0.031, 0.05])
J_TRUE = np.array([[0.036, 0.001, -0.002], [0.001, 0.037, 0.0005], [-0.002, 0.0005, 0.053]])

#: case -> (module, registry name): one batch per case (a batch shares n_xc).
CH5_CASES = {
    "absc": ("controllers.absc", "absc"),
    "absc-modified": ("controllers.absc_modified", "absc-modified"),
    "akbsc": ("controllers.akbsc", "akbsc"),
    "akbsc-lowpass": ("controllers.akbsc", "akbsc"),
    "udbsc": ("controllers.udbsc", "udbsc"),
    "dobsc": ("controllers.dobsc", "dobsc"),
}


def _controller(case: str, rng: np.random.Generator):
    """A controller of ``case`` with random gains and options (one vehicle of a batch)."""
    from controllers import make_controller

    u = rng.uniform
    proj = bool(rng.random() < 0.8)
    if case in ("absc", "absc-modified"):
        gains = {"k1": u(0.3, 0.6), "k2": u(0.4, 0.7), "k3": u(0.4, 0.7), "k4": u(3, 9, 3),
                 "lambda": u(0.05, 3.0), "Gamma": u(5e-4, 5e-2, 6), "k_dtau": u(1, 6),
                 "k_psi1": u(0.5, 2)}
        opts = {"projection": proj, "d_f_max": u(0.2, 5), "d_tau_max": u(0.1, 2)}
        if case == "absc":
            gains["gamma4"] = u(1, 60)
            opts["bandwidth_rad_s"] = u(25, 100)
        else:
            gains.update(k_omega=u(1, 4), k_psi2=u(0.5, 2), z_psi_max=float(rng.choice([0, 0.4])))
            opts["omega_d_max"] = u(0.3, 10)
    else:
        gains = {"k1": u(0.3, 0.6), "k2": u(0.4, 0.7), "k3": u(0.4, 0.7), "k4": u(3, 9, 3),
                 "k_psi1": u(0.5, 2), "gamma4": u(1, 60)}
        opts = {"projection": proj}
        if case == "akbsc-lowpass":
            gains["truth_lowpass_s"] = u(0.01, 0.05)
        if case.startswith("akbsc"):
            opts.update(d_f_max=u(0.2, 5), d_tau_max=u(0.1, 2))
        if case == "udbsc":
            opts["parameters"] = str(rng.choice(["truth", "nominal"]))
        if case == "dobsc":
            gains.update(w_f=u(5, 20), w_tau=u(20, 60))
            opts.update(mass_error=u(-0.2, 0.2), d_f_max=u(0.2, 5), d_tau_max=u(0.1, 2))
    return make_controller(CH5_CASES[case][1], M_NOM * u(0.8, 1.2), J_NOM * u(0.8, 1.2), gains,
                           **opts)


def _xc(c, rng: np.random.Generator) -> np.ndarray:
    """x0 of ``c`` perturbed; some estimates on a projection bound, some beyond it."""
    xc = c.x0()
    n = xc.size
    xc[0] *= 1.0 + 0.3 * rng.uniform(-1, 1)
    xc[1:] += rng.normal(0.0, 0.3, n - 1) * (np.abs(xc[1:]) + 0.3)

    def at_bound(x, lo, hi):  # on the bound (the rate projection) or 5 % beyond (the clip)
        pick = rng.random(np.shape(x)) < 0.3
        past = np.where(rng.random(np.shape(x)) < 0.5, 1.0, 1.05)
        side = rng.random(np.shape(x)) < 0.5
        bound = np.where(side, lo * np.where(lo > 0, 1 / past, past), hi * past)
        return np.where(pick, bound, x)

    if hasattr(c, "J_v_lo"):  # the adaptive designs
        xc[1] = at_bound(c.a_hat0 * (1.0 + 0.2 * rng.uniform(-1, 1)), c.a_hat_min, c.a_hat_max)
        xc[0] = at_bound(xc[0], xc[1] * c.u_min, xc[1] * c.u_max)
        xc[2:5] = at_bound(xc[2:5], -c.d_f_max, c.d_f_max)
        xc[5:11] = at_bound(c.J_v_hat0 * (1.0 + 0.1 * rng.normal(size=6)), c.J_v_lo, c.J_v_hi)
        xc[11:14] = at_bound(xc[11:14], -c.d_tau_max, c.d_tau_max)
        if c.name == "absc-modified":
            xc[14:17] = at_bound(xc[14:17], -c.omega_d_max, c.omega_d_max)
        xc[-3:] = rng.uniform(0, 1, 3)
    else:
        if rng.random() < 0.3:  # the thrust floor: on it, or 5 % below
            xc[0] = c.u_min * rng.choice([1.0, 0.95])
        if c.name == "dobsc":
            xc[5:8] = at_bound(xc[5:8], -c.d_f_max, c.d_f_max)
            xc[11:14] = at_bound(xc[11:14], -c.d_tau_max, c.d_tau_max)
    return xc


def ch5_batch(case: str, K: int, seed: int) -> tuple[dict[str, np.ndarray], list]:
    """Seeded inputs of one batch of ``case`` (K vehicles) and the K controller objects."""
    from uam_pin.frames import R_from_euler_zyx
    from uam_pin.types import (
        REF_SIZE,
        STATE_SIZE,
        TRUTH_SIZE,
        Truth,
        VehicleState,
        state_row,
        truth_row,
    )

    rng = np.random.default_rng(seed)
    ctls = [_controller(case, rng) for _ in range(K)]
    n_xc, n_p = ctls[0].x0().size, ctls[0].params().size
    XC, P = np.empty((K, n_xc)), np.empty((K, n_p))
    Y, REF, TR = np.empty((K, STATE_SIZE)), np.empty((K, REF_SIZE)), np.empty((K, TRUTH_SIZE))
    for k, c in enumerate(ctls):
        XC[k], P[k] = _xc(c, rng), c.params()
        y = VehicleState(p=rng.normal(0, 0.8, 3), v=rng.normal(0, 0.8, 3),
                         R=R_from_euler_zyx(rng.uniform(-0.6, 0.6, 3) * [1, 1, 5]),
                         omega=rng.normal(0, 0.8, 3))
        state_row(y, Y[k])
        REF[k] = rng.normal(0, 1, REF_SIZE)
        truth_row(Truth(m=rng.uniform(1.5, 2.5), J=J_TRUE * rng.uniform(0.8, 1.2),
                        d_f=rng.normal(0, 0.5, 3), d_tau=rng.normal(0, 0.5, 3) * 3), TR[k])
    active = rng.random(K) < 0.9
    inputs = {"t": np.array(rng.uniform(0, 10)), "XC": XC, "Y": Y, "REF": REF, "TR": TR, "P": P,
              "active": active}
    return inputs, ctls


def run_batch_law(case: str, inputs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """CMD, XCD (evaluate), XC after project, V (lyapunov) of ``case``'s kernels on ``inputs``.

    Inactive rows keep the NaN the output arrays start with.
    """
    law = import_module(CH5_CASES[case][0]).BATCH_LAW
    t = float(inputs["t"])
    XC, Y, REF, TR, P, active = (np.ascontiguousarray(inputs[k]) for k in
                                 ("XC", "Y", "REF", "TR", "P", "active"))
    K = XC.shape[0]
    CMD, XCD, V = np.full((K, 4), np.nan), np.full_like(XC, np.nan), np.full(K, np.nan)
    law.evaluate(t, XC, Y, REF, TR, P, CMD, XCD, active)
    XP = XC.copy()
    law.project(t, XP, P, active)
    law.lyapunov(t, XC, Y, REF, TR, P, V, active)
    return {"CMD": CMD, "XCD": XCD, "XP": XP, "V": V}
