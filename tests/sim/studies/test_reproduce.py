"""`uam reproduce --quick --only ch4` end to end: every Ch. 4 claim judged, a self-contained
report, and the cache reused.

CI cost: the quick Ch. 4 set is 27 runs (IOABSC on the figure-8, pick and place and the
eq. 4.29/4.30 variants as printed and as flown, 20-35 s each, and the nominal-plant runs):
about 70 CPU-s on this project's 2-core machine, run once per session (module fixture);
the second call reads every run from the cache.
"""

from __future__ import annotations

import json
import re

import pytest

from sim.cli.uam import main
from sim.studies.reproduce.claims import claims_for
from sim.studies.reproduce.verdict import VERDICTS


@pytest.fixture(scope="module")
def quick_ch4(tmp_path_factory):
    base = tmp_path_factory.mktemp("reproduce")
    out, cache = base / "report", base / "cache"
    args = ["reproduce", "--quick", "--only", "ch4", "--out", str(out), "--cache", str(cache),
            "--jobs", "2", "--quiet"]
    assert main(args) == 0
    return out, cache, args


def test_every_ch4_claim_has_a_verdict(quick_ch4):
    out, _, _ = quick_ch4
    data = json.loads((out / "claims.json").read_text())
    assert data["quick"] is True and data["chapters"] == ["ch4"]
    got = {c["id"]: c for c in data["claims"]}
    assert set(got) == {c.id for c in claims_for(["ch4"])}
    for c in got.values():
        assert c["verdict"] in VERDICTS[:3], (c["id"], c["verdict"])  # never "not evaluated"
        assert c["measured"]["quick"] is True or c["kind"] in ("analysis", "diagnostic")
        assert {"thesis_value", "tolerance", "experiments", "verdict_reason"} <= set(c)
        if c["verdict"] == "reproduced with deviation":
            assert c["errata"] and c["errata"]["path"].startswith("docs/"), c["id"]
        if c["verdict"] == "not reproduced":  # with its measured cause
            assert c["cause"] and "Cause: " in c["verdict_reason"], c["id"]
    # the thesis scenario flies the thesis's controller as printed: IOABSC tracks the figure-8
    small = got["ch4.fig8_fixed.pos_err_small_bound"]["measured"]["printed"]["value"]
    assert 0.0 < small < 0.1


def test_the_report_is_self_contained_and_says_what_it_ran(quick_ch4):
    out, _, _ = quick_ch4
    md = (out / "report.md").read_text()
    assert "uam reproduce --quick --only ch4" in md and "## Chapter 4" in md
    assert "[ours]" in md and "ch4.pnp.cube_picked_and_placed" in md
    html = (out / "report.html").read_text()
    assert html.count("data:image/png;base64,") >= 4
    assert not re.search(r"""(src|href)=["']?(https?:|//)""", html)
    assert "<script" not in html and "<link" not in html
    figs = sorted(p.name for p in (out / "figures").glob("*.png"))
    assert "fig.ch4.fig8_fixed.png" in figs and "fig.ch4.pnp.png" in figs


def test_a_second_run_reads_every_run_from_the_cache(quick_ch4, capsys):
    out, cache, args = quick_ch4
    n_entries = len(list(cache.glob("*.npz")))
    assert n_entries >= 20
    assert main([a for a in args if a != "--quiet"]) == 0
    assert "0 run(s) to simulate" in capsys.readouterr().out
    assert len(list(cache.glob("*.npz"))) == n_entries
