"""The report stage: renders from small synthetic artifacts, self-contained HTML, verdicts follow
the numbers, missing inputs name their stage, same artifacts -> same bytes."""

from __future__ import annotations

import json
import re
import shutil

import pytest

from boostnet import artifact_io
from boostnet.errors import MissingArtifactError
from boostnet.report import stage
from boostnet.report.artifacts import load_artifacts

from .report_fixture import EXPERT, PLANT, SCENARIOS, _confusion, record_lineage, report_cfg, write_fixtures
from .stagehelp import run_stage


def _cfg(data, reports, *extra):
    return report_cfg(data, reports, *extra)


@pytest.fixture(scope="module")
def arts(tmp_path_factory):
    return write_fixtures(tmp_path_factory.mktemp("artifacts"))


@pytest.fixture(scope="module")
def rendered(arts, tmp_path_factory):
    out = tmp_path_factory.mktemp("reports")
    rep = stage.run(_cfg(arts, out))
    return out, rep


def _claim(rep, key):
    return next(c for c in rep.claims if c.key == key)


# ---------------------------------------------------------------------------------------------
# tests
# ---------------------------------------------------------------------------------------------
def test_report_renders_self_contained(rendered):
    out, rep = rendered
    html = (out / "report.html").read_text()
    md = (out / "report.md").read_text()
    assert (out / "report.html").stat().st_size < 2_000_000
    imgs = re.findall(r"<img\b[^>]*>", html)
    assert len(imgs) >= 5
    for tag in imgs:
        assert re.search(r'src="data:image/png;base64,[A-Za-z0-9+/=]+"', tag), tag[:80]
    srcs = re.findall(r'\bsrc="([^"]*)"', html)
    assert srcs and all(s.startswith("data:image/png;base64,") for s in srcs)
    assert all(h.startswith("#") for h in re.findall(r'\bhref="([^"]*)"', html))
    assert "url(" not in html and "<script" not in html and "<link" not in html and "@import" not in html

    refs = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md)
    assert len(refs) >= 5
    for r in refs:
        assert (out / r).is_file(), r
    assert {p.name for p in (out / "figures").glob("*.png")} >= {r.split("/")[-1] for r in refs}

    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in metrics.values())
    assert all(not isinstance(v, (dict, list)) for v in metrics.values())
    assert metrics["train.br.test_accuracy"] == pytest.approx(0.973, abs=5e-4)
    assert "git" not in " ".join(metrics)
    # claims.json (README's glance table is rendered from it) holds the report's own verdicts
    claims = json.loads((out / "claims.json").read_text())["claims"]
    assert [c["verdict"] for c in claims] == [c.verdict for c in rep.claims] and len(claims) >= 10
    for c in claims:
        assert metrics[f"claims.{c['key']}.reproduced"] == (c["verdict"] == "reproduced")

    # the content: reproduction table, errata with the literal failure, every paper scenario
    assert "| claim |" in md and "reproduced" in md
    assert "never boosts" in md and "69.74 V" in md
    for s in SCENARIOS:
        assert md.count(f"traces_{s}.png") == 1 and md.count(f"*{s} (paper Fig.") == 1
    assert "off scale" in md  # pi_paper's ~230 V peak is clipped and said so
    assert "nan V" not in md and "nan A" not in md  # a caption names only the peaks it has
    assert _claim(rep, "accuracy").verdict == "reproduced"
    assert _claim(rep, "hidden").verdict == "setup"  # 5 selected, paper 15: not in the grid 2, 5, 8
    assert _claim(rep, "literal").verdict == "not reproduced"
    assert _claim(rep, "computation").verdict == "not measured"  # no bench.json in the fixture
    assert _claim(rep, "pi_overshoot_pi_paper").verdict in ("reproduced", "differs")
    # no benchmarks section here: the sections are still numbered 1, 2, 3, ... without a gap
    nums = [int(n) for n in re.findall(r"^## (\d+)\. ", md, re.M)]
    assert nums == list(range(1, len(nums) + 1)) and "Benchmarks" not in md


def test_same_artifacts_same_bytes(arts, rendered, tmp_path):
    out1, _ = rendered
    out2 = tmp_path / "again"
    stage.run(_cfg(arts, out2))
    for name in ("report.md", "metrics.json", "report.html"):
        assert (out1 / name).read_bytes() == (out2 / name).read_bytes(), name
    f1 = sorted(p.name for p in (out1 / "figures").glob("*.png"))
    assert f1 == sorted(p.name for p in (out2 / "figures").glob("*.png"))
    for n in f1:
        assert (out1 / "figures" / n).read_bytes() == (out2 / "figures" / n).read_bytes(), n


