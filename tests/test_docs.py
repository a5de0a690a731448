"""The documentation that users read stays consistent with the code and the tests."""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _assemble():
    spec = importlib.util.spec_from_file_location("assemble", ROOT / "docs/errata/assemble.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_thesis_errata_is_assembled_from_the_section_files():
    text = (ROOT / "docs/thesis-errata.md").read_text()
    assert text == _assemble().render(), "run: python docs/errata/assemble.py"


def test_every_test_the_errata_cite_exists():
    """Each `tests/...py::test_name` cited as proof names a real test function."""
    text = (ROOT / "docs/thesis-errata.md").read_text()
    cited = re.findall(r"(tests/[\w/]+\.py)::(\w+)", text)
    assert len(cited) > 20
    for path, name in cited:
        source = (ROOT / path).read_text()
        assert re.search(rf"def {name}\b", source), f"{path}::{name} is cited but missing"


def test_readme_starts_with_the_two_commands():
    head = "\n".join((ROOT / "README.md").read_text().splitlines()[:10])
    assert "make demo" in head and "make test" in head


def _links(path: Path):
    text = path.read_text()
    return re.findall(r"\]\(([^)\s]+)\)", text)


def test_relative_links_in_the_docs_resolve():
    """Every relative link of README.md and docs/ names a file that exists, and every
    anchor into the committed reproduction report is one of its anchors (so the errata,
    tracking.md and compare.md cannot point at a claim the report does not have)."""
    report = ROOT / "docs/reproduction/report.md"
    assert report.is_file(), "make it with: uam reproduce --out docs/reproduction"
    anchors = set(re.findall(r'<a id="([^"]+)"></a>', report.read_text()))
    files = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
    checked = 0
    for path in files:
        for link in _links(path):
            if re.match(r"[a-z]+:", link) or link.startswith("#"):
                continue
            target, _, anchor = link.partition("#")
            resolved = (path.parent / target).resolve()
            assert resolved.exists(), f"{path.relative_to(ROOT)}: broken link {link}"
            if anchor and resolved == report.resolve():
                assert anchor in anchors, f"{path.relative_to(ROOT)}: no anchor #{anchor}"
            checked += 1
    assert checked > 20


def test_the_committed_reproduction_report_names_its_commit_and_every_claim():
    import json

    from sim.studies.reproduce.claims import CLAIMS

    data = json.loads((ROOT / "docs/reproduction/claims.json").read_text())
    assert data["quick"] is False and re.match(r"commit [0-9a-f]{12}", data["source"])
    assert {c["id"] for c in data["claims"]} == {c.id for c in CLAIMS}
    assert all(c["verdict"] != "not evaluated" for c in data["claims"])
    assert all(c["cause"] for c in data["claims"] if c["verdict"] == "not reproduced")
