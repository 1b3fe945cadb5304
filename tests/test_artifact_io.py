"""The atomic artifact writer (boostnet.artifact_io), tested directly (issue #21).

A write goes to a temporary file in the destination folder and is moved into place: a writer that
fails half-way leaves the previous file byte for byte, and no temporary file behind. The half-way
failure is real: ``write_npz`` converts each member while the zip is being written, so an object
that fails (or watches the folder) inside ``__array__`` interrupts the writer mid-file.
"""

from __future__ import annotations

import json
import os
import stat

import numpy as np
import pytest

from boostnet import artifact_io
from boostnet.errors import ConfigError

from .stagehelp import is_fifo, make_fifo


class Boom(Exception):
    pass


class Member:
    """An array-like member of an npz: runs ``hook`` when the writer converts it (mid-write)."""

    def __init__(self, hook):
        self.hook = hook

    def __array__(self, dtype=None, copy=None):
        return self.hook()


def _old_npz(path):
    artifact_io.write_npz({"a": np.arange(5.0)}, path)
    return path.read_bytes()


def _entries(folder):
    return sorted(p.name for p in folder.iterdir())


def test_writer_failing_half_way_keeps_the_old_file_and_no_temp(tmp_path):
    path = tmp_path / "w.npz"
    old = _old_npz(path)
    seen = {}

    def fail():
        # member "a" is already in the zip: the new file is half-written at this point
        seen["dest"] = path.read_bytes()
        seen["entries"] = _entries(tmp_path)
        raise Boom

    with pytest.raises(Boom):
        artifact_io.write_npz({"a": np.zeros(1000), "b": Member(fail)}, path)
    assert seen["dest"] == old  # the destination is untouched while writing
    assert len(seen["entries"]) == 2  # the write goes to a second file ...
    tmp = next(n for n in seen["entries"] if n != "w.npz")
    assert tmp.startswith(".w.npz.")  # ... a hidden temp file in the same folder
    assert path.read_bytes() == old  # afterwards: the old file, byte for byte
    assert _entries(tmp_path) == ["w.npz"]  # and no temporary file left
    with np.load(path, allow_pickle=False) as z:
        assert np.array_equal(z["a"], np.arange(5.0))


def test_text_writer_failing_keeps_the_old_file(tmp_path):
    path = tmp_path / "r.md"
    artifact_io.write_text("old report\n", path)
    with pytest.raises(UnicodeEncodeError):
        artifact_io.write_text("new report " * 1000 + "\udcff", path)  # not encodable: fails writing
    assert path.read_text() == "old report\n"
    assert _entries(tmp_path) == ["r.md"]


def test_interrupt_keeps_the_old_file(tmp_path):
    """KeyboardInterrupt (what a terminal's ^C raises) is not an Exception: the cleanup still runs."""
    path = tmp_path / "w.npz"
    old = _old_npz(path)

    def interrupt():
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        artifact_io.write_npz({"a": np.zeros(3), "b": Member(interrupt)}, path)
    assert path.read_bytes() == old and _entries(tmp_path) == ["w.npz"]


def test_successful_write_replaces_and_leaves_only_the_file(tmp_path):
    path = tmp_path / "sub" / "dir" / "m.json"  # parents are created
    artifact_io.write_json({"b": 1, "a": [1.5, float("nan")]}, path)
    artifact_io.write_json({"b": 2, "a": np.float64(0.25), "c": np.int64(3)}, path)
    assert json.loads(path.read_text()) == {"a": 0.25, "b": 2, "c": 3}
    assert _entries(path.parent) == ["m.json"]
    # mkstemp creates files 0600; artifacts are ordinary files (0666 less the umask)
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~umask
    p2 = artifact_io.write_bytes(b"\x00\x01", tmp_path / "b.bin")
    assert p2 == tmp_path / "b.bin" and p2.read_bytes() == b"\x00\x01"
    assert stat.S_IMODE(p2.stat().st_mode) == 0o666 & ~umask


def test_replace_is_atomic_for_a_reader_holding_the_old_file(tmp_path):
    """os.replace swaps the directory entry: a reader that opened the old file still reads it whole."""
    path = tmp_path / "w.npz"
    old = _old_npz(path)
    with open(path, "rb") as fh:
        artifact_io.write_npz({"a": np.ones(10_000)}, path)
        assert fh.read() == old
    with np.load(path, allow_pickle=False) as z:
        assert np.array_equal(z["a"], np.ones(10_000))


def test_json_is_strict_and_deterministic(tmp_path):
    a = artifact_io.write_json({"z": 1, "y": {"b": np.nan, "a": np.inf}}, tmp_path / "a.json")
    b = artifact_io.write_json({"y": {"a": float("inf"), "b": float("nan")}, "z": 1}, tmp_path / "b.json")
    assert a.read_bytes() == b.read_bytes()
    assert json.loads(a.read_text()) == {"y": {"a": None, "b": None}, "z": 1}
    assert "NaN" not in a.read_text() and "Infinity" not in a.read_text()


def test_atomic_write_refuses_a_fifo_and_leaves_it(tmp_path):
    p = make_fifo(tmp_path)
    with pytest.raises(ConfigError, match="not a regular file|regular file or a new path"):
        artifact_io.write_bytes(b"x", p)
    assert is_fifo(p) and [q.name for q in tmp_path.iterdir()] == ["pipe"]  # no temporary left
