"""Scenario files: schema validation with one clear line, shipped files, seeded training loads."""

import math

import numpy as np
import pytest
import yaml

from boostnet.errors import ConfigError
from boostnet.scenario import load_scenario, parse_scenario, shipped_names

from .conftest import PAPER, PAPER_100UF, SCENARIO_DIR
from .stagehelp import TINY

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


def test_relative_mismatch_scales_whatever_plant_the_controllers_model():
    for model in (PAPER, PAPER_100UF):
        for name, f in (("mismatch_plus20", 1.2), ("mismatch_minus20", 0.8)):
            sc = load_scenario(name, SCENARIO_DIR)
            true = sc.true_plant(model)
            assert true["l_h"] == pytest.approx(f * model["l_h"], rel=1e-12)
            assert true["c_f"] == pytest.approx(
                f * model["c_f"], rel=1e-12
            )  # 120 uF on paper_100uF, not 0.12 F
            assert true["rl_ohm"] == model["rl_ohm"]


def test_a_relative_entry_simulates_exactly_as_its_absolute_value():
    from boostnet.controllers.fixed import FixedDuty
    from boostnet.simulation import simulate

    base = dict(TINY, duration_s=0.01, load_ohm=[[0.0, 20.0]])
    rel = parse_scenario(dict(base, name="rel", plant={"l_scale": 1.3, "c_scale": 0.7, "rl_scale": 2.0}))
    true = rel.true_plant(PAPER_100UF)
    ab = parse_scenario(dict(base, name="abs", plant=true))
    res = simulate([rel, ab], FixedDuty(duty=0.3), PAPER_100UF)
    np.testing.assert_array_equal(res.vc_v[:, 0], res.vc_v[:, 1])
    np.testing.assert_array_equal(res.il_a[:, 0], res.il_a[:, 1])
    nominal = simulate([parse_scenario(dict(base, name="nom"))], FixedDuty(duty=0.3), PAPER_100UF)
    assert np.max(np.abs(nominal.vc_v[:, 0] - res.vc_v[:, 0])) > 1.0  # the factors do change the plant


@pytest.mark.parametrize(
    "plant, says",
    [
        ({"l_h": 0.01, "l_scale": 1.2}, "plant.l_scale=1.2 is not allowed: expected either plant.l_h"),
        ({"c_scale": 0.0}, "plant.c_scale=0.0 is not allowed: expected a finite number > 0"),
        ({"c_scale": -1.0}, "plant.c_scale"),
        ({"x_scale": 1.0}, "plant.x_scale"),
    ],
)
def test_bad_relative_entries_are_refused(plant, says):
    with pytest.raises(ConfigError, match="^scenario tiny_step: ") as e:
        parse_scenario(dict(TINY, plant=plant))
    assert says in str(e.value)


def test_the_mismatch_sweep_scales_a_relative_scenario_again(tmp_path):
    from boostnet.pipeline.seeding import write_mismatch_scenarios

    (tmp_path / "shipped").mkdir()
    (tmp_path / "shipped" / "m.yaml").write_text(yaml.safe_dump(dict(TINY, name="m", plant={"c_scale": 1.2})))
    (out,) = write_mismatch_scenarios(
        [tmp_path / "job" / "m.yaml"], tmp_path / "shipped", PAPER_100UF, 1.0, 0.5
    )
    plant = yaml.safe_load(out.read_text())["plant"]
    assert plant == {"l_h": pytest.approx(PAPER_100UF["l_h"]), "c_f": pytest.approx(0.6 * PAPER_100UF["c_f"])}
