"""``uam compare``: several controllers on identical conditions (thesis Sec. 5.6)."""

from __future__ import annotations

from sim.cli.run import parse_sets
from sim.core.status import RunStatus
from sim.studies.compare import (
    DEFAULT_CONTROLLERS,
    DEFAULT_DISTURBANCE,
    DEFAULT_SCENARIO,
    run_comparison,
    summary_lines,
)
from uam_pin.errors import ConfigError

__all__ = ["register"]


def register(sub) -> None:
    """Add ``uam compare`` to the ``uam`` subcommands."""
    p = sub.add_parser(
        "compare",
        help="run several controllers on identical conditions; table and overlay plots "
        "(thesis Sec. 5.6)",
        description="Run the controllers on SCENARIO with the same config (only the controller "
        "changes), in parallel processes. Writes OUT/<controller>/ run folders, "
        "comparison.md/.csv and the plots of Figs. 5.20/5.21. See docs/compare.md.",
    )
    p.add_argument(
        "scenario",
        nargs="?",
        default=DEFAULT_SCENARIO,
        help=f"scenario name, see `uam scenarios` (default: {DEFAULT_SCENARIO})",
    )
    p.add_argument(
        "--controllers",
        default=",".join(DEFAULT_CONTROLLERS),
        help=f"comma-separated names (default: {','.join(DEFAULT_CONTROLLERS)})",
    )
    p.add_argument("--arm", help="arm override (default: the scenario's, the thesis arm)")
    p.add_argument("--duration", type=float, help="simulated time [s] (default: the scenario's)")
    p.add_argument(
        "--disturbance",
        default=DEFAULT_DISTURBANCE,
        help="none, ch4, ch5, eq4.29, eq4.30, eq4.29+4.30, or scenario (the scenario's own); "
        "ch4 (default) is Sec. 4.4's 0.2 N / 0.2 N m; ch5, Sec. 5.5's 0.3, exceeds the "
        "thesis vehicle's yaw authority (docs/compare.md)",
    )
    p.add_argument("--seed", type=int, help="random seed (default: 0)")
    p.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE",
        help="a config key for every case, as `uam run --set` (e.g. --set "
        "'actuators=\"ideal\"')",
    )
    p.add_argument(
        "--set-for", action="append", default=[], metavar="CONTROLLER:KEY=VALUE",
        help="a config key for one controller's case only (e.g. --set-for "
        "ioabsc:controller_options.thesis_exact=true --set-for absc-modified:gains.lambda=3)",
    )
    p.add_argument("--jobs", type=int, help="worker processes (default: min(cases, CPUs))")
    p.add_argument("--out", help="folder (default: runs/compare-<scenario>-<disturbance>-<time>)")
    p.add_argument("--no-plots", action="store_true", help="skip each case's plots/")
    p.add_argument("--replay", action="store_true", help="write each case's replay.html")
    p.add_argument("--quiet", action="store_true", help="only the final table")
    p.set_defaults(func=_cmd_compare)


def _per_controller(items: list[str]) -> dict[str, dict]:
    """``--set-for NAME:KEY=VALUE`` -> {NAME: {KEY: VALUE}} (VALUE as ``--set``)."""
    by_name: dict[str, list[str]] = {}
    for item in items:
        name, sep, rest = item.partition(":")
        if not sep or not name.strip() or "=" not in rest:
            raise ConfigError(f"--set-for {item!r}: expected CONTROLLER:KEY=VALUE")
        by_name.setdefault(name.strip(), []).append(rest)
    return {name: parse_sets(rest) for name, rest in by_name.items()}


def _cmd_compare(args) -> int:
    overrides = {"seed": args.seed} if args.seed is not None else {}
    cmp = run_comparison(
        args.scenario,
        args.controllers,
        arm=args.arm,
        duration=args.duration,
        disturbance=args.disturbance,
        overrides=overrides,
        sets=parse_sets(args.set),
        per_controller=_per_controller(args.set_for),
        jobs=args.jobs,
        out_dir=args.out,
        plots=not args.no_plots,
        replay=args.replay,
        log=None if args.quiet else _flushed_print,
    )
    print(summary_lines(cmp))
    if cmp.signum:
        return 128 + cmp.signum  # 130 after SIGINT, 143 after SIGTERM
    return 0 if any(c.status == RunStatus.COMPLETED for c in cmp.cases) else 1


def _flushed_print(msg: str) -> None:
    print(msg, flush=True)
