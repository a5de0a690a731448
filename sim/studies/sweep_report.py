"""Outputs of a sweep: ``cases.csv``, summary plots and ``report.md``.

- ``cases.csv``: one row a case, its parameters (vectors as ``key.0..2`` plus
  ``key.norm``), status, success and the summary metrics of ``sim.io.metrics``.
- ``plots/errors_by_controller.png``: distributions of the final and RMS
  position errors of the completed cases, per controller.
- ``plots/success_vs_axes.png``: the success rate against each axis, one
  panel an axis, one line a controller.
- ``report.md``: counts per controller, and for each controller the values of
  each axis at which it fails (failure rate per value or bin, and for numeric
  axes the largest value that still succeeded and the smallest that failed).

matplotlib is imported only when the plots are drawn (``sim.io.plots.pyplot``).
"""

from __future__ import annotations

import csv
import io
import math
import re
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np

from sim.core.status import RunStatus
from sim.io.plots import pyplot, save_figure
from sim.io.run_folder import write_atomic
from sim.studies.status import CaseStatus

__all__ = ["flat_params", "flat_row", "write_table", "write_rows", "read_table", "axis_groups",
           "write_outputs"]  # fmt: skip

_TIME_RE = re.compile(r"t = [-+0-9.e]+ s")
_FIXED = ("index", "case_id", "controller", "sample", "seed")
_TAIL = ("status", "success", "reason", "wall_time_s", "cpu_time_s", "batch_size", "host", "pid")
#: Metrics drawn in the error-distribution plot (when present).
PLOT_METRICS = ("final_position_error_m", "rms_position_error_m")
#: Numeric axes with more distinct values than this are binned (quantiles) in the report.
MAX_LEVELS = 4
_MAX_BINS = 4


def _is_vector(value) -> bool:
    return isinstance(value, list) and all(
        isinstance(v, (int, float)) and not isinstance(v, bool) for v in value
    )


def flat_params(params: dict, keys: list[str]) -> dict:
    """Parameters as CSV columns: a vector ``key`` as ``key.0``, ``key.1``, ... and
    ``key.norm``, anything else as ``key`` (None where a case has no such parameter)."""
    row: dict = {}
    for key in keys:
        value = params.get(key)
        if _is_vector(value):
            for i, v in enumerate(value):
                row[f"{key}.{i}"] = v
            row[f"{key}.norm"] = float(np.linalg.norm(value))
        else:
            row[key] = value
    return row


def flat_row(record: dict, axis_keys: list[str]) -> dict:
    """The CSV row of a case record (parameters flattened, metrics as columns)."""
    row = {k: record.get(k) for k in _FIXED}
    row.update(flat_params(record["params"], axis_keys))
    for key in _TAIL:
        row[key] = record.get(key)
    for key, value in sorted(record.get("metrics", {}).items()):
        row[key] = value
    return row


def write_table(records: list[dict], axis_keys: list[str], path: Path) -> Path:
    """Write ``cases.csv`` (empty cells for parameters a case does not have)."""
    return write_rows([flat_row(r, axis_keys) for r in records], path)


def write_rows(rows: list[dict], path: Path) -> Path:
    """Write a CSV table of dict rows, atomically: the columns in order of first
    appearance, an empty cell where a row has no value (or None)."""
    columns: list[str] = []
    for row in rows:
        for key in row:
            if key not in columns:
                columns.append(key)
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=columns, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: ("" if v is None else v) for k, v in row.items()})
    write_atomic(Path(path), buf.getvalue())
    return Path(path)


def read_table(path: Path) -> list[dict]:
    """Read ``cases.csv`` back (strings; empty cells as '')."""
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def _axis_value(record: dict, key: str):
    """The value used to group a case on ``key``: the norm for a vector, None if absent."""
    if key not in record["params"]:
        return None
    value = record["params"][key]
    if _is_vector(value):
        return float(np.linalg.norm(value))
    return value


def _label(value) -> str:
    if isinstance(value, float):
        return f"{value:.3g}"
    return str(value)


