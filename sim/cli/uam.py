"""The ``uam`` command line. Entry points stay thin: they parse, then call the library.

``uam model`` is here; every other subcommand registers itself from its module of
``sim.cli`` (run, scenarios, show, replay, home, compare, sweep, bench, reproduce).
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

from sim.cli import bench, compare, home, replay, reproduce, run, sweep
from sim.io.run_folder import check_writable_file, write_atomic
from uam_pin import UAM
from uam_pin.errors import UamError

__all__ = ["main", "build_parser"]


def _add_uam_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--vehicle",
        default="thesis",
        help="vehicle: 'thesis' (Table 4.1), 'ibvs' (Table 3.2), 'hexarotor' (heavy lift, "
        "for z1) or a URDF path (default: thesis)",
    )
    p.add_argument(
        "--arm",
        default=None,
        help="arm: thesis, flying_arm_2, so100, so101, z1 (on --vehicle hexarotor), none, or "
        "a URDF path "
        "(default: the scenario's arm, the thesis 2-DOF arm)",
    )
    p.add_argument(
        "--no-thrust-check",
        action="store_true",
        help="fly a UAM even if hovering needs more than 80%% of the rotors' thrust",
    )


def _cmd_model(args) -> int:
    if args.save:
        check_writable_file(args.save)  # before composing
    uam = UAM.load(
        vehicle=args.vehicle,
        arm=args.arm if args.arm is not None else "thesis",
        check_thrust=not args.no_thrust_check,
    )
    print(uam.summary())
    if args.save:
        text = uam.dynamics_urdf() if args.dynamics_only else uam.urdf
        out = write_atomic(Path(args.save), text)
        kind = "dynamics-only URDF" if args.dynamics_only else "URDF"
        print(f"wrote the composed {kind} to {out}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``uam`` and its subcommands."""
    parser = argparse.ArgumentParser(
        prog="uam",
        description="uam-pin: model, control, simulate and replay Unmanned Aerial "
        "Manipulators (a multirotor carrying an arm) on Pinocchio.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True

    p = sub.add_parser(
        "model",
        help="print a summary of a UAM (mass, J_eta_eta, joints, frames); save its URDF",
        description="Compose a vehicle and an arm and print the model summary.",
    )
    _add_uam_options(p)
    p.add_argument("--save", metavar="FILE", help="write the composed URDF to FILE")
    p.add_argument(
        "--dynamics-only",
        action="store_true",
        help="with --save: no meshes, and a 'floating' joint from a 'world' link "
        "(what MuJoCo or Gazebo need to load the same system)",
    )
    p.set_defaults(func=_cmd_model)

    for module in (run, replay, home, compare, sweep, bench, reproduce):
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run ``uam``; returns the exit code (errors print one clear line, exit 2).

    Warnings meant for the user (``UserWarning`` and its subclasses, ``UamWarning``
    among them) print as ``uam: warning: ...`` lines, not as Python's file:line form.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    with warnings.catch_warnings():
        shown = warnings.showwarning

        def show(message, category, filename, lineno, file=None, line=None):
            if issubclass(category, UserWarning):
                print(f"uam: warning: {message}", file=sys.stderr)
            else:
                shown(message, category, filename, lineno, file, line)

        warnings.showwarning = show
        try:
            return int(args.func(args) or 0)
        except UamError as exc:
            print(f"uam: error: {exc}", file=sys.stderr)
            return 2


if __name__ == "__main__":
    sys.exit(main())
