"""``uam bench``: the cost of a closed-loop step against a bare ``pin.aba``."""

from __future__ import annotations

from pathlib import Path

from sim.io.run_folder import check_writable_file
from sim.studies.bench import markdown_table, run_bench, write_bench

__all__ = ["register"]


def register(sub) -> None:
    """Add ``uam bench`` to the subcommand parser ``sub``."""
    p = sub.add_parser(
        "bench",
        help="time the closed loop per controller (ratio to a bare pin.aba) and the start-up",
        description="Cost of one closed-loop step (physics + controller + recording) for the "
        "default UAM and a 6-DOF arm, for every controller, with RK4 and semi-implicit Euler, "
        "as microseconds, ratio to a bare pin.aba call of the same run, and real-time factor "
        "at 1 kHz; the env-steps per CPU second of the vector env uam-pin/Figure8-v0 "
        "(N = 256, 10 x 1 ms per env-step); the start-up time of `uam run hover "
        "--duration 1`, warm and cold.",
    )
    p.add_argument("--quick", action="store_true", help="fewer steps and repetitions")
    p.add_argument("--out", default="bench.json", help="JSON output file (default: bench.json)")
    p.add_argument("--controllers", help="comma-separated subset of the controllers")
    p.add_argument("--no-startup", action="store_true", help="skip the start-up measurement")
    p.add_argument("--no-gym", action="store_true", help="skip the vector-env throughput")
    p.add_argument("--markdown", action="store_true", help="also print a markdown table")
    p.set_defaults(func=_cmd_bench)


def _cmd_bench(args) -> int:
    check_writable_file(args.out)  # before minutes of measuring
    controllers = None if not args.controllers else args.controllers.split(",")
    result = run_bench(quick=args.quick, controllers=controllers, startup=not args.no_startup,
                       gym=not args.no_gym)  # fmt: skip
    out = write_bench(result, Path(args.out))
    if args.markdown:
        print(markdown_table(result))
    print(f"wrote {out}")
    return 0
