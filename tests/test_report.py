"""The report stage: renders from small synthetic artifacts, self-contained HTML, verdicts follow
the numbers, missing inputs name their stage, same artifacts -> same bytes."""

from __future__ import annotations

import json
import re
import shutil

import numpy as np
import pandas as pd
import pytest

from boostnet import artifact_io
from boostnet.errors import MissingArtifactError
from boostnet.metrics import run_metrics
from boostnet.network import save_network
from boostnet.report import stage
from boostnet.report.artifacts import load_artifacts
from boostnet.scenario import load_scenario

from .conftest import PAPER, SCENARIO_DIR
from .stagehelp import make_cfg, run_stage

FEATURES = ["vref_v", "vc_v", "il_a"]
CONTROLLERS = ["mpc", "ann_br", "ann_mlp", "pi_paper"]
SCENARIOS = ["paper_normal", "paper_load_disconnect", "paper_load_double"]
EXPERT = {"name": "mpc", "horizon": 1, "cost": "current_reference", "k_a_per_v": 10.0, "i_bias_a": 6.5,
          "i_max_a": 40.0, "load_feedforward": False}
PLANT = dict(PAPER, name="paper")


# ---------------------------------------------------------------------------------------------
# fixture artifacts: synthetic, schema-correct, small
# ---------------------------------------------------------------------------------------------
def _samples(n=2001, T=50e-6, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(n) * T
    v = 70.0 + 25.6 * (1 - np.exp(-t / 0.03)) + rng.normal(0, 0.05, n)
    i = np.clip(40.0 * np.exp(-t / 0.05) + rng.uniform(0, 8, n), 0, None)
    s = (i < 10.0 * (95.0 - v) + 6.5).astype(np.int64)
    load = np.where(t < 0.05, 20.0, 10.0)
    return pd.DataFrame({"t_s": t, "vref_v": np.full(n, 95.0), "vc_v": v, "il_a": i, "s_opt": s,
                         "load_ohm": load, "vin_v": np.full(n, 70.0)})


def _confusion(n, acc):
    wrong = round(n * (1 - acc))
    fp, fn = wrong - wrong // 3, wrong // 3
    pos = int(0.26 * n)
    return [[n - pos - fp, fp], [fn, pos - fn]]


def _network(model, h, rng, x_min, x_max):
    arrays = {"W1": rng.normal(0, 1.5, (h, 3)), "b1": rng.normal(0, 0.5, h), "W2": rng.normal(0, 1, h),
              "b2": 0.1, "x_min": x_min, "x_max": x_max,
              "y_gain": 0.5 if model == "br" else 1.0, "y_offset": 0.5 if model == "br" else 0.0,
              "threshold": 0.5 if model == "br" else 0.0}
    return arrays


def _trace(controller, sc, T=1e-3):
    t = np.arange(round(sc.duration_s / T) + 1) * T
    load = np.array([sc.load_ohm.at(x) for x in t])
    ev = sc.event_times()
    if controller == "pi_paper":
        v = 70 + 106 * (1 - np.exp(-t / 0.05)) + 60 * np.exp(-(((t - 0.1) / 0.04) ** 2))
        il = 5 + 400 * np.exp(-(((t - 0.06) / 0.03) ** 2))
    else:
        v = 70 + 25 * (1 - np.exp(-t / 0.03))
        for te in ev:
            r0, r1 = sc.load_ohm.at(te - 1e-9), sc.load_ohm.at(te)
            sign = 1.0 if r1 > r0 else -1.0
            v = v + np.where(t >= te, sign * 0.5 * np.exp(-(t - te) / 0.05), 0.0)
        if controller != "mpc":
            v = v + 0.01 * np.sin(2 * np.pi * 50 * t)
        il = np.minimum(40.0, np.where(np.isfinite(load), v ** 2 / (load * 70.0), 0.0) + 200 * np.exp(-t / 0.02))
    s = (np.arange(t.size) % 4 == 0).astype(float)
    return pd.DataFrame({"controller": controller, "scenario": sc.name, "t_s": t, "vref_v": np.full(t.size, 95.0),
                         "vc_v": v, "il_a": il, "s": s, "load_ohm": load})


def write_fixtures(d, test_accuracy=0.98, hidden=5):
    rng = np.random.default_rng(0)
    s = _samples()
    artifact_io.write_parquet(s, d / "simulate" / "samples.parquet")
    artifact_io.write_json({"stage": "simulate", "rows": len(s), "seed": 0, "boostnet_version": "0.1.0",
                   "rows_per_class": {"0": int((s.s_opt == 0).sum()), "1": int(s.s_opt.sum())},
                   "config": {"expert": EXPERT, "plant": PLANT, "scale": {"name": "ci"}, "seed": 0},
                   "scenario": {"name": "train", "duration_s": 0.1, "load_ohm": [[0.0, 20.0], [0.05, 10.0]],
                                "vref_v": [[0.0, 95.0]], "vin_v": [[0.0, 70.0]]}}, d / "simulate" / "meta.json")
    perm = rng.permutation(len(s))
    a, b = int(0.6 * len(s)), int(0.8 * len(s))
    for name, idx in (("train", perm[:a]), ("val", perm[a:b]), ("test", perm[b:])):
        artifact_io.write_parquet(s.iloc[np.sort(idx)].reset_index(drop=True), d / "split" / f"{name}.parquet")
    n_test = len(s) - b

    rows = []
    for m in ("br", "mlp"):
        for h in (2, 5, 8):
            for seed in (0, 1):
                row = {"model": m, "hidden": h, "seed": seed, "val_accuracy": 0.9 + 0.01 * h + 0.002 * seed,
                       "train_accuracy": 0.91 + 0.01 * h, "fit_time_s": 0.1 * h}
                if m == "br":
                    row.update(gamma=3.0 * h, n_params=5 * h + 1, epochs=50)
                rows.append(row)
    res = pd.DataFrame(rows)
    artifact_io.write_parquet(res, d / "search" / "results.parquet")
    artifact_io.write_json({"hidden": hidden, "rule": "one_se", "select_by": "br", "best_hidden": 8, "paper_hidden": 15},
                  d / "search" / "selected.json")

    x_min = s[FEATURES].min().to_numpy().copy()
    x_max = s[FEATURES].max().to_numpy().copy()
    x_min[0], x_max[0] = 95.0, 95.0
    for m in ("br", "mlp"):
        acc = test_accuracy if m == "br" else 0.97
        met = {"test_accuracy": acc, "val_accuracy": acc + 0.001, "train_accuracy": acc + 0.002,
               "confusion_matrix": _confusion(n_test, acc), "hidden": hidden, "fit_time_s": 1.5}
        if m == "br":
            met.update(gamma=17.3, n_params=5 * hidden + 1, epochs=50, stop_reason="epochs")
            e = np.arange(51)
            artifact_io.write_parquet(pd.DataFrame({"epoch": e, "mse": 0.2 * np.exp(-e / 10) + 0.02, "ssx": 5 + 0.1 * e,
                                           "gamma": 17.3 * (1 - np.exp(-e / 8)), "alpha": np.full(51, 0.01),
                                           "beta": np.full(51, 50.0), "mu": np.full(51, 0.005),
                                           "gradient": np.exp(-e / 5)}), d / "train" / "br" / "history.parquet")
        artifact_io.write_json(met, d / "train" / m / "metrics.json")
        save_network(d / "train" / m, _network(m, hidden, rng, x_min, x_max),
                     {"model": m, "features": FEATURES, "hidden": hidden})

    scs = [load_scenario(n, SCENARIO_DIR) for n in SCENARIOS]
    traces, metrics, div = [], [], {}
    for c in CONTROLLERS:
        div[c] = {}
        for sc in scs:
            tr = _trace(c, sc)
            traces.append(tr)
            agree = (np.arange(len(tr)) % 50 != 0).astype(float) if c.startswith("ann") else None
            rows = run_metrics(tr.t_s, tr.vc_v, tr.il_a, tr.s, tr.vref_v, sc.event_times(), agree=agree)
            rows.append({"segment": 0, "metric": "failed_to_boost", "value": 0.0})
            metrics.append(pd.DataFrame(rows).assign(controller=c, scenario=sc.name))
            div[c][sc.name] = False
    artifact_io.write_parquet(pd.concat(traces, ignore_index=True), d / "evaluate" / "traces.parquet")
    me = pd.concat(metrics, ignore_index=True)[["controller", "scenario", "segment", "metric", "value"]]
    artifact_io.write_parquet(me, d / "evaluate" / "metrics.parquet")
    artifact_io.write_json({"stage": "evaluate", "diverged": div, "scenarios": {sc.name: sc.to_dict() for sc in scs},
                   "config": {"evaluate": {"band": 0.02, "steady_window_s": 0.01}}}, d / "evaluate" / "meta.json")
    artifact_io.write_json({"scenario": "paper_normal", "cost": "paper_literal", "horizon": 1, "switch_on_share": 0.0,
                   "vc_max_v": 70.29, "vc_final_v": 69.74, "vin_v": 70.0, "vref_v": 95.0, "boosted": False},
                  d / "evaluate" / "paper_literal.json")
    return d


def _cfg(data, reports, *extra):
    # low resolution keeps the test fast; the size and self-containment checks do not depend on it
    return make_cfg(f"paths.data_dir={data}", f"paths.reports_dir={reports}", "++report.dpi=50",
                    "++report.decision_grid=100", *extra)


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
    assert metrics["train.br.test_accuracy"] == pytest.approx(0.98)
    assert "git" not in " ".join(metrics)

    # the content: reproduction table, errata with the literal failure, every paper scenario
    assert "| claim |" in md and "reproduced" in md
    assert "never boosts" in md and "69.74 V" in md
    for s in SCENARIOS:
        assert md.count(f"traces_{s}.png") == 1 and md.count(f"*{s} (paper Fig.") == 1
    assert "off scale" in md  # pi_paper's ~230 V peak is clipped and said so
    assert _claim(rep, "accuracy").verdict == "reproduced"
    assert _claim(rep, "hidden").verdict == "differs"          # 5 selected, paper 15
    assert _claim(rep, "literal").verdict == "not reproduced"
    assert _claim(rep, "computation").verdict == "not measured"  # no bench.json in the fixture
    assert _claim(rep, "pi_overshoot_pi_paper").verdict in ("reproduced", "differs")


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
    m["test_accuracy"] = 0.90
    artifact_io.write_json(m, p)
    artifact_io.write_json({"hidden": 15, "rule": "best", "select_by": "br", "best_hidden": 15, "paper_hidden": 15},
                  d / "search" / "selected.json")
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
    assert "90.00 %" in row and "not reproduced" in row


def test_disconnect_verdict_from_the_metric(arts, tmp_path):
    """Raise the overshoot after the load disconnection above the 1 % tolerance: the verdict flips."""
    from boostnet.report.claims import TOLERANCES, Context, c_disconnect
    from boostnet.report.view import EvalView

    art = load_artifacts(arts, tmp_path, ("br", "mlp"))

    def verdict():
        cx = Context(art=art, ev=EvalView(art.metrics, art.evaluate_meta), expert=EXPERT, plant=PLANT, tol=TOLERANCES)
        return c_disconnect(cx)

    assert verdict().verdict == "reproduced"
    m = art.metrics
    sel = (m.controller == "ann_br") & (m.scenario == "paper_load_disconnect") & (m.segment == 1) & \
          (m.metric == "overshoot_pct")
    m.loc[sel, "value"] = 3.0
    c = verdict()
    assert c.verdict == "not reproduced" and c.measured.startswith("3.00 %")


@pytest.mark.parametrize("path,stage_name", [
    ("simulate/meta.json", "simulate"),
    ("split/test.parquet", "split"),
    ("search/selected.json", "search"),
    ("train/mlp/weights.npz", "train"),
    ("train/br/history.parquet", "train"),
    ("evaluate/metrics.parquet", "evaluate"),
])
def test_missing_artifact_raises_with_stage(arts, tmp_path, path, stage_name):
    d = tmp_path / "data"
    shutil.copytree(arts, d)
    (d / path).unlink()
    with pytest.raises(MissingArtifactError) as err:
        load_artifacts(d, tmp_path / "reports")
    assert err.value.stage == stage_name and path.split("/")[-1] in str(err.value)


@pytest.mark.parametrize("path,stage_name", [("train/br/metrics.json", "train"), ("evaluate/traces.parquet", "evaluate")])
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
    artifact_io.write_json({"decision_cost": {  # the schema of `make bench` (a subset)
        "hidden": 15, "ann_flops": 282, "mpc_flops": {"1": 29, "2": 87}, "mpc_c_us": {"1": 0.012, "2": 0.023},
        "ann_by_hidden": {"5": {"c": 0.07}, "15": {"c": 0.215}}, "crossover_horizon_flops": 4,
        "crossover_horizon_time_by_impl": {"C -O2 scalar": 6},
        "mpc_over_ann_time_ratio_at_N1": {"C -O2 scalar": {"median": 0.055, "unit": "x"}}}}, out / "bench.json")
    artifact_io.write_text("# Benchmarks\n\n## Decision cost\n\n| case | µs |\n|---|---:|\n| mpc | 4.0 |\n\nSee `bench/`.\n\n"
                  "![cost](figures/mpc_decision_cost.png)\n", out / "bench.md")
    from boostnet.report.figures import Figure, png
    tiny = Figure(figsize=(1, 1))
    tiny.add_subplot().plot([0, 1])
    artifact_io.write_bytes(png(tiny, 20), out / "figures" / "mpc_decision_cost.png")   # referenced by bench.md
    artifact_io.write_bytes(png(tiny, 21), out / "mpc_decision_cost_batch.png")         # not referenced: own figure
    rep = stage.run(_cfg(arts, out))
    c = _claim(rep, "computation")
    assert c.verdict == "not reproduced" and "ops 29 vs 282" in c.measured and "C 12 vs 215 ns" in c.measured
    assert "trained 5-neuron net: C 70 ns" in c.reason
    md = (out / "report.md").read_text()
    assert "\n### Decision cost\n" in md and "| mpc | 4.0 |" in md and "# Benchmarks" not in md
    html = (out / "report.html").read_text()
    assert "<h3>Decision cost</h3>" in html and "<td class=\"l\">mpc</td>" in html
    assert json.loads((out / "metrics.json").read_text())["bench.decision_cost.mpc_c_us.1"] == 0.012
    refs = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md)
    assert "figures/mpc_decision_cost.png" in refs and "mpc_decision_cost_batch.png" in refs
    assert all((out / r).is_file() for r in refs)
    srcs = re.findall(r'\bsrc="([^"]*)"', html)
    assert len(srcs) == len(refs) and all(x.startswith("data:image/png;base64,") for x in srcs)


@pytest.mark.parametrize("opts,key", [({"dpii": 80}, "report.dpii"), ({"dpi": -1}, "report.dpi"),
                                      ({"tolerances": {"accuracy": 1}}, "report.tolerances.accuracy")])
def test_bad_report_options(opts, key):
    from boostnet.errors import ConfigError
    from boostnet.report.build import options

    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        options(opts)
    assert options({"tolerances": {"accuracy_pt": 2.0}})["tolerances"]["accuracy_pt"] == 2.0
