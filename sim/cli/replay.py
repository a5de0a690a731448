"""``uam replay``: a run on a local meshcat server, or its self-contained replay.html."""

from __future__ import annotations

from sim.io.run_folder import check_writable_file
from sim.viz.live import serve_run
from sim.viz.replay import write_replay_for_run

__all__ = ["register"]


def register(sub) -> None:
    """Add ``uam replay`` to the ``uam`` subcommands."""
    p = sub.add_parser(
        "replay",
        help="serve a run on a local meshcat server and play it (or write replay.html)",
        description="Serve run folder DIR on a meshcat server on loopback, print its URL and "
        "play the run until Ctrl-C. With --html FILE, write the self-contained replay instead.",
    )
    p.add_argument("dir", help="a folder written by `uam run`")
    p.add_argument("--html", metavar="FILE", help="write the static replay to FILE and exit")
    p.add_argument("--port", type=int, help="web port (default: the first free from 7000)")
    p.add_argument("--fps", type=float, default=30.0, help="animation frames per second")
    p.set_defaults(func=_cmd_replay)


def _cmd_replay(args) -> int:
    if args.html:
        check_writable_file(args.html)
        path = write_replay_for_run(args.dir, args.html, fps=args.fps)
        print(f"wrote {path}")
        return 0
    serve_run(args.dir, port=args.port, fps=args.fps, block=True)
    return 0
