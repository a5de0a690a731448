"""Writing the plots and the replay is announced and cheap (issue 15: 8-12 s, silent).

Measured on the project's 2-core machine (load ~2) for the 90 s pick and place:
the plots and replay.html took 3.1-3.8 s after the flight; now 1.2-1.4 s. The
savings are structural, and these tests hold them: matplotlib and the meshcat
viewer are imported while the flight runs, the viewer without pinocchio's viser
module (trimesh and scipy.spatial, ~1 s), and the figures use fixed margins
instead of ``tight_layout`` (which draws every figure twice).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from sim.cli.uam import main

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("outputs") / "run"
    assert main(["run", "hover", "--duration", "1", "--out", str(out), "--quiet", "--no-plots",
                 "--no-replay"]) == 0  # fmt: skip
    return out


def test_the_replay_does_not_import_trimesh(run_dir, tmp_path):
    code = (
        "import sys\n"
        "from sim.viz.replay import write_replay_for_run\n"
        f"write_replay_for_run({str(run_dir)!r}, {str(tmp_path / 'r.html')!r})\n"
        "print('trimesh' in sys.modules, 'pinocchio.visualize' in sys.modules)\n"
    )
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         cwd=ROOT, check=True)  # fmt: skip
    assert out.stdout.split() == ["False", "True"]
    assert (tmp_path / "r.html").stat().st_size > 100_000
    # the real viser module is still importable afterwards
    from sim.viz.scene import visualizer_class

    visualizer_class()
    from pinocchio.visualize.viser_visualizer import ViserVisualizer

    assert ViserVisualizer is not None


def test_make_plots_does_not_lay_out_twice(run_dir, tmp_path, monkeypatch):
    from matplotlib.figure import Figure

    from sim.io.plots import make_plots
    from sim.io.run_folder import load_run

    calls = []
    monkeypatch.setattr(Figure, "tight_layout", lambda self, *a, **k: calls.append(1))
    _, arrays, _, _ = load_run(run_dir, with_uam=False)
    paths = make_plots(arrays, tmp_path / "plots", "t")
    assert len(paths) == 6 and calls == []


def test_uam_run_says_what_it_writes_after_the_progress_bar(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", "hover", "--duration", "0.5", "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert f"writing plots/ and replay.html into {out} ..." in err
