"""The report's first screen (issue 32, item 7): a conclusion written from the verdicts, the scale,
each verdict word's rule; the claims the configuration fixes are ``setup`` at every scale; the
computation claim reads the cost stage's measurement."""

from __future__ import annotations

import copy
import json
import re
import shutil

import pytest

from boostnet import artifact_io
from boostnet.report import front, stage
from boostnet.report.artifacts import load_artifacts
from boostnet.report.claims import (
    CONFIG_FIXED,
    TOLERANCES,
    VERDICT_RULES,
    VERDICTS,
    Claim,
    Context,
    evaluate_claims,
)
from boostnet.report.view import EvalView

from .report_fixture import EXPERT, PLANT, _confusion, record_lineage, report_cfg, write_fixtures


def _cfg(data, reports, *extra):
    return report_cfg(data, reports, *extra, dpi=40, decision_grid=60)


@pytest.fixture(scope="module")
def arts(tmp_path_factory):
    return write_fixtures(tmp_path_factory.mktemp("artifacts"))


@pytest.fixture(scope="module")
def rendered(arts, tmp_path_factory):
    out = tmp_path_factory.mktemp("reports")
    return out, stage.run(_cfg(arts, out))


def _head(md: str) -> str:
    """What comes before the first section: the first screen."""
    return md.split("\n## 1. ", 1)[0]


def _claims(art, expert=EXPERT) -> dict:
    cx = Context(
        art=art, ev=EvalView(art.metrics, art.evaluate_meta), expert=expert, plant=PLANT, tol=TOLERANCES
    )
    return {c.key: c for c in evaluate_claims(cx)}


# --- the conclusion ------------------------------------------------------------------------------
def _c(key, verdict, source="Sec. IV"):
    return Claim(
        key=key,
        claim=f"claim {key}",
        source=source,
        paper="p",
        measured="m",
        criterion="rule",
        verdict=verdict,
    )


CLAIMS = [
    _c("accuracy", "reproduced", "abstract, Sec. III"),
    _c("better_than_pi", "not reproduced", "abstract, Sec. IV"),
    _c("computation", "not measured", "abstract, Sec. V"),
    _c("settle", "not reproduced"),
    _c("disconnect", "reproduced"),
    _c("offset", "differs"),
    _c("dataset_rows", "setup", "Fig. 6"),
    _c("split", "setup", "Sec. III"),
    _c("hidden", "differs", "Sec. III"),
]


def _flip(claims, key, verdict):
    out = copy.deepcopy(claims)
    next(c for c in out if c.key == key).verdict = verdict
    return out


def test_conclusion_is_three_sentences_from_the_verdicts():
    s = front.conclusion(CLAIMS, "ci")
    assert len(s) == 3 and all(x.endswith(".") for x in s)
    assert s[0] == (
        "Of the 3 claims of the paper's abstract, 1 is reproduced (“claim accuracy”), 1 is not reproduced "
        "(“claim better_than_pi”) and 1 is not measured (“claim computation”)."
    )
    assert s[1] == (
        "In closed loop, 1 of the 3 claims on the paper's scenarios is reproduced; 1 differs (“claim offset”) "
        "and 1 is not reproduced (“claim settle”)."
    )
    assert s[2].startswith(
        "Of the 3 claims on the data set, the grid search and eq. (6), 1 differs (“claim hidden”)"
    )
    assert "2 are settings (setup): the setup rows are the configuration's numbers at scale `ci`" in s[2]


@pytest.mark.parametrize(
    "key,verdict,changed,text",
    [
        ("computation", "reproduced", 0, "2 are reproduced (“claim accuracy”, “claim computation”)"),
        ("accuracy", "not reproduced", 0, "2 are not reproduced (“claim accuracy”, “claim better_than_pi”)"),
        ("settle", "reproduced", 1, "2 of the 3 claims on the paper's scenarios are reproduced; 1 differs"),
        ("offset", "not reproduced", 1, "2 are not reproduced (“claim settle”, “claim offset”)"),
        ("hidden", "setup", 2, "3 are settings (setup)"),
        ("split", "not measured", 2, "1 is not measured (“claim split”)"),
    ],
)
def test_a_verdict_that_flips_changes_its_sentence_and_only_it(key, verdict, changed, text):
    before, after = front.conclusion(CLAIMS, "ci"), front.conclusion(_flip(CLAIMS, key, verdict), "ci")
    assert after[changed] != before[changed] and text in after[changed]
    assert [a for k, a in enumerate(after) if k != changed] == [
        b for k, b in enumerate(before) if k != changed
    ]


def test_no_setup_row_no_setup_sentence():
    claims = _flip(_flip(CLAIMS, "dataset_rows", "differs"), "split", "reproduced")
    assert "setup" not in front.conclusion(claims, "ci")[2]


