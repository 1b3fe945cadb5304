"""The MLP baseline and the common network format (save/load, numpy forward = each model's own output)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from boostnet import network
from boostnet.errors import ConfigError, MissingArtifactError
from boostnet.learning.mlp import MLPNetwork
from boostnet.learning.trainbr import BRNetwork
from boostnet.pipeline import simulate

from .stagehelp import make_cfg

FEATURES = ["vref_v", "vc_v", "il_a"]


@pytest.fixture(scope="module")
def mpc_data(tmp_path_factory):
    """The ci-scale MPC log (6001 rows), split 60/40 at random: our data, small."""
    d = tmp_path_factory.mktemp("sim")
    simulate.run(make_cfg(f"paths.data_dir={d}", "scale=ci", "simulate.progress=false"))
    import pandas as pd

    df = pd.read_parquet(d / "simulate" / "samples.parquet")
    X, y = df[FEATURES].to_numpy(), df["s_opt"].to_numpy()
    idx = np.random.default_rng(0).permutation(len(df))
    tr, va = idx[: int(0.6 * len(df))], idx[int(0.6 * len(df)) :]
    return X[tr], y[tr], X[va], y[va]


@pytest.fixture(scope="module")
def mlp(mpc_data):
    Xtr, ytr, _, _ = mpc_data
    # L-BFGS restarts can stall near the base rate (seed 0 here: 79 %), hence a fixed good seed
    return MLPNetwork(hidden=4, random_state=2).fit(Xtr, ytr)


@pytest.fixture(scope="module")
def br(mpc_data):
    Xtr, ytr, _, _ = mpc_data
    return BRNetwork(hidden=4, epochs=40, random_state=0).fit(Xtr, ytr)


def test_mlp_learns_our_data_well_above_base_rate(mlp, mpc_data):
    _, _, Xva, yva = mpc_data
    base = max(yva.mean(), 1 - yva.mean())
    acc = mlp.score(Xva, yva)
    assert base < 0.8 and acc >= 0.95, (base, acc)
    assert mlp.n_params_ == 4 * 3 + 2 * 4 + 1 and mlp.classes_.tolist() == [0, 1]


def test_mlp_output_is_sklearns_own_forward_pass(mlp, mpc_data):
    _, _, Xva, _ = mpc_data
    Xs = mlp.x_scaler_.transform(Xva)  # the same mapminmax as BR, fitted on train data
    assert Xs.min() >= -1.0 - 0.1 and np.allclose(mlp.x_scaler_.x_min_, mpc_data[0].min(axis=0))
    np.testing.assert_allclose(mlp.predict_proba(Xva), mlp.clf_.predict_proba(Xs), rtol=1e-10, atol=1e-12)
    assert np.array_equal(mlp.predict(Xva), mlp.clf_.predict(Xs))


@pytest.mark.parametrize("which", ["br", "mlp"])
def test_forward_equals_each_models_own_output(which, br, mlp, mpc_data):
    _, _, Xva, _ = mpc_data
    est = br if which == "br" else mlp
    arrays = network.br_to_network(est) if which == "br" else est.to_arrays()
    out = network.forward(arrays, Xva)
    np.testing.assert_allclose(out, est.decision_function(Xva), rtol=1e-12, atol=1e-12)
    assert np.array_equal(network.decide(arrays, Xva), est.predict(Xva))
    assert network.decide(arrays, Xva).dtype == np.int64
    assert network.forward(arrays, Xva[0]).shape == (1,)  # one row
    if which == "br":
        assert float(arrays["threshold"]) == 0.5
    else:
        assert (float(arrays["y_gain"]), float(arrays["y_offset"]), float(arrays["threshold"])) == (
            1.0,
            0.0,
            0.0,
        )


@pytest.mark.parametrize("which", ["br", "mlp"])
def test_saved_common_format_reproduces_each_model(which, br, mlp, mpc_data, tmp_path):
    _, _, Xva, _ = mpc_data
    est = br if which == "br" else mlp
    arrays = network.br_to_network(est) if which == "br" else est.to_arrays()
    network.save_network(tmp_path / which, arrays, {"model": which, "features": FEATURES})
    got, _ = network.load_network(tmp_path / which)
    np.testing.assert_allclose(network.forward(got, Xva), est.decision_function(Xva), rtol=1e-12, atol=1e-12)
    assert np.array_equal(network.decide(got, Xva), est.predict(Xva))


def test_save_load_round_trip(tmp_path, mlp, mpc_data):
    arrays = mlp.to_arrays()
    network.save_network(tmp_path / "m", arrays, {"model": "mlp", "features": FEATURES, "seed": 1})
    assert sorted(p.name for p in (tmp_path / "m").iterdir()) == ["model.json", "weights.npz"]
    got, meta = network.load_network(tmp_path / "m")
    assert set(got) == set(network.ARRAY_KEYS)
    for k in network.ARRAY_KEYS:
        assert np.array_equal(got[k], arrays[k]) and got[k].shape == arrays[k].shape
    assert meta["model"] == "mlp" and meta["hidden"] == 4 and meta["features"] == FEATURES
    assert meta["activation"] == "tanh" and meta["output"] == "logit" and meta["seed"] == 1
    np.load(tmp_path / "m" / "weights.npz", allow_pickle=False)  # no pickle inside
    assert np.array_equal(network.decide(got, mpc_data[2]), mlp.predict(mpc_data[2]))


def test_load_refuses_missing_and_mismatched_files(tmp_path, mlp):
    d = tmp_path / "m"
    with pytest.raises(MissingArtifactError, match="run the 'train' stage first"):
        network.load_network(d)
    network.save_network(d, mlp.to_arrays(), {"model": "mlp", "features": FEATURES})
    meta = json.loads((d / "model.json").read_text())
    (d / "model.json").write_text(json.dumps(dict(meta, hidden=15)))
    with pytest.raises(
        MissingArtifactError, match=r"inconsistent.*W1 has shape \(4, 3\), expected \(15, 3\)"
    ):
        network.load_network(d)
    (d / "model.json").write_text(json.dumps(dict(meta, features=FEATURES[:2])))
    with pytest.raises(MissingArtifactError, match="inconsistent"):
        network.load_network(d)
    bad = dict(mlp.to_arrays(), W2=np.zeros(3))
    np.savez(d / "weights.npz", **bad)
    (d / "model.json").write_text(json.dumps(meta))
    with pytest.raises(MissingArtifactError, match="W2 has shape"):
        network.load_network(d)
    with pytest.raises(ConfigError, match="common network format"):
        network.save_network(d, bad, {"model": "mlp", "features": FEATURES})
    with pytest.raises(ConfigError, match="metadata.features"):
        network.save_network(d, mlp.to_arrays(), {"model": "mlp", "features": ["a"]})


def test_mlp_param_errors_name_the_parameter(mpc_data):
    Xtr, ytr, _, _ = mpc_data
    for kw, key in [({"hidden": 0}, "hidden"), ({"solver": "newton"}, "solver"), ({"tol": 0.0}, "tol")]:
        with pytest.raises(ConfigError, match=key):
            MLPNetwork(**kw).fit(Xtr, ytr)
    with pytest.raises(ConfigError, match="both classes"):
        MLPNetwork(hidden=2).fit(Xtr, np.zeros(len(Xtr), dtype=int))


@pytest.mark.parametrize("which", ["br", "mlp"])
def test_decide_on_controller_batches(which, br, mlp):
    """What the closed-loop ANN controller calls every period on a batch of states: one decision per
    row, the same as row by row, and the same as the estimator's own predict (scikit-learn's forward
    pass for the MLP, the torch forward for BR)."""
    est = br if which == "br" else mlp
    arrays = network.as_arrays(network.br_to_network(br) if which == "br" else mlp.to_arrays())
    v, i = np.meshgrid(np.linspace(70, 100, 20), np.linspace(0, 40, 10))
    X = np.column_stack([np.full(v.size, 95.0), v.ravel(), i.ravel()])
    out = network.decide(arrays, X)
    assert out.shape == (200,) and out.dtype == np.int64 and set(np.unique(out)) == {0, 1}
    rows = [network.decide(arrays, x) for x in X]  # a (d,) row gives shape (1,)
    assert all(r.shape == (1,) for r in rows)
    assert np.array_equal(out, np.concatenate(rows))
    assert np.array_equal(out, est.predict(X))
    for sub in (X[:1], X[7:8], X[:0]):
        assert np.array_equal(network.decide(arrays, sub), est.predict(sub) if len(sub) else np.zeros(0))


def test_both_estimators_check_their_hyperparameters_alike():
    """The shared checks (errors.check_number / check_random_state): numpy scalars pass, bools do not,
    and only the BR net takes a numpy Generator as random_state."""
    X = np.random.default_rng(0).uniform(size=(40, 3))
    y = (X[:, 0] > 0.5).astype(np.int64)
    BRNetwork(hidden=np.int64(2), epochs=2, mu=np.float64(0.01), random_state=np.random.default_rng(1)).fit(
        X, y
    )
    MLPNetwork(hidden=np.int64(2), max_iter=5, alpha=np.float64(1e-4), random_state=np.int64(1)).fit(X, y)
    with pytest.raises(ConfigError, match="random_state=Generator.*None or an integer >= 0"):
        MLPNetwork(hidden=2, random_state=np.random.default_rng(1)).fit(X, y)
    for est in (BRNetwork(hidden=True), MLPNetwork(hidden=True)):
        with pytest.raises(ConfigError, match="hidden=True"):
            est.fit(X, y)


def test_stop_reason_is_the_fits_own_when_fits_run_in_threads():
    """Convergence comes from sklearn's warnings, whose filters are process-wide: fits in threads
    (joblib inside a Hydra joblib job) once recorded each other's, so a fit said 'converged' or
    'max_iter' depending on its neighbour (found by the SLURM-vs-joblib sweep comparison)."""
    from joblib import Parallel, delayed

    rng = np.random.default_rng(0)
    X = rng.normal(size=(400, 3))
    y = (X[:, 0] + 0.3 * rng.normal(size=400) > 0).astype(int)

    def fit(h, it):
        return MLPNetwork(hidden=h, max_iter=it, random_state=0).fit(X, y).stop_reason_

    calls = [(2, 5), (4, 2000), (2, 2000), (4, 5)] * 3
    alone = [fit(*c) for c in calls]
    assert set(alone) == {"max_iter", "converged"}  # both outcomes present: the check can fail
    assert Parallel(n_jobs=2, backend="threading")(delayed(fit)(*c) for c in calls) == alone
