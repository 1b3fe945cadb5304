"""boostnet.constraints: one declaration per parameter, and the bad-value cases made from it.

Every settings field declared with a constraint is checked with the values its constraint must
refuse (one ConfigError naming the key, with the constraint's own 'expected' text) and the values
it must take. A new field declared this way gets its cases without a line here."""

import math

import pytest

from boostnet import constraints as C
from boostnet.errors import ConfigError
from boostnet.pipeline import settings

DECLARED = settings.declared_constraints()


def test_the_settings_declare_their_values_with_constraints():
    kinds = {type(c).__name__ for _, c in DECLARED}
    assert len(DECLARED) >= 80 and kinds == {"Real", "Integer", "Options", "Text", "Boolean"}, (
        len(DECLARED),
        kinds,
    )


@pytest.mark.parametrize("key,constraint", DECLARED, ids=[k for k, _ in DECLARED])
def test_every_declared_bad_value_is_one_line_naming_the_key(key, constraint):
    bad = constraint.bad_values()
    assert bad, key
    for v in bad:
        with pytest.raises(ConfigError) as exc:
            constraint(key, v)
        line = str(exc.value)
        assert key in line and constraint.allowed in line and "\n" not in line, (key, v, line)
    for v in constraint.good_values():
        assert constraint(key, v) == v or (isinstance(v, float) and math.isclose(constraint(key, v), v))


def test_huge_integers_and_non_finite_numbers_end_in_one_line():
    """Issue 33: 10**400 ended in a 29-line OverflowError where a float was expected."""
    for c in (C.Real(0, None, "neither"), C.Real(), C.Real(0, 100.0, "right")):
        for v in (10**400, -(10**400), math.nan, math.inf):
            with pytest.raises(ConfigError, match="expected a"):
                c("dataset.duration_s", v)


@pytest.mark.parametrize(
    "constraint,allowed",
    [
        (C.Real(), "a finite number"),
        (C.Real(0, None, "neither"), "a finite number > 0"),
        (C.Real(0, None, "left"), "a finite number >= 0"),
        (C.Real(None, 5, "neither"), "a finite number < 5"),
        (C.Real(0, 1000.0, "both"), "a finite number in [0, 1000]"),
        (C.Real(0, 1, "neither", none_ok=True), "a finite number in (0, 1) or null"),
        (C.Integer(1, 14), "an integer in 1..14"),
        (C.Integer(1), "an integer >= 1"),
        (C.Integer(1, None, none_ok=True), "an integer >= 1 or null"),
        (C.Options(("a", "b")), "one of ['a', 'b']"),
        (C.Text(none_ok=True), "a non-empty string or null"),
        (C.Boolean(), "true or false"),
    ],
)
def test_the_expected_texts(constraint, allowed):
    assert constraint.allowed == allowed


def test_interval_ends_follow_closed():
    assert C.Real(0, 1, "left")("k", 0) == 0
    with pytest.raises(ConfigError):
        C.Real(0, 1, "left")("k", 1)
    assert C.Real(0, 1, "right")("k", 1) == 1
    with pytest.raises(ConfigError):
        C.Real(0, 1, "right")("k", 0)
    with pytest.raises(ValueError):
        C.Real(0, 1, "open")


def test_the_docs_table_is_the_declared_one():
    import subprocess
    import sys

    from .conftest import ROOT

    r = subprocess.run(
        [
            sys.executable,
            str(ROOT / "tools" / "constraint_table.py"),
            "--check",
            str(ROOT / "docs" / "robustness.md"),
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stdout + r.stderr
