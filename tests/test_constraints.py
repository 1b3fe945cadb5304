"""boostnet.constraints: one declaration per parameter, and the bad-value cases made from it.

Every settings field declared with a constraint is checked with the values its constraint must
refuse (one ConfigError naming the key, with the constraint's own 'expected' text) and the values
it must take. A new field declared this way gets its cases without a line here."""

import math

import pytest

from boostnet import constraints as C
from boostnet.dcbus import CONVERTER_FIELDS
from boostnet.errors import ConfigError
from boostnet.pipeline import settings
from boostnet.scenario import FIELDS as SCENARIO_FIELDS

DECLARED = settings.declared_constraints()


def test_the_settings_declare_their_values_with_constraints():
    kinds = {type(c).__name__ for _, c in DECLARED}
    assert len(DECLARED) >= 80 and kinds == {"Real", "Integer", "Options", "Text", "Boolean", "Pair"}, (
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


def _general_spec():
    import yaml

    from boostnet.pipeline.paths import ROOT

    return dict(yaml.safe_load((ROOT / "conf" / "dataset" / "general.yaml").read_text())["dataset"])


@pytest.mark.parametrize("key", [k for k, _ in DECLARED if k.startswith("dataset.")])
def test_the_general_dataset_refuses_each_declared_bad_value_by_its_key(key):
    """The wiring, not only the constraint: check_spec refuses every bad value of each key's
    declaration in one line naming the key, and takes the good ones."""
    from boostnet import dataset

    k = key.removeprefix("dataset.")
    c = dataset.SPEC[k]
    spec = _general_spec()
    for v in c.bad_values():
        with pytest.raises(ConfigError) as exc:
            dataset.check_spec({**spec, k: v})
        line = str(exc.value)
        expected = "a value (conf/dataset/general.yaml has one)" if v is None else c.allowed
        assert line.startswith(f"{k}=") and expected in line and "\n" not in line, (k, v, line)
    for v in c.good_values():
        if k in ("vin_v", "vref_v", "min_boost_v"):
            continue  # the cross-key rule (Vref reaches above Vin + min_boost_v) decides those
        assert dataset.check_spec({**spec, k: v})[k] == v


@pytest.mark.parametrize("model", ["br", "mlp"])
def test_each_estimator_refuses_each_declared_bad_value_by_its_parameter(model):
    from boostnet.learning.search import ESTIMATORS

    cls = ESTIMATORS[model]
    for name, c in cls.parameter_constraints.items():
        for v in c.bad_values():
            with pytest.raises(ConfigError) as exc:
                cls(**{name: v})._validate_params()
            line = str(exc.value)
            assert name in line and c.allowed in line and "\n" not in line, (model, name, v, line)
        for v in c.good_values():
            cls(**{name: v})._validate_params()


def test_the_settings_models_keys_are_the_estimators_declarations():
    """One rule, one place: models.br.* / models.mlp.* are checked by the estimators' own objects."""
    from boostnet.learning import params

    by_key = dict(DECLARED)
    for model, table in (("br", params.BR), ("mlp", params.MLP)):
        keys = [k for k in by_key if k.startswith(f"models.{model}.")]
        assert keys and all(by_key[k] is table[k.rsplit(".", 1)[1]] for k in keys), model


def _yaml(*parts):
    import yaml

    from boostnet.pipeline.paths import ROOT

    return yaml.safe_load(ROOT.joinpath("conf", *parts).read_text())


@pytest.mark.parametrize("field", sorted(SCENARIO_FIELDS))
def test_a_scenario_file_refuses_each_declared_bad_value_of_its_fields(field):
    """The scenario file's scalar fields: every bad value of each declaration, set in a shipped
    scenario, is refused by parse_scenario in one line naming the scenario and the field."""
    from boostnet.scenario import parse_scenario

    base = _yaml("scenario", "train.yaml" if field.startswith("random_load.") else "paper_normal.yaml")
    if field.startswith("source."):
        base["source"] = {"r_ohm": 0.0}
    c = SCENARIO_FIELDS[field]

    def with_value(v):
        raw = {**base, **({k: dict(x) for k, x in base.items() if isinstance(x, dict)})}
        if "." in field:
            head, leaf = field.split(".")
            raw[head][leaf] = v
        else:
            raw[field] = v
        return raw

    for v in c.bad_values():
        with pytest.raises(ConfigError) as exc:
            parse_scenario(with_value(v))
        line = str(exc.value)
        assert line.startswith(f"scenario {base['name']}: {field}=") and c.allowed in line, (field, v, line)
        assert "\n" not in line
    for v in c.good_values():
        parse_scenario(with_value(v))


@pytest.mark.parametrize("field", sorted(CONVERTER_FIELDS))
def test_a_bus_file_refuses_each_declared_bad_value_of_its_converters(field):
    from boostnet.dcbus import parse_bus

    base = _yaml("bus", "bus_share.yaml")
    c = CONVERTER_FIELDS[field]
    for v in c.bad_values():
        raw = {**base, "converters": [{**base["converters"][0], field: v}, base["converters"][1]]}
        with pytest.raises(ConfigError) as exc:
            parse_bus(raw)
        line = str(exc.value)
        assert f"converters[0].{field}=" in line and c.allowed in line and "\n" not in line, (field, v, line)
    for v in c.good_values():
        parse_bus({**base, "converters": [{**base["converters"][0], field: v}, base["converters"][1]]})
