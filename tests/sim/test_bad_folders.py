"""Broken run folders and unwritable outputs give one clear error line (issue 15).

Before: ``uam show`` / ``uam replay`` on a truncated result.npz or a summary.json
that is not JSON raised BadZipFile / JSONDecodeError tracebacks; ``replay --html
/proc/x.html`` and ``model --save /proc/x.urdf`` raised OSError tracebacks, and
``model --save DIR`` left a stray temporary file.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from sim.cli.uam import main


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("good") / "run"
    assert main(["run", "hover", "--duration", "0.3", "--out", str(out), "--quiet",
                 "--no-plots", "--no-replay"]) == 0  # fmt: skip
    return out


def _broken(run_dir, tmp_path, name, text):
    bad = tmp_path / "bad"
    shutil.copytree(run_dir, bad)
    (bad / name).write_bytes(text if isinstance(text, bytes) else text.encode())
    return bad


def _one_error_line(capsys) -> str:
    err = capsys.readouterr().err
    assert err.startswith("uam: error: ") and err.count("\n") == 1, err
    return err


@pytest.mark.parametrize(
    ("name", "mangle", "words"),
    [
        ("result.npz", lambda b: b[:500], ["result.npz: cannot be read as a NumPy", "corrupt"]),
        ("summary.json", lambda b: b[:40], ["summary.json: cannot be read as JSON"]),
        ("summary.json", lambda b: b"[1, 2]", ["summary.json: not a run summary"]),
        ("config.toml", lambda b: b"scenario = ", ["config.toml: cannot be read as TOML"]),
    ],
    ids=["truncated-npz", "truncated-json", "json-list", "bad-toml"],
)
@pytest.mark.parametrize("command", ["show", "replay-html"])
def test_a_broken_file_in_a_run_folder_is_one_clear_error(
    run_dir, tmp_path, capsys, name, mangle, words, command
):
    bad = _broken(run_dir, tmp_path, name, mangle((run_dir / name).read_bytes()))
    args = ["show", str(bad)] if command == "show" else [
        "replay", str(bad), "--html", str(tmp_path / "r.html")]  # fmt: skip
    assert main(args) == 2
    err = _one_error_line(capsys)
    assert str(bad / name) in err
    for word in words:
        assert word in err


@pytest.mark.parametrize(
    "args",
    [["replay", "RUN", "--html", "/proc/x.html"], ["model", "--save", "/proc/x.urdf"]],
    ids=["replay-html", "model-save"],
)
def test_an_unwritable_output_is_one_clear_error(run_dir, capsys, args):
    args = [str(run_dir) if a == "RUN" else a for a in args]
    assert main(args) == 2
    err = _one_error_line(capsys)
    assert "/proc/x." in err and "cannot write it" in err


def test_model_save_to_a_folder_is_refused_and_leaves_no_temporary_file(tmp_path, capsys):
    folder = tmp_path / "DIR"
    folder.mkdir()
    assert main(["model", "--save", str(folder)]) == 2
    assert "is a folder, not a file" in _one_error_line(capsys)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["DIR"]
    assert not list(folder.iterdir())


def test_show_says_which_outputs_are_missing(run_dir, tmp_path, capsys):
    summary = json.loads((run_dir / "summary.json").read_text())
    bad = _broken(run_dir, tmp_path, "summary.json",
                  json.dumps({**summary, "outputs_pending": ["plots", "replay"]}))  # fmt: skip
    capsys.readouterr()
    assert main(["show", str(bad)]) == 0
    out = capsys.readouterr().out
    assert "missing     plots, replay: not written" in out


@pytest.mark.parametrize(
    ("name", "text", "words"),
    [
        ("result.npz", b"PK\x03\x04 truncated", "result.npz: cannot be read as a NumPy"),
        ("summary.json", b'{"status": "compl', "summary.json: cannot be read as JSON"),
    ],
    ids=["truncated-npz", "truncated-json"],
)
def test_uam_replay_on_a_broken_folder_is_one_line_and_starts_no_server(
    run_dir, tmp_path, name, text, words
):
    """The live replay (no --html) refuses before it starts its meshcat bridge: a
    subprocess, so that a replay that did start would time out instead of hanging."""
    bad = _broken(run_dir, tmp_path, name, text)
    root = Path(__file__).resolve().parents[2]
    proc = subprocess.run([sys.executable, "-m", "sim.cli", "replay", str(bad), "--port", "7351"],
                          cwd=root, env={**os.environ, "PYTHONPATH": str(root)},
                          capture_output=True, text=True, timeout=60)  # fmt: skip
    assert proc.returncode == 2 and proc.stdout == "", (proc.stdout, proc.stderr)
    assert proc.stderr.startswith(f"uam: error: {bad / name}: {words.split(': ', 1)[1]}")
    assert proc.stderr.count("\n") == 1, proc.stderr


@pytest.mark.parametrize("command", ["model", "replay-html"])
def test_a_path_ending_in_a_slash_is_refused_and_nothing_is_written(run_dir, tmp_path, capsys,
                                                                    command):  # fmt: skip
    """Before: `uam model --save new/` wrote a file named 'new'."""
    target = f"{tmp_path}/new/"
    args = ["model", "--save", target] if command == "model" else [
        "replay", str(run_dir), "--html", target]  # fmt: skip
    assert main(args) == 2
    assert f"{target}: names a folder, not a file" in _one_error_line(capsys)
    assert list(tmp_path.iterdir()) == []
