"""The kernel cache is keyed by every kernel source, not by one file's timestamp."""

from __future__ import annotations

from uam_pin.jit import kernel_source_hash


def _tree(root, helper: str, other: str) -> None:
    for pkg in ("uam_pin", "controllers", "sim"):
        (root / pkg).mkdir(parents=True, exist_ok=True)
    (root / "uam_pin" / "helpers.py").write_text(f"from uam_pin.jit import njit\n{helper}\n")
    (root / "controllers" / "law.py").write_text("from uam_pin.jit import njit\nx = 1\n")
    (root / "sim" / "cli.py").write_text(other)


def test_an_edit_to_a_helper_in_another_file_changes_the_cache_key(tmp_path):
    _tree(tmp_path, "y = 1", "print('a')\n")
    before = kernel_source_hash(tmp_path, "0.68")
    _tree(tmp_path, "y = 2", "print('a')\n")  # the helper a law calls changed
    assert kernel_source_hash(tmp_path, "0.68") != before


def test_modules_without_kernels_and_the_numba_version():
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as d:
        root = Path(d)
        _tree(root, "y = 1", "print('a')\n")
        key = kernel_source_hash(root, "0.68")
        _tree(root, "y = 1", "print('b')\n")  # no kernel there: the same compiled code
        assert kernel_source_hash(root, "0.68") == key
        assert kernel_source_hash(root, "0.69") != key