def test_verdicts_follow_the_numbers(arts, rendered, tmp_path):
    d = tmp_path / "data"
    shutil.copytree(arts, d)
    p = d / "train" / "br" / "metrics.json"
    m = json.loads(p.read_text())
    n = sum(map(sum, m["confusion_matrix"]))
    m["confusion_matrix"] = _confusion(
        n, 0.90
    )  # the matrix and the accuracy together (they are cross-checked)
    m["test_accuracy"] = (m["confusion_matrix"][0][0] + m["confusion_matrix"][1][1]) / n
    artifact_io.write_json(m, p)
    artifact_io.write_json(
        {"hidden": 15, "rule": "best", "select_by": "br", "best_hidden": 15, "paper_hidden": 15},
        d / "search" / "selected.json",
    )
    record_lineage(d, ("search", "train"))  # the edits, recorded: else lineage refuses them
    out = tmp_path / "reports"
    rep = stage.run(_cfg(d, out))
    assert _claim(rep, "accuracy").verdict == "not reproduced"
    assert _claim(rep, "hidden").verdict == "reproduced"
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["claims.accuracy.reproduced"] == 0 and metrics["claims.hidden.reproduced"] == 1
    before = json.loads((rendered[0] / "metrics.json").read_text())
    assert before["claims.accuracy.reproduced"] == 1 and before["claims.hidden.reproduced"] == 0
    md = (out / "report.md").read_text()
    row = next(ln for ln in md.splitlines() if ln.startswith("| Accuracy of the BR network"))
    assert f"{100 * m['test_accuracy']:.2f} %" in row and "not reproduced" in row


def test_disconnect_verdict_from_the_metric(arts, tmp_path):
    """Raise the transient after the load disconnection above the 1 % tolerance: the verdict flips."""
    from boostnet.report.claims import TOLERANCES, Context, c_disconnect
    from boostnet.report.view import EvalView

    art = load_artifacts(arts, tmp_path, ("br", "mlp"))

    def verdict():
        cx = Context(
            art=art, ev=EvalView(art.metrics, art.evaluate_meta), expert=EXPERT, plant=PLANT, tol=TOLERANCES
        )
        return c_disconnect(cx)

    assert verdict().verdict == "reproduced"
    m = art.metrics
    sel = (
        (m.controller == "ann_br")
        & (m.scenario == "paper_load_disconnect")
        & (m.segment == 1)
        & (m.metric == "transient_pct")
    )
    m.loc[sel, "value"] = 3.0
    c = verdict()
    assert c.verdict == "not reproduced" and c.measured.startswith("ann_br 3.00 %")


@pytest.mark.parametrize(
    "path,stage_name",
    [
        ("simulate/meta.json", "simulate"),
        ("split/test.parquet", "split"),
        ("search/selected.json", "search"),
        ("train/mlp/weights.npz", "train"),
        ("train/br/history.parquet", "train"),
        ("evaluate/metrics.parquet", "evaluate"),
    ],
)
def test_missing_artifact_raises_with_stage(arts, tmp_path, path, stage_name):
    d = tmp_path / "data"
    shutil.copytree(arts, d)
    (d / path).unlink()
    with pytest.raises(MissingArtifactError) as err:
        load_artifacts(d, tmp_path / "reports")
    assert err.value.stage == stage_name and path.split("/")[-1] in str(err.value)


