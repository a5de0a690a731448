"""The compiled kernels of the plant's inputs: references, arm references, mixer and motor
lag, disturbances (issue 12: every law once, as a batch kernel).

- compiled == plain Python (``UAM_NO_JIT=1``), bitwise, on seeded batches that hold K
  different references, rotor sets and disturbances;
- a batch row equals the same vehicle's single-vehicle view (the classes) bitwise;
- the mixer keeps its eq. 2.7 behaviour (round trip inside the limits, yaw given up
  first, clamping) and the motor lag is the exact first-order step.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "controllers"))
from kernel_subprocess import assert_compiled_equals_python  # noqa: E402

from sim.core.actuators import Mixer, MotorLag  # noqa: E402
from sim.core.disturbances import (  # noqa: E402
    Disturbance,
    disturbance_for,
    disturbance_rows,
    mass_factor_eq_4_30,
    triangular_d_f,
)
from sim.core.providers import ArmReferenceRows, DisturbanceRows, MixerRows, ReferenceRows  # noqa: E402
from sim.references.arm import (  # noqa: E402
    FixedArm,
    QuinticMove,
    SinusoidArm,
    arm_reference_rows,
    generic_moving_arm,
    pick_and_place_schedule,
    thesis_moving_arm,
)
from sim.references.vehicle import (  # noqa: E402
    Figure8,
    Hover,
    PickAndPlaceReference,
    ReferenceTrajectory,
    reference_rows,
)
from uam_pin import UAM  # noqa: E402
from uam_pin.types import REF_SIZE, Reference, reference_row  # noqa: E402

#: The batches of the tests below, built the same way in the test and in the script.
_BUILD = r"""
import math
import numpy as np
from sim.core.actuators import Mixer
from sim.core.disturbances import Disturbance, disturbance_for, triangular_d_f
from sim.references.arm import (FixedArm, QuinticMove, SinusoidArm, generic_moving_arm,
                                pick_and_place_schedule, thesis_moving_arm)
from sim.references.vehicle import Figure8, Hover, PickAndPlaceReference
from uam_pin.rotors import RotorSet


def vehicle_references(rng):
    u = rng.uniform
    return [Figure8(), Hover([1.0, -2.0, -3.0], 0.5), PickAndPlaceReference(),
            PickAndPlaceReference(normalize_sigmoid=False, sigmoid_rate=2.5),
            Figure8(A=u(0.2, 2), B=u(0.2, 2), T=u(2, 20), altitude_ned=-u(0.5, 3),
                    psi_amp=u(-2, 2)),
            PickAndPlaceReference(lowering_amplitude=u(0.05, 0.3), lowering_duration=u(2, 6),
                                  sigmoid_center=u(44, 46))]


def arm_references(rng):
    ext = [math.pi / 4, math.pi / 4]
    return [FixedArm([0.1, -0.3]), thesis_moving_arm(),
            SinusoidArm(rng.normal(size=2), rng.uniform(0, 1, 2), rng.uniform(0.5, 3, 2),
                        rng.normal(size=2), rng.normal(size=2)),
            QuinticMove([-0.5, 1.0], [0.7, 0.2], 2.0, 3.0),
            pick_and_place_schedule([-math.pi / 4, 3 * math.pi / 4], ext),
            generic_moving_arm([-2.0, -1.5], [2.0, 1.0], [0.1, -0.2])]


def mixers(rotors):
    out = []
    for i, scale in enumerate((1.0, 0.8, 1.3, 1.0, 0.9)):
        out.append(Mixer(RotorSet(rotors.frames, rotors.positions_flu * scale, rotors.axes_flu,
                                  rotors.spin, rotors.k_u, rotors.k_tau_over_k_u,
                                  rotors.f_max * (1.0 + 0.1 * i), rotors.f_min + 0.1 * i)))
    return out


def disturbances():
    return [disturbance_for("ch4", 2.0, 1.6), disturbance_for("eq4.29", 2.0, 1.6),
            disturbance_for("eq4.29+4.30", 2.1, 1.6), None,
            Disturbance([0.1, -0.2, 0.3], [0.01, 0.0, -0.02], d_f_accel=triangular_d_f,
                        total_mass=2.5, vehicle_mass=1.9)]