def axis_groups(records: list[dict], key: str) -> list[tuple[str, list[dict], float | None]]:
    """Group records on axis ``key``: (label, records, numeric centre or None).

    Categorical values (and numeric axes with at most ``MAX_LEVELS`` values) get
    one group a value; other numeric axes 2-4 quantile bins. Vectors group by norm.
    """
    present = [(r, _axis_value(r, key)) for r in records if key in r["params"]]
    if not present:
        return []
    values = [v for _, v in present]
    numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)
    distinct = sorted(set(map(_label, values))) if not numeric else sorted(set(values))
    if not numeric or len(distinct) <= MAX_LEVELS:
        groups: dict = defaultdict(list)
        for r, v in present:
            groups[v if numeric else _label(v)].append(r)
        order = sorted(groups) if numeric else list(dict.fromkeys(_label(v) for v in values))
        return [(_label(k), groups[k], float(k) if numeric else None) for k in order]
    n_bins = max(2, min(_MAX_BINS, len(distinct) // 2))
    edges = np.quantile(np.asarray(values, float), np.linspace(0, 1, n_bins + 1))
    out = []
    for i in range(n_bins):
        lo, hi = edges[i], edges[i + 1]
        last = i == n_bins - 1
        members = [r for r, v in present if lo <= v < hi or (last and v == hi)]
        if members:
            out.append((f"[{lo:.3g}, {hi:.3g}{']' if last else ')'}", members, 0.5 * (lo + hi)))
    return out


def _fail_kinds(records: list[dict]) -> str:
    c = Counter(
        r["status"] if r["status"] != RunStatus.COMPLETED else "out of bounds"
        for r in records
        if not r["success"]
    )
    return ", ".join(f"{k} {n}" for k, n in c.most_common())


def _numeric_threshold(records: list[dict], key: str) -> str | None:
    """For a numeric axis: the largest value that succeeded and the smallest that failed."""
    pairs = [(_axis_value(r, key), r["success"]) for r in records if key in r["params"]]
    if not pairs or not all(
        isinstance(v, (int, float)) and not isinstance(v, bool) for v, _ in pairs
    ):
        return None
    ok = [v for v, s in pairs if s]
    bad = [v for v, s in pairs if not s]
    if not bad or not ok:
        return None
    name = f"|{key}|" if any(_is_vector(r["params"].get(key)) for r in records) else key
    parts = [
        f"smallest failing {name} = {min(bad):.3g}",
        f"largest succeeding {name} = {max(ok):.3g}",
    ]
    if min(bad) > max(ok):
        parts.append("every case above the largest success failed")
    return "; ".join(parts)


def _stats(values: list[float]) -> str:
    if not values:
        return "-"
    arr = np.asarray(values, float)
    return f"{np.median(arr):.3g} / {np.percentile(arr, 90):.3g} / {np.max(arr):.3g}"


def _report(spec, records: list[dict], result, plots: list[Path]) -> str:
    """report.md: the sweep, a table per controller, what makes each fail, the failures."""
    by_ctrl: dict = defaultdict(list)
    for r in records:
        by_ctrl[r["controller"]].append(r)
    lines = _overview(spec, records, result) + _controller_table(by_ctrl)
    lines += ["", "## Conditions that make each controller fail", ""]
    for ctrl, rs in by_ctrl.items():
        lines += _failure_conditions(ctrl, rs, spec.axis_keys())
    lines += _failing_cases(records)
    if plots:
        lines += ["## Plots", ""] + [f"![{p.stem}](plots/{p.name})" for p in plots] + [""]
    lines += ["Table: `cases.csv` (one row a case); each case's run folder: `cases/<case>/`.", ""]
    return "\n".join(lines)


def _overview(spec, records: list[dict], result) -> list[str]:
    """The title and the facts of the sweep: spec, cases, time, axes, success bounds."""
    axis_keys = spec.axis_keys()
    return [
        f"# Sweep `{spec.name}`",
        "",
        f"- spec: `{spec.source}`; scenario `{spec.scenario}`; controllers "
        + ", ".join(f"`{c}`" for c in spec.controllers),
        f"- {len(records)} cases ({result.ran} run now, {result.skipped} already recorded); "
        f"seed {spec.seed}, {spec.samples} random sample(s) per grid point",
        f"- wall time {result.wall_time_s:.1f} s"
        + (
            f", {result.throughput_cases_per_min:.1f} cases/min "
            f"({result.steady_cases_per_min:.1f} after the first result)"
            if result.ran
            else ""
        ),
        "- axes: " + (", ".join(f"`{k}`" for k in axis_keys) or "none"),
        "- success: status `completed`"
        + "".join(f" and `{k}` <= {v:g}" for k, v in spec.success.items()),
        "",
    ]


def _controller_table(by_ctrl: dict) -> list[str]:
    """One row a controller: cases, successes, statuses and the final-error statistics."""
    lines = [
        "## Per controller",
        "",
        "| controller | cases | success | completed | diverged | error | failed | "
        "final error [m] median / p90 / max |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for ctrl, rs in by_ctrl.items():
        st = Counter(r["status"] for r in rs)
        finals = [
            r["metrics"].get("final_position_error_m")
            for r in rs
            if r["status"] == RunStatus.COMPLETED
        ]
        finals = [v for v in finals if v is not None]
        ok = sum(r["success"] for r in rs)
        lines.append(
            f"| {ctrl} | {len(rs)} | {ok} ({100 * ok / len(rs):.0f} %) | "
            f"{st[RunStatus.COMPLETED]} | {st[RunStatus.DIVERGED]} | {st[CaseStatus.ERROR]} | "
            f"{st[CaseStatus.FAILED] + st[CaseStatus.LOST]} | {_stats(finals)} |"
        )
    return lines


def _failure_conditions(ctrl: str, rs: list[dict], axis_keys: list[str]) -> list[str]:
    """For one controller: the failure rate per axis value (the most telling axes first),
    the conditions worse than its overall rate, numeric thresholds and the reasons."""
    fails = [r for r in rs if not r["success"]]
    lines = [f"### `{ctrl}`: {len(fails)} of {len(rs)} cases fail", ""]
    if not fails:
        return lines + ["No failure on any axis value.", ""]
    overall = len(fails) / len(rs)
    lines += [
        f"Overall failure rate {100 * overall:.0f} %. Failures / cases per axis "
        "value, the axes whose values separate failure from success best first "
        "(spread = highest minus lowest failure rate):",
        "",
    ]
    ranked = _ranked_axes(rs, axis_keys)
    for spread, key, rates, _groups in ranked:
        name = f"|{key}|" if any(_is_vector(r["params"].get(key)) for r in rs) else key
        cells = ", ".join(f"{label}: {f}/{n}" for label, f, n in rates)
        lines.append(f"- `{name}` (spread {100 * spread:.0f} %): {cells}")
    worst = [
        (f / n, key, label, f, n, members)
        for _, key, rates, groups in ranked
        for (label, f, n), (_, members, _) in zip(rates, groups, strict=True)
        if f and n > 1 and f / n > overall + 1e-12
    ]
    worst.sort(key=lambda w: (-w[0], -w[3]))
    if worst:
        lines += ["", "Conditions with a failure rate above the overall rate:", ""]
        lines += [
            f"- `{key}` = {label}: {f}/{n} fail ({_fail_kinds(members)})"
            for _, key, label, f, n, members in worst[:10]
        ]
    thresholds = [(k, t) for k in axis_keys if (t := _numeric_threshold(rs, k))]
    if thresholds:
        lines += ["", "Numeric axes:", ""]
        lines += [f"- `{k}`: {t}" for k, t in thresholds]
    return lines + _reasons(fails) + [""]


def _ranked_axes(rs: list[dict], axis_keys: list[str]) -> list[tuple]:
    """(spread, key, [(label, failures, cases)], groups) per axis, largest spread first."""
    ranked = []
    for key in axis_keys:
        groups = axis_groups(rs, key)
        if not groups:
            continue
        rates = [
            (label, sum(not m["success"] for m in members), len(members))
            for label, members, _ in groups
        ]
        spread = max(f / n for _, f, n in rates) - min(f / n for _, f, n in rates)
        ranked.append((spread, key, rates, groups))
    ranked.sort(key=lambda item: -item[0])
    return ranked


def _reasons(fails: list[dict]) -> list[str]:
    """The failure reasons, most common first (times blanked out to group them)."""
    reasons: dict[str, list[str]] = defaultdict(list)
    for r in fails:
        if r["reason"]:
            text = _short_reason(r)
            reasons[_TIME_RE.sub("t = ... s", text)].append(text)
    if not reasons:
        return []
    lines = ["", "Reasons (most common first; one example each):", ""]
    for _, texts in sorted(reasons.items(), key=lambda kv: -len(kv[1]))[:8]:
        lines.append(f"- {len(texts)}x {texts[0]}")
    return lines


def _failing_cases(records: list[dict]) -> list[str]:
    """A table of the first 40 cases that did not succeed."""
    bad = [r for r in records if not r["success"]]
    if not bad:
        return []
    lines = [
        "## Failing cases",
        "",
        "| case | controller | status | reason | parameters |",
        "|---|---|---|---|---|",
    ]
    for r in bad[:40]:
        params = ", ".join(f"{k}={_fmt_param(v)}" for k, v in r["params"].items())
        lines.append(
            f"| `{r['case_id']}` | {r['controller']} | {r['status']} | "
            f"{_short_reason(r).replace('|', '/')} | {params} |"
        )
    if len(bad) > 40:
        lines.append(f"| ... | {len(bad) - 40} more in cases.csv | | | |")
    return lines + [""]


def _fmt_param(v) -> str:
    if _is_vector(v):
        return "[" + ", ".join(f"{x:.3g}" for x in v) + "]"
    return _label(v)


def _short_reason(record: dict) -> str:
    reason = record.get("reason") or ""
    if record["status"] == RunStatus.COMPLETED and not reason:
        return "completed outside the success bounds"
    reason = reason.splitlines()[0] if reason else record["status"]
    return reason if len(reason) <= 160 else reason[:157] + "..."


def _plots(spec, records: list[dict], out: Path) -> list[Path]:
    plt = pyplot()
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    ctrls = list(dict.fromkeys(r["controller"] for r in records))
    fig, axes = plt.subplots(
        1, len(PLOT_METRICS), figsize=(5 * len(PLOT_METRICS), 4), squeeze=False
    )
    for ax, metric in zip(axes[0], PLOT_METRICS, strict=True):
        data = []
        for c in ctrls:
            vals = [
                r["metrics"].get(metric)
                for r in records
                if r["controller"] == c and r["status"] == RunStatus.COMPLETED
            ]
            data.append([v for v in vals if v is not None and math.isfinite(v)])
        if any(data):
            ax.boxplot([d if d else [np.nan] for d in data], tick_labels=ctrls, showfliers=True)
            for i, d in enumerate(data):
                jitter = np.linspace(-0.15, 0.15, len(d)) if len(d) > 1 else np.zeros(len(d))
                ax.plot(i + 1 + jitter, d, ".", alpha=0.5, color="C1")
            if all(v > 0 for d in data for v in d) and any(data):
                ax.set_yscale("log")
        ax.set_title(f"{metric} (completed cases)")
        ax.set_ylabel(metric.rsplit("_", 1)[0] + " [" + metric.rsplit("_", 1)[1] + "]")
        ax.grid(alpha=0.3)
    fig.tight_layout()
    paths.append(save_figure(fig, out / "errors_by_controller.png", dpi=90))

    keys = [k for k in spec.axis_keys() if any(k in r["params"] for r in records)]
    if keys:
        ncol = min(3, len(keys))
        nrow = math.ceil(len(keys) / ncol)
        fig, axes = plt.subplots(nrow, ncol, figsize=(4.5 * ncol, 3.3 * nrow), squeeze=False)
        for ax, key in zip(axes.flat, keys, strict=False):
            labels = [g[0] for g in axis_groups(records, key)]
            for ci, c in enumerate(ctrls):
                groups = {
                    g[0]: g[1]
                    for g in axis_groups([r for r in records if r["controller"] == c], key)
                }
                xs = [i for i, lab in enumerate(labels) if lab in groups]
                ys = [np.mean([m["success"] for m in groups[labels[i]]]) for i in xs]
                if xs:
                    ax.plot(xs, ys, "o-", label=c, color=f"C{ci}")
            ax.set_xticks(range(len(labels)), labels, rotation=30, ha="right", fontsize=7)
            name = f"|{key}|" if any(_is_vector(r["params"].get(key)) for r in records) else key
            ax.set_title(name, fontsize=9)
            ax.set_ylim(-0.05, 1.05)
            ax.set_ylabel("success rate")
            ax.grid(alpha=0.3)
        for ax in list(axes.flat)[len(keys) :]:
            ax.set_visible(False)
        handles = [
            plt.Line2D([], [], color=f"C{i}", marker="o", label=c) for i, c in enumerate(ctrls)
        ]
        axes.flat[0].legend(handles=handles, fontsize=7)
        fig.tight_layout()
        paths.append(save_figure(fig, out / "success_vs_axes.png", dpi=90))
    return paths


def write_outputs(spec, records: list[dict], out_dir: Path, result):
    """Write cases.csv, plots/ and report.md; returns (table, plots, report) paths."""
    table = write_table(records, spec.axis_keys(), out_dir / "cases.csv")
    try:
        plots = _plots(spec, records, out_dir / "plots") if records else []
    except Exception as exc:  # noqa: BLE001 - plots must not void a sweep
        plots = []
        write_atomic(out_dir / "plots_error.txt", f"{type(exc).__name__}: {exc}\n")
    report = out_dir / "report.md"
    write_atomic(report, _report(spec, records, result, plots))
    return table, plots, report
