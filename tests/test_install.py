"""The package installs and runs away from its source tree: wheel, editable, Dask workers.

Each test builds from a copy of the source tree (no ``.git``, ``.venv``, ``runs``
or build leftovers) in a temporary directory, installs it into a fresh venv and
runs every command from a directory outside both trees, with ``PYTHONPATH``
unset, so nothing can come from the checkout by accident.

What a fresh venv can and cannot see:

- **Its own site-packages**: the uam-pin wheel (``uam_pin``, ``uam_pin/urdf``,
  ``controllers``, ``sim``, the ``uam`` script), or, for the editable test, the
  editable finder that setuptools writes for ``pip install -e COPY``.
- **The third-party dependencies** (pin, numpy, numba, dask, ...), taken from
  the project's own ``.venv`` to keep the cost down: one ``.pth`` line adds that
  site-packages directory to ``sys.path``, and a second line runs ``import
  cmeel_pth`` (the hook that Pinocchio's cmeel wheels install) to add the cmeel
  prefix. A directory added by a ``.pth`` line is not a site dir, so **its own
  ``.pth`` files are not processed**: the project's editable finder
  (``__editable__.uam_pin-0.1.0.pth``) never runs, and the tests check that
  ``uam_pin``, ``sim`` and ``controllers`` come from the fresh venv (or, for the
  editable install, from the copy), that ``controllers.CONTROLLERS`` is ours,
  and that the URDFs come from the wheel's ``uam_pin/urdf``. The venv's own
  site-packages comes first on ``sys.path``, so its ``uam-pin`` metadata wins.
- **Not**: the source tree (not on ``sys.path``, not the working directory),
  the user site (``PYTHONNOUSERSITE=1``), the compose cache of the user
  (``UAM_CACHE_DIR`` is a fresh folder), numba's cache of the tree (the compiled
  kernels are built again next to the installed modules).

Building needs setuptools >= 77 from the package index (pip's build isolation),
as ``make`` does. CI cost, measured on the project's 2-core machine shared with
other jobs (load 3.6-4.6): 138 s wall, 82 s CPU for the tests of this file (one
wheel build of ~15 s, one cold numba compilation of the engine's kernels in the
wheel venv, ~70 s of it, the editable install flown with ``UAM_NO_JIT=1``, one Dask
scheduler and worker). With a second cold compilation for the editable install it
was 236 s at load 4.5-5.5.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import sysconfig
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
_IGNORE = shutil.ignore_patterns(
    ".git",
    ".venv",
    "runs",
    "build",
    "dist",
    "*.egg-info",
    "__pycache__",
    ".pytest_cache",
    ".ruff_cache",
)
_TIMEOUT_S = 300

#: Printed by the venv's Python: where each of our packages comes from.
_WHERE = """
import importlib.metadata, json, os, sys, sysconfig
import controllers, sim, uam_pin
from uam_pin.paths import URDF_DIR
print(json.dumps({
    "uam_pin": uam_pin.__file__,
    "sim": sim.__file__,
    "controllers": controllers.__file__,
    "controllers_registry": sorted(controllers.CONTROLLERS),
    "urdf_dir": str(URDF_DIR),
    "purelib": sysconfig.get_paths()["purelib"],
    "editable_finders": sorted(m for m in sys.modules if m.startswith("__editable__")),
    "dist": str(importlib.metadata.distribution("uam-pin")._path),
    "suppliers": [  # every sys.path entry that holds one of our packages
        p for p in sys.path
        if any(os.path.isfile(os.path.join(p, n, "__init__.py")) for n in ("uam_pin", "sim"))
    ],
}))
"""


def _env(tmp: Path) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    env.pop("VIRTUAL_ENV", None)
    env.update(
        PYTHONNOUSERSITE="1",
        UAM_CACHE_DIR=str(tmp / "uam-cache"),
        MPLBACKEND="Agg",
        PIP_DISABLE_PIP_VERSION_CHECK="1",
    )
    return env


def _run(cmd, cwd: Path, env: dict, timeout: float = _TIMEOUT_S) -> subprocess.CompletedProcess:
    out = subprocess.run(
        [str(c) for c in cmd], cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout
    )
    assert out.returncode == 0, (
        f"{' '.join(map(str, cmd))} exited {out.returncode}\n{out.stdout[-3000:]}\n"
        f"{out.stderr[-3000:]}"
    )
    return out


def _copy_source(dst: Path) -> Path:
    shutil.copytree(ROOT, dst, ignore=_IGNORE, symlinks=True)
    return dst


def _fresh_venv(path: Path, env: dict) -> Path:
    """A venv without pip whose third-party packages are the project's (see the docstring)."""
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", path], check=True, env=env)
    python = path / "bin" / "python"
    purelib = subprocess.run(
        [python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        check=True,
        capture_output=True,
        text=True,
        env=env,
    ).stdout.strip()
    deps = sysconfig.get_paths()["purelib"]  # the project's .venv (this interpreter's)
    # 'z' sorts after the editable finder's '__editable__' .pth, which must run first.
    (Path(purelib) / "zz_uam_test_dependencies.pth").write_text(f"{deps}\nimport cmeel_pth\n")
    return python


def _pip(*args, env: dict, cwd: Path) -> str:
    out = _run([sys.executable, "-m", "pip", *args], cwd=cwd, env=env)
    return out.stdout + out.stderr


def _readme_api_example() -> str:
    text = (ROOT / "README.md").read_text()
    section = text.split("## The Python API", 1)[1]
    match = re.search(r"```python\n(.*?)```", section, re.S)
    assert match, "README.md: no python block under 'The Python API'"
    return match.group(1)


def _where(python: Path, cwd: Path, env: dict) -> dict:
    return json.loads(_run([python, "-c", _WHERE], cwd, env).stdout)


def _check_runs(python: Path, work: Path, env: dict) -> dict:
    """`uam model`, a 1 s `uam run hover` and the README's API example, from ``work``;
    returns the hover's summary."""
    uam = python.parent / "uam"
    model = _run([uam, "model"], work, env).stdout
    assert "thesis" in model and "arm_joint2" in model, model
    out = work / "hover"
    _run([uam, "run", "hover", "--duration", "1", "--out", out], work, env)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed", summary
    for name in ("result.npz", "config.toml", "replay.html"):
        assert (out / name).is_file(), name
    assert list((out / "plots").glob("*.png"))
    example = work / "api_example.py"
    example.write_text(_readme_api_example() + "\nprint('api ok', uam.n_arm, M.shape)\n")
    assert "api ok" in _run([python, example], work, env).stdout
    return summary


@pytest.fixture(scope="module")
def wheel_venv(tmp_path_factory):
    """(python, work dir, env, wheel build log) of a fresh venv holding the built wheel."""
    tmp = tmp_path_factory.mktemp("wheel")
    env = _env(tmp)
    # the venv sits inside a git repository of its own: a run must not record its commit
    git = ["git", "-c", "user.name=t", "-c", "user.email=t@t", "-c", "init.defaultBranch=x"]
    subprocess.run([*git, "init", "-q", str(tmp)], check=True)
    subprocess.run([*git, "-C", str(tmp), "commit", "-q", "--allow-empty", "-m", "x"],
                   check=True)  # fmt: skip
    src = _copy_source(tmp / "src")
    log = _pip("wheel", "--no-deps", "-v", "-w", tmp / "dist", src, env=env, cwd=tmp)
    (wheel,) = (tmp / "dist").glob("uam_pin-*.whl")
    python = _fresh_venv(tmp / "venv", env)
    _pip("--python", python, "install", "--no-deps", "--no-index", wheel, env=env, cwd=tmp)
    shutil.rmtree(src)  # nothing may come from the copy either
    work = tmp / "work"
    work.mkdir()
    return python, work, env, log


def test_wheel_installs_and_runs_outside_the_tree(wheel_venv):
    python, work, env, log = wheel_venv
    assert "project.license" not in log, "setuptools warns about project.license"
    venv = python.parent.parent
    where = _where(python, work, env)
    purelib = Path(where["purelib"])
    assert purelib.is_relative_to(venv)
    for name in ("uam_pin", "sim", "controllers"):  # generic names: they must be ours
        assert Path(where[name]).is_relative_to(purelib), (name, where[name])
    assert "geometric" in where["controllers_registry"]
    urdf_dir = Path(where["urdf_dir"])
    assert urdf_dir == purelib / "uam_pin" / "urdf"
    shipped = sorted(p.name for p in urdf_dir.iterdir())
    expected = sorted(p.name for p in (ROOT / "urdf").glob("*") if p.suffix in (".urdf", ".toml"))
    assert shipped == expected
    assert Path(where["dist"]).is_relative_to(purelib)
    assert where["editable_finders"] == []
    assert where["suppliers"] == [str(purelib)]
    summary = _check_runs(python, work, env)
    assert summary["manifest"]["git_commit"] is None  # not the enclosing repository's
    assert summary["manifest"]["versions"]["uam-pin"] == "0.1.0"


def test_editable_install_runs_outside_the_tree(tmp_path):
    """``pip install -e`` (what ``make`` does): the URDFs come from the source tree.

    With ``UAM_NO_JIT=1``: what this test adds to the wheel test is where the packages
    and the URDFs are found; a cold numba compilation of the engine (which the wheel
    and the Dask tests do from an installed tree) would add ~60-100 s under load."""
    env = {**_env(tmp_path), "UAM_NO_JIT": "1"}
    src = _copy_source(tmp_path / "src")
    python = _fresh_venv(tmp_path / "venv", env)
    _pip("--python", python, "install", "--no-deps", "-e", src, env=env, cwd=tmp_path)
    work = tmp_path / "work"
    work.mkdir()
    where = _where(python, work, env)
    for name in ("uam_pin", "sim", "controllers"):
        assert Path(where[name]).is_relative_to(src), (name, where[name])
    assert "geometric" in where["controllers_registry"]
    assert Path(where["urdf_dir"]) == src / "urdf"
    assert where["editable_finders"], "the editable finder did not run"
    _check_runs(python, work, env)


def test_pyproject_lists_every_package_of_the_tree():
    """The wheel's packages are listed by hand (see pyproject.toml): none may be missing."""
    import tomllib

    setuptools_cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(setuptools_cfg["packages"])
    found = {
        ".".join(init.parent.relative_to(ROOT).parts)
        for top in ("uam_pin", "controllers", "sim")
        for init in (ROOT / top).rglob("__init__.py")
    }
    missing = sorted(found - listed)
    assert not missing, f"pyproject.toml [tool.setuptools] packages lacks {missing}"
    assert setuptools_cfg["package-dir"] == {"uam_pin.urdf": "urdf"}
    assert listed - found == {"uam_pin.urdf"}


def _start(cmd, cwd: Path, env: dict, log: Path) -> subprocess.Popen:
    return subprocess.Popen(
        [str(c) for c in cmd],
        cwd=cwd,
        env=env,
        stdout=log.open("w"),
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


_SWEEP_SPEC = """
[sweep]
name = "wheel-dask"
scenario = "hover"
controller = "geometric"
seed = 1
samples = 2

[base]
duration = 0.5
output_rate = 50.0

[random]
"initial.p_ned_offset" = { uniform = [-0.1, 0.1] }
"""


def test_dask_sweep_on_workers_that_have_only_the_wheel(wheel_venv):
    """A scheduler and a worker from the wheel venv; the driver is this checkout's ``uam``."""
    from distributed import Client

    python, work, env, _ = wheel_venv
    dask_dir = work / "dask"
    dask_dir.mkdir()
    scheduler_file = dask_dir / "scheduler.json"
    scheduler = _start(
        [python, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port", "0",
         "--no-dashboard", "--scheduler-file", scheduler_file],
        dask_dir, env, dask_dir / "scheduler.log",
    )  # fmt: skip
    worker = None
    try:
        deadline = time.monotonic() + 60
        while not scheduler_file.is_file() and time.monotonic() < deadline:
            assert scheduler.poll() is None, (dask_dir / "scheduler.log").read_text()
            time.sleep(0.2)
        address = json.loads(scheduler_file.read_text())["address"]
        worker = _start(
            [python, "-m", "distributed.cli.dask_worker", "--scheduler-file", scheduler_file,
             "--nthreads", "1", "--no-nanny", "--no-dashboard", "--local-directory", dask_dir],
            dask_dir, env, dask_dir / "worker.log",
        )  # fmt: skip
        with Client(address, timeout=60) as client:
            client.wait_for_workers(1, timeout=60)
            # eval (a builtin, pickled by name) runs on the worker: where its sim comes from.
            sim_file = client.submit(eval, "__import__('sim').__file__", pure=False).result()
        assert Path(sim_file).is_relative_to(python.parent.parent), sim_file

        spec = work / "sweep.toml"
        spec.write_text(_SWEEP_SPEC)
        out = work / "sweep-out"
        uam = Path(sys.executable).parent / "uam"  # the driver: this checkout's install
        _run([uam, "sweep", spec, "--out", out, "--scheduler", address, "--quiet"], work, env)
        records = [json.loads(p.read_text()) for p in sorted(out.glob("cases/*/case.json"))]
        assert [r["status"] for r in records] == ["completed", "completed"], records
        assert {r["pid"] for r in records} == {worker.pid}  # the wheel worker ran them
        assert (out / "report.md").is_file()
    finally:
        if worker is not None:
            _stop(worker)
        _stop(scheduler)


@pytest.mark.skipif(not (ROOT / ".git").exists(), reason="not a git checkout")
def test_a_run_from_the_checkout_records_its_commit():
    from sim.io.run_folder import manifest

    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True,
                          text=True, check=True).stdout.strip()  # fmt: skip
    assert manifest("", "", 0)["git_commit"] == head
