"""Every child process ends with ``uam``, on SIGINT and SIGTERM; Ctrl-C is one line (issue 15).

Each test starts ``uam`` as a subprocess (``python -m sim.cli``, what the ``uam``
script runs), lists its descendants through ``/proc``, signals it, and checks the
exit code (128 + the signal), the one line it prints, the folder it leaves, and
that no descendant survives: the sweep's forkserver and workers, and the meshcat
bridge of ``uam replay`` (which runs in a session of its own). With SIGKILL the
parent cannot clean up: its children must notice on their own.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc")


def _default_sigint() -> None:
    """In the child before exec: SIGINT as a terminal gives it. A shell's background job
    (``pytest &``) ignores SIGINT, and an ignored signal stays ignored across exec."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _uam(*args, **kw) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.Popen([sys.executable, "-m", "sim.cli", *args], cwd=ROOT, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_default_sigint, **kw)  # fmt: skip


def _descendants(pid: int) -> list[int]:
    children: dict[int, list[int]] = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            ppid = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
        except (OSError, IndexError, ValueError):
            continue
        children.setdefault(ppid, []).append(int(entry.name))
    out, stack = [], [pid]
    while stack:
        for child in children.get(stack.pop(), []):
            out.append(child)
            stack.append(child)
    return out


def _alive(pids: list[int]) -> list[int]:
    """The pids that still run (a zombie waiting for its parent counts as ended)."""
    out = []
    for pid in pids:
        try:
            state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if state != "Z":
            out.append(pid)
    return out


def _wait_gone(pids: list[int], timeout_s: float) -> list[int]:
    deadline = time.monotonic() + timeout_s
    while _alive(pids) and time.monotonic() < deadline:
        time.sleep(0.2)
    return _alive(pids)


def _wait_for(predicate, proc: subprocess.Popen, timeout_s: float = 120.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.05)


def _kill_all(proc: subprocess.Popen, pids: list[int]) -> None:
    for pid in [proc.pid, *_alive(pids)]:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    proc.communicate()


SPEC = """
[sweep]
name = "signals"
scenario = "hover"
controller = "geometric"
seed = 1
samples = 6

[base]
duration = 2.0
output_rate = 50.0
"""


@pytest.mark.parametrize(
    ("signum", "group"),
    [(signal.SIGINT, True), (signal.SIGTERM, False)],
    ids=["Ctrl-C to the process group", "SIGTERM to uam alone"],
)
def test_a_signalled_sweep_stops_its_workers_and_records_the_cases_it_ran(
    tmp_path, signum, group
):
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC)
    out = tmp_path / "sweep"
    # --batch-size 1: six batches, so that both workers run (one batch of six would
    # keep one worker busy and the other never started)
    proc = _uam("sweep", str(spec), "--out", str(out), "--workers", "2", "--quiet",
                "--batch-size", "1", start_new_session=True)  # fmt: skip
    kids: list[int] = []
    try:
        _wait_for(lambda: list(out.glob("cases/*/case.json")), proc)
        kids = _descendants(proc.pid)
        assert len(kids) >= 3  # forkserver, two workers (and the resource tracker)
        if group:  # what a terminal does: every process of the foreground job
            os.killpg(proc.pid, signum)
        else:
            proc.send_signal(signum)
        _, err = proc.communicate(timeout=90)
        assert proc.returncode == 128 + signum, err
        assert "Traceback" not in err, err
        assert f"{signal.Signals(signum).name}: the sweep stopped" in err
        assert _wait_gone(kids, 10.0) == []
    finally:
        if proc.poll() is None or _alive(kids):
            _kill_all(proc, kids)
    recorded = [json.loads(p.read_text()) for p in out.glob("cases/*/case.json")]
    assert recorded and all(r["status"] == "completed" for r in recorded)
    for folder in (out / "cases").iterdir():  # a case stopped midway: a valid, marked run
        if not (folder / "case.json").exists():
            summary = json.loads((folder / "summary.json").read_text())
            assert summary["status"] == "interrupted"
    # the same command resumes: only the cases not recorded run
    again = _uam("sweep", str(spec), "--out", str(out), "--workers", "2", "--quiet")
    text, err = again.communicate(timeout=120)
    assert again.returncode == 0, err
    assert f"({6 - len(recorded)} run, {len(recorded)} already recorded)" in text


def test_the_workers_of_a_killed_sweep_end_on_their_own(tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC)
    out = tmp_path / "sweep"
    proc = _uam("sweep", str(spec), "--out", str(out), "--workers", "2", "--quiet",
                stdin=subprocess.DEVNULL)  # fmt: skip
    kids: list[int] = []
    try:
        _wait_for(lambda: list(out.glob("cases/*/case.json")), proc)
        kids = _descendants(proc.pid)
        proc.kill()
        proc.wait()
        assert _wait_gone(kids, 20.0) == []  # 1 s to notice, <= 5 s to finish a case
    finally:
        _kill_all(proc, kids)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("replay") / "run"
    proc = _uam("run", "hover", "--duration", "0.5", "--out", str(out), "--quiet",
                "--no-plots", "--no-replay")  # fmt: skip
    proc.communicate(timeout=120)
    assert proc.returncode == 0
    return out


