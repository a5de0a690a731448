"""Load a UAM and print its terms: the thesis quadrotor with the 2-DOF arm (Tables 4.1, 4.2).

    python examples/load_uam.py [--arm so101]

The model layer alone (``uam_pin``): the composed Pinocchio model, the dynamics of
eq. 2.46-2.50 in the thesis coordinates x = [p^n, eta, alpha] (NED, ZYX angles, joint
angles) and the coupling terms d_f, d_tau that the arm puts on the vehicle.
"""

from __future__ import annotations

import argparse

import numpy as np

from uam_pin import UAM


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--arm", default="thesis", help="thesis, so101, z1, none, or a URDF")
    args = parser.parse_args(argv)
    uam = UAM.load(arm=args.arm, check_thrust=False)
    print(uam.summary())
    n = uam.n_arm
    # a state: 1 m up (NED z = -1), tilted 0.1 rad in roll, arm joints at 0.3 rad
    x = np.concatenate([[0.0, 0.0, -1.0], [0.1, 0.0, 0.0], np.full(n, 0.3)])
    xdot = np.concatenate([[0.5, 0.0, 0.0], [0.0, 0.0, 0.2], np.full(n, 1.0)])
    M, C, G = uam.M(x), uam.C(x, xdot), uam.G(x)
    np.set_printoptions(precision=4, suppress=True, linewidth=110)
    print(f"\nM(x) of eq. 2.46, ({M.shape[0]}, {M.shape[1]}), symmetric:\n{M}")
    print(f"\nC(x, xdot) xdot: {C @ xdot}")
    print(f"G(x) = dP/dx:    {G}")
    m, J = uam.vehicle_inertia(x[6:])
    d_f, d_tau = uam.coupling(x, xdot, np.zeros_like(xdot))
    print(f"\nUAM-V of eq. 2.50: m = {m:.4f} kg, J_eta_eta =\n{J}")
    print(f"coupling while the arm moves: d_f = {d_f} m/s^2 (NED), d_tau = {d_tau} N m (FRD)")
    return {"M": M, "C": C, "G": G, "d_f": d_f, "d_tau": d_tau, "m": m}


if __name__ == "__main__":
    main()