@pytest.mark.parametrize(
    "path,stage_name", [("train/br/metrics.json", "train"), ("evaluate/traces.parquet", "evaluate")]
)
def test_missing_artifact_one_line_exit_2(arts, tmp_path, path, stage_name):
    d = tmp_path / "data"
    shutil.copytree(arts, d)
    (d / path).unlink()
    out = tmp_path / "reports"
    r = run_stage("report", f"paths.data_dir={d}", f"paths.reports_dir={out}", cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ") and f"'{stage_name}'" in lines[0], r.stderr
    assert not (out / "report.md").exists()


def test_bench_section_and_computation_claim(arts, tmp_path):
    out = tmp_path / "reports"
    out.mkdir()
    from boostnet.report.provenance import write_vouched_json

    write_vouched_json(  # as make bench writes it: with bench.meta.json
        {
            "decision_cost": {  # the schema of `make bench` (a subset)
                "hidden": 15,
                "ann_flops": 282,
                "mpc_flops": {"1": 29, "2": 87},
                "mpc_c_us": {"1": 0.012, "2": 0.023},
                "ann_by_hidden": {"5": {"c": 0.07}, "15": {"c": 0.215}},
                "crossover_horizon_flops": 4,
                "crossover_horizon_time_by_impl": {"C -O2 scalar": 6},
                "mpc_over_ann_time_ratio_at_N1": {"C -O2 scalar": {"median": 0.055, "unit": "x"}},
            }
        },
        out / "bench.json",
    )
    artifact_io.write_text(
        "# Benchmarks\n\n## Decision cost\n\n| case | µs |\n|---|---:|\n| mpc | 4.0 |\n\nSee `bench/`.\n\n"
        "![cost](figures/mpc_decision_cost.png)\n",
        out / "bench.md",
    )
    from boostnet.report.figures import Figure, png

    tiny = Figure(figsize=(1, 1))
    tiny.add_subplot().plot([0, 1])
    artifact_io.write_bytes(
        png(tiny, 20), out / "figures" / "mpc_decision_cost.png"
    )  # referenced by bench.md
    artifact_io.write_bytes(png(tiny, 21), out / "mpc_decision_cost_batch.png")  # not referenced: own figure
    rep = stage.run(_cfg(arts, out))
    c = _claim(rep, "computation")
    assert c.verdict == "not reproduced" and "ops 29 vs 282" in c.measured and "C 12 vs 215 ns" in c.measured
    assert "trained 5-neuron net: C 70 ns" in c.reason
    md = (out / "report.md").read_text()
    assert "\n### Decision cost\n" in md and "| mpc | 4.0 |" in md and "# Benchmarks" not in md
    nums = [int(n) for n in re.findall(r"^## (\d+)\. ", md, re.M)]
    assert nums == list(range(1, len(nums) + 1)) and "## 8. Benchmarks" in md
    html = (out / "report.html").read_text()
    assert "<h3>Decision cost</h3>" in html and '<td class="l">mpc</td>' in html
    metrics = json.loads((out / "metrics.json").read_text())  # compact: the claim's numbers, not bench.json's
    assert not any(k.startswith("bench.") for k in metrics) and "claims.computation.reproduced" in metrics
    refs = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md)
    assert "figures/mpc_decision_cost.png" in refs and "mpc_decision_cost_batch.png" in refs
    assert all((out / r).is_file() for r in refs)
    srcs = re.findall(r'\bsrc="([^"]*)"', html)
    assert len(srcs) == len(refs) and all(x.startswith("data:image/png;base64,") for x in srcs)


@pytest.mark.parametrize(
    "opts,key",
    [
        ({"dpii": 80}, "report.dpii"),
        ({"dpi": -1}, "report.dpi"),
        ({"tolerances": {"accuracy": 1}}, "report.tolerances.accuracy"),
        ({"tolerances": {"settle_ms": -1}}, "report.tolerances.settle_ms"),
        ({"tolerances": {"settle_ms": float("nan")}}, "report.tolerances.settle_ms"),
    ],
)
def test_bad_report_options(opts, key):
    from boostnet.errors import ConfigError
    from boostnet.report.build import options

    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        options(opts)
    assert options({"tolerances": {"accuracy_pt": 2.0}})["tolerances"]["accuracy_pt"] == 2.0


def test_the_tolerances_are_declared_once_in_the_config():
    """claims.TOLERANCES is conf/config.yaml's report.tolerances, whose keys are exactly the fields of
    settings.Tolerances (a key in one and not the other fails here or in settings.load); an
    override reaches the report's options and the rest keep the config's values."""
    from dataclasses import fields

    import yaml

    from boostnet.pipeline.paths import CONF_DIR
    from boostnet.pipeline.settings import Tolerances
    from boostnet.report.build import options
    from boostnet.report.claims import TOLERANCES

    conf = yaml.safe_load((CONF_DIR / "config.yaml").read_text())["report"]["tolerances"]
    assert TOLERANCES == conf and list(TOLERANCES) == [f.name for f in fields(Tolerances)]
    assert len(TOLERANCES) >= 14 and all(isinstance(v, float) and v >= 0 for v in TOLERANCES.values())
    tol = options({"tolerances": {"settle_ms": 3.0}})["tolerances"]
    assert tol == {**TOLERANCES, "settle_ms": 3.0}


