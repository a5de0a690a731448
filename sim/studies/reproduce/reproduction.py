"""``run_reproduction``: every simulation claim of the thesis, run, judged and reported.

1. The claims of the chapters asked for (``sim.studies.reproduce.claims``) and the
   figures (``...figures``) name the runs they read; those runs of the plan
   (``...experiments``) are resolved (a bad config raises here, before any output).
2. The runs the cache does not hold are simulated (``...runs.execute``: one lockstep
   batch per group of state-feedback runs, IBVS flights, nominal set-ups; in worker
   processes), each finished run stored in the cache.
3. Each claim is measured as printed and as flown and judged (``...verdict.judge``).
4. ``OUT/report.md``, ``OUT/report.html`` (self-contained) and ``OUT/claims.json`` are
   written, with the figures in ``OUT/figures/``.
"""

from __future__ import annotations

import os
import subprocess
import time
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

from sim.app.signals import stop_on_signals
from sim.io.plots import save_figure
from sim.io.run_folder import manifest, prepare_out_dir
from sim.studies.reproduce.cache import RunCache, RunData, default_cache_dir
from sim.studies.reproduce.claims import THRESHOLDS, Context, cause_of, claims_for
from sim.studies.reproduce.experiments import all_runs
from sim.studies.reproduce.figures import figures_for
from sim.studies.reproduce.report import Block, write_report
from sim.studies.reproduce.runs import default_jobs, execute, prepare
from sim.studies.reproduce.verdict import VERDICTS, Claim, Measurement, Verdict, fmt, judge
from uam_pin.errors import ConfigError

__all__ = ["CHAPTERS", "Reproduction", "run_reproduction", "parse_chapters"]

CHAPTERS = ("ch3", "ch4", "ch5")
_TITLES = {
    "ch3": "Chapter 3: IBVS line following",
    "ch4": "Chapter 4: inner-outer adaptive backstepping (IOABSC)",
    "ch5": "Chapter 5: full-dynamics adaptive backstepping (ABSC) and the Sec. 5.6 comparison",
}
_ROOT = Path(__file__).resolve().parents[3]


@dataclass
class Reproduction:
    """What a reproduction wrote and found."""

    out_dir: Path
    files: list[Path]
    verdicts: dict[str, Verdict]
    counts: dict[str, dict[str, int]]  # chapter -> verdict -> claims
    wall_time_s: float
    simulated: int
    cached: int
    interrupted: bool = False


def parse_chapters(text: str | None) -> tuple[str, ...]:
    """``"ch3,ch4"`` -> ("ch3", "ch4"); None: all. ConfigError names a bad chapter."""
    if not text:
        return CHAPTERS
    names = tuple(dict.fromkeys(p.strip().lower() for p in text.split(",") if p.strip()))
    bad = [n for n in names if n not in CHAPTERS]
    if bad or not names:
        raise ConfigError(f"--only: unknown chapter(s) {bad or text!r}; choose from "
                          f"{', '.join(CHAPTERS)}, comma-separated")  # fmt: skip
    return names


def _git_state(out: Path) -> str:
    """The commit the report is made at, and whether the checkout differs from it (the
    report's own folder ``out`` excepted: a re-made report changes its committed files)."""
    commit = manifest("", "", 0)["git_commit"]
    if commit is None:
        return "unknown commit (not a git checkout)"
    cmd = ["git", "status", "--porcelain", "--untracked-files=no", "--", "."]
    if out.resolve().is_relative_to(_ROOT):
        cmd.append(f":(exclude){out.resolve().relative_to(_ROOT).as_posix()}")
    try:
        dirty = subprocess.run(cmd, capture_output=True, text=True, timeout=10, cwd=_ROOT).stdout
    except (OSError, subprocess.SubprocessError):
        dirty = ""
    return f"commit {commit[:12]}" + (" with uncommitted changes" if dirty.strip() else "")


def _link(path: str, out: Path, section: str = "") -> str:
    """A Markdown link from the report to a repository file (plain text if not in a checkout)."""
    target = _ROOT / path
    label = f"{path}" + (f" § {section}" if section else "")
    inside = out.resolve().is_relative_to(_ROOT)
    if not (target.exists() and inside):
        return f"`{label}`"
    return f"[{label}]({Path(os.path.relpath(target, out.resolve())).as_posix()})"


