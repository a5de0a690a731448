"""Issue 3: the geometric controller tracks the figure-8 through the real simulator.

A bare, undisturbed thesis vehicle whose mass and inertia the controller knows
exactly, the thesis start p(0) = [-2, 2, 0] at rest with eta = 0 (Sec. 4.4), 1 kHz
physics (RK4 on the manifold, Pinocchio ABA) and a 1 kHz sampled controller behind
the rotor mixer with its clamping: under 1 cm of position error after 10 s.
"""

from __future__ import annotations

import numpy as np

from controllers import make_controller
from sim.core.actuators import Mixer
from sim.core.loop import Timing
from sim.plants.uam import UamCase, run_cases
from sim.references.vehicle import Figure8
from uam_pin import UAM
from uam_pin.frames import from_thesis


def test_geometric_tracks_figure8_below_1cm_after_10s_on_bare_vehicle():
    uam = UAM.load(vehicle="thesis", arm=None)
    m_nom, J_nom = uam.vehicle_inertia(np.zeros(0))
    controller = make_controller("geometric", m_nom, J_nom)
    q0, v0 = from_thesis(np.array([-2.0, 2.0, 0.0, 0.0, 0.0, 0.0]), np.zeros(6))
    case = UamCase(uam, controller, Figure8(), Mixer(uam.rotors), q0, v0)
    # 1 kHz physics and control, recording at 200 Hz, 10.5 s
    (res,) = run_cases([case], Timing(dt=1e-3, n_steps=10500, ctrl_every=1, out_every=5))
    assert res.status == "completed", res.reason
    a = res.arrays
    t = a["t"]
    err = np.linalg.norm(a["p_ned"] - a["p_ref_ned"], axis=1)

    # the controller's parameters are exactly the plant's, and nothing disturbs it
    np.testing.assert_allclose(a["truth_m"], m_nom, rtol=1e-12)
    np.testing.assert_allclose(a["truth_J"], np.broadcast_to(J_nom, a["truth_J"].shape), atol=1e-12)
    assert np.abs(a["truth_d_f"]).max() < 1e-9 and np.abs(a["truth_d_tau"]).max() < 1e-9

    assert err[0] > 2.9  # starts 3 m away from p_d(0) = [0, 0, -1]
    assert t[-1] >= 10.5 - 1e-9
    assert err[t >= 10.0].max() < 0.01
    # it flew the figure-8 within the rotor limits (the mixer clamps at 9.4 N each)
    assert a["rotor_thrust"].max() <= uam.rotors.f_max + 1e-12
