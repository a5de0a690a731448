"""controller_options are checked against each controller's declared options (issue 15).

Before, an unknown option or a value of the wrong type reached the constructor
and ended in a TypeError or ValueError traceback. ``make_controller`` now checks
them first (``controllers.check_controller_options``) with the messages of the
gains: the controller, the option, what it must be, the known options.
"""

from __future__ import annotations

import inspect

import numpy as np
import pytest

from controllers import (
    CONTROLLERS,
    check_controller_options,
    controller_options,
    make_controller,
)
from sim.cli.uam import main
from uam_pin.errors import ConfigError

M, J = 1.8, np.diag([0.03, 0.03, 0.05])
WRONG = {  # a value of the wrong kind for each kind
    "number": "fast",
    "number or None": "none",
    "bool": 1,
    "str": 3.0,
    "callable": 2.0,
}


@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_every_controller_declares_options_and_builds_with_their_defaults(name):
    declared = controller_options(name)
    assert declared, name
    defaults = {
        key: default
        for key, (_, default) in declared.items()
        if default is not inspect.Parameter.empty and default is not None
    }
    make_controller(name, M, J, None, **defaults)  # what is declared is accepted


@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_an_unknown_option_names_the_controller_the_option_and_the_known_ones(name):
    with pytest.raises(ConfigError) as err:
        make_controller(name, M, J, None, mass_factr0=0.5)
    msg = str(err.value)
    assert msg.startswith(f"{name}: unknown option 'mass_factr0'; known: ")
    assert all(key in msg for key in controller_options(name))


@pytest.mark.parametrize(
    ("name", "key"),
    [(name, key) for name in sorted(CONTROLLERS) for key in controller_options(name)],
)
def test_a_value_of_the_wrong_kind_is_a_config_error_naming_the_option(name, key):
    kind, _ = controller_options(name)[key]
    if kind == "any":
        pytest.skip("no kind declared")
    with pytest.raises(ConfigError, match=f"^{name}: option '{key}' must be "):
        make_controller(name, M, J, None, **{key: WRONG[kind]})


def test_numbers_must_be_finite_and_not_bools():
    for bad in (float("nan"), float("inf"), True):
        with pytest.raises(ConfigError, match="'mass_factor0' must be a finite real number"):
            check_controller_options("absc", {"mass_factor0": bad})
    assert check_controller_options("absc", {"mass_factor0": np.float64(0.5), "u_min": None})


def test_the_cli_refuses_a_bad_option_before_writing_anything(tmp_path, capsys):
    out = tmp_path / "run"
    for setting, words in [
        ("controller_options.bogus=1", "absc: unknown option 'bogus'; known: "),
        ('controller_options.mass_factor0="x"', "absc: option 'mass_factor0' must be a finite"),
    ]:
        rc = main(["run", "hover", "--controller", "absc", "--set", setting, "--out", str(out),
                   "--quiet", "--no-plots", "--no-replay"])  # fmt: skip
        assert rc == 2
        assert words in capsys.readouterr().err
        assert not out.exists()