def test_the_report_opens_with_the_conclusion_of_its_own_verdicts(arts, rendered, tmp_path):
    out, rep = rendered
    md = (out / "report.md").read_text()
    first = md.split("\n\n")[1]  # after the title
    assert first == "**Conclusion (scale `ci`).** " + " ".join(front.conclusion(rep.claims, "ci"))
    html = (out / "report.html").read_text()
    assert re.search(
        r"</h1>\n<p class=\"lead\"><strong>Conclusion \(scale <code>ci</code>\)\.</strong>", html
    )
    # the data changes one verdict (accuracy 90 %: not reproduced): the conclusion says so
    acc = "“Accuracy of the BR network ≈ 97 %”"
    assert re.search(r"\d are reproduced \(“Accuracy of the BR network ≈ 97 %”", first)
    d = tmp_path / "data"
    shutil.copytree(arts, d)
    p = d / "train" / "br" / "metrics.json"
    m = json.loads(p.read_text())
    n = sum(map(sum, m["confusion_matrix"]))
    m["confusion_matrix"] = _confusion(n, 0.90)
    m["test_accuracy"] = (m["confusion_matrix"][0][0] + m["confusion_matrix"][1][1]) / n
    artifact_io.write_json(m, p)
    record_lineage(d, ("train",))
    rep2 = stage.run(_cfg(d, tmp_path / "reports"))
    first2 = (tmp_path / "reports" / "report.md").read_text().split("\n\n")[1]
    assert first2 != first and first2 == "**Conclusion (scale `ci`).** " + " ".join(
        front.conclusion(rep2.claims, "ci")
    )
    assert acc in first2.split("is not reproduced")[1].split(")")[0]
    assert "1 is reproduced (“ANN performs better than PI under the load tests”)" in first2


# --- the verdict words and the scale, at the top -------------------------------------------------
def test_every_verdict_word_is_defined_on_the_first_screen(rendered):
    out, rep = rendered
    head = _head((out / "report.md").read_text())
    for v in VERDICTS:
        n = sum(c.verdict == v for c in rep.claims)
        assert f"- **{v}** ({n}): {VERDICT_RULES[v]}" in head, v
    html = (out / "report.html").read_text()
    # the definitions come before the table of contents and the first section
    assert html.index('<ul class="verdicts">') < html.index("<nav>") < html.index("<h2")
    for v in VERDICTS:
        assert f"<li><strong>{v}</strong>" in html[: html.index("<nav>")], v


def test_the_scale_is_shown_at_the_top(arts, rendered):
    out, _ = rendered
    head = _head((out / "report.md").read_text())
    line = next(ln for ln in head.splitlines() if ln.startswith("**Scale"))
    # the fixture: a 0.1 s episode, 2 001 samples, a grid of 2, 5, 8 neurons x 2 seeds, 3 scenarios
    assert line.startswith(
        "**Scale `ci`** (small and fast, for CI): a 0.100 s training episode (2 001 samples), a grid of 2, 5, 8 "
        "neurons × 2 seeds, 3 closed-loop scenarios."
    )
    for label, _keys in CONFIG_FIXED.values():
        assert label in line
    assert head.index("**Scale") < head.index("**Verdicts:**")
    art = load_artifacts(arts, out, ("br", "mlp"))
    full = front.scale_line("full", art, EvalView(art.metrics, art.evaluate_meta))
    assert full.startswith("**Scale `full`** (the paper's sizes)") and "scale=full" not in full


# --- setup at every scale -------------------------------------------------------------------------
@pytest.mark.parametrize("scale", ["ci", "full"])
def test_what_the_configuration_fixes_is_setup_at_every_scale(arts, tmp_path, scale):
    art = load_artifacts(arts, tmp_path, ("br", "mlp"))
    art.simulate_meta["config"]["scale"] = {"name": scale}
    art.split_meta["fractions"] = {"train": 0.6, "val": 0.2, "test": 0.2}
    c = _claims(art)
    # the fixture's numbers are not the paper's (2 001 samples, 5 neurons), yet no verdict on them
    for key in CONFIG_FIXED:
        assert c[key].verdict == "setup", (key, c[key].reason)
    assert c["dataset_rows"].measured == "2 001" and f"(scale {scale})" in c["dataset_rows"].reason
    assert f"search.hidden, scale {scale}" in c["hidden"].reason
    # the paper's own numbers are a setting too: 30 001 samples of a 1.5 s episode
    art.simulate_meta["rows"], art.simulate_meta["scenario"]["duration_s"] = 30001, 1.5
    assert _claims(art)["dataset_rows"].verdict == "setup"
    # a claim on behaviour stays one: the class balance on the configured episode
    assert c["class_balance"].verdict == "differs"


