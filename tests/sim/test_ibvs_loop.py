"""The IBVS closed loop on the Pinocchio model (Ch. 3, Sec. 3.3).

The long runs use a 1 kHz physics rate instead of the scenario's 4 kHz:
``test_1khz_matches_4khz`` shows the outer-loop signals agree to < 1e-4 (the
inner-loop poles at -400..-1107 rad/s are inside RK4's stability region at 1 kHz and
decay within a few steps either way).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from controllers.ibvs import DEFAULT_GAINS, IbvsGainWarning, outer_closed_loop
from sim.io.metrics import ibvs_metrics
from sim.io.plots import plot_ibvs
from sim.scenarios.ibvs import THESIS_BOUNDS, initial_placement_thesis, make_scenario
from sim.scenarios.ibvs_build import simulate_ibvs
from sim.vision.closed_loop import PitchProfile, check_physics_rate, true_parameters
from sim.vision.targets import LineTarget, parallel_lines, piecewise_linear_lines
from uam_pin.errors import ConfigError, VisionError

FAST = dict(physics_rate_hz=1000.0)


def _run(name="ibvs-line", seed=0, **kw):
    opts = dict(FAST)
    opts.update(kw)
    return simulate_ibvs(make_scenario(name, **opts), seed=seed, enforce_rate=False)


@pytest.fixture(scope="module")
def exact():
    """Noise-free, exact focal length: the setting of Theorem 3.2.1 (plus the inner loop)."""
    return _run(noise="none", focal_error=0.0, duration=18.5)


def test_noise_free_convergence_to_true_parameters(exact):
    """Feature errors -> 0, v_tilde -> 0, D_hat -> D_h, D_l from their definitions."""
    r = exact
    assert r["status"] == "completed"
    s = r["features_true"][-1]
    assert abs(s[0]) < 1e-6 and abs(s[1] - 1.0) < 1e-6 and abs(s[2]) < 5e-4
    np.testing.assert_allclose(r["features"][-1], s, atol=1e-5)  # no noise; held <= 46 ms
    assert abs(r["v_h"][-1] - r["est_v_h_hat"][-1]) < 1e-6
    assert abs(r["v_l"][-1] - r["est_v_l_hat"][-1]) < 1e-4
    par = true_parameters(make_scenario("ibvs-line"))
    assert r["est_D_h_hat"][-1] == pytest.approx(par["D_h"], abs=1e-6)
    assert r["est_D_l_hat"][-1] == pytest.approx(par["D_l"], abs=1e-4)
    assert par["D_h"] == pytest.approx(0.5389, abs=1e-4)  # printed 0.539
    assert par["D_l"] == pytest.approx(0.1135, abs=1e-4)  # printed 0.0612 (errata)
    assert r["p_ned"][-1, 2] == pytest.approx(-6.0, abs=1e-4)  # p_3 -> -X3*
    assert abs(r["lateral_error"][-1]) < 1e-3
    # the yaw turned by -e_psi0: alpha^v = psi - psi_line -> 0
    assert r["eta"][-1, 2] == pytest.approx(-0.35 * math.pi, abs=1e-5)


def test_thesis_claims_hold_without_noise_and_focal_error(exact):
    m = ibvs_metrics(exact)
    for key, bound in THESIS_BOUNDS.items():
        assert m[key] < bound, key
    assert m["ibvs_p3_final"] == pytest.approx(-6.0, abs=0.02)


def test_theorem_3_2_1_rate_fitted_from_the_log(exact):
    """log|D_tilde| decays at the slowest eigenvalue of eqs. 3.15 / 3.17 (within 5 %)."""
    r = exact
    t = r["t"]
    par = true_parameters(make_scenario("ibvs-line"))
    for sub, b, window in (("h", par["b_h"], (6.0, 14.0)), ("l", par["b_l"], (9.0, 18.0))):
        err = np.abs(r[f"est_D_{sub}_hat"] - par[f"D_{sub}"])
        sel = (t > window[0]) & (t < window[1])
        rate = np.polyfit(t[sel], np.log(err[sel]), 1)[0]
        slowest = float(np.max(np.linalg.eigvals(outer_closed_loop(DEFAULT_GAINS, b, sub)).real))
        assert rate == pytest.approx(slowest, rel=0.05), (sub, rate, slowest)


def test_disturbance_is_fixed_in_the_virtual_frame(exact):
    """delta = [0, -1, -1] in V (eq. 2.22a): after the 63 deg yaw no force acts along the line.

    The roll settles at atan(D_l) and the velocity along the line stays constant
    (the design does not control it; theta* = 0). A world-fixed delta would
    accelerate the vehicle along the line at |sin(psi)| m/s^2.
    """
    r = exact
    par = true_parameters(make_scenario("ibvs-line"))
    assert r["eta"][-1, 0] == pytest.approx(math.atan(par["D_l"]), abs=1e-4)
    assert abs(r["eta"][-1, 1]) < 1e-5
    sel = r["t"] > 15.0
    psi = r["eta"][sel, 2]
    v_ned = np.gradient(r["p_ned"], r["t"], axis=0)[sel]
    v_along = np.cos(psi) * v_ned[:, 0] + np.sin(psi) * v_ned[:, 1]
    assert np.ptp(v_along) < 1e-3
    assert abs(v_along.mean()) > 0.1  # it does drift: the lateral transient turned into it


def test_1khz_matches_4khz():
    """Same sample instants on both grids (20 / 100 Hz sensing): only the integration differs."""
    kw = dict(noise="none", focal_error=0.2, duration=0.8, feature_rate_hz=20.0)
    kw["attitude_rate_hz"] = 100.0
    a = _run(**kw)
    b = _run(**kw, physics_rate_hz=4000.0)
    np.testing.assert_array_equal(a["t"], b["t"])
    for key in ("est_v_h_hat", "est_D_h_hat", "est_v_l_hat", "est_D_l_hat", "f_T", "phi_ref"):
        assert np.max(np.abs(a[key] - b[key])) < 1e-6, key
    assert np.max(np.abs(a["p_ned"] - b["p_ned"])) < 1e-6
    assert np.max(np.abs(a["features_true"] - b["features_true"])) < 1e-6


def test_physics_rate_is_raised_for_the_inner_poles():
    rate, lam = check_physics_rate(1000.0, DEFAULT_GAINS, (0.03, 0.03, 0.05))
    assert lam == pytest.approx(1107.3, abs=0.5) and rate == 4000.0
    assert rate * 1.0 >= lam / 0.3
    sc = make_scenario("ibvs-line", duration=0.02, physics_rate_hz=1000.0, noise="none")
    with pytest.warns(UserWarning, match="using 4000 Hz"):
        r = simulate_ibvs(sc)
    assert r["physics_rate_hz"] == 4000.0


def test_positive_focal_error_converges_with_predicted_bias():
    """+20 % focal length: D_hat still -> D, measured features -> 0, but the position is biased.

    Onboard eq. 2.24 uses lambda_hat: the controller zeroes the measured feature, so the
    true offset angle beta solves lambda tan(beta + phi) = lambda_hat tan(phi) at the
    steady roll phi = atan(D_l): lateral error = X3 tan(beta) (0.135 m, thesis: < 0.035 m).
    """
    r = _run(noise="none", focal_error=0.2, duration=13.0)
    assert r["status"] == "completed"
    par = true_parameters(make_scenario("ibvs-line"))
    assert r["est_D_h_hat"][-1] == pytest.approx(par["D_h"], abs=1e-4)
    assert r["est_D_l_hat"][-1] == pytest.approx(par["D_l"], abs=5e-4)
    assert np.max(np.abs(r["features"][-1] - [0.0, 1.0, 0.0])) < 5e-3
    phi = r["eta"][-1, 0]
    beta = math.atan(1.2 * math.tan(phi)) - phi
    X3 = -r["p_ned"][-1, 2]
    assert abs(r["lateral_error"][-1]) == pytest.approx(X3 * math.tan(beta), rel=0.03)
    assert abs(r["lateral_error"][-1]) > THESIS_BOUNDS["ibvs_lateral_error_max"]


def test_negative_focal_error_destabilizes_the_roll_feature_loop():
    """-20 % focal length: lambda - lambda_hat > 0 adds eps (lambda - lambda_hat) phi to e_l.

    Static loop gain phi -> e_l -> phi*: eps lam |fe| (k_l (l2 + gamma) + 2 beta_l) = 1.88
    at -20 % (> 1, positive feedback: diverges even from near equilibrium, so the target
    is lost, reported as data); 0.47 at -5 % (converges).
    """
    near = initial_placement_thesis(p0_ned=(0.0, 0.0, -6.0), s_psi0=0.0, s_l0=0.02)
    common = dict(target=near, p0_ned=(0.0, 0.0, -6.0), noise="none", D_h_hat0=0.54)
    common["D_l_hat0"] = 0.11
    lost = _run(focal_error=-0.2, duration=3.0, **common)
    assert lost["status"] == "target_lost" and 0.0 < lost["t_lost"] < 1.0
    assert lost["t"][-1] <= lost["t_lost"] and np.all(np.isfinite(lost["features"]))
    ok = _run(focal_error=-0.05, duration=4.0, **common)
    assert ok["status"] == "completed"
    assert np.max(np.abs(ok["features"][-200:, 2])) < 0.01


def test_table_3_1_noise_loses_the_target_as_data():
    """With the printed Table 3.1 deviations (std 0.18 on e_l) the roll command is so
    noisy that a line leaves the 480 px image: status and time are data, not a crash."""
    r = _run(duration=6.0)  # default: Table 3.1 noise, +20 % focal error
    assert r["status"] == "target_lost" and math.isfinite(r["t_lost"])
    m = ibvs_metrics(r, t_settle=0.0)
    assert m["ibvs_status"] == "target_lost" and m["ibvs_t_lost"] == r["t_lost"]
    assert len(r["t"]) >= 1 and r["t"][-1] <= r["t_lost"]


def test_turn_scenario_follows_the_30_degree_turn():
    """Piecewise target (Sec. 3.4): yaw follows the 30 deg turn, the lateral error recovers.

    Moving at 1.2 m/s under the pitch profile, the vehicle cuts the corner (peak
    lateral error 0.6 m at the turn) and settles on the second leg.
    """
    turn = piecewise_linear_lines(turn_point_ned=(3.0, 0.0))
    pitch = PitchProfile(((1.0, 4.0, -0.04), (9.0, 12.0, 0.04)))  # the default, 4 s earlier
    r = _run("ibvs-line-turn", target=turn, pitch=pitch, noise="none", focal_error=0.0,
             duration=17.0)  # fmt: skip
    assert r["status"] == "completed"
    assert r["eta"][-1, 2] == pytest.approx(math.radians(30.0), abs=1e-3)
    p = r["p_ned"][-1, :2]
    d2 = np.array([math.cos(math.pi / 6), math.sin(math.pi / 6)])
    assert (p - np.array([3.0, 0.0])) @ d2 > 5.0  # past the turn: only leg 2 in view
    assert abs(r["lateral_error"][-1]) < 0.01
    assert abs(r["height_error"][-1]) < 0.01
    sel = r["t"] > 2.0
    assert 0.3 < np.max(np.abs(r["lateral_error"][sel])) < 0.8
    e_psi = r["features_true"][:, 0]
    assert np.max(np.abs(e_psi)) > 0.03 and abs(e_psi[-1]) < 1e-5  # turn seen, then aligned


def test_torque_limits_are_applied_and_logged():
    """Table 3.3 asks for 237 N m of roll torque at t = 0; optional per-axis limits clip it."""
    free = _run(noise="none", duration=0.05)
    assert np.max(np.abs(free["tau_frd"][:, 0])) > 200.0
    lim = (3.3, 3.3, 0.3)
    r = _run(noise="none", focal_error=0.0, duration=1.0, tau_max_frd=lim)
    assert r["status"] == "completed"
    assert np.all(np.abs(r["tau_frd"]) <= np.array(lim) + 1e-12)
    assert np.max(np.abs(r["tau_frd"][:, 0])) == pytest.approx(3.3)
    assert r["footprint_ned"].shape == (len(r["t"]), 4, 3)


def test_metrics_and_plots(exact, tmp_path):
    m = ibvs_metrics(exact)
    for key in (*THESIS_BOUNDS, "ibvs_p3_final", "ibvs_status"):
        assert key in m
    thin = {k: (v[::4] if isinstance(v, np.ndarray) and v.shape[:1] == exact["t"].shape else v)
            for k, v in exact.items()}  # fmt: skip
    paths = plot_ibvs(thin, tmp_path, dpi=40)
    assert len(paths) == 6 and all(p.stat().st_size > 1000 for p in paths)


def test_bad_inputs():
    line = np.array([[0.0, 0.0], [1.0, 0.0]])
    skew = LineTarget((line, np.array([[0.0, 1.0], [1.0, 1.4]])))
    with pytest.raises(VisionError, match="parallel"):
        simulate_ibvs(make_scenario("ibvs-line", target=skew, duration=0.01))
    with pytest.raises(VisionError, match="at least 2 lines"):
        make_scenario("ibvs-line", target=LineTarget((line,)))
    with pytest.raises(VisionError, match="focal length"):
        simulate_ibvs(make_scenario("ibvs-line", focal_px=0.0, duration=0.01))
    with pytest.raises(VisionError, match="focal length"):
        simulate_ibvs(make_scenario("ibvs-line", focal_error=-1.0, duration=0.01))
    with pytest.raises(ConfigError, match="unknown scenario option"):
        make_scenario("ibvs-line", speed=3)
    with pytest.raises(ConfigError, match="unknown scenario"):
        make_scenario("ibvs-circle")
    with pytest.raises(ConfigError, match="unknown noise"):
        make_scenario("ibvs-line", noise="loud")
    with pytest.raises(ConfigError, match="tau_max_frd"):
        simulate_ibvs(make_scenario("ibvs-line", tau_max_frd=(1.0, 1.0), duration=0.01))
    with pytest.raises(ConfigError, match="integer multiple"):
        simulate_ibvs(make_scenario("ibvs-line", output_rate_hz=300.0, duration=0.01))
    with pytest.raises(VisionError, match="outside the image"):
        far = parallel_lines(0.0, (50.0, 50.0))
        simulate_ibvs(make_scenario("ibvs-line", target=far, duration=0.01), enforce_rate=False)
    with pytest.warns(IbvsGainWarning, match=r"l_h2 > b_h k_h fails"):
        simulate_ibvs(
            make_scenario("ibvs-line", gains={"k_h": 3.0}, duration=0.01, noise="none", **FAST),
            enforce_rate=False,
        )


def test_a_batch_gives_each_vehicle_its_run_alone_bitwise():
    """K = 4 IBVS vehicles in one lockstep batch (different seeds, noise, gains, targets,
    pitch and disturbances; one loses its target at 0.69 s): each gets bitwise the
    arrays, status and end time it gets alone, and the lost one stops alone."""
    from sim.scenarios.ibvs_build import simulate_ibvs_batch

    opts = dict(FAST, duration=1.0)
    scenarios = [
        make_scenario("ibvs-line", noise="none", focal_error=0.0, **opts),
        make_scenario("ibvs-line", **opts),  # Table 3.1 noise: seed 1 loses the target
        make_scenario("ibvs-line", noise="none", delta_v=(0.0, 1.5, -0.5),
                      gains={"K_psi": 3.0, "k_h": 1.1}, **opts),  # fmt: skip
        make_scenario("ibvs-line-turn", noise="none", pitch=PitchProfile(((0.2, 0.6, -0.05),)),
                      **opts),  # fmt: skip
    ]
    seeds = [0, 1, 2, 3]
    batch = simulate_ibvs_batch(scenarios, seeds, enforce_rate=False)
    assert [r["status"] for r in batch] == ["completed", "target_lost", "completed", "completed"]
    assert batch[1]["t_lost"] == pytest.approx(0.692)
    for sc, seed, got in zip(scenarios, seeds, batch, strict=True):
        alone = simulate_ibvs(sc, seed=seed, enforce_rate=False)
        assert (got["status"], got["reason"], got["t_end"]) == (
            alone["status"], alone["reason"], alone["t_end"])  # fmt: skip
        arrays = [k for k, v in alone.items() if isinstance(v, np.ndarray)]
        assert "features" in arrays and "est_D_l_hat" in arrays
        for k in arrays:
            assert np.array_equal(got[k], alone[k], equal_nan=True), k
    assert not np.array_equal(batch[0]["q"], batch[2]["q"])  # the cases do differ


def test_a_batch_needs_one_time_grid():
    from sim.scenarios.ibvs_build import simulate_ibvs_batch

    scs = [make_scenario("ibvs-line", duration=0.01, **FAST),
           make_scenario("ibvs-line", duration=0.02, **FAST)]  # fmt: skip
    with pytest.raises(ConfigError, match="one time grid"):
        simulate_ibvs_batch(scs, [0, 1], enforce_rate=False)
