"""Disturbances: constants of Secs. 4.4/5.5, eq. 4.29 triangle wave, eq. 4.30 mass factor."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.app.run import resolve_config
from sim.core.disturbances import Disturbance, disturbance_for, mass_factor_eq_4_30, triangular_d_f
from sim.scenarios.build import build
from uam_pin.errors import ConfigError

M_TOTAL, M_VEHICLE = 1.8, 1.6  # thesis vehicle 1.6 kg + two 0.1 kg links


def test_constants_ch4_ch5():
    for kind, level in (("ch4", 0.2), ("ch5", 0.3)):
        d = disturbance_for(kind, M_TOTAL, M_VEHICLE)
        for t in (0.0, 3.3, 50.0):
            f, tau = d.wrench(t)
            np.testing.assert_array_equal(f, [level] * 3)
            np.testing.assert_array_equal(tau, [level] * 3)
            assert d.vehicle_mass_factor(t) == 1.0
    f, tau = disturbance_for("none", M_TOTAL, M_VEHICLE).wrench(1.0)
    np.testing.assert_array_equal(f, 0.0)
    np.testing.assert_array_equal(tau, 0.0)


def test_triangular_d_f_eq_4_29():
    off = np.array([0.0, -3.0, -2.0])
    # values: 0 at even t, 2 at odd t, 1 half way
    for t, tri in (
        (0.0, 0.0),
        (1.0, 2.0),
        (0.5, 1.0),
        (2.0, 0.0),
        (3.0, 2.0),
        (-1.0, 2.0),
        (4.25, 0.5),
        (5.75, 0.5),
    ):
        np.testing.assert_allclose(triangular_d_f(t), tri * np.ones(3) + off, atol=1e-12)
    ts = np.random.default_rng(0).uniform(-10, 30, 400)
    vals = np.array([triangular_d_f(t) for t in ts])
    assert vals[:, 0].min() >= 0.0 and vals[:, 0].max() <= 2.0
    np.testing.assert_allclose(vals - vals[:, :1], np.tile([0.0, -3.0, -2.0], (400, 1)))
    # period 2 s, slope +-2 m/s^3 away from the corners
    h = 1e-6
    for t in ts:
        np.testing.assert_allclose(triangular_d_f(t + 2.0), triangular_d_f(t), atol=1e-9)
        if abs(t - round(t)) > 1e-3:
            slope = (triangular_d_f(t + h) - triangular_d_f(t - h))[0] / (2 * h)
            assert abs(abs(slope) - 2.0) < 1e-5
            assert np.sign(slope) == (1 if math.floor(t) % 2 == 0 else -1)


def test_d_f_is_applied_as_mass_times_acceleration():
    d = disturbance_for("eq4.29", M_TOTAL, M_VEHICLE)
    for t in (0.3, 1.1, 7.9):
        f, tau = d.wrench(t)
        np.testing.assert_allclose(f, M_TOTAL * triangular_d_f(t))
        np.testing.assert_array_equal(tau, 0.0)
        # the simulator passes the present mass (payload attached, factor applied)
        f2, _ = d.wrench(t, total_mass=M_TOTAL + 0.1)
        np.testing.assert_allclose(f2, (M_TOTAL + 0.1) * triangular_d_f(t))
        # f / m is the acceleration d_f of eq. 2.50, whatever the mass
        np.testing.assert_allclose(f2 / (M_TOTAL + 0.1), triangular_d_f(t))


def test_mass_factor_eq_4_30():
    assert mass_factor_eq_4_30(0.0) == 1.0
    assert mass_factor_eq_4_30(1.5) == pytest.approx(1.5)
    assert mass_factor_eq_4_30(4.5) == pytest.approx(0.5)
    assert mass_factor_eq_4_30(7.3) == pytest.approx(mass_factor_eq_4_30(1.3))
    d = disturbance_for("eq4.29+4.30", M_TOTAL, M_VEHICLE)
    for t in (0.0, 1.5, 4.5, 2.2):
        k = mass_factor_eq_4_30(t)
        assert d.vehicle_mass_factor(t) == k
        # the factor scales the vehicle only: m(t) = 1.6 k + 0.2
        m_t = M_VEHICLE * k + (M_TOTAL - M_VEHICLE)
        assert d.current_total_mass(t) == pytest.approx(m_t)
        np.testing.assert_allclose(d.wrench(t)[0], m_t * triangular_d_f(t))
        # a present mass given by the plant is used as is (no second factor)
        np.testing.assert_allclose(d.wrench(t, total_mass=m_t)[0], m_t * triangular_d_f(t))
    # the literal eq. 4.30 m = 1 +- 0.5 kg would be lighter than the vehicle alone; ours never is
    ms = [d.current_total_mass(t) for t in np.linspace(0, 6, 61)]
    assert min(ms) == pytest.approx(0.5 * M_VEHICLE + 0.2) and min(ms) > 0.5
    assert disturbance_for("eq4.30", M_TOTAL, M_VEHICLE).wrench(1.0)[0].tolist() == [0, 0, 0]


def test_bad_inputs():
    with pytest.raises(ConfigError, match="unknown"):
        disturbance_for("wind", M_TOTAL, M_VEHICLE)
    with pytest.raises(ConfigError, match="total_mass"):
        Disturbance(d_f_accel=triangular_d_f)
    with pytest.raises(ConfigError, match="f_ext_ned"):
        Disturbance(f_ext_ned=[1.0, float("inf"), 0.0])
    with pytest.raises(ConfigError, match="exceeds"):
        Disturbance(mass_factor=mass_factor_eq_4_30, total_mass=1.0, vehicle_mass=2.0)


def test_config_disturbance_constants_replace_the_named_ones():
    """``disturbance_constants`` sets eq. 2.5's constants; the named kind keeps its d_f(t)."""
    cfg = resolve_config("hover", {"disturbance": "eq4.29", "duration": 0.1}, None,
                         {"disturbance_constants": {"f_ext_ned": [0.1, -0.2, 0.3]}})  # fmt: skip
    d = build(cfg).case.disturbance
    np.testing.assert_array_equal(d.f_ext_ned, [0.1, -0.2, 0.3])
    np.testing.assert_array_equal(d.tau_ext_frd, [0.0, 0.0, 0.0])  # eq4.29 has none
    assert d.d_f_accel is triangular_d_f
    assert "disturbance_constants" in cfg.to_toml()
    for bad, key in (({"f": [0, 0, 0]}, "unknown"), ({"tau_ext_frd": [1, 2]}, "tau_ext_frd")):
        with pytest.raises(ConfigError, match=key):
            resolve_config("hover", {}, None, {"disturbance_constants": bad})