# --- the computation claim reads the cost stage ----------------------------------------------------
def _cost(ann_ops=48.0, mpc_ops=29, ann_ns=(19.5, 20.2, 21.0), mpc_ns=(12.0, 12.7, 13.1)):
    """A cost/decision_cost.json; times (q1, median, q3), min and max far out (one slowed sample)."""

    def ns(t):
        return {"q1": t[0], "median": t[1], "q3": t[2], "min": t[0] / 2, "max": 3 * t[2], "samples": list(t)}

    return {
        "states": {"source": "split/test.parquet", "n": 401},
        "expert": {"horizon": 1, "measured": True, "ops": mpc_ops, "sequences": 2},
        "networks": {
            "br": {
                "hidden": 5,
                "features": ["vref_v", "vc_v", "il_a"],
                "ops": ann_ops,
                "w_tanh": 10,
                "ops_by_tanh_weight": {"1": 30},
                "crossover_horizon_ops": 2,
            }
        },
        "agreement": {"mpc": 1.0, "br": 1.0},
        "decision_time": {
            "compiler": "cc -O2",
            "machine": {"cpu": "Test CPU 9000", "cores": 2, "load_before": [0.5, 0.5, 0.5]},
            "repeats": 3,
            "ns_per_decision": {"mpc": ns(mpc_ns), "br": ns(ann_ns)},
        },
    }


@pytest.mark.parametrize(
    "kw,expected",
    [
        ({}, "not reproduced"),  # dearer in operations (48 vs 29) and in C time beyond the spread
        ({"ann_ops": 20.0, "ann_ns": (5.0, 5.5, 6.0)}, "reproduced"),  # cheaper in both
        ({"ann_ops": 20.0}, "differs"),  # cheaper in operations, dearer in time
        ({"ann_ns": (11.0, 12.5, 13.5)}, "differs"),  # dearer in operations, a tie within the spread
        ({"ann_ops": 20.0, "ann_ns": (12.5, 12.9, 13.0)}, "differs"),  # cheaper ops, tie: not enough
    ],
)
def test_the_computation_claim_follows_the_cost_stage(arts, tmp_path, kw, expected):
    art = load_artifacts(arts, tmp_path, ("br", "mlp"))
    assert _claims(art)["computation"].verdict == "not measured"  # no cost/ (nor bench.json)
    art.cost = _cost(**kw)
    c = _claims(art)["computation"]
    assert c.verdict == expected, c.reason
    t = art.cost["decision_time"]["ns_per_decision"]
    ops = f"ops 29 vs {art.cost['networks']['br']['ops']:.0f}"
    assert (
        ops in c.measured
        and f"vs {t['br']['median']:.1f} [{t['br']['q1']:.1f}–{t['br']['q3']:.1f}] ns" in c.measured
    )
    assert "Test CPU 9000, 2 cores" in c.reason and "the upper quartile of its 3 samples" in c.criterion
    assert c.numbers["measured"] == pytest.approx(29 / art.cost["networks"]["br"]["ops"])


def test_no_c_time_no_verdict(arts, tmp_path):
    art = load_artifacts(arts, tmp_path, ("br", "mlp"))
    art.cost = _cost()
    art.cost["decision_time"] = {"compiler": "no C compiler", "error": "no C compiler", "ns_per_decision": {}}
    c = _claims(art)["computation"]
    assert c.verdict == "not measured" and "C time not measured: no C compiler" in c.reason
    assert "ops 29 vs 48" in c.measured


def test_the_report_uses_the_cost_stage_it_ran(arts, tmp_path):
    """The cost stage on the fixture's networks and test split, then the report: the claim is judged
    from cost/decision_cost.json, its numbers in the table."""
    from boostnet.pipeline.runner import run

    d = tmp_path / "data"
    shutil.copytree(arts, d)
    out = tmp_path / "reports"
    res = run("cost", _cfg(d, out))
    dc = json.loads((d / "cost" / "decision_cost.json").read_text())
    assert dc["expert"]["ops"] == res["expert"]["ops"] == 29 and dc["networks"]["br"]["hidden"] == 5
    rep = stage.run(_cfg(d, out))
    c = next(c for c in rep.claims if c.key == "computation")
    assert c.verdict in ("reproduced", "differs", "not reproduced")
    assert f"N = 1 MPC vs 5-neuron ANN: ops 29 vs {dc['networks']['br']['ops']:.0f}" in c.measured
    br = dc["decision_time"]["ns_per_decision"]["br"]
    assert f"{br['median']:.1f} [{br['q1']:.1f}–{br['q3']:.1f}] ns" in c.measured
    md = (out / "report.md").read_text()
    assert "simulate → split → search → train → evaluate, cost)" in md
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["claims.computation.measured"] == pytest.approx(29 / dc["networks"]["br"]["ops"])
