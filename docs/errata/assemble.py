"""Assemble docs/thesis-errata.md from the section files in docs/errata/ (run after editing)."""

from pathlib import Path

HERE = Path(__file__).resolve().parent
ORDER = ["model", "actuators", "scenarios", "ch3", "ch4", "ch5", "compare"]
HEADER = """# Thesis errata

The thesis (`../shared/thesis/`) was typed by hand; some printed formulas have wrong
signs, indices or missing terms. Nothing in uam-pin copies a formula blindly: every
law and term was derived again, verified numerically, and each correction below names
the test that proves it. Each section also lists what was checked and **confirmed as
printed**. Entries read `eq. X.Y: printed ..., correct ..., proven by tests/...`.

This file is assembled from `docs/errata/*.md` by `python docs/errata/assemble.py`.

Sections: {toc}
"""


def render() -> str:
    """The text of docs/thesis-errata.md."""
    parts, toc = [], []
    for name in ORDER:
        text = (HERE / f"{name}.md").read_text().strip()
        title, _, body = text.partition("\n")
        title = title.lstrip("# ").strip()
        toc.append(f"[{title}](#{name})")
        body = "\n".join("#" + line if line.startswith("#") else line for line in body.splitlines())
        body = body.replace("](../", "](")  # links relative to docs/errata/ -> to docs/
        parts.append(f'<a id="{name}"></a>\n\n## {title}\n{body}\n')
    return HEADER.format(toc=" · ".join(toc)) + "\n" + "\n".join(parts)


def main() -> None:
    (HERE.parent / "thesis-errata.md").write_text(render())


if __name__ == "__main__":
    main()
