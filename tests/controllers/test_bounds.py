"""controllers.bounds: the one smooth saturation c tanh(z/c) of the laws, its energy, off = inf."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controllers.bounds import saturation_energy, saturation_energy3, smooth_saturation


def test_saturation_slope_and_curvature_are_the_derivatives():
    rng = np.random.default_rng(0)
    for _ in range(200):
        c = float(rng.uniform(0.1, 3.0))
        z = float(rng.normal(0.0, 2.0 * c))
        s, ds, dds = smooth_saturation(z, c)
        assert s == c * math.tanh(z / c) and abs(s) < c
        h = 1e-6 * c
        assert ds == pytest.approx((smooth_saturation(z + h, c)[0]
                                    - smooth_saturation(z - h, c)[0]) / (2 * h), rel=1e-6, abs=1e-8)
        assert dds == pytest.approx((smooth_saturation(z + h, c)[1]
                                     - smooth_saturation(z - h, c)[1]) / (2 * h),
                                    rel=1e-5, abs=1e-9 / c)
        # the energy's derivative is the saturation, and it is c^2 log cosh(z / c)
        assert (saturation_energy(z + h, c) - saturation_energy(z - h, c)) / (2 * h) == (
            pytest.approx(s, rel=1e-6, abs=1e-9))
        assert saturation_energy(z, c) == pytest.approx(c * c * math.log(math.cosh(z / c)),
                                                        rel=1e-12, abs=1e-300)


def test_off_is_inf_and_gives_the_unsaturated_terms_exactly():
    for z in (0.0, -0.3, 2.5e3, -7.0e-9):
        assert smooth_saturation(z, math.inf) == (z, 1.0, 0.0)
        assert saturation_energy(z, math.inf) == 0.5 * z * z
    z3 = (0.4, -1.5, 3.0)
    assert saturation_energy3(z3, math.inf) == 0.5 * (0.4 * 0.4 + 1.5 * 1.5 + 3.0 * 3.0)


def test_energy_of_a_vector_is_the_sum_of_its_components_and_finite_far_out():
    rng = np.random.default_rng(1)
    for _ in range(100):
        c = float(rng.uniform(0.1, 2.0))
        z3 = tuple(rng.normal(0.0, 3.0 * c, 3))
        total = sum(saturation_energy(zi, c) for zi in z3)
        assert saturation_energy3(z3, c) == pytest.approx(total, rel=1e-14)
    # log cosh x = x + log1p(exp(-2 x)) - log 2 does not overflow where cosh does
    assert saturation_energy(1e4, 1.0) == pytest.approx(1e4 - math.log(2.0), rel=1e-15)


def test_compiled_equals_python_bitwise():
    rng = np.random.default_rng(2)
    for _ in range(500):
        c = float(rng.choice([rng.uniform(0.05, 3.0), math.inf]))
        z = float(rng.normal(0.0, 3.0))
        z3 = tuple(rng.normal(0.0, 3.0, 3))
        for fn, args in ((smooth_saturation, (z, c)), (saturation_energy, (z, c)),
                         (saturation_energy3, (z3, c))):
            assert fn(*args) == getattr(fn, "py_func", fn)(*args), fn


def test_projection_zeroes_only_an_outward_rate_at_a_bound():
    from controllers.bounds import project_box3, project_rate

    assert project_rate(1.0, -2.0, 1.0, 3.0, True) == (0.0, True)  # at the floor, outwards
    assert project_rate(1.0, 2.0, 1.0, 3.0, True) == (2.0, False)  # inwards
    assert project_rate(3.5, 0.1, 1.0, 3.0, True) == (0.0, True)  # beyond the ceiling
    assert project_rate(1.0, -2.0, 1.0, 3.0, False) == (-2.0, False)  # projection off
    assert project_rate(1e300, 1.0, -math.inf, math.inf, True) == (1.0, False)  # bound off
    rates, acted = project_box3((0.5, -0.5, 0.1), (1.0, -1.0, 1.0), 0.5, True)
    assert rates == (0.0, 0.0, 1.0) and acted
    py = getattr(project_box3, "py_func", project_box3)
    assert py((0.5, -0.5, 0.1), (1.0, -1.0, 1.0), 0.5, True) == (rates, acted)
