"""`uam sweep` refuses what it cannot do well, in one line, before it writes (issue 15)."""

from __future__ import annotations

import time

import pytest

from sim.cli.uam import main

SPEC = """
[sweep]
name = "{name}"
scenario = "hover"
controller = "geometric"
seed = 1
samples = {samples}

[base]
duration = 0.3
"""


def _spec(tmp_path, name="bad", samples=2, extra=""):
    path = tmp_path / "spec.toml"
    path.write_text(SPEC.format(name=name, samples=samples) + extra)
    return path


def _error(capsys) -> str:
    err = capsys.readouterr().err
    assert err.startswith("uam: error: ") and err.count("\n") == 1, err
    return err


@pytest.mark.parametrize(
    ("spec_kw", "args", "words"),
    [
        ({}, ["--duration", "0"], ["[base] of geometric: duration", "got 0"]),
        ({"name": "x/../../escaped"}, [], ["sweep.name: 'x/../../escaped'", "no '/'"]),
        ({"samples": 100_000_000}, ["--dry-run"], ["100000000 cases", "more than 1000000"]),
        # every case was an error row in a written sweep folder before
        ({}, ["--duration", "1e9"], ["spec.toml: duration = 1e+09 s", "TiB in memory"]),
        # every case failed the criterion, quietly, before
        ({"extra": "\n[success]\nfinal_error_m = 0.1\n"}, [],
         ["success.final_error_m: not a metric of a run", "final_position_error_m"]),
    ],
    ids=["duration-0", "escaping-name", "huge-dry-run", "recording-too-large", "unknown-metric"],
)
def test_a_bad_spec_is_refused_before_anything_is_written(tmp_path, capsys, spec_kw, args, words):
    out = tmp_path / "out"
    assert main(["sweep", str(_spec(tmp_path, **spec_kw)), "--out", str(out), *args]) == 2
    err = _error(capsys)
    for word in words:
        assert word in err, err
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["spec.toml"]


def test_a_dry_run_prints_its_cases(tmp_path, capsys):
    assert main(["sweep", str(_spec(tmp_path, samples=3)), "--dry-run"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 4 and lines[-1] == "3 cases"


def test_an_unreachable_scheduler_is_one_line_after_a_bounded_wait(tmp_path, capsys):
    out = tmp_path / "out"
    started = time.monotonic()
    rc = main(["sweep", str(_spec(tmp_path)), "--out", str(out), "--scheduler",
               "tcp://127.0.0.1:9", "--scheduler-timeout", "1"])  # fmt: skip
    assert rc == 2 and time.monotonic() - started < 15
    err = _error(capsys)
    assert "--scheduler tcp://127.0.0.1:9: no Dask scheduler answered within 1 s" in err
    assert not out.exists()


def test_a_sweep_whose_every_case_errors_exits_non_zero(tmp_path, capsys):
    extra = '\n[controllers.geometric.random]\n"controller_options.bogus" = { uniform = [0, 1] }\n'
    out = tmp_path / "out"
    rc = main(["sweep", str(_spec(tmp_path, extra=extra)), "--out", str(out), "--workers", "0",
               "--quiet"])  # fmt: skip
    assert rc == 1
    err = capsys.readouterr().err
    assert "every case failed (2 error/failed/lost)" in err and "unknown option 'bogus'" in err
    assert (out / "report.md").is_file()


@pytest.mark.parametrize("command", ["sweep", "compare"])
def test_an_out_that_is_a_file_is_one_line_naming_it(tmp_path, capsys, command):
    """Before: 'cannot write to OUT (File exists)' for a sweep; the file stays as it was."""
    out = tmp_path / "notes.txt"
    out.write_text("keep me")
    if command == "sweep":
        args = [str(_spec(tmp_path)), "--workers", "0"]
    else:
        args = ["hover", "--controllers", "geometric", "--duration", "0.3", "--no-plots"]
    assert main([command, *args, "--out", str(out), "--quiet"]) == 2
    assert f"--out: {out} is a file, not a folder" in _error(capsys)
    assert out.read_text() == "keep me"
