"""``uam bench``: the cost of a closed-loop step against a bare ``pin.aba``."""

from __future__ import annotations

from pathlib import Path

from controllers import CONTROLLERS
from sim.io.run_folder import check_writable_file
from sim.studies.bench import (
    BATCH_SIZES,
    NOT_STATE_FEEDBACK,
    batch_markdown_table,
    markdown_table,
    run_bench,
    write_bench,
)
from uam_pin.errors import ConfigError

__all__ = ["register"]


def register(sub) -> None:
    """Add ``uam bench`` to the subcommand parser ``sub``."""
    p = sub.add_parser(
        "bench",
        help="time the closed loop per controller (ratio to a bare pin.aba) and the start-up",
        description="Cost of one closed-loop step (physics + controller + recording) for the "
        "default UAM and a 6-DOF arm, for every controller, with RK4 and semi-implicit Euler, "
        "as microseconds, ratio to a bare pin.aba call of the same run, and real-time factor "
        "at 1 kHz; the cost per vehicle-step of K vehicles in one lockstep batch (K = 1 .. "
        "1024, absc-modified and geometric, RK4 with and without truth, Euler, 2 threads); "
        "the env-steps per CPU second of the vector env uam-pin/Figure8-v0 "
        "(N = 256, 10 x 1 ms per env-step); the start-up time of `uam run hover "
        "--duration 1`, warm and cold.",
    )
    p.add_argument("--quick", action="store_true", help="fewer steps and repetitions")
    p.add_argument("--out", default="bench.json", help="JSON output file (default: bench.json)")
    p.add_argument("--controllers", help="comma-separated subset of the controllers")
    p.add_argument("--no-startup", action="store_true", help="skip the start-up measurement")
    p.add_argument("--no-batch", action="store_true", help="skip the batch measurements")
    p.add_argument("--batch-sizes", default=",".join(str(k) for k in BATCH_SIZES),
                   help="comma-separated batch sizes K (default: %(default)s)")  # fmt: skip
    p.add_argument("--no-gym", action="store_true", help="skip the vector-env throughput")
    p.add_argument("--markdown", action="store_true", help="also print a markdown table")
    p.set_defaults(func=_cmd_bench)


def _cmd_bench(args) -> int:
    check_writable_file(args.out)  # before minutes of measuring
    controllers = None if not args.controllers else args.controllers.split(",")
    known = set(CONTROLLERS) | set(NOT_STATE_FEEDBACK)  # the latter: a skip with its reason
    unknown = [name for name in controllers or () if name not in known]
    if unknown:  # before: a "skip" line, then minutes measuring the rest
        raise ConfigError(
            f"--controllers: unknown controller(s) {', '.join(map(repr, unknown))}; "
            f"known: {', '.join(sorted(CONTROLLERS))}"
        )
    try:
        sizes = tuple(int(k) for k in args.batch_sizes.split(","))
    except ValueError:
        raise ConfigError(
            f"--batch-sizes: comma-separated integers, got {args.batch_sizes!r}"
        ) from None
    if not sizes or min(sizes) < 1:
        raise ConfigError(f"--batch-sizes: each K must be >= 1, got {args.batch_sizes!r}")
    result = run_bench(quick=args.quick, controllers=controllers, startup=not args.no_startup,
                       batch=not args.no_batch, batch_sizes=sizes,
                       gym=not args.no_gym)  # fmt: skip
    out = write_bench(result, Path(args.out))
    if args.markdown:
        print(markdown_table(result))
        if result["batch"]:
            print()
            print(batch_markdown_table(result))
    print(f"wrote {out}")
    return 0
