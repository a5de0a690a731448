"""Reference trajectories: analytic derivatives vs central differences, Table 4.4 values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.references.vehicle import (
    P_D1_NED,
    P_D2_NED,
    PSI_D2,
    Figure8,
    Hover,
    PickAndPlaceReference,
    sigmoid_derivatives,
)
from uam_pin.errors import ConfigError
from uam_pin.types import Reference

H = 1e-4  # central-difference step [s]; truncation error ~ H^2/6 * |d^(k+3)|


def _check_derivatives(ref, times, rtol=1e-6, atol=1e-7):
    """Each analytic order k+1 matches the central difference of order k (k = 0..3)."""
    for t in times:
        P, Y = ref.derivatives(t)
        Pp, Yp = ref.derivatives(t + H)
        Pm, Ym = ref.derivatives(t - H)
        fd_P = (Pp - Pm) / (2 * H)
        fd_Y = (Yp - Ym) / (2 * H)
        scale = 1.0 + np.abs(P).max()
        np.testing.assert_allclose(fd_P[:4], P[1:], rtol=rtol, atol=atol * scale, err_msg=f"t={t}")
        np.testing.assert_allclose(fd_Y[:4], Y[1:], rtol=rtol, atol=atol * scale, err_msg=f"t={t}")


def _times_away_from(breaks, t_end, n, seed):
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        t = float(rng.uniform(0.0, t_end))
        if all(abs(t - b) > 10 * H for b in breaks):
            out.append(t)
    return out


def test_figure8_values_match_sec_4_4():
    ref = Figure8()
    r = ref(2.5)
    assert isinstance(r, Reference)
    np.testing.assert_allclose(r.p, [1.5 * math.sin(math.pi / 2), 0.75 * math.sin(math.pi), -1.0])
    assert r.psi == pytest.approx(3 * math.pi / 4 * math.cos(math.pi / 2), abs=1e-15)
    # velocity: d/dt A sin(2 pi t / T) = A 2 pi / T cos(.)
    r0 = ref(0.0)
    np.testing.assert_allclose(r0.v, [1.5 * 2 * math.pi / 10, 0.75 * 4 * math.pi / 10, 0.0])
    assert r0.psi == pytest.approx(3 * math.pi / 4)
    assert r0.psi_ddot == pytest.approx(-3 * math.pi / 4 * (2 * math.pi / 10) ** 2)


def test_figure8_derivatives_finite_difference():
    _check_derivatives(Figure8(), _times_away_from((), 20.0, 25, seed=1))
    _check_derivatives(
        Figure8(A=0.7, B=2.0, T=3.3, altitude_ned=-2.0, psi_amp=1.0),
        _times_away_from((), 10.0, 10, seed=2),
    )


def test_figure8_is_periodic():
    ref = Figure8()
    P0, Y0 = ref.derivatives(1.234)
    P1, Y1 = ref.derivatives(11.234)
    np.testing.assert_allclose(P0, P1, atol=1e-12)
    np.testing.assert_allclose(Y0, Y1, atol=1e-12)


def test_hover_is_constant():
    ref = Hover([1.0, -2.0, -3.0], psi=0.5)
    for t in (0.0, 3.0, 100.0):
        r = ref(t)
        np.testing.assert_array_equal(r.p, [1.0, -2.0, -3.0])
        for d in (r.v, r.a, r.j, r.s):
            np.testing.assert_array_equal(d, 0.0)
        assert (r.psi, r.psi_dot, r.psi_ddot) == (0.5, 0.0, 0.0)
    _check_derivatives(ref, [1.0, 7.0])


def test_sigmoid_derivatives_finite_difference():
    for rate in (1.0, 2.5):
        for t in np.linspace(40.0, 50.0, 23):
            d = sigmoid_derivatives(t, 45.0, rate)
            dp = sigmoid_derivatives(t + H, 45.0, rate)
            dm = sigmoid_derivatives(t - H, 45.0, rate)
            np.testing.assert_allclose((dp - dm)[:4] / (2 * H), d[1:], rtol=1e-6, atol=1e-8)
    # value and symmetry: sigma(c) = 1/2, sigma(c+x) + sigma(c-x) = 1
    assert sigmoid_derivatives(45.0)[0] == pytest.approx(0.5)
    assert sigmoid_derivatives(47.0)[0] + sigmoid_derivatives(43.0)[0] == pytest.approx(1.0)
    # numerically stable far away
    assert sigmoid_derivatives(-1e4)[0] == 0.0 and sigmoid_derivatives(1e4)[0] == 1.0


@pytest.mark.parametrize("normalize", [True, False])
def test_pick_and_place_derivatives_finite_difference(normalize):
    ref = PickAndPlaceReference(normalize_sigmoid=normalize)
    times = _times_away_from(ref.breakpoints(), 90.0, 120, seed=3)
    times += [28.0, 29.5, 45.0, 44.0, 52.0, 69.0]  # inside the lowering and the transfer
    _check_derivatives(ref, times)


def test_pick_and_place_table_4_4_values():
    ref = PickAndPlaceReference(normalize_sigmoid=False)
    p1, p2 = np.array(P_D1_NED), np.array(P_D2_NED)
    for t in (0.0, 10.0, 20.0, 26.9, 32.0, 39.9):
        np.testing.assert_allclose(ref(t).p, p1)
        assert ref(t).psi == 0.0
    # lowering h(t - 27) = [0, 0, 0.1 sin(pi (t-27)/5)], deepest at 29.5 s (NED z down)
    np.testing.assert_allclose(ref(29.5).p, p1 + [0, 0, 0.1])
    np.testing.assert_allclose(ref(29.0).p, p1 + [0, 0, 0.1 * math.sin(2 * math.pi / 5)])
    np.testing.assert_allclose(ref(68.0).p, p2 + [0, 0, 0.1 * math.sin(math.pi / 5)])
    # literal sigmoid at 45 s: half way, yaw psi2 / 2
    np.testing.assert_allclose(ref(45.0).p, 0.5 * (p1 + p2))
    assert ref(45.0).psi == pytest.approx(PSI_D2 / 2)
    for t in (60.0, 66.0, 73.0, 79.9):
        np.testing.assert_allclose(ref(t).p, p2)
        assert ref(t).psi == pytest.approx(PSI_D2)
    np.testing.assert_allclose(ref(80.0).p, 0.0)
    assert ref(85.0).psi == 0.0


def test_pick_and_place_normalized_transfer_is_continuous():
    lit = PickAndPlaceReference(normalize_sigmoid=False)
    nrm = PickAndPlaceReference(normalize_sigmoid=True)
    eps = 1e-9
    # the literal sigmoid jumps at 40 s by sigma(40) |p2 - p1|; the normalised one does not
    jump_lit = np.linalg.norm(lit(40.0).p - lit(40.0 - eps).p)
    s40 = 1 / (1 + math.exp(5))
    assert jump_lit == pytest.approx(
        s40 * np.linalg.norm(np.subtract(P_D2_NED, P_D1_NED)), rel=1e-6
    )
    assert np.linalg.norm(nrm(40.0).p - nrm(40.0 - eps).p) < 1e-8
    assert np.linalg.norm(nrm(60.0 - eps).p - nrm(60.0).p) < 1e-8
    assert abs(nrm(60.0 - eps).psi - nrm(60.0).psi) < 1e-8
    # and stays within 0.7 % of |p2 - p1| of the literal sigmoid
    for t in np.linspace(40, 60, 41):
        assert np.linalg.norm(nrm(t).p - lit(t).p) <= 0.0068 * 4.9


def test_pick_and_place_lowering_is_continuous_in_position():
    ref = PickAndPlaceReference()
    eps = 1e-9
    for tb in (27.0, 29.0, 32.0, 67.0, 70.0, 72.0, 73.0):
        assert np.linalg.norm(ref(tb).p - ref(tb - eps).p) < 1e-8, tb


def test_second_lowering_ends_after_one_half_sine():
    """Table 4.4 keeps p2 + h(t - 67) to 73 s (6 s); h lasts 5 s, so [72, 73) holds p2."""
    ref = PickAndPlaceReference()
    p2 = np.array(P_D2_NED)
    for t in (72.0, 72.3, 72.99):
        np.testing.assert_allclose(ref(t).p, p2)
        np.testing.assert_array_equal(ref(t).v, 0.0)
    # never above the set-point (NED z smaller) during either lowering
    for t in np.linspace(27, 32, 51):
        assert ref(t).p[2] >= P_D1_NED[2] - 1e-12
    for t in np.linspace(67, 73, 61):
        assert ref(t).p[2] >= P_D2_NED[2] - 1e-12


def test_pick_and_place_phase_labels():
    ref = PickAndPlaceReference()
    assert ref.segment_index(0.0) == 0 and ref.segment_index(29.0) == 3
    assert ref.segment_index(89.0) == 10
    assert "grasp" in ref.phase(30.0) and "release" in ref.phase(71.0)


def test_bad_parameters_raise_config_error():
    with pytest.raises(ConfigError, match="T"):
        Figure8(T=0.0)
    with pytest.raises(ConfigError, match="p_ned"):
        Hover([0.0, float("nan"), 0.0])
    with pytest.raises(ConfigError, match="times"):
        PickAndPlaceReference(times=(0, 1, 2))
    with pytest.raises(ConfigError, match="sigmoid_rate"):
        PickAndPlaceReference(sigmoid_rate=-1.0)