def _value(m: Measurement | None) -> str:
    if m is None:
        return "—"
    if m.value is None:
        return "no value"
    return fmt(m.value) + (" (quick)" if m.quick else "")


def _verdict_cell(v: Verdict, out: Path) -> str:
    cell = f"**{v.verdict}**"
    if v.ref is not None:
        cell += f" ({_link(v.ref.path, out, v.ref.section)})"
    return cell


def _anchor(cid: str) -> str:
    return cid.replace(".", "-").lower()


def _claim_blocks(claim: Claim, ms: dict, v: Verdict, out: Path) -> list[Block]:
    blocks = [Block("h", (4, f"`{claim.id}`", _anchor(claim.id))),
              Block("p", (f"{claim.section}, thesis line {claim.line} ({claim.kind}): "
                          f"“{claim.quote}”",)),
              ]  # fmt: skip
    items = [f"**thesis:** {claim.thesis_value}", f"**metric:** {claim.metric}",
             f"**passes if:** {claim.tolerance.text()}"]  # fmt: skip
    for label, profile in zip(claim.labels, ("printed", "flown"), strict=True):
        m = ms.get(profile)
        if m is None:
            continue
        runs = ", ".join(f"`{r}`" for r in claim.runs.get(profile, ())) or "definitions"
        checks = "; ".join(f"{what}: {'holds' if ok else 'fails'}" for what, ok in m.checks)
        text = f"**{label}** ({runs}): {_value(m)}"
        if checks:
            text += f"; {checks}"
        if m.note:
            text += f". {m.note}"
        items.append(text)
    items.append(f"**verdict:** {_verdict_cell(v, out)}: {v.reason}")
    blocks.append(Block("ul", (items,)))
    return blocks


def _runs_table(ids: list[str], data: dict[str, RunData], plan: dict) -> Block:
    rows = []
    for rid in ids:
        d = data.get(rid)
        if d is None:
            continue
        rows.append([f"`{rid}`", plan[rid].title, d.status + (f" ({d.reason})" if d.reason else ""),
                     f"{d.t_end:g}", f"{d.wall_time_s:.1f}", "cache" if d.cached else "run"])
    return Block("table", (["run", "what", "status", "simulated [s]", "wall [s]", "from"], rows))


def _header(args: str, source: str, quick: bool, elapsed: float, n_sim: int, n_cached: int,
            counts: dict, chapters) -> list[Block]:  # fmt: skip
    now = datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")
    mode = "quick (shorter horizons, fewer seeds: verdicts marked quick)" if quick else "full"
    blocks = [
        Block("h", (1, "Reproduction of the thesis's simulation results", "")),
        Block("p", (f"Generated by `uam reproduce{args}` at {source} on {now}; mode "
                    f"{mode}; {n_sim} run(s) simulated and {n_cached} read from the cache in "
                    f"{elapsed:.0f} s of wall time.",)),
        Block("p", ("Every simulation claim of Chs. 3-5 of the thesis (M. A. Rafique, 2022) and "
                    "the nominal-plant results of `docs/tracking.md`, each run twice. **As "
                    "printed**: the thesis's gains, noise, rotor assumptions (ideal actuators, "
                    "the commanded wrench applied exactly, where the thesis had no rotor limits; "
                    "continuous-time controllers, as its Simscape models) and disturbances. **As "
                    "flown**: the full simulator with the thesis vehicle's rotor limits and our "
                    "documented deviations. For the nominal-plant rows the two columns are the "
                    "thesis set-up and the documented alternative; for printed numbers, the "
                    "numbers and the numbers after their errata.",)),
        Block("p", ("Verdicts: **reproduced** (as printed passes, no reading of an errata entry "
                    "needed); **reproduced with deviation** (passes only under a recorded "
                    "reading, or only as flown: the link names the errata entry); **not "
                    "reproduced** (neither passes; the reason gives the measured values and the "
                    "cause). A value outside its tolerance is never reproduced. Thresholds "
                    "marked [ours] are ours: the thesis gives no number for them.",)),
    ]  # fmt: skip
    rows = []
    for ch in chapters:
        c = counts.get(ch, {})
        rows.append([_TITLES[ch].split(":")[0], *(str(c.get(v, 0)) for v in VERDICTS),
                     str(sum(c.values()))])
    blocks.append(Block("table", (["chapter", *VERDICTS, "claims"], rows)))
    return blocks


