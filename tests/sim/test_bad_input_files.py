"""A file argument that is a folder or not text is one clear error line (issue 15).

Before: ``uam run --config DIR`` and ``uam sweep DIR`` raised IsADirectoryError,
and a binary file given as --config, sweep spec, --arm or --vehicle raised
UnicodeDecodeError tracebacks. Each must be exit 2, one ``uam: error:`` line that
names the file, and nothing written.
"""

from __future__ import annotations

import pytest

from sim.cli.uam import main

#: Not UTF-8 (an ELF header and a lone continuation byte).
BINARY = b"\x7fELF\x02\x01\x01\x00" + bytes(range(128, 256))


@pytest.fixture
def files(tmp_path):
    folder = tmp_path / "folder.toml"
    folder.mkdir()
    binary = tmp_path / "binary"
    binary.write_bytes(BINARY)
    urdf = tmp_path / "binary.urdf"
    urdf.write_bytes(BINARY)
    arm_dir = tmp_path / "arm"
    arm_dir.mkdir()
    return {"dir": folder, "bin": binary, "urdf": urdf, "armdir": arm_dir}


RUN = ["--out", "{out}", "--quiet", "--no-plots", "--no-replay"]


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (
            ["run", "hover", "--config", "{dir}", *RUN],
            ["--config: file {dir} is a folder; give a .toml file"],
        ),
        (["run", "hover", "--config", "{bin}", *RUN], ["{bin}: not valid TOML (not UTF-8 text"]),
        (["sweep", "{dir}", "--out", "{out}"], ["sweep spec {dir} is a folder"]),
        (["sweep", "{bin}", "--dry-run"], ["{bin}: not valid TOML (not UTF-8 text"]),
        (["run", "hover", "--arm", "{urdf}", *RUN], ["{urdf}: cannot read the arm URDF", "utf-8"]),
        (
            ["run", "hover", "--arm", "{armdir}", *RUN],
            ["arm: {armdir} is a folder; give the arm's .urdf file"],
        ),
        (["model", "--vehicle", "{urdf}"], ["{urdf}: cannot read the URDF", "utf-8"]),
    ],
    ids=[
        "config-dir",
        "config-binary",
        "sweep-dir",
        "sweep-binary",
        "arm-binary",
        "arm-dir",
        "vehicle-binary",
    ],  # fmt: skip
)
def test_a_folder_or_binary_file_is_one_clear_error(tmp_path, files, capsys, args, words):
    out = tmp_path / "out"
    paths = {**files, "out": out}
    rc = main([a.format(**paths) for a in args])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert err.startswith("uam: error: ") and err.count("\n") == 1, err
    for word in words:
        assert word.format(**paths) in err, (word, err)
    assert not out.exists()