def test_every_scenario_has_a_figure_and_metrics_json_is_compact(arts, tmp_path):
    """Issue 18: the further scenarios get a compact figure each (names that map to one file name
    get two files); metrics.json keeps the paper scenarios' headline metrics only (for
    dvc metrics show), every metric stays in evaluate/metrics.parquet."""
    import pandas as pd

    from boostnet.report.build import COMPACT_METRICS, build_report, flat_metrics
    from boostnet.report.view import EvalView
    from boostnet.scenario import PAPER_SCENARIOS

    art = load_artifacts(arts, tmp_path, ("br", "mlp"))
    extra = ["vref_step", "a+b", "a_b"]
    for name in extra:
        for attr in ("metrics", "traces"):
            df = getattr(art, attr)
            setattr(art, attr, pd.concat([df, df[df["scenario"] == "paper_normal"].assign(scenario=name)]))
        art.evaluate_meta["scenarios"][name] = dict(art.evaluate_meta["scenarios"]["paper_normal"], name=name)
    rep = build_report(art, {"dpi": 40, "decision_grid": 60}, {"python": "3"}, EXPERT, PLANT)
    names = set(rep.figures)
    for f in ("traces_vref_step.png", "traces_a_b.png", "traces_a_b_.png"):
        assert f in names, sorted(names)
    assert "vref_step: " in rep.markdown and "over the whole run" in rep.markdown
    metrics = rep.metrics
    assert metrics == flat_metrics(art, EvalView(art.metrics, art.evaluate_meta), rep.claims)
    ev = {k.split(".")[2] for k in metrics if k.startswith("evaluate.")}
    assert ev == set(PAPER_SCENARIOS)  # not vref_step, a+b, a_b
    assert {k.split(".")[-1] for k in metrics if k.startswith("evaluate.")} <= set(COMPACT_METRICS)
    assert not any(k.startswith("bench.") for k in metrics) and len(metrics) < 1000


def test_the_sweep_summary_gives_agreement_in_percent_and_panels_with_units(tmp_path):
    import pandas as pd

    from boostnet.report.sweep import PANEL, headline, summary_markdown

    table = pd.DataFrame(
        {
            "stage": ["evaluate"] * 2,
            "controller": ["ann_br"] * 2,
            "scenario": ["s"] * 2,
            "segment": [0, 1],
            "metric": ["mpc_agreement"] * 2,
            "value": [0.9, 0.8],
            "job": ["0"] * 2,
        }
    )
    info = {"jobs": ["0"], "swept": {}, "fixed": {}, "empty": [], "sweep_dir": "/tmp/s", "overrides": []}
    assert headline(table, info)["mpc_agreement"].iloc[0] == pytest.approx(85.0)  # % (mean of 90, 80)
    md = summary_markdown(table, info, plot_name=None)
    assert "### agreement with the MPC (%), mean over the segments" in md and "| 85 |" in md
    assert all("(" in label for label in PANEL.values())  # every panel title carries its unit


def test_regulates_is_per_segment_in_the_tables_and_whole_scenario_apart(arts, tmp_path):
    """Issue 28, item 3: a start-up segment that settles reads "yes" although a later segment of the
    same run limit-cycles; the scenario's verdict (every segment) is given apart."""
    from boostnet.report.tables import regulation_table, scenario_metrics_table
    from boostnet.report.view import EvalView

    art = load_artifacts(arts, tmp_path, ("br", "mlp"))
    m = art.metrics
    sc = "paper_load_double"
    at = (m.controller == "ann_br") & (m.scenario == sc)
    m.loc[at & (m.segment == 1) & (m.metric == "regulates"), "value"] = 0.0
    m.loc[at & (m.segment == 1) & (m.metric == "limit_cycle"), "value"] = 1.0
    ev = EvalView(m, art.evaluate_meta)
    t = scenario_metrics_table(ev, sc)
    assert t.columns[-1] == "regulates"
    rows = [r for r in t.rows if r[0].replace("\\_", "_").split()[0] == "ann_br"]
    assert [r[-1] for r in rows] == ["yes", "no (limit cycle)"]
    assert ev.segment_regulates("ann_br", sc, 0, 0.02) and not ev.regulates("ann_br", sc, 0.02)[0]
    reg = regulation_table(ev, 0.02)
    row = next(r for r in reg.rows if r[0].replace("\\_", "_") == sc)
    assert row[1 + ev.controllers.index("ann_br")].startswith("✗")
    # metrics written before the per-segment metric existed: the steady-state error decides
    old = m[m.metric != "regulates"]
    assert EvalView(old, art.evaluate_meta).segment_regulates("ann_br", sc, 1, 0.02)


def test_the_report_names_sections_by_title_not_by_a_number_that_moves(rendered):
    """The sections are numbered as they come (optional ones come and go), so the text must not
    quote a section's number: "section 7" was the closed-loop section only while the sections
    before it were all present."""
    out, rep = rendered
    md = (out / "report.md").read_text()
    assert re.findall(r"\bsection \d+", md, flags=re.I) == []
    assert "the section *Closed loop*" in md and "the section *The paper's claims*" in md
