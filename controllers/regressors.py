"""Linear-in-parameters regressors of the rigid-body inertia (eq. 4.36).

The inertia matrix J (3, 3), symmetric, FRD [kg m^2], has six unique entries.
They are stacked in the **thesis ordering** of eq. 4.36 (Sec. 4.3)::

    J_v = [J_xx, J_yy, J_zz, J_xy, J_yz, J_zx]          (6,) [kg m^2]

    J = [[J_xx, J_xy, J_zx],
         [J_xy, J_yy, J_yz],
         [J_zx, J_yz, J_zz]]

(The printed matrix has ``J_yx`` in row 3, column 2; by symmetry ``J_yz`` is
meant, see docs/errata/ch4.md.) With that ordering the two regressors of
eq. 4.36 are exactly as printed:

- ``Phi(omega) @ J_v == S(omega) @ J @ omega``  (gyroscopic term, (3, 6));
- ``Psi(x) @ J_v == J @ x``                      (any vector x, (3, 6)).

The formulas are written once, as compiled scalar kernels on 3-sequences
(``uam_pin.jit.njit``; tuples in, tuples out, summed in index order so that the
compiled and the Python code agree bitwise), which the batch laws of Ch. 4-5 call:

- :func:`phi_entries`, :func:`psi_entries`: the 18 entries of Phi(omega), Psi(x),
  row-major (3 x 6); :func:`regressor_entries` their sum Y = Phi(omega) + Psi(x);
- :func:`regressor_times` ``Y @ J_v`` (3-tuple), :func:`regressor_t_times` ``Y^T z``
  (6-tuple);
- :func:`jv_of_matrix_row` the J_v of a row-major 9-sequence (a truth row's J);
- :func:`inertia_estimate_energy` the Lyapunov term ``J_v_tilde^T Gamma^-1 J_v_tilde / 2``
  of an inertia estimate (eqs. 4.39, 5.43, 5.81).

The NumPy functions below are thin views of those kernels.

Public API (stable; used by the IOABSC and ABSC controllers):
``JV_NAMES``, ``J_from_Jv(J_v)``, ``Jv_from_J(J)``, ``Phi(omega)``, ``Psi(x)``, and the
kernels above.
"""

from __future__ import annotations

import numpy as np

from uam_pin.errors import InputError
from uam_pin.jit import njit

__all__ = [
    "JV_NAMES",
    "J_from_Jv",
    "Jv_from_J",
    "Phi",
    "Psi",
    "phi_entries",
    "psi_entries",
    "regressor_entries",
    "regressor_times",
    "regressor_t_times",
    "jv_of_matrix_row",
    "inertia_estimate_energy",
]

#: Names of the entries of J_v, in the order of eq. 4.36.
JV_NAMES: tuple[str, ...] = ("J_xx", "J_yy", "J_zz", "J_xy", "J_yz", "J_zx")


@njit(cache=True)
def phi_entries(omega):
    """The 18 entries of Phi(omega) (eq. 4.36), row-major (3 x 6), as a tuple."""
    w1, w2, w3 = omega[0], omega[1], omega[2]
    return (
        0.0, -w2 * w3, w2 * w3, -w1 * w3, w2 * w2 - w3 * w3, w1 * w2,
        w1 * w3, 0.0, -w1 * w3, w2 * w3, -w1 * w2, w3 * w3 - w1 * w1,
        -w1 * w2, w1 * w2, 0.0, w1 * w1 - w2 * w2, w1 * w3, -w2 * w3,
    )


@njit(cache=True)
def psi_entries(x):
    """The 18 entries of Psi(x) (eq. 4.36), row-major (3 x 6), as a tuple."""
    x1, x2, x3 = x[0], x[1], x[2]
    return (
        x1, 0.0, 0.0, x2, 0.0, x3,
        0.0, x2, 0.0, x1, x3, 0.0,
        0.0, 0.0, x3, 0.0, x2, x1,
    )


@njit(cache=True)
def regressor_entries(omega, x):
    """Y = Phi(omega) + Psi(x) (eqs. 4.36, 5.41), 18 entries row-major, as a tuple.

    ``Y @ J_v == omega x (J omega) + J x``.
    """
    a = phi_entries(omega)
    b = psi_entries(x)
    return (
        a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3], a[4] + b[4], a[5] + b[5],
        a[6] + b[6], a[7] + b[7], a[8] + b[8], a[9] + b[9], a[10] + b[10], a[11] + b[11],
        a[12] + b[12], a[13] + b[13], a[14] + b[14], a[15] + b[15], a[16] + b[16],
        a[17] + b[17],
    )


@njit(cache=True)
def regressor_times(Y, J_v):
    """``Y @ J_v`` (3-tuple) of an 18-entry regressor and a 6-sequence, summed in index order."""
    return (
        Y[0] * J_v[0] + Y[1] * J_v[1] + Y[2] * J_v[2] + Y[3] * J_v[3] + Y[4] * J_v[4]
        + Y[5] * J_v[5],
        Y[6] * J_v[0] + Y[7] * J_v[1] + Y[8] * J_v[2] + Y[9] * J_v[3] + Y[10] * J_v[4]
        + Y[11] * J_v[5],
        Y[12] * J_v[0] + Y[13] * J_v[1] + Y[14] * J_v[2] + Y[15] * J_v[3] + Y[16] * J_v[4]
        + Y[17] * J_v[5],
    )


