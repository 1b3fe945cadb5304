"""Scenario files: schema validation with one clear line, shipped files, seeded training loads."""

import math

import numpy as np
import pytest

from boostnet.errors import ConfigError
from boostnet.scenario import load_scenario, parse_scenario, shipped_names

from .conftest import SCENARIO_DIR

BASE = dict(name="x", duration_s=1.0, vref_v=[[0.0, 95.0]], load_ohm=[[0.0, 20.0]], vin_v=[[0.0, 70.0]])


def test_shipped_scenarios_load():
    names = shipped_names(SCENARIO_DIR)
    for required in ("paper_normal", "paper_load_disconnect", "paper_load_double", "train"):
        assert required in names
    for n in names:
        assert load_scenario(n, SCENARIO_DIR).name == n


def test_paper_load_disconnect_events():
    sc = load_scenario("paper_load_disconnect", SCENARIO_DIR)
    assert sc.event_times() == [0.4, 0.5, 0.6]
    assert math.isinf(sc.load_ohm.at(0.45))


def test_train_loads_cover_range_and_follow_seed():
    a = load_scenario("train", SCENARIO_DIR, rng=np.random.default_rng(0))
    b = load_scenario("train", SCENARIO_DIR, rng=np.random.default_rng(0))
    c = load_scenario("train", SCENARIO_DIR, rng=np.random.default_rng(1))
    assert a == b and a != c
    powers = sorted(95.0**2 / r for r in a.load_ohm.value)
    assert len(powers) == 10 and a.duration_s == 1.5
    for j, p in enumerate(powers):  # one level in each 150 W bin
        assert 150 * j <= p <= 150 * (j + 1)


@pytest.mark.parametrize(
    "change,match",
    [
        (dict(load_ohm=[[0.0, 20.0], [0.5, 10.0], [0.3, 5.0]]), "sorted"),
        (dict(vref_v=[[0.0, 60.0]]), "cannot step down"),
        (dict(vin_v=[[0.0, 70.0], [0.5, 100.0]]), "cannot step down"),
        (dict(load_ohm=[[0.0, -5.0]]), "load > 0"),
        (dict(load_ohm=[[0.0, 20.0], [1.5, 10.0]]), "inside"),
        (dict(load_ohm=[[0.1, 20.0]]), "time 0.0"),
        (dict(duration_s=-1), "duration_s"),
        (dict(plant={"l_h": -0.01}), "l_h"),
        (dict(plant={"q_f": 1.0}), "keys"),
        (dict(bogus=1), "keys"),
        (dict(delay_periods=3), "delay_periods"),
        (dict(vref_v="95"), "pairs"),
    ],
)
def test_bad_scenarios_are_refused_with_one_line(change, match):
    with pytest.raises(ConfigError, match=match) as err:
        parse_scenario({**BASE, **change})
    assert "\n" not in str(err.value)


def test_unknown_scenario_name_lists_valid_ones():
    with pytest.raises(ConfigError, match="paper_normal"):
        load_scenario("no_such_scenario", SCENARIO_DIR)


def test_scenario_by_path(tmp_path):
    p = tmp_path / "mine.yaml"
    p.write_text("name: mine\nduration_s: 0.1\nvref_v: [[0.0, 100.0]]\nload_ohm: [[0.0, .inf]]\n")
    sc = load_scenario(str(p), SCENARIO_DIR)
    assert sc.name == "mine" and math.isinf(sc.load_ohm.value[0]) and sc.vin_v.value == (70.0,)


def test_a_recorded_scenario_parses_back_with_its_open_circuit():
    """Scenario.to_dict in a JSON meta writes an open circuit's .inf as null; from_record reads it
    back as the same scenario (the report takes its segments from it)."""
    import json
    import math

    from boostnet.scenario import from_record, parse_scenario

    sc = parse_scenario(
        {
            "name": "rec",
            "duration_s": 0.4,
            "vref_v": [[0, 95]],
            "load_ohm": [[0, 20], [0.1, float("inf")], [0.3, 10]],
        }
    )
    rec = json.loads(json.dumps(sc.to_dict()).replace("Infinity", "null"))
    assert rec["load_ohm"][1][1] is None
    back = from_record(rec)
    assert back.event_times() == sc.event_times() == [0.1, 0.3]
    assert math.isinf(back.load_ohm.value[1]) and back.to_dict() == sc.to_dict()
