"""``uam home``: the home-configuration optimizer of Sec. 4.1 for an arm, beside the thesis's."""

from __future__ import annotations

from sim.kinematics.home import compare_with_thesis
from uam_pin import UAM

__all__ = ["register"]


def register(sub) -> None:
    """Add ``uam home`` to the ``uam`` subcommands."""
    p = sub.add_parser(
        "home",
        help="the home-configuration optimizer of Sec. 4.1 for an arm, next to the thesis's",
        description="Minimise the arm's first moment of mass about the body origin within the "
        "joint limits, below the mount plane and clear of the airframe (Sec. 4.1); print "
        "the optimum with and without those constraints and the thesis's alpha_h.",
    )
    p.add_argument("--arm", default="thesis", help="arm name or URDF path (default: thesis)")
    p.add_argument("--vehicle", default="thesis", help="vehicle (default: thesis)")
    p.set_defaults(func=_cmd_home)


def _cmd_home(args) -> int:
    uam = UAM.load(vehicle=args.vehicle, arm=args.arm, check_thrust=False)
    rows = compare_with_thesis(uam)
    labels = {"given": "thesis alpha_h", "constrained": "optimum (constrained)",
              "unconstrained": "optimum (no constraints)"}
    print(f"home configuration of {uam.name} (first moment of mass about the body origin)")
    for key, row in rows.items():
        alpha = ", ".join(f"{a: .4f}" for a in row["alpha"])
        clear = "clear" if row["clear"] else "NOT clear of the airframe / mount plane"
        print(f"  {labels.get(key, key):<26s} alpha = [{alpha}] rad  "
              f"|sum m p| = {row['norm']:.4f} kg m  {clear}")
    return 0