TIMES = np.concatenate([np.linspace(-1.0, 90.0, 371), [0.0, 20.0, 27.0, 29.0, 32.0, 40.0,
                                                       45.0, 60.0, 67.0, 70.0, 72.5, 80.0]])
"""

_SCRIPT = _BUILD + r"""
from sim.core.actuators import mix_rows
from sim.core.disturbances import disturbance_rows
from sim.references.arm import arm_reference_rows
from sim.references.vehicle import reference_rows
from uam_pin import UAM

rng = np.random.default_rng(7)
refs = vehicle_references(rng)
K = len(refs)
P = np.zeros((K, max(r.params().shape[0] for r in refs)))
for k, r in enumerate(refs):
    P[k, : r.params().shape[0]] = r.params()
active = np.ones(K, dtype=np.bool_)
active[1] = False
REF = np.full((len(TIMES), K, 18), -7.0)
for i, t in enumerate(TIMES):
    reference_rows(float(t), P, REF[i], active)
arefs = arm_references(rng)
PA = np.zeros((len(arefs), max(a.params().shape[0] for a in arefs)))
for k, a in enumerate(arefs):
    PA[k, : a.params().shape[0]] = a.params()
AREF = np.zeros((len(TIMES), len(arefs), 6))
for i, t in enumerate(TIMES):
    arm_reference_rows(float(t), PA, AREF[i], np.ones(len(arefs), dtype=np.bool_))
ms = mixers(UAM.load().rotors)
PM = np.stack([m.params(tc) for m, tc in zip(ms, (0.0, 0.02, 0.05, 0.0, 0.01))])
n = ms[0].n_rot
CMD = np.column_stack([rng.uniform(-5.0, 60.0, (200, 1)), rng.normal(0, 0.6, (200, 3))])
CMD[7] = np.nan
F, F_SET = np.zeros((len(ms), n)), np.zeros(len(ms), dtype=np.bool_)
REAL, ROT = np.zeros((200, len(ms), 4)), np.zeros((200, len(ms), 2 * n + 1))
for i in range(200):
    C = np.roll(CMD, i, axis=0)[: len(ms)]
    mix_rows(1e-3, i % 3 != 2, C, PM, F, F_SET, REAL[i], ROT[i], np.ones(len(ms), np.bool_))
ds = disturbances()
PD = np.stack([np.zeros(8) if d is None else d.params() for d in ds])
WEXT = np.zeros((len(TIMES), len(ds), 6))
for i, t in enumerate(TIMES):
    disturbance_rows(float(t), PD, WEXT[i], np.ones(len(ds), dtype=np.bool_))
