"""``uam sweep``: a grid / Monte Carlo sweep of runs on a local pool or a Dask cluster."""

from __future__ import annotations

import json
import signal
import sys
from pathlib import Path

from sim.studies.status import ERROR_STATUSES, CaseStatus
from sim.studies.sweep import (
    DEFAULT_BATCH_SIZE,
    SCHEDULER_TIMEOUT_S,
    SweepResult,
    SweepSpec,
    connect_scheduler,
    iter_cases,
    load_spec,
    run_sweep,
)
from uam_pin.errors import SweepSpecError

__all__ = ["register"]


def register(sub) -> None:
    """Add ``uam sweep`` to the ``uam`` subcommands."""

    p = sub.add_parser(
        "sweep",
        help="run a grid / Monte Carlo sweep of runs (local pool or Dask) -> cases.csv, "
        "plots, report.md",
        description="Expand SPEC.toml into cases (see docs/sweeps.md), run the ones not yet "
        "recorded in --out, then write cases.csv, plots/ and report.md.",
    )
    p.add_argument("spec", help="sweep spec (TOML), e.g. examples/sweep_example.toml")
    p.add_argument("--out", help="sweep folder (default: runs/sweep-<name>)")
    p.add_argument(
        "--workers",
        type=int,
        default=2,
        help="local worker processes (0: in this process; default: 2)",
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="Dask scheduler address (e.g. tcp://10.0.0.1:8786; one clear error if none "
        "answers within --scheduler-timeout); default: local pool",
    )
    p.add_argument(
        "--scheduler-timeout",
        type=float,
        default=SCHEDULER_TIMEOUT_S,
        metavar="SECONDS",
        help="how long to wait for --scheduler to answer (default: %(default)g s)",
    )
    p.add_argument(
        "--duration", type=float, help="override the runs' duration [s] (default: the spec's)"
    )
    p.add_argument(
        "--retry-failed",
        action="store_true",
        help="rerun recorded error/failed cases (completed/diverged are kept)",
    )
    p.add_argument(
        "--no-run-folders",
        action="store_true",
        help="keep only case.json per case (workers without a shared file system)",
    )
    p.add_argument(
        "--batch-size",
        type=int,
        default=DEFAULT_BATCH_SIZE,
        help=f"cases per lockstep batch of the engine, one batch a worker or Dask task at a "
        f"time (default: {DEFAULT_BATCH_SIZE})",
    )
    p.add_argument("--dry-run", action="store_true", help="print the cases and exit")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_sweep)


def _cmd_sweep(args) -> int:
    if args.workers < 0:
        raise SweepSpecError(f"--workers: expected >= 0, got {args.workers}")
    overrides = {"duration": args.duration} if args.duration is not None else None
    spec = load_spec(args.spec, overrides)
    if args.dry_run:
        n = 0
        for case in iter_cases(spec):  # printed as they are made (up to MAX_CASES)
            print(
                f"{case.index:5d} {case.case_id}  seed {case.seed}  "
                f"{json.dumps(case.params, default=str)}",
                flush=n < 100,
            )
            n += 1
        print(f"{n} cases")
        return 0
    out = Path(args.out) if args.out else Path("runs") / f"sweep-{spec.name}"
    result = _run_cli_sweep(spec, out, args)
    if result.signum:
        recorded = sum(1 for r in result.records if r["status"] != "interrupted")
        print(
            f"{signal.Signals(result.signum).name}: the sweep stopped; {recorded} case(s) are "
            f"recorded in {out}/cases (the interrupted ones are not): run the same command "
            "again to resume",
            file=sys.stderr,
        )
        return 128 + result.signum
    return _print_summary(result)


def _run_cli_sweep(spec: SweepSpec, out: Path, args) -> SweepResult:
    scheduler = args.scheduler
    if scheduler is not None:
        if not args.scheduler_timeout > 0:
            raise SweepSpecError(f"--scheduler-timeout: expected > 0, got {args.scheduler_timeout}")
        scheduler = connect_scheduler(scheduler, args.scheduler_timeout)
    try:
        return _sweep(spec, out, args, scheduler)
    finally:
        if scheduler is not None:
            scheduler.close()


def _sweep(spec: SweepSpec, out: Path, args, scheduler) -> SweepResult:
    return run_sweep(
        spec,
        out,
        workers=args.workers,
        scheduler=scheduler,
        progress=not args.quiet,
        retry_failed=args.retry_failed,
        keep_runs=not args.no_run_folders,
        batch_size=args.batch_size,
    )


def _print_summary(result: SweepResult) -> int:
    n_ok = sum(r["success"] for r in result.records)
    print(
        f"{len(result.records)} cases ({result.ran} run, {result.skipped} already recorded) in "
        f"{result.wall_time_s:.1f} s ({result.throughput_cases_per_min:.0f} cases/min); "
        f"{n_ok} succeeded -> {result.report}"
    )
    if result.records and all(r["status"] in ERROR_STATUSES for r in result.records):
        first = result.records[0]
        print(
            f"every case failed ({len(result.records)} error/failed/lost); the first, "
            f"{first['case_id']}: {first['reason']}",
            file=sys.stderr,
        )
        return 1
    lost = [r for r in result.records if r["status"] == CaseStatus.LOST]
    if lost:
        print(
            f"{len(lost)} case(s) lost (a worker died: {lost[0]['reason']}); they are not "
            "recorded: run the same command again to run them",
            file=sys.stderr,
        )
        return 1
    return 0
