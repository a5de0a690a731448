"""`uam run --list-keys`: every --set key with its type, default and unit, and only real ones."""

from __future__ import annotations

import pytest

from sim.app.flights import flight_for
from sim.app.run import resolve_config
from sim.cli.uam import main
from sim.scenarios.keys import config_keys
from uam_pin.errors import ConfigError


def _nest(flat: dict) -> dict:
    out: dict = {}
    for key, value in flat.items():
        node = out
        *parents, leaf = key.split(".")
        for part in parents:
            node = node.setdefault(part, {})
        node[leaf] = value
    return out


@pytest.mark.parametrize(
    ("scenario", "overrides"),
    [("hover", {}), ("pick-and-place", {"controller": "dobsc"}), ("ibvs-line", {})],
)
def test_every_listed_key_set_to_its_listed_default_is_accepted(scenario, overrides):
    cfg = resolve_config(scenario, overrides, None)
    rows = config_keys(cfg)
    keys = {r.key for r in rows}
    assert {"duration", "dt", "output_rate", "initial.p_ned", "settle_time"} <= keys
    if scenario != "ibvs-line":
        assert any(k.startswith("gains.") for k in keys)
        assert any(k.startswith("controller_options.") for k in keys)
    else:
        assert "ibvs.noise" in keys and not any(k.startswith("gains.") for k in keys)
    values = {
        r.key: r.default
        for r in rows
        if not (isinstance(r.default, str) and r.type != "string")  # "tuned", "none", ...
        and r.key not in ("scenario",)
    }
    again = resolve_config(scenario, overrides, None, _nest(values))
    flight_for(again)  # every value is valid where the listing says it goes
    for r in rows:
        assert r.type and (r.unit or r.what), r


def test_a_key_that_is_not_listed_is_refused():
    with pytest.raises(ConfigError, match="unknown gain 'k_xx'"):
        flight_for(resolve_config("hover", {}, None, {"gains": {"k_xx": 1.0}}))


def test_the_cli_prints_the_table(capsys):
    assert main(["run", "hover", "--list-keys"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].split()[:4] == ["KEY", "TYPE", "DEFAULT", "UNIT"]
    duration = next(line for line in out if line.startswith("duration "))
    assert duration.split()[1:4] == ["float", "5.0", "s"]


@pytest.mark.parametrize("command", [["run"], ["model"]], ids=["run", "model"])
def test_help_names_the_vehicle_that_carries_z1_and_explains_the_disturbances(command, capsys):
    with pytest.raises(SystemExit) as exit_:
        main([*command, "--help"])
    assert exit_.value.code == 0
    text = " ".join(capsys.readouterr().out.split())  # argparse wraps at the terminal width
    assert "z1 (on --vehicle hexarotor)" in text  # --arm
    assert "hexarotor' (heavy lift, for z1)" in text or "hexarotor (heavy lift, for z1)" in text
    if command == ["run"]:
        for words in ("ch4: constant 0.2 N force and 0.2 N m torque", "ch5: constant 0.3 N",
                      "eq4.29: triangular acceleration disturbance", "eq4.30: vehicle mass",
                      "eq4.29+4.30: both"):  # fmt: skip
            assert words in text, words