@pytest.mark.parametrize(
    ("signum", "code"),
    [(signal.SIGINT, 0), (signal.SIGTERM, 143), (signal.SIGKILL, -9)],
    ids=["SIGINT", "SIGTERM", "SIGKILL"],
)
def test_the_meshcat_bridge_of_uam_replay_ends_with_it(run_dir, signum, code):
    """SIGINT is how `uam replay` is meant to end (exit 0); SIGTERM exits 143; after
    SIGKILL the bridge, in a session of its own, notices that its parent is gone."""
    proc = _uam("replay", str(run_dir), "--port", "7350")
    kids: list[int] = []
    try:
        line = proc.stdout.readline()
        assert "open http://127.0.0.1:" in line, (line, proc.stderr.read())
        kids = _descendants(proc.pid)
        assert kids, "no bridge process"
        proc.send_signal(signum)
        proc.communicate(timeout=30)
        assert proc.returncode == code
        assert _wait_gone(kids, 5.0) == []
    finally:
        _kill_all(proc, kids)


@pytest.mark.parametrize(
    ("signum", "line"),
    [(signal.SIGINT, "uam: interrupted\n"), (signal.SIGTERM, "uam: terminated\n")],
    ids=["SIGINT", "SIGTERM"],
)
def test_a_signal_while_uam_imports_is_one_line(tmp_path, signum, line):
    """0.1-0.5 s after the start `uam` is importing its libraries (about 1.5 s); before,
    Ctrl-C there printed a KeyboardInterrupt traceback. A signal that lands before Python
    runs (killed by it) or after the imports (a run folder exists) missed the window: the
    next delay is tried."""
    for attempt, delay in enumerate((0.3, 0.2, 0.5, 0.1, 0.4)):
        out = tmp_path / f"run{attempt}"
        proc = _uam("run", "hover", "--out", str(out), "--quiet")
        time.sleep(delay)
        proc.send_signal(signum)
        _, err = proc.communicate(timeout=60)
        if out.exists() or proc.returncode == -signum:
            continue
        assert (proc.returncode, err) == (128 + signum, line)
        return
    pytest.fail("no signal landed while uam imported (the machine too loaded?)")


def test_ctrl_c_while_the_plots_are_written_keeps_a_valid_summary(tmp_path):
    """Two SIGINTs once summary.json lists the pending outputs: the plots in progress are
    finished, the replay is skipped, and summary.json says it is missing. Signals that
    land after the last output (this process was descheduled for the ~1 s of plotting)
    must leave a complete folder; then the test tries again, up to three times."""
    for attempt in range(3):
        out = tmp_path / f"run{attempt}"
        proc = _uam("run", "hover", "--duration", "2", "--out", str(out), "--quiet")

        def pending(out=out):
            try:
                return "outputs_pending" in json.loads((out / "summary.json").read_text())
            except (OSError, ValueError):
                return False

        _wait_for(pending, proc)
        proc.send_signal(signal.SIGINT)
        time.sleep(0.05)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
        assert proc.returncode == 130 and "Traceback" not in err, err
        summary = json.loads((out / "summary.json").read_text())
        assert summary["status"] == "completed"  # the flight was over
        assert "plots_error" not in summary["extras"], summary["extras"]
        if "outputs_pending" not in summary:  # too late: every output is there
            assert len(summary["extras"]["plots"]) > 0 and (out / "replay.html").is_file()
            continue
        assert summary["outputs_pending"] in (["replay"], ["plots", "replay"])
        assert not (out / "replay.html").exists()
        show = _uam("show", str(out))
        text, _ = show.communicate(timeout=60)
        assert "missing     " + ", ".join(summary["outputs_pending"]) in text
        return
    pytest.fail("the signals landed after the outputs three times (the machine too loaded?)")


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signalled_comparison_stops_its_workers_and_keeps_its_table(tmp_path, signum):
    out = tmp_path / "cmp"
    # --jobs 2: two batches (geometric + udbsc, dobsc), in two worker processes
    proc = _uam("compare", "hover", "--controllers", "geometric,dobsc,udbsc", "--duration",
                "300", "--jobs", "2", "--out", str(out), "--no-plots", "--quiet")  # fmt: skip
    kids: list[int] = []
    try:
        _wait_for(lambda: len(list(out.glob("*/config.toml"))) == 3, proc)
        time.sleep(0.5)
        kids = _descendants(proc.pid)
        assert len(kids) >= 2
        proc.send_signal(signum)
        _, err = proc.communicate(timeout=90)
        assert proc.returncode == 128 + signum and "Traceback" not in err, err
        assert _wait_gone(kids, 10.0) == []
    finally:
        if proc.poll() is None or _alive(kids):
            _kill_all(proc, kids)
    table = (out / "comparison.md").read_text()
    assert table.count("interrupted") >= 3  # every batch stopped midway
    for case in ("geometric", "dobsc", "udbsc"):
        summary = json.loads((out / case / "summary.json").read_text())
        assert summary["status"] == "interrupted"
