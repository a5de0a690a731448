"""The report of a reproduction: report.md, a self-contained report.html and claims.json.

Both documents are rendered from one list of blocks (heading, paragraph, table, list,
figure), so they say the same. Inline markup in the text is a small subset of Markdown
(``code``, **bold**, [text](link)); the HTML gets the figures inline as base64 PNG and no
external resource (no script, style sheet, font or image is fetched).
"""

from __future__ import annotations

import base64
import html
import json
import math
import re
from dataclasses import dataclass
from pathlib import Path

from sim.io.run_folder import write_atomic

__all__ = ["Block", "render_markdown", "render_html", "write_report", "claims_json"]

_STYLE = """body{font-family:sans-serif;max-width:78em;margin:2em auto;padding:0 1em;
line-height:1.4;color:#222}table{border-collapse:collapse;margin:1em 0;font-size:90%}
td,th{border:1px solid #bbb;padding:.3em .5em;vertical-align:top;text-align:left}
th{background:#eee}code{background:#f3f3f3;padding:0 .2em}img{max-width:100%}
.v-reproduced{background:#dff0d8}.v-reproduced-with-deviation{background:#fcf8e3}
.v-not-reproduced{background:#f2dede}.v-not-evaluated{background:#eee}
figure{margin:1.5em 0}figcaption{font-size:90%;color:#444}"""


@dataclass(frozen=True)
class Block:
    """One element of the report: kind ``h`` (level, text, anchor), ``p`` (text), ``table``
    (header, rows), ``ul`` (items), ``fig`` (path relative to the report, caption)."""

    kind: str
    data: tuple


def _md_cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def render_markdown(blocks: list[Block]) -> str:
    out: list[str] = []
    for b in blocks:
        if b.kind == "h":
            level, text, anchor = b.data
            if anchor:
                out.append(f'<a id="{anchor}"></a>\n')
            out.append(f"{'#' * level} {text}\n")
        elif b.kind == "p":
            out.append(f"{b.data[0]}\n")
        elif b.kind == "table":
            header, rows = b.data
            out.append("| " + " | ".join(_md_cell(h) for h in header) + " |")
            out.append("|" + "---|" * len(header))
            out += ["| " + " | ".join(_md_cell(c) for c in row) + " |" for row in rows]
            out.append("")
        elif b.kind == "ul":
            out += [f"- {item}" for item in b.data[0]]
            out.append("")
        elif b.kind == "fig":
            path, caption = b.data
            out.append(f"![{caption}]({path})\n\n*{caption}*\n")
    return "\n".join(out).rstrip() + "\n"


_INLINE = (
    (re.compile(r"`([^`]+)`"), r"<code>\1</code>"),
    (re.compile(r"\*\*([^*]+)\*\*"), r"<b>\1</b>"),
    (re.compile(r"\[([^\]]+)\]\(([^)\s]+)\)"), r'<a href="\2">\1</a>'),
)


def _inline(text: str) -> str:
    out = html.escape(str(text), quote=False)
    for pattern, repl in _INLINE:
        out = pattern.sub(repl, out)
    return out


def _verdict_class(text: str) -> str:
    for v in ("not reproduced", "reproduced with deviation", "not evaluated", "reproduced"):
        if str(text).startswith(f"**{v}**") or str(text) == v:
            return f' class="v-{v.replace(" ", "-")}"'
    return ""


def render_html(blocks: list[Block], base: Path, title: str) -> str:
    """The HTML of ``blocks``; figures read from ``base`` and inlined."""
    body: list[str] = []
    for b in blocks:
        if b.kind == "h":
            level, text, anchor = b.data
            aid = f' id="{anchor}"' if anchor else ""
            body.append(f"<h{level}{aid}>{_inline(text)}</h{level}>")
        elif b.kind == "p":
            body.append(f"<p>{_inline(b.data[0])}</p>")
        elif b.kind == "table":
            header, rows = b.data
            head = "".join(f"<th>{_inline(h)}</th>" for h in header)
            trs = "".join("<tr>" + "".join(f"<td{_verdict_class(c)}>{_inline(c)}</td>"
                                           for c in row) + "</tr>" for row in rows)
            body.append(f"<table><thead><tr>{head}</tr></thead><tbody>{trs}</tbody></table>")
        elif b.kind == "ul":
            body.append("<ul>" + "".join(f"<li>{_inline(i)}</li>" for i in b.data[0]) + "</ul>")
        elif b.kind == "fig":
            path, caption = b.data
            data = base64.b64encode((base / path).read_bytes()).decode("ascii")
            body.append(f'<figure><img alt="{html.escape(caption)}" '
                        f'src="data:image/png;base64,{data}"><figcaption>{_inline(caption)}'
                        "</figcaption></figure>")
    return (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8"><title>'
            f"{html.escape(title)}</title><style>{_STYLE}</style></head><body>\n"
            + "\n".join(body) + "\n</body></html>\n")


def _jsonable(x):
    if isinstance(x, float) and not math.isfinite(x):
        return None if math.isnan(x) else ("inf" if x > 0 else "-inf")
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if hasattr(x, "item"):
        return _jsonable(x.item())
    return x


def claims_json(meta: dict, entries: list[dict]) -> str:
    """claims.json: the run's facts and one entry per claim (NaN as null, inf as "inf")."""
    return json.dumps(_jsonable({"schema_version": 1, **meta, "claims": entries}), indent=1) + "\n"


def write_report(out: Path, blocks: list[Block], meta: dict, entries: list[dict],
                 title: str) -> list[Path]:  # fmt: skip
    """report.md, report.html and claims.json in ``out`` (each written atomically)."""
    out = Path(out)
    paths = [write_atomic(out / "report.md", render_markdown(blocks)),
             write_atomic(out / "report.html", render_html(blocks, out, title)),
             write_atomic(out / "claims.json", claims_json(meta, entries))]  # fmt: skip
    return paths
