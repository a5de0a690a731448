"""Tests of the inertia regressors of eq. 4.36 (controllers/regressors.py)."""

from __future__ import annotations

import numpy as np
import pytest

from controllers.regressors import (
    JV_NAMES,
    J_from_Jv,
    Jv_from_J,
    Phi,
    Psi,
    inertia_estimate_energy,
)
from uam_pin.errors import InputError, UamError
from uam_pin.frames import skew


def _random_inertia(rng: np.random.Generator) -> np.ndarray:
    """A random symmetric positive-definite inertia with non-zero products of inertia."""
    A = rng.normal(size=(3, 3))
    return A @ A.T + 0.1 * np.eye(3)


@pytest.mark.parametrize("seed", range(20))
def test_phi_identity(seed):
    """eq. 4.36: Phi(omega) J_v == S(omega) J omega for random J and omega."""
    rng = np.random.default_rng(seed)
    J = _random_inertia(rng)
    omega = rng.normal(scale=3.0, size=3)
    np.testing.assert_allclose(Phi(omega) @ Jv_from_J(J), skew(omega) @ J @ omega, atol=1e-12)
    np.testing.assert_allclose(Phi(omega) @ Jv_from_J(J), np.cross(omega, J @ omega), atol=1e-12)


@pytest.mark.parametrize("seed", range(20))
def test_psi_identity(seed):
    """eq. 4.36: Psi(x) J_v == J x for random J and x."""
    rng = np.random.default_rng(100 + seed)
    J = _random_inertia(rng)
    x = rng.normal(scale=3.0, size=3)
    np.testing.assert_allclose(Psi(x) @ Jv_from_J(J), J @ x, atol=1e-12)


def test_regressors_are_linear_in_J_v_for_every_basis_vector():
    """Each column k of Phi / Psi is the image of the k-th inertia basis matrix."""
    rng = np.random.default_rng(7)
    omega, x = rng.normal(size=3), rng.normal(size=3)
    for k in range(6):
        E = J_from_Jv(np.eye(6)[k])
        np.testing.assert_allclose(Phi(omega)[:, k], np.cross(omega, E @ omega), atol=1e-14)
        np.testing.assert_allclose(Psi(x)[:, k], E @ x, atol=1e-14)


def test_thesis_ordering_of_J_v():
    """J_v = [Jxx, Jyy, Jzz, Jxy, Jyz, Jzx] as printed below eq. 4.36."""
    J = np.array([[1.0, 4.0, 6.0], [4.0, 2.0, 5.0], [6.0, 5.0, 3.0]])
    np.testing.assert_array_equal(Jv_from_J(J), [1, 2, 3, 4, 5, 6])
    assert JV_NAMES == ("J_xx", "J_yy", "J_zz", "J_xy", "J_yz", "J_zx")


@pytest.mark.parametrize("seed", range(5))
def test_round_trip(seed):
    rng = np.random.default_rng(200 + seed)
    J = _random_inertia(rng)
    np.testing.assert_allclose(J_from_Jv(Jv_from_J(J)), J, atol=1e-15)
    Jv = rng.normal(size=6)
    np.testing.assert_allclose(Jv_from_J(J_from_Jv(Jv)), Jv, atol=1e-15)


def test_inertia_estimate_energy_is_the_weighted_square_of_the_error():
    """J_v_tilde' Gamma^-1 J_v_tilde / 2 (eqs. 4.39, 5.43), compiled == plain Python."""
    rng = np.random.default_rng(9)
    for _ in range(50):
        A = rng.normal(size=(3, 3))
        J = A @ A.T + np.eye(3)
        J_v_hat, Gamma = rng.normal(size=6), rng.uniform(1e-4, 1e-1, 6)
        e = Jv_from_J(J) - J_v_hat
        got = inertia_estimate_energy(J.reshape(9), J_v_hat, Gamma)
        assert got == pytest.approx(0.5 * e @ np.diag(1 / Gamma) @ e, rel=1e-13)
        py = getattr(inertia_estimate_energy, "py_func", inertia_estimate_energy)
        assert got == py(J.reshape(9), J_v_hat, Gamma)


def test_bad_inputs_raise_input_error():
    with pytest.raises(InputError):
        J_from_Jv(np.zeros(5))
    with pytest.raises(InputError):
        Jv_from_J(np.zeros((2, 3)))
    with pytest.raises(InputError, match="symmetric"):
        Jv_from_J(np.array([[1.0, 0.1, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]))
    assert issubclass(InputError, UamError)
