"""Hostile scenario files end in one line and quickly: aliases, duplicate keys, binary files, size,
values of the wrong type, load definitions that contradict each other, absurd sizes."""

from __future__ import annotations

import time

import pytest

from boostnet.errors import ConfigError
from boostnet.scenario import MAX_FILE_BYTES, load_scenario

from .conftest import SCENARIO_DIR

OK = "name: f\nduration_s: 0.1\nvref_v: [[0.0, 95.0]]\nload_ohm: [[0.0, 20.0]]\n"
BOMB = (
    "a: &a [x, x, x, x, x, x, x, x, x]\n"
    + "".join(f"{c}: &{c} [{', '.join(['*' + p] * 9)}]\n" for p, c in zip("abcdefgh", "bcdefghi"))
    + "name: *i\nduration_s: 0.1\n"
)


def _load(tmp_path, text, binary=False):
    f = tmp_path / "s.yaml"
    (f.write_bytes if binary else f.write_text)(text)
    return load_scenario(str(f), SCENARIO_DIR)


def test_a_valid_file_loads(tmp_path):
    assert _load(tmp_path, OK).name == "f"


@pytest.mark.parametrize(
    "text, needle",
    [
        (BOMB, "anchors or aliases"),  # 9^9 names from 600 bytes
        ("name: f\nname: g\n" + OK.split("\n", 1)[1], "each key appears once"),
        ("name: [a, b]\nduration_s: 0.1\nvref_v: [[0.0, 95.0]]\nload_ohm: [[0.0, 20.0]]\n", "name"),
        ("name: f\nduration_s: true\nvref_v: [[0.0, 95.0]]\nload_ohm: [[0.0, 20.0]]\n", "duration_s"),
        (OK + "random_load: {levels: 3}\n", "no load_ohm beside random_load"),
        ("name: f\nduration_s: 0.1\nvref_v: [[0.0, 95.0]]\nrandom_load: {levels: 100000000}\n", "levels"),
        ("? [a, b]\n: 1\n" + OK, "plain keys"),
    ],
)
def test_hostile_files_are_refused_with_one_line(tmp_path, text, needle):
    t0 = time.perf_counter()
    with pytest.raises(ConfigError) as err:
        _load(tmp_path, text)
    assert needle in str(err.value) and "\n" not in str(err.value)
    assert time.perf_counter() - t0 < 5.0  # refused before any expansion or allocation (no hang)


def test_binary_and_oversized_files_are_refused(tmp_path):
    with pytest.raises(ConfigError, match="UTF-8"):
        _load(tmp_path, b"\xff\xfe\x00name: f\n", binary=True)
    with pytest.raises(ConfigError, match=f"at most {MAX_FILE_BYTES} bytes"):
        _load(tmp_path, OK + "description: " + "x" * (MAX_FILE_BYTES + 10) + "\n")