dump(REF=REF, AREF=AREF, REAL=REAL, ROT=ROT, F=F, WEXT=WEXT)
"""


def _namespace():
    ns: dict = {}
    exec(_BUILD, ns)  # noqa: S102 - the test's own batch builders, shared with the script
    return ns


def test_input_kernels_compiled_equal_plain_python_bitwise():
    out = assert_compiled_equals_python(_SCRIPT)
    assert np.isfinite(out["REF"][:, 0]).all() and (out["REF"][:, 1] == -7.0).all()  # inactive
    assert out["ROT"][:, :, -1].any() and not out["ROT"][:, :, -1].all()  # some saturate
    assert np.isfinite(out["WEXT"]).all()


def test_batch_rows_equal_each_vehicles_own_view():
    """K different references, rotor sets and disturbances in one batch: each row is,
    bitwise, what the vehicle's object gives alone."""
    ns = _namespace()
    rng = np.random.default_rng(7)
    refs, arefs = ns["vehicle_references"](rng), ns["arm_references"](rng)
    rows, arows = ReferenceRows(refs), ArmReferenceRows(arefs, 2)
    assert len(rows.rows.groups) == 1 and not rows.rows.python  # one call for all kinds
    REF, AREF = np.zeros((len(refs), REF_SIZE)), np.zeros((len(arefs), 6))
    for t in ns["TIMES"]:
        rows.fill(float(t), REF, np.ones(len(refs), dtype=np.bool_))
        arows.fill(float(t), AREF, np.ones(len(arefs), dtype=np.bool_))
        for k, r in enumerate(refs):
            assert REF[k].tobytes() == reference_row(r(float(t))).tobytes(), (k, t)
        for k, a in enumerate(arefs):
            assert AREF[k].tobytes() == np.concatenate(a(float(t))).tobytes(), (k, t)
    ms = ns["mixers"](UAM.load().rotors)
    mixer = MixerRows(ms, [0.0] * len(ms))
    CMD = np.column_stack([rng.uniform(-5.0, 60.0, len(ms)), rng.normal(0, 0.6, (len(ms), 3))])
    REAL, ROT = np.zeros((len(ms), 4)), np.zeros((len(ms), mixer.rot_size))
    mixer.mix(CMD, REAL, ROT, 1e-3, np.ones(len(ms), dtype=np.bool_))
    for k, m in enumerate(ms):
        alloc = m.allocate(CMD[k, 0], CMD[k, 1:4])
        assert REAL[k].tobytes() == np.array([alloc.u, *alloc.tau_frd]).tobytes()
        assert ROT[k].tobytes() == np.array([*alloc.f, *alloc.f_cmd,
                                             float(alloc.saturated)]).tobytes()  # fmt: skip
    ds = ns["disturbances"]()
    masses = [2.0, 2.0, 2.1, 1.0, 2.5]
    dist = DisturbanceRows(ds, masses)
    WEXT = np.full((len(ds), 6), 3.0)
    for t in (0.0, 0.3, 1.7, 5.2):
        dist.fill(t, WEXT, np.ones(len(ds), dtype=np.bool_))
        for k, d in enumerate(ds):
            want = np.zeros(6) if d is None else np.concatenate(d.wrench(t, masses[k]))
            if d is not None and d.d_f_accel is None:  # a constant row is written once
                want = np.concatenate(d.wrench(0.0, masses[k]))
            assert WEXT[k].tobytes() == want.tobytes(), (k, t)


def test_python_references_run_vehicle_by_vehicle_beside_compiled_ones():
    """A plain callable, and a subclass that redefines ``derivatives``, run in Python;
    the others still in one kernel call."""

    class Tilted(Figure8):
        def derivatives(self, t):
            P, Y = super().derivatives(t)
            return P * 2.0, Y

    def plain(t):
        z = np.zeros(3)
        return Reference(p=np.array([t, 0.0, -1.0]), v=np.array([1.0, 0.0, 0.0]), a=z, j=z, s=z)

    refs = [Figure8(), plain, Tilted(), Hover()]
    assert Tilted().batch_kernel() is None and Figure8().batch_kernel() is reference_rows
    rows = ReferenceRows(refs)
    assert [k for k, _ in rows.rows.python] == [1, 2]
    REF = np.zeros((4, REF_SIZE))
    rows.fill(0.7, REF, np.ones(4, dtype=np.bool_))
    for k, r in enumerate(refs):
        np.testing.assert_array_equal(REF[k], reference_row(r(0.7)))
    assert REF[2, 0] == 2.0 * REF[0, 0]


def test_reference_derivatives_view_is_the_kernel_row():
    ref = PickAndPlaceReference()
    for t in (0.0, 28.0, 45.0, 68.0, 85.0):
        P, Y = ref.derivatives(t)
        row = ref.derivative_row(t)
        assert np.concatenate([P.ravel(), Y]).tobytes() == row.tobytes()
        r = ref(t)
        assert r.psi == Y[0] and r.psi_ddot == Y[2]
    assert isinstance(Hover(), ReferenceTrajectory)


def test_mixer_prioritizes_yaw_then_clamps():
    """Outside the limits the yaw torque is scaled down first (roll, pitch and thrust
    kept where possible), then each rotor is clamped; NaN saturates."""
    mixer = Mixer(UAM.load().rotors)
    hover = 2.0 * 9.81
    alloc = mixer.allocate(hover, np.array([0.0, 0.0, 2.0]))  # far more yaw than possible
    assert alloc.saturated
    assert alloc.u == pytest.approx(hover, rel=1e-12)
    assert abs(alloc.tau_frd[0]) < 1e-12 and abs(alloc.tau_frd[1]) < 1e-12
    assert 0.0 < alloc.tau_frd[2] < 2.0
    assert np.all(alloc.f >= mixer.f_min) and np.all(alloc.f <= mixer.f_max)
    nan = mixer.allocate(math.nan, np.zeros(3))
    assert nan.saturated and np.isnan(nan.f).all()