def _thresholds_block() -> list[Block]:
    rows = [[f"`{k}`", f"{fmt(v)} {u}".strip(), what] for k, (v, u, what) in THRESHOLDS.items()]
    return [Block("h", (2, "Our thresholds", "thresholds")),
            Block("p", ("Where the thesis states a claim without a number, the verdict uses "
                        "these (one table: `sim.studies.reproduce.claims.THRESHOLDS`).",)),
            Block("table", (["name", "value", "reads"], rows))]  # fmt: skip


def run_reproduction(
    out_dir: str | Path,
    *,
    quick: bool = False,
    chapters=CHAPTERS,
    jobs: int | None = None,
    cache_dir: str | Path | None = "default",
    progress: bool = True,
    log=print,
    command: str = "",
) -> Reproduction:
    """Run, judge and report the claims of ``chapters`` (module docstring).

    Args:
        out_dir: the report folder (created; an existing report in it is replaced).
        quick: the shorter horizons and fewer seeds of ``--quick``.
        chapters: a subset of :data:`CHAPTERS`.
        jobs: worker processes (default: the cores, at most 2; 1 runs in this process).
        cache_dir: the run cache ("default": ``~/.cache/uam-pin/reproduce``; None: none).
        progress: a progress bar on stderr.
        log: where progress lines go (None: silent).
        command: the command line, for the report's header.
    """
    say = log or (lambda _m: None)
    started = time.perf_counter()
    chapters = tuple(c for c in CHAPTERS if c in set(chapters))
    claims = claims_for(chapters)
    figures = figures_for(chapters)
    plan = all_runs(quick)
    wanted = []
    for c in claims:
        wanted += [r for ids in c.runs.values() for r in ids]
    for f in figures:
        wanted += list(f.runs)
    ids = [r for r in dict.fromkeys(wanted) if r in plan]
    prepared = [prepare(plan[r]) for r in ids]  # bad input raises here
    out = prepare_out_dir(Path(out_dir))
    cache = RunCache(default_cache_dir() if cache_dir == "default" else cache_dir)
    jobs = default_jobs() if jobs is None else int(jobs)
    if jobs < 1:
        raise ConfigError(f"--jobs: must be >= 1, got {jobs}")
    say(f"reproduce: {len(claims)} claims of {', '.join(chapters)}, {len(ids)} runs"
        f"{' (quick)' if quick else ''}, {jobs} process(es)")
    with stop_on_signals() as stop:
        data = execute(prepared, cache, jobs=jobs, progress=progress, log=say)
        interrupted = bool(stop.signum) or any(d.status == "interrupted" for d in data.values())
    n_cached = len({p.key for p in prepared if data.get(p.run.id) is not None
                    and data[p.run.id].cached})  # fmt: skip
    n_sim = len({p.key for p in prepared}) - n_cached
    ctx = Context(data, quick)

    verdicts: dict[str, Verdict] = {}
    measured: dict[str, dict] = {}
    counts: dict[str, dict[str, int]] = {}
    for c in claims:
        m = {p: c.measure(ctx, p) for p in ("printed", "flown")}
        measured[c.id] = m
        verdicts[c.id] = v = judge(c, m["printed"], m["flown"], cause_of(c, ctx))
        counts.setdefault(c.chapter, {}).setdefault(v.verdict, 0)
        counts[c.chapter][v.verdict] += 1

    fig_dir = out / "figures"
    fig_dir.mkdir(exist_ok=True)
    drawn: dict[str, str] = {}
    for f in figures:
        if not any(r in data for r in f.runs):
            continue
        try:
            fig = f.draw({r: data[r] for r in f.runs if r in data}, quick)
            fig.tight_layout()
            save_figure(fig, fig_dir / f"{f.id}.png", dpi=72)
            drawn[f.id] = f"figures/{f.id}.png"
        except Exception as exc:  # noqa: BLE001 - a figure must not void the report
            say(f"  figure {f.id} failed: {type(exc).__name__}: {exc}")

    elapsed = time.perf_counter() - started
    args = f" {command}" if command else ""
    source = _git_state(out)
    blocks = _header(args, source, quick, elapsed, n_sim, n_cached, counts, chapters)
    if interrupted:
        blocks.append(Block("p", ("**Interrupted**: the runs that did not finish have no value "
                                  "(run the command again: finished runs are cached).",)))
    for ch in chapters:
        blocks.append(Block("h", (2, _TITLES[ch], ch)))
        rows = []
        chapter_claims = [c for c in claims if c.chapter == ch]
        for c in chapter_claims:
            m, v = measured[c.id], verdicts[c.id]
            rows.append([f"[`{c.id}`](#{_anchor(c.id)}) {c.section}, L{c.line}", c.thesis_value,
                         _value(m["printed"]), _value(m["flown"]), c.tolerance.text(),
                         _verdict_cell(v, out)])  # fmt: skip
        blocks.append(Block("table", (["claim", "thesis", "as printed", "as flown", "passes if",
                                       "verdict"], rows)))  # fmt: skip
        for f in figures:
            if f.chapter == ch and f.id in drawn:
                blocks.append(Block("fig", (drawn[f.id], f"{f.title} (thesis: {f.thesis})")))
        blocks.append(Block("h", (3, "Claims in detail", "")))
        for c in chapter_claims:
            blocks += _claim_blocks(c, measured[c.id], verdicts[c.id], out)
        ch_runs = [r for r in ids if _chapter_of(r) == ch]
        blocks.append(Block("h", (3, "Runs", "")))
        blocks.append(_runs_table(ch_runs, data, plan))
    blocks += _thresholds_block()
    entries = [_entry(c, measured[c.id], verdicts[c.id], ctx) for c in claims]
    meta = {"generated_by": f"uam reproduce{args}", "source": source,
            "created_utc": datetime.now(UTC).isoformat(timespec="seconds"), "quick": quick,
            "chapters": list(chapters), "wall_time_s": elapsed, "runs_simulated": n_sim,
            "runs_cached": n_cached, "interrupted": interrupted,
            "versions": manifest("", "", 0)["versions"]}  # fmt: skip
    files = write_report(out, blocks, meta, entries, "uam reproduce: the thesis's claims")
    files += [fig_dir / Path(p).name for p in drawn.values()]
    say(f"reproduce: {elapsed:.0f} s; " + "; ".join(
        f"{ch}: " + ", ".join(f"{n} {v}" for v, n in counts.get(ch, {}).items())
        for ch in chapters) + f" -> {out / 'report.md'}")
    return Reproduction(out, files, verdicts, counts, elapsed, n_sim, n_cached, interrupted)


