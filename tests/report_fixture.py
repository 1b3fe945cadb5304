"""The report's synthetic fixture artifacts: schema-correct, small (shared by the report tests).

No pipeline stage is imported here, so tests of the verdict rules can build the fixture without the
stages package.
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd

from boostnet import artifact_io
from boostnet.metrics import run_metrics
from boostnet.network import save_network
from boostnet.pipeline.lineage import adopt
from boostnet.scenario import load_scenario

from .conftest import PAPER, SCENARIO_DIR

FEATURES = ["vref_v", "vc_v", "il_a"]
CONTROLLERS = ["mpc", "ann_br", "ann_mlp", "pi_paper"]
SCENARIOS = ["paper_normal", "paper_load_disconnect", "paper_load_double"]
EXPERT = {
    "name": "mpc",
    "horizon": 1,
    "cost": "current_reference",
    "k_a_per_v": 10.0,
    "i_bias_a": 6.5,
    "i_max_a": 40.0,
    "load_feedforward": False,
}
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
    return pd.DataFrame(
        {
            "t_s": t,
            "vref_v": np.full(n, 95.0),
            "vc_v": v,
            "il_a": i,
            "s_opt": s,
            "load_ohm": load,
            "vin_v": np.full(n, 70.0),
        }
    )


def _confusion(n, acc):
    wrong = round(n * (1 - acc))
    fp, fn = wrong - wrong // 3, wrong // 3
    pos = int(0.26 * n)
    return [[n - pos - fp, fp], [fn, pos - fn]]


def _network(model, h, rng, x_min, x_max):
    arrays = {
        "W1": rng.normal(0, 1.5, (h, 3)),
        "b1": rng.normal(0, 0.5, h),
        "W2": rng.normal(0, 1, h),
        "b2": 0.1,
        "x_min": x_min,
        "x_max": x_max,
        "y_gain": 0.5 if model == "br" else 1.0,
        "y_offset": 0.5 if model == "br" else 0.0,
        "threshold": 0.5 if model == "br" else 0.0,
    }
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
        il = np.minimum(
            40.0, np.where(np.isfinite(load), v**2 / (load * 70.0), 0.0) + 200 * np.exp(-t / 0.02)
        )
    s = (np.arange(t.size) % 4 == 0).astype(float)
    return pd.DataFrame(
        {
            "controller": controller,
            "scenario": sc.name,
            "t_s": t,
            "vref_v": np.full(t.size, 95.0),
            "vc_v": v,
            "il_a": il,
            "s": s,
            "load_ohm": load,
        }
    )


def write_fixtures(d, test_accuracy=0.973, hidden=5):
    rng = np.random.default_rng(0)
    s = _samples()
    artifact_io.write_parquet(s, d / "simulate" / "samples.parquet")
    artifact_io.write_json(
        {
            "stage": "simulate",
            "rows": len(s),
            "seed": 0,
            "boostnet_version": "0.1.0",
            "rows_per_class": {"0": int((s.s_opt == 0).sum()), "1": int(s.s_opt.sum())},
            "config": {"expert": EXPERT, "plant": PLANT, "scale": {"name": "ci"}, "seed": 0},
            "scenario": {
                "name": "train",
                "duration_s": 0.1,
                "load_ohm": [[0.0, 20.0], [0.05, 10.0]],
                "vref_v": [[0.0, 95.0]],
                "vin_v": [[0.0, 70.0]],
            },
        },
        d / "simulate" / "meta.json",
    )
    perm = rng.permutation(len(s))
    a, b = int(0.6 * len(s)), int(0.8 * len(s))
    for name, idx in (("train", perm[:a]), ("val", perm[a:b]), ("test", perm[b:])):
        artifact_io.write_parquet(
            s.iloc[np.sort(idx)].reset_index(drop=True), d / "split" / f"{name}.parquet"
        )
    n_test = len(s) - b

    rows = []
    for m in ("br", "mlp"):
        for h in (2, 5, 8):
            for seed in (0, 1):
                row = {
                    "model": m,
                    "hidden": h,
                    "seed": seed,
                    "val_accuracy": 0.9 + 0.01 * h + 0.002 * seed,
                    "train_accuracy": 0.91 + 0.01 * h,
                    "fit_time_s": 0.1 * h,
                }
                if m == "br":
                    row.update(gamma=3.0 * h, n_params=5 * h + 1, epochs=50)
                rows.append(row)
    res = pd.DataFrame(rows)
    artifact_io.write_parquet(res, d / "search" / "results.parquet")
    artifact_io.write_json(
        {"hidden": hidden, "rule": "one_se", "select_by": "br", "best_hidden": 8, "paper_hidden": 15},
        d / "search" / "selected.json",
    )

    x_min = s[FEATURES].min().to_numpy().copy()
    x_max = s[FEATURES].max().to_numpy().copy()
    x_min[0], x_max[0] = 95.0, 95.0
    for m in ("br", "mlp"):
        acc = test_accuracy if m == "br" else 0.97
        cm = _confusion(n_test, acc)
        met = {
            "test_accuracy": (cm[0][0] + cm[1][1]) / n_test,  # what the confusion matrix says
            "val_accuracy": acc + 0.001,
            "train_accuracy": acc + 0.002,
            "confusion_matrix": cm,
            "hidden": hidden,
            "fit_time_s": 1.5,
        }
        if m == "br":
            met.update(gamma=17.3, n_params=5 * hidden + 1, epochs=50, stop_reason="epochs")
            e = np.arange(51)
            artifact_io.write_parquet(
                pd.DataFrame(
                    {
                        "epoch": e,
                        "mse": 0.2 * np.exp(-e / 10) + 0.02,
                        "ssx": 5 + 0.1 * e,
                        "gamma": 17.3 * (1 - np.exp(-e / 8)),
                        "alpha": np.full(51, 0.01),
                        "beta": np.full(51, 50.0),
                        "mu": np.full(51, 0.005),
                        "gradient": np.exp(-e / 5),
                    }
                ),
                d / "train" / "br" / "history.parquet",
            )
        artifact_io.write_json(met, d / "train" / m / "metrics.json")
        save_network(
            d / "train" / m,
            _network(m, hidden, rng, x_min, x_max),
            {"model": m, "features": FEATURES, "hidden": hidden},
        )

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
    artifact_io.write_json(
        {
            "stage": "evaluate",
            "diverged": div,
            "scenarios": {sc.name: sc.to_dict() for sc in scs},
            # the shipped files' bytes, as evaluate records them (claims count only shipped scenarios)
            "scenario_sha256": {n: artifact_io.file_sha256(SCENARIO_DIR / f"{n}.yaml") for n in SCENARIOS},
            "config": {"evaluate": {"band": 0.02, "steady_window_s": 0.01}},
        },
        d / "evaluate" / "meta.json",
    )
    artifact_io.write_json(
        {
            "scenario": "paper_normal",
            "cost": "paper_literal",
            "horizon": 1,
            "switch_on_share": 0.0,
            "vc_max_v": 70.29,
            "vc_final_v": 69.74,
            "vin_v": 70.0,
            "vref_v": 95.0,
            "boosted": False,
        },
        d / "evaluate" / "paper_literal.json",
    )
    record_lineage(d)
    return d


def record_lineage(d, stages=("simulate", "split", "search", "train", "evaluate")):
    """Give the fixture folders the lineage records a reader requires (the import step, with the
    descriptive fields a stage's meta.json carries kept)."""
    for stage in stages:
        meta = d / stage / "meta.json"
        extra = json.loads(meta.read_text()) if meta.is_file() else {}
        adopt(d, stage, "tests/report_fixture.py", extra=extra)


def report_cfg(data, reports, *extra, dpi: int = 50, decision_grid: int = 100):
    """The report stage's config on fixture artifacts; low resolution keeps the tests fast (the size
    and self-containment checks do not depend on it)."""
    from .stagehelp import make_cfg

    return make_cfg(
        f"paths.data_dir={data}",
        f"paths.reports_dir={reports}",
        f"++report.dpi={dpi}",
        f"++report.decision_grid={decision_grid}",
        *extra,
    )