def test_motor_lag_in_the_mixer_starts_at_the_first_allocation():
    mixer = Mixer(UAM.load().rotors)
    rows = MixerRows([mixer], [0.05])
    REAL, ROT = np.zeros((1, 4)), np.zeros((1, rows.rot_size))
    act = np.ones(1, dtype=np.bool_)
    CMD = np.array([[15.0, 0.0, 0.0, 0.0]])
    rows.mix(CMD, REAL, ROT, 1e-3, act)
    f0 = mixer.allocate(15.0, np.zeros(3)).f
    np.testing.assert_array_equal(ROT[0, :4], f0)  # no jump at the start
    lag = MotorLag(4, 0.05, f0)
    CMD[0, 0] = 25.0
    for _ in range(50):
        rows.mix(CMD, REAL, ROT, 1e-3, act)
        f = lag.step(mixer.allocate(25.0, np.zeros(3)).f, 1e-3)
        assert ROT[0, :4].tobytes() == f.tobytes()
    assert REAL[0, 0] == pytest.approx(15.0 + 10.0 * (1.0 - math.exp(-1.0)), rel=1e-12)
    rows.mix(CMD, REAL, ROT, 1e-3, act, lag=False)  # an RK4 stage: the allocation, no lag
    np.testing.assert_array_equal(ROT[0, :4], mixer.allocate(25.0, np.zeros(3)).f)


def test_disturbance_rows_match_eq_4_29_and_a_python_d_f():
    d = disturbance_for("eq4.29", 2.0, 1.6)
    P, W = d.params(2.3)[None, :], np.zeros((1, 6))
    for t in (0.0, 0.5, 1.0, 1.5, 3.25):
        disturbance_rows(t, P, W, np.ones(1, dtype=np.bool_))
        np.testing.assert_array_equal(W[0, :3], 2.3 * triangular_d_f(t))
    assert mass_factor_eq_4_30(1.5) == pytest.approx(1.5)
    custom = Disturbance(d_f_accel=lambda t: np.array([t, 0.0, 0.0]), total_mass=2.0,
                         vehicle_mass=1.6)  # fmt: skip
    assert custom.params() is None
    rows = DisturbanceRows([custom, d], [2.0, 2.0])
    W = np.zeros((2, 6))
    rows.fill(0.5, W, np.ones(2, dtype=np.bool_))
    np.testing.assert_array_equal(W[0], [1.0, 0, 0, 0, 0, 0])
    np.testing.assert_array_equal(W[1, :3], 2.0 * triangular_d_f(0.5))


def test_arm_rows_of_a_batch_with_different_profiles():
    arefs = [FixedArm([0.1, 0.2]), QuinticMove([0, 0], [1, 1], 0.0, 1.0), thesis_moving_arm(),
             SinusoidArm([0, 0], [0.1, 0.1], [1, 2]), generic_moving_arm([-1, -1], [1, 1], [0, 0]),
             pick_and_place_schedule([0.0, 0.5], [0.5, 0.0])]  # fmt: skip
    P = np.zeros((len(arefs), max(a.params().shape[0] for a in arefs)))
    for k, a in enumerate(arefs):
        P[k, : a.params().shape[0]] = a.params()
    AREF = np.zeros((len(arefs), 6))
    arm_reference_rows(0.5, P, AREF, np.ones(len(arefs), dtype=np.bool_))
    np.testing.assert_array_equal(AREF[0], [0.1, 0.2, 0, 0, 0, 0])
    np.testing.assert_allclose(AREF[1, :2], [0.5, 0.5], rtol=1e-15)  # quintic half way
    assert AREF[2, 1] == pytest.approx(1.5 * math.pi * 0.5)
