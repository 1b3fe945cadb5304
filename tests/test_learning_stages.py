"""split -> search -> train: contract artifacts, determinism, the selection rule, one-line errors."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pandas as pd
import pytest

from boostnet import network
from boostnet.errors import ConfigError
from boostnet.learning import search as fits
from boostnet.learning.dagger import fit_br
from boostnet.learning.search import RESULT_COLUMNS, select_hidden
from boostnet.learning.split import split_indices
from boostnet.pipeline import search, simulate, split, train
from boostnet.pipeline.lineage import adopt

from .stagehelp import files_under, make_cfg, run_stage

CI = ("scale=ci", "simulate.progress=false")


@pytest.fixture(scope="module")
def samples_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("samples")
    simulate.run(make_cfg(f"paths.data_dir={d}", *CI))
    return d


def data_with_samples(samples_dir, dest):
    shutil.copytree(samples_dir / "simulate", dest / "simulate")
    return dest


def cfg(d, *extra):
    return make_cfg(f"paths.data_dir={d}", *CI, *extra)


# ------------------------------------------------------------------------------------------------
# split
# ------------------------------------------------------------------------------------------------
def test_split_fractions_disjoint_cover_and_deterministic(samples_dir, tmp_path):
    outs = []
    for j, extra in enumerate([(), (), ("seed=1",), ("split.train=0.5", "split.val=0.3", "split.test=0.2")]):
        d = data_with_samples(samples_dir, tmp_path / str(j))
        if "seed=1" in extra:  # the seed-0 samples under another split seed: a deliberate import
            adopt(d, "simulate", "the seed-0 samples")
        split.run(cfg(d, *extra))
        outs.append({f.name: f.read_bytes() for f in (d / "split").iterdir() if f.is_file()})
        if j == 0:
            src = pd.read_parquet(d / "simulate" / "samples.parquet")
            parts = {p: pd.read_parquet(d / "split" / f"{p}.parquet") for p in ("train", "val", "test")}
            assert [len(parts[p]) for p in ("train", "val", "test")] == [3601, 1200, 1200]
            assert all(list(df.columns) == list(src.columns) for df in parts.values())
            t = np.concatenate([df["t_s"].to_numpy() for df in parts.values()])
            assert np.array_equal(np.sort(t), src["t_s"].to_numpy())  # disjoint, cover everything
            assert all(df["t_s"].is_monotonic_increasing for df in parts.values())  # time order
            assert pd.api.types.is_integer_dtype(parts["train"]["s_opt"])
        if j == 3:
            assert json.loads(outs[-1]["meta.json"])["rows"] == {"train": 3001, "val": 1800, "test": 1200}
    assert sorted(outs[0]) == ["meta.json", "test.parquet", "train.parquet", "val.parquet"]
    assert outs[0] == outs[1]
    assert outs[0]["train.parquet"] != outs[2]["train.parquet"]


def test_stratified_split_keeps_the_class_balance():
    rng = np.random.default_rng(5)
    labels = (rng.random(1001) < 0.26).astype(int)
    fr = {"train": 0.6, "val": 0.2, "test": 0.2}
    for strat in (None, labels):
        idx = split_indices(len(labels), fr, seed=3, labels=strat)
        assert [len(idx[p]) for p in ("train", "val", "test")] == [601, 200, 200]
        assert np.array_equal(np.sort(np.concatenate(list(idx.values()))), np.arange(1001))
    idx = split_indices(len(labels), fr, seed=3, labels=labels)
    n1 = labels.sum()
    for p, f in fr.items():
        assert abs(labels[idx[p]].sum() - f * n1) <= 1.0, p
    again = split_indices(len(labels), fr, seed=3, labels=labels)
    assert all(np.array_equal(idx[p], again[p]) for p in idx)


# ------------------------------------------------------------------------------------------------
# selection rule
# ------------------------------------------------------------------------------------------------
def synthetic_results():
    acc = {2: [0.90, 0.92, 0.94], 5: [0.96, 0.97, 0.98], 8: [0.975, 0.98, 0.985], 12: [0.97, 0.99, 0.98]}
    rows = [
        {"model": "br", "hidden": h, "seed": s, "val_accuracy": a}
        for h, v in acc.items()
        for s, a in enumerate(v)
    ]
    rows += [{"model": "mlp", "hidden": h, "seed": 0, "val_accuracy": 0.5} for h in acc]
    return pd.DataFrame(rows)


def test_selection_rule_on_a_synthetic_table():
    r = synthetic_results()
    # means: 2 -> .92, 5 -> .97, 8 -> .98, 12 -> .98 (tie: the smaller is best); se(8) = .005/sqrt(3)
    best = select_hidden(r, "br", "best")
    assert best["hidden"] == 8 and best["best_hidden"] == 8
    one = select_hidden(r, "br", "one_se")
    assert one["best_hidden"] == 8 and one["hidden"] == 8  # 5 is .01 below, outside .0029
    r.loc[(r.model == "br") & (r.hidden == 8), "val_accuracy"] = [0.95, 0.98, 1.01]  # se .0173
    one = select_hidden(r, "br", "one_se")
    assert one["best_hidden"] == 8 and one["hidden"] == 5
    assert one["threshold"] == pytest.approx(0.98 - 0.03 / np.sqrt(3))
    assert one["mean_val_accuracy"]["br"]["5"] == pytest.approx(0.97)
    assert one["per_size"]["mlp"]["2"]["n"] == 1 and one["per_size"]["mlp"]["2"]["se"] == 0.0
    assert select_hidden(r, "mlp", "one_se")["hidden"] == 2  # all equal: the smallest
    assert one["paper_hidden"] == 15


def test_one_fit_fan_out_for_search_train_and_dagger():
    """fan_out returns call order whatever the cost order or n_jobs; restarts keep the first best."""
    rng = np.random.default_rng(0)
    X = rng.uniform(-1.0, 1.0, (400, 3))
    y = (X[:, 0] + 0.3 * X[:, 1] ** 2 > 0.1).astype(np.int64)
    data = {"train": (X[:300], y[:300]), "val": (X[300:], y[300:])}
    params = fits.model_params({}, "br", epochs=4)
    calls = [("br", h, 7, params, data) for h in (1, 3, 2)]
    one = fits.fan_out(fits.fit_one, calls, 1, cost=[1.0, 3.0, 2.0])
    two = fits.fan_out(fits.fit_one, calls, 2, cost=[1.0, 3.0, 2.0])
    assert [r["hidden"] for r in one] == [1, 3, 2]

    def strip(rows):
        return [{k: v for k, v in r.items() if k != "fit_time_s"} for r in rows]

    assert strip(one) == strip(two)
    restarts = [fits.fit_one("br", 3, 5 + j, params, data) for j in range(3)]
    best = fits.fit_restarts("br", 3, 5, params, data, restarts=3)
    assert best["seed"] == max(restarts, key=lambda r: r["val_accuracy"])["seed"]
    br = fit_br(*data["train"], 3, params, 5, *data["val"], restarts=3)
    assert br["seed"] == best["seed"] and br["val_accuracy"] == best["val_accuracy"]
    assert np.array_equal(
        network.forward(br["arrays"], X),
        network.forward(fits.fit_restarts("br", 3, 5, params, data, restarts=3, keep=True)["_arrays"], X),
    )


# ------------------------------------------------------------------------------------------------
# end to end at ci scale
# ------------------------------------------------------------------------------------------------
def test_simulate_split_search_train_end_to_end(samples_dir, tmp_path):
    d = data_with_samples(samples_dir, tmp_path / "data")
    split.run(cfg(d))
    sel = search.run(cfg(d, "search.n_jobs=2"))
    res = pd.read_parquet(d / "search" / "results.parquet")
    assert set(RESULT_COLUMNS) <= set(res.columns) and len(res) == 2 * 3 * 2
    assert res[["model", "hidden", "seed"]].drop_duplicates().shape[0] == 12
    assert res.loc[res.model == "br", "gamma"].between(0, res.loc[res.model == "br", "n_params"]).all()
    on_disk = json.loads((d / "search" / "selected.json").read_text())
    assert (
        isinstance(on_disk["hidden"], int)
        and on_disk["hidden"] in (2, 5, 8)
        and on_disk == json.loads(json.dumps(sel))
    )
    # the same search in-process: identical except for the timings
    d2 = data_with_samples(samples_dir, tmp_path / "data2")
    split.run(cfg(d2))
    search.run(cfg(d2, "search.n_jobs=1"))
    res2 = pd.read_parquet(d2 / "search" / "results.parquet")
    pd.testing.assert_frame_equal(res.drop(columns="fit_time_s"), res2.drop(columns="fit_time_s"))
    assert (d / "search" / "selected.json").read_bytes() != b"" and json.loads(
        (d / "search" / "selected.json").read_text()
    )["per_size"] == json.loads((d2 / "search" / "selected.json").read_text())["per_size"]

    summary = train.run(cfg(d))
    test = pd.read_parquet(d / "split" / "test.parquet")
    X, y = test[["vref_v", "vc_v", "il_a"]].to_numpy(), test["s_opt"].to_numpy()
    for m in ("br", "mlp"):
        md = d / "train" / m
        assert {"weights.npz", "model.json", "metrics.json"} <= {p.name for p in md.iterdir()}
        met = json.loads((md / "metrics.json").read_text())
        for k in (
            "test_accuracy",
            "val_accuracy",
            "train_accuracy",
            "confusion_matrix",
            "hidden",
            "fit_time_s",
        ):
            assert k in met, k
        (tn, fp), (fn, tp) = met["confusion_matrix"]
        assert tn + fp + fn + tp == len(test) and tp + fn == int(y.sum())
        assert met["test_accuracy"] == pytest.approx((tn + tp) / len(test))
        arrays, meta = network.load_network(md)
        assert meta["hidden"] == met["hidden"] == on_disk["hidden"] and meta["model"] == m
        assert network.accuracy(arrays, X, y) == met["test_accuracy"] == summary[m]["test_accuracy"]
    br_met = json.loads((d / "train" / "br" / "metrics.json").read_text())
    for k in ("gamma", "n_params", "epochs", "stop_reason"):
        assert k in br_met, k
    # Vref is constant (95 V) in the paper's data: removeconstantrows leaves 4h + 1 parameters
    assert br_met["n_params"] == 4 * br_met["hidden"] + 1
    hist = pd.read_parquet(d / "train" / "br" / "history.parquet")
    assert len(hist) == br_met["epochs"] + 1 and {"epoch", "mse", "gamma", "mu"} <= set(hist.columns)
    # ci budgets are tiny (one restart, few epochs): only "no worse than the majority class" here;
    # that the nets learn the data is tested in test_mlp.py and by the full-scale run
    base = max(y.mean(), 1 - y.mean())
    assert min(summary["mlp"]["test_accuracy"], summary["br"]["test_accuracy"]) >= base - 0.02
    # replicates (issue 16): every restart recorded and saved; the kept one is the selection rule's;
    # one fit on the split's other method (split/alt/)
    seeds = [r["seed"] for r in br_met["restarts"]]
    assert seeds == [0, 1] and all(
        (d / "train" / "br" / "restarts" / str(k) / "weights.npz").is_file() for k in seeds
    )
    # train.select=closed_loop: the passing restart with the smallest margin use on the validation
    # scenarios (every restart's closed-loop result recorded)
    ok = [r for r in br_met["restarts"] if r["cl_passed"]] or br_met["restarts"]
    best = min(
        ok, key=lambda r: (r["cl_worst_use"] if r["cl_worst_use"] is not None else float("inf"), r["seed"])
    )
    assert br_met["seed"] == best["seed"] and br_met["selected_by"] == "closed_loop"
    assert br_met["closed_loop"]["passed"] == best["cl_passed"]
    assert all(
        0 <= r["test_accuracy"] <= 1 and r["n_params"] == br_met["n_params"] for r in br_met["restarts"]
    )
    assert br_met["alt_split"]["method"] == "blocked" and 0 <= br_met["alt_split"]["test_accuracy"] <= 1
    smeta = json.loads((d / "split" / "meta.json").read_text())
    assert (
        smeta["test_with_train_neighbour_share"] > 0.5
        and smeta["alt"]["test_with_train_neighbour_share"] < 0.01
    )
    first = train.run(cfg(tmp_path / "data", "train.select=first", "train.models=[br]"))["br"]
    assert first["seed"] == 0 and first["selected_by"] == "first"  # MATLAB's one initialisation
    # train.hidden overrides selected.json
    d3 = tmp_path / "data3"
    shutil.copytree(d / "split", d3 / "split")
    train.run(cfg(d3, "train.hidden=3", "train.models=[mlp]"))
    assert network.load_network(d3 / "train" / "mlp")[1]["hidden"] == 3 and not (d3 / "train" / "br").exists()


# ------------------------------------------------------------------------------------------------
# bad input: one line on stderr, exit 2, nothing written
# ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "stage,overrides,needle,inputs",
    [
        ("split", ["split.train=0.7"], "split.train+split.val+split.test", "simulate"),
        ("split", ["split.val=0", "split.train=0.8"], "split.val=0", "simulate"),
        ("split", [], "run the 'simulate' stage first", None),
        ("search", ["search.hidden=[0,5]"], "search.hidden", "split"),
        ("search", [], "run the 'split' stage first", None),
        ("train", ["train.hidden=0"], "train.hidden", "split"),
        ("train", ["train.hidden=3"], "run the 'split' stage first", "simulate"),
        ("train", [], "run the 'search' stage first", "split"),
    ],
)
def test_bad_input_one_line_exit_2_nothing_written(samples_dir, tmp_path, stage, overrides, needle, inputs):
    d = tmp_path / "data"
    d.mkdir()
    if inputs == "simulate":
        data_with_samples(samples_dir, d)
    elif inputs == "split":
        src = tmp_path / "src"
        data_with_samples(samples_dir, src)
        split.run(cfg(src))
        shutil.copytree(src / "split", d / "split")
    before = {p: p.read_bytes() for p in files_under(d)}
    r = run_stage(stage, f"paths.data_dir={d}", "scale=ci", *overrides, cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ") and needle in lines[0], r.stderr
    assert {p: p.read_bytes() for p in files_under(d)} == before


def test_blocked_split_is_contiguous_and_has_no_time_neighbours():
    from boostnet.learning.split import neighbour_share

    n, T = 1001, 50e-6
    t = np.arange(n) * T
    fr = {"train": 0.6, "val": 0.2, "test": 0.2}
    b = split_indices(n, fr, seed=0, method="blocked")
    assert b["train"].tolist() == list(range(601)) and b["test"][0] == 801 and b["test"][-1] == n - 1
    r = split_indices(n, fr, seed=0)
    # a random split of a time series: most test samples sit one period from a training sample
    assert neighbour_share(t[r["train"]], t[r["test"]], T) > 0.8
    assert neighbour_share(t[b["train"]], t[b["test"]], T) == 0.0
    # groups (episodes): a neighbour in another episode does not count
    assert neighbour_share([0.0], [0.0], T, group_train=[0], group_test=[1]) == 0.0
    with pytest.raises(ConfigError):
        split_indices(n, fr, seed=0, method="shuffled")


def test_restart_selection_rules():
    rows = [
        {"seed": 0, "val_accuracy": 0.90, "log_evidence": 5.0},
        {"seed": 1, "val_accuracy": 0.95, "log_evidence": 1.0},
        {"seed": 2, "val_accuracy": 0.95, "log_evidence": 9.0},
    ]
    assert fits.select_fit(rows, "val_accuracy")["seed"] == 1  # ties: the lowest seed
    assert fits.select_fit(rows, "evidence")["seed"] == 2
    assert fits.select_fit(rows, "first")["seed"] == 0
    nan = [dict(r, log_evidence=float("nan")) for r in rows]  # the MLP has no evidence
    assert fits.select_fit(nan, "evidence")["seed"] == 1
    with pytest.raises(ConfigError, match="select"):
        fits.select_fit(rows, "best")


def test_the_progress_bar_advances_by_each_fits_cost(monkeypatch):
    """The search runs its longest fits first; counting fits, 1/180 done after a minute read as a
    3-hour run. The bar's total is the summed cost and each finished fit adds its own cost."""
    from boostnet.learning import search

    seen = {}

    class Bar:
        def __init__(self, total, **kw):
            seen["total"], seen["updates"] = total, []

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            return False

        def set_postfix_str(self, s, refresh=True):
            seen["postfix"] = s

        def update(self, n):
            seen["updates"].append(n)

    monkeypatch.setattr(search, "tqdm", Bar)
    out = search.fan_out(lambda x: 10 * x, [(1,), (3,), (2,)], 1, cost=[1.0, 3.0, 2.0], progress=True)
    assert out == [10, 30, 20]  # results in call order
    assert seen["total"] == 6.0 and seen["updates"] == [3.0, 2.0, 1.0]  # longest first, by cost
    assert seen["postfix"] == "3/3 fits"


def test_the_blocked_split_sizes_validation_by_its_own_fraction():
    from boostnet.learning.split import split_indices

    parts = split_indices(100, {"train": 0.5, "val": 0.3, "test": 0.2}, seed=0, method="blocked")
    assert [len(parts[k]) for k in ("train", "val", "test")] == [50, 30, 20]
    assert parts["val"][0] == 50 and parts["test"][0] == 80  # contiguous blocks in time order