def _chapter_of(rid: str) -> str:
    if rid.startswith("nom.absc"):
        return "ch5"
    if rid.startswith("nom."):
        return "ch4"
    return rid.split(".")[0]


def _measured(m: Measurement | None):
    if m is None:
        return None
    return {"value": m.value, "checks": [{"what": w, "holds": ok} for w, ok in m.checks],
            "note": m.note}  # fmt: skip


def _entry(c: Claim, m: dict, v: Verdict, ctx: Context) -> dict:
    tol = c.tolerance
    quick = any(x is not None and x.quick for x in m.values())
    return {
        "id": c.id, "chapter": c.chapter, "section": c.section, "thesis_line": c.line,
        "quote": c.quote, "kind": c.kind, "thesis_value": c.thesis_value, "metric": c.metric,
        "tolerance": {"op": tol.op, "bound": tol.bound, "unit": tol.unit, "ours": tol.ours,
                      "text": tol.text()},
        "experiments": {p: list(c.runs.get(p, ())) for p in ("printed", "flown")},
        "labels": list(c.labels),
        "measured": {"printed": _measured(m["printed"]), "flown": _measured(m["flown"]),
                     "quick": quick},
        "verdict": v.verdict, "verdict_reason": v.reason,
        "errata": None if v.ref is None else {"path": v.ref.path, "section": v.ref.section,
                                              "what": v.ref.what},
        "cause": cause_of(c, ctx) if v.verdict == "not reproduced" else "",
    }  # fmt: skip
