"""``uam reproduce``: regenerate the thesis's simulation results and judge every claim."""

from __future__ import annotations

__all__ = ["register"]

DEFAULT_OUT = "runs/reproduction"


def register(sub) -> None:
    """Add ``uam reproduce`` to the ``uam`` subcommands."""
    p = sub.add_parser(
        "reproduce",
        help="run every simulation experiment of the thesis as printed and as flown, and "
        "judge each claim (report.md, report.html, claims.json)",
        description="Run the simulation experiments of thesis Chs. 3-5 twice (as printed: the "
        "thesis's gains, noise, ideal actuators and disturbances; as flown: the full simulator "
        "with rotor limits and the documented deviations), measure every claim and write "
        "OUT/report.md, a self-contained OUT/report.html and OUT/claims.json. Finished runs "
        "are cached (key: the resolved config and the sources they run).",
    )
    p.add_argument("--quick", action="store_true",
                   help="shorter horizons and fewer seeds (a few minutes); verdicts marked quick")
    p.add_argument("--out", default=DEFAULT_OUT, help=f"report folder (default: {DEFAULT_OUT})")
    p.add_argument("--only", metavar="CHAPTERS",
                   help="comma-separated subset of ch3,ch4,ch5 (default: all)")
    p.add_argument("--jobs", type=int,
                   help="worker processes (default: the cores, at most 2; 1: this process)")
    p.add_argument("--cache", metavar="DIR",
                   help="run cache folder (default: ~/.cache/uam-pin/reproduce)")
    p.add_argument("--no-cache", action="store_true", help="run everything, store nothing")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_reproduce)


def _cmd_reproduce(args) -> int:
    # imported here: the experiment tables cost ~0.15 s to import, which every `uam`
    # command would pay at start (the warm start of `uam run` is < 2 s)
    from sim.studies.reproduce import parse_chapters, run_reproduction

    chapters = parse_chapters(args.only)
    parts = [x for x in ("--quick" if args.quick else "",
                         f"--only {','.join(chapters)}" if args.only else "") if x]
    cache = None if args.no_cache else (args.cache or "default")
    rep = run_reproduction(
        args.out, quick=args.quick, chapters=chapters, jobs=args.jobs, cache_dir=cache,
        progress=not args.quiet, log=None if args.quiet else _flushed_print,
        command=" ".join(parts),
    )  # fmt: skip
    print(f"report: {rep.out_dir / 'report.md'} (and report.html, claims.json)")
    return 130 if rep.interrupted else 0


def _flushed_print(msg: str) -> None:
    print(msg, flush=True)