@njit(cache=True)
def regressor_t_times(Y, z):
    """``Y^T @ z`` (6-tuple) of an 18-entry regressor and a 3-sequence, summed in index order."""
    return (
        Y[0] * z[0] + Y[6] * z[1] + Y[12] * z[2],
        Y[1] * z[0] + Y[7] * z[1] + Y[13] * z[2],
        Y[2] * z[0] + Y[8] * z[1] + Y[14] * z[2],
        Y[3] * z[0] + Y[9] * z[1] + Y[15] * z[2],
        Y[4] * z[0] + Y[10] * z[1] + Y[16] * z[2],
        Y[5] * z[0] + Y[11] * z[1] + Y[17] * z[2],
    )


@njit(cache=True)
def jv_of_matrix_row(J):
    """J_v (6-tuple, eq. 4.36 ordering) of a symmetric J given row-major as a 9-sequence."""
    return (J[0], J[4], J[8], J[1], J[5], J[6])


@njit(cache=True)
def inertia_estimate_energy(J, J_v_hat, Gamma):
    """``J_v_tilde^T Gamma^-1 J_v_tilde / 2`` with ``J_v_tilde = J_v(J) - J_v_hat``.

    Args:
        J: the true inertia, row-major 9-sequence [kg m^2]; J_v_hat: 6-sequence, the
            estimate (eq. 4.36 ordering); Gamma: 6-sequence, the diagonal adaptation gain.
    """
    J_v = jv_of_matrix_row(J)
    total = 0.0
    for i in range(6):
        e = J_v[i] - J_v_hat[i]
        total += e * (e / Gamma[i])
    return 0.5 * total


_J_INDEX = ((0, 0), (0, 1), (0, 2), (1, 0), (1, 1), (1, 2), (2, 0), (2, 1), (2, 2))


def J_from_Jv(J_v: np.ndarray) -> np.ndarray:
    """The symmetric (3, 3) inertia matrix of the 6-vector J_v (eq. 4.36 ordering).

    Args:
        J_v: (..., 6) ``[J_xx, J_yy, J_zz, J_xy, J_yz, J_zx]`` [kg m^2]; leading axes
            (e.g. a recorded history (N, 6)) are kept.

    Returns:
        (..., 3, 3) symmetric J [kg m^2].
    """
    J_v = np.asarray(J_v, dtype=float)
    if J_v.ndim < 1 or J_v.shape[-1] != 6:
        raise InputError(f"J_v: expected shape (6,) or (..., 6), got {J_v.shape}")
    J = np.empty((*J_v.shape[:-1], 3, 3))
    for (r, c), i in zip(_J_INDEX, (0, 3, 5, 3, 1, 4, 5, 4, 2), strict=True):
        J[..., r, c] = J_v[..., i]
    return J


def Jv_from_J(J: np.ndarray) -> np.ndarray:
    """The 6-vector J_v (eq. 4.36 ordering) of a symmetric (3, 3) inertia matrix.

    Args:
        J: (3, 3) symmetric inertia [kg m^2].

    Raises:
        InputError: if J is not (3, 3) or not symmetric (to 1e-9 relative).
    """
    J = np.asarray(J, dtype=float)
    if J.shape != (3, 3):
        raise InputError(f"J: expected shape (3, 3), got {J.shape}")
    if not np.allclose(J, J.T, rtol=0.0, atol=1e-9 * max(1.0, float(np.abs(J).max()))):
        raise InputError(f"J: inertia matrix must be symmetric, got\n{J}")
    return np.array(jv_of_matrix_row(J.reshape(9)))


def Phi(omega: np.ndarray) -> np.ndarray:
    """Gyroscopic regressor of eq. 4.36: ``Phi(omega) @ J_v == S(omega) @ J @ omega``.

    Args:
        omega: (3,) body angular velocity, FRD [rad/s].

    Returns:
        (3, 6) regressor [rad^2/s^2] (:func:`phi_entries`).
    """
    return np.array(phi_entries(_vec3(omega, "omega"))).reshape(3, 6)


def Psi(x: np.ndarray) -> np.ndarray:
    """Linear regressor of eq. 4.36: ``Psi(x) @ J_v == J @ x`` for any (3,) vector x.

    Args:
        x: (3,) vector (e.g. omega_bar_d [rad/s^2] of eq. 4.35), FRD.

    Returns:
        (3, 6) regressor, same unit as x (:func:`psi_entries`).
    """
    return np.array(psi_entries(_vec3(x, "x"))).reshape(3, 6)


def _vec3(x, name: str) -> np.ndarray:
    x = np.ascontiguousarray(x, dtype=float)
    if x.shape != (3,):
        raise InputError(f"{name}: expected shape (3,), got {x.shape}")
    return x
