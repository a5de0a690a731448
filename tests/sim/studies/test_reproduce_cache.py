"""The run cache of `uam reproduce`: keys follow the config and the sources a run executes."""

from __future__ import annotations

import numpy as np

from sim.studies.reproduce.cache import RunCache, RunData, module_closure, run_key
from sim.studies.reproduce.experiments import all_runs
from sim.studies.reproduce.runs import prepare


def test_a_run_depends_on_its_controller_and_the_engine_not_on_other_controllers():
    mods = module_closure(["sim.app.batch", "controllers.ioabsc"])
    assert {"controllers.ioabsc", "sim.plants.uam", "sim.core.loop", "uam_pin.model"} <= set(mods)
    assert not {"controllers.absc", "controllers.akbsc", "controllers.dobsc",
                "sim.studies.compare", "sim.viz.replay"} & set(mods)  # fmt: skip
    nominal = module_closure(["sim.plants.rigid", "controllers.absc"])
    assert "controllers.absc" in nominal and "controllers.ioabsc" not in nominal


def test_the_key_changes_with_the_config_and_the_sources():
    k1, _ = run_key("a", ["sim.app.batch", "controllers.ioabsc"])
    assert k1 == run_key("a", ["sim.app.batch", "controllers.ioabsc"])[0]
    assert k1 != run_key("b", ["sim.app.batch", "controllers.ioabsc"])[0]
    assert k1 != run_key("a", ["sim.app.batch", "controllers.absc"])[0]


def test_equal_resolved_configs_share_a_key():
    """Sec. 5.6's flown IOABSC case is Ch. 4's flown moving-arm run: one simulation."""
    plan = all_runs(quick=True)
    a = prepare(plan["ch4.fig8_moving.flown"])
    b = prepare(plan["ch5.cmp.flown.ch4.ioabsc"])
    c = prepare(plan["ch4.fig8_moving.printed"])
    assert a.key == b.key and a.key != c.key
    assert c.config["actuators"] == "ideal" and c.config["mode"] == "continuous"
    assert a.config["actuators"] == "rotors" and a.config["controller_options"] == {}


def test_finished_runs_round_trip_and_interrupted_ones_are_not_stored(tmp_path):
    cache = RunCache(tmp_path)
    arrays = {"t": np.linspace(0, 1, 5), "p_ned": np.ones((5, 3))}
    cache.store("k1", RunData(arrays, "completed", "", 1.0, 0.5, {"a": 1}, {"t_lost": None}),
                ["m"])
    got = cache.load("k1")
    assert got.cached and got.status == "completed" and got.config == {"a": 1}
    np.testing.assert_array_equal(got.arrays["p_ned"], arrays["p_ned"])
    cache.store("k2", RunData(arrays, "interrupted"), [])
    assert cache.load("k2") is None and not (tmp_path / "k2.npz").exists()
    (tmp_path / "k3.npz").write_bytes(b"not a zip")
    assert cache.load("k3") is None  # a damaged entry is run again
    assert RunCache(None).load("k1") is None


def _key_in(root, monkeypatch, run):
    """The key of ``run`` with the project sources read from ``root`` (fresh digests)."""
    from sim.studies.reproduce import cache as cache_mod

    monkeypatch.setattr(cache_mod, "SOURCE_ROOT", root)
    cache_mod.forget_digests()
    return prepare(run).key


def test_editing_the_docs_or_another_controller_keeps_the_key_editing_the_engine_changes_it(
    tmp_path, monkeypatch
):
    """The key reads the sources the run executes (issue 14): on a copy of the packages,
    an edited doc or an edited ABSC leave an IOABSC run's key alone; an edited IOABSC or
    engine loop change it; the key depends on the content, not on the file's time."""
    import shutil

    from sim.studies.reproduce import cache as cache_mod

    real = cache_mod.SOURCE_ROOT
    for pkg in ("uam_pin", "controllers", "sim"):
        shutil.copytree(real / pkg, tmp_path / pkg, ignore=shutil.ignore_patterns("__pycache__"))
    (tmp_path / "docs").mkdir()
    shutil.copy(real / "docs/tracking.md", tmp_path / "docs/tracking.md")
    run = all_runs(quick=True)["ch4.fig8_fixed.printed"]
    try:
        k0 = _key_in(tmp_path, monkeypatch, run)
        assert k0 == _key_in(real, monkeypatch, run)  # same sources, same key

        def edit(rel):
            path = tmp_path / rel
            path.write_text(path.read_text() + "\n# edited\n")
            return _key_in(tmp_path, monkeypatch, run)

        (tmp_path / "controllers/ioabsc.py").touch()
        assert _key_in(tmp_path, monkeypatch, run) == k0
        assert edit("docs/tracking.md") == k0
        assert edit("controllers/absc.py") == k0
        k1 = edit("controllers/ioabsc.py")
        assert k1 != k0
        assert edit("sim/core/loop.py") not in (k0, k1)
    finally:
        cache_mod.forget_digests()
