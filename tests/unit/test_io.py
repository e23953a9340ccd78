"""Atomic writes: nothing half-written, ordinary permissions."""

import os

import pytest

from iadrc.errors import ConfigError
from iadrc.io import MAX_TOML_DEPTH, atomic_write, read_toml


def test_interrupted_write_leaves_old_file(tmp_path):
    path = tmp_path / "report.html"
    path.write_text("old")
    def half_write() -> None:
        with atomic_write(path) as fh:
            fh.write("new, half")
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        half_write()
    assert path.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["report.html"]


def test_finished_write_replaces_with_umask_mode(tmp_path):
    path = tmp_path / "out.txt"
    with atomic_write(path) as fh:
        fh.write("done")
    assert path.read_text() == "done"
    umask = os.umask(0)
    os.umask(umask)
    assert path.stat().st_mode & 0o777 == 0o666 & ~umask


def _nested(depth: int) -> str:
    """``a`` holding arrays nested ``depth`` levels deep."""
    return "a = " + "[" * depth + "]" * depth + "\n"


@pytest.mark.parametrize("text", [_nested(5000), _nested(MAX_TOML_DEPTH + 1),
                                  "[" + ".".join(["t"] * 5000) + "]\nx = 1\n"],
                         ids=["arrays-5000", "arrays-limit+1", "dotted-tables-5000"])
def test_a_toml_file_nested_too_deep_names_the_file_and_the_limit(tmp_path, text):
    path = tmp_path / "deep.toml"
    path.write_text(text)
    with pytest.raises(ConfigError) as err:
        read_toml(path, "preset")
    assert str(err.value) == (f"preset = {str(path)!r} is invalid: a preset TOML file nested at "
                              f"most {MAX_TOML_DEPTH} levels deep (arrays and tables)")


def test_a_toml_file_nested_exactly_to_the_limit_is_read(tmp_path):
    path = tmp_path / "deep.toml"
    path.write_text(_nested(MAX_TOML_DEPTH))
    node = read_toml(path, "preset")["a"]
    for _ in range(MAX_TOML_DEPTH - 1):
        assert len(node) == 1
        node = node[0]
    assert node == []
