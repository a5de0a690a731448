"""``uam scenarios``, ``uam run`` and ``uam show``: the named scenarios, one run, its folder."""

from __future__ import annotations

import json
import sys
import tomllib
from pathlib import Path

from controllers import CONTROLLERS
from sim.app.run import default_out_dir, execute, resolve_config
from sim.core.disturbances import DISTURBANCE_HELP
from sim.core.status import RunStatus
from sim.io.run_folder import load_run
from sim.scenarios.keys import config_keys, format_keys
from sim.scenarios.registry import scenario_lines
from sim.studies.seeded_batch import check_batch_size, run_seeded_batch
from sim.viz.live import LiveView
from uam_pin.errors import ConfigError

__all__ = ["register", "parse_sets"]


def register(sub) -> None:
    """Add ``scenarios``, ``run`` and ``show`` to the ``uam`` subcommands."""
    _register_scenarios(sub)
    _register_run(sub)
    _register_show(sub)


def _register_scenarios(sub) -> None:
    p = sub.add_parser("scenarios", help="list the named scenarios, one line each")
    p.set_defaults(func=_cmd_scenarios)


def _cmd_scenarios(args) -> int:
    print("\n".join(scenario_lines()))
    return 0


def _register_run(sub) -> None:
    p = sub.add_parser(
        "run",
        help="simulate a scenario and write a run folder (result.npz, summary.json, plots, "
        "replay.html)",
        description="Simulate SCENARIO (see `uam scenarios`) and write a run folder. "
        "Options override the scenario's values; --config FILE reads a full config "
        "(a run's config.toml reproduces it bitwise).",
    )
    p.add_argument("scenario", nargs="?", help="scenario name (default: the config's, or hover)")
    p.add_argument(
        "--controller", help=f"vehicle controller: {', '.join(CONTROLLERS)} (default: the "
        "scenario's: ioabsc for the Ch. 4 scenarios, as the thesis flew them; geometric for "
        "hover)"
    )
    p.add_argument(
        "--arm",
        help="arm: thesis, flying_arm_2, so100, so101, z1 (on --vehicle hexarotor), none, or "
        "a URDF path (default: thesis)",
    )
    p.add_argument(
        "--vehicle",
        help="vehicle: thesis, ibvs, hexarotor (heavy lift, for z1) or a URDF path with its "
        "rotor .toml (default: thesis)",
    )
    p.add_argument("--duration", type=float, help="simulated time [s] (default: the scenario's)")
    p.add_argument("--dt", type=float, help="physics step [s] (default: 0.001)")
    p.add_argument("--control-dt", type=float, help="controller period [s] (default: 0.001)")
    p.add_argument(
        "--mode",
        choices=("sampled", "continuous"),
        help="controller execution (default: sampled, zero-order hold)",
    )
    p.add_argument("--integrator", choices=("rk4", "euler"), help="default: rk4")
    p.add_argument(
        "--disturbance",
        help="; ".join(f"{name}: {what}" for name, what in DISTURBANCE_HELP.items())
        + " (default: the scenario's)",
    )
    p.add_argument(
        "--seed", type=int, help="random seed; with --batch the batch's seed (default: 0)"
    )
    p.add_argument("--out", help="run folder (default: runs/<scenario>-<controller>-<arm>-<time>)")
    p.add_argument(
        "--force",
        action="store_true",
        help="write into an --out folder that exists and is not a run folder (an old run "
        "folder, or with --batch an old batch folder, is always replaced whole, without this)",
    )
    p.add_argument("--config", help="TOML config file (e.g. a run's config.toml)")
    p.add_argument("--no-plots", action="store_true", help="skip plots/")
    p.add_argument("--no-replay", action="store_true", help="skip replay.html")
    p.add_argument(
        "--no-thrust-check",
        action="store_true",
        help="fly a UAM even if hovering needs more than 80%% of the rotor thrust",
    )
    p.add_argument(
        "--live",
        action="store_true",
        help="stream the run to a local meshcat server (loopback), paced to real time",
    )
    p.add_argument(
        "--live-fast",
        action="store_true",
        help="stream it as fast as the simulation runs (frames dropped, never slowed)",
    )
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override any config key, TOML value, dotted for tables "
        "(e.g. --set ibvs.noise='\"none\"' --set gains.k_x=20 --set initial.p_ned=[0,0,-2])",
    )
    p.add_argument(
        "--batch",
        type=int,
        metavar="N",
        help="fly N seeded variations of the scenario as one lockstep batch (initial "
        "position and attitude errors, disturbance constants, initial estimates; --set fixes "
        "any of them) into OUT/case-000 ... and OUT/batch.csv; --seed is the batch's seed",
    )
    p.add_argument("--plots", action="store_true", help="with --batch: write each case's plots/")
    p.add_argument(
        "--replay", action="store_true", help="with --batch: write each case's replay.html"
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument(
        "--list-keys",
        action="store_true",
        help="list every --set key of this scenario and controller with its type, default "
        "and unit, and exit",
    )
    p.set_defaults(func=_cmd_run)


def parse_sets(items: list[str]) -> dict:
    """``--set a.b=VALUE`` -> {"a": {"b": VALUE}} with VALUE parsed as TOML (else a string)."""
    out: dict = {}
    for item in items:
        key, sep, text = item.partition("=")
        if not sep or not key:
            raise ConfigError(f"--set {item!r}: expected KEY=VALUE")
        try:
            value = tomllib.loads(f"v = {text}")["v"]
        except tomllib.TOMLDecodeError:
            value = text
        node = out
        *parents, leaf = key.split(".")
        for part in parents:
            node = node.setdefault(part, {})
        node[leaf] = value
    return out


def _summary_line(cfg, outcome) -> str:
    m = outcome.metrics
    head = (
        f"{outcome.status}: {cfg['scenario']} with {cfg['controller']} on {cfg['arm']} arm, "
        f"{m.get('simulated_time_s', 0):.1f} s simulated in {outcome.wall_time_s:.1f} s "
        f"({m.get('real_time_factor') or float('nan'):.1f}x real time)"
    )
    if "ibvs_status" in m:
        if "ibvs_abs_e_psi_max" in m:
            head += (
                f"; after 10 s |e_psi| {m['ibvs_abs_e_psi_max']:.4f}, |e_h| "
                f"{m['ibvs_abs_e_h_max']:.4f}, |e_l| {m['ibvs_abs_e_l_max']:.4f}, p3 "
                f"{m['ibvs_p3_final']:.3f} m"
            )
    else:
        head += (
            f"; rms position error {m.get('rms_position_error_m', float('nan')):.4f} m, final "
            f"{m.get('final_position_error_m', float('nan')):.4f} m"
        )
    line = f"{head} -> {outcome.out_dir}"
    if outcome.reason:
        line += f"\n  {outcome.reason}"
    return line


def _cmd_run(args) -> int:
    overrides = {
        "controller": args.controller,
        "arm": args.arm,
        "vehicle": args.vehicle,
        "duration": args.duration,
        "dt": args.dt,
        "control_dt": args.control_dt,
        "mode": args.mode,
        "integrator": args.integrator,
        "disturbance": args.disturbance,
        "seed": args.seed,
    }
    if args.no_thrust_check:
        overrides["thrust_check"] = False
    if args.dt is not None and args.control_dt is None and args.config is None:
        overrides["control_dt"] = max(args.dt, 0.001)
    if args.batch is not None:
        return _cmd_run_batch(args, overrides)
    cfg = resolve_config(args.scenario, overrides, args.config, parse_sets(args.set))
    if args.list_keys:
        print(format_keys(config_keys(cfg)))
        return 0
    live = None
    if args.live or args.live_fast:

        def live(setup):
            return LiveView(setup.uam, scene=setup.scene, realtime=not args.live_fast)
    outcome = execute(
        cfg,
        Path(args.out) if args.out else None,
        plots=not args.no_plots,
        replay=not args.no_replay,
        progress=not args.quiet,
        live=live,
        force=args.force,
    )
    print(_summary_line(cfg, outcome))
    if outcome.signum:
        return 128 + outcome.signum  # 130 for SIGINT, 143 for SIGTERM, as a shell reports it
    return 0 if outcome.status == RunStatus.COMPLETED else 1


def _cmd_run_batch(args, overrides: dict) -> int:
    """``uam run SCENARIO --batch N``: every bad input is refused before anything is written."""
    check_batch_size(args.batch)
    for flag, given in (("--config", args.config), ("--live", args.live),
                        ("--live-fast", args.live_fast)):  # fmt: skip
        if given:
            raise ConfigError(
                f"--batch: cannot be combined with {flag} (a batch varies a scenario; "
                "fly a case's config.toml alone with `uam run --config`)"
            )
    sets = parse_sets(args.set)
    cfg = resolve_config(args.scenario, overrides, None, sets)
    out = Path(args.out) if args.out else default_out_dir(cfg)
    result = run_seeded_batch(cfg, args.batch, cfg["seed"], out, sets=sets, plots=args.plots,
                              replay=args.replay, progress=not args.quiet,
                              force=args.force)  # fmt: skip
    print(result.summary_line())
    if result.signum:
        return 128 + result.signum
    return 0 if all(s == RunStatus.COMPLETED for s in result.statuses) else 1


def _register_show(sub) -> None:
    p = sub.add_parser("show", help="print the summary of a run folder")
    p.add_argument("dir", help="a folder written by `uam run`")
    p.add_argument("--json", action="store_true", help="print summary.json as it is")
    p.set_defaults(func=_cmd_show)


def _cmd_show(args) -> int:
    _, arrays, summary, config = load_run(args.dir, with_uam=False)
    if args.json:
        json.dump(summary, sys.stdout, indent=2)
        print()
        return 0
    print(f"run {args.dir}")
    print(
        f"  status      {summary['status']}"
        + (f" ({summary['reason']})" if summary.get("reason") else "")
    )
    print(
        f"  scenario    {config.get('scenario')}  controller {config.get('controller')}  "
        f"arm {config.get('arm')}  vehicle {config.get('vehicle')}"
    )
    print(
        f"  duration    {config.get('duration')} s, dt {config.get('dt')} s, "
        f"{config.get('mode')}, seed {config.get('seed')}"
    )
    pending = summary.get("outputs_pending") or []
    if pending:
        print(
            f"  missing     {', '.join(pending)}: not written (the run was stopped while "
            f"writing them); `uam replay {args.dir} --html ...` writes a replay"
        )
    extras = summary.get("extras") or {}
    for name in ("plots", "replay"):
        if f"{name}_error" in extras:
            print(f"  failed      {name}: {extras[f'{name}_error']}")
    for note in summary.get("warnings") or []:
        print(f"  warning     {note}")
    for key, value in sorted(summary.get("metrics", {}).items()):
        print(f"  {key:<36s} {value}")
    print(f"  samples     {arrays['t'].shape[0]}")
    return 0
