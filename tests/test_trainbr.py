"""Tests for boostnet.learning: mapminmax and the trainbr (Bayesian-regularised LM) network."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from sklearn.base import clone
from sklearn.linear_model import BayesianRidge
from sklearn.model_selection import GridSearchCV

from boostnet import network
from boostnet.learning.scaling import MapMinMax
from boostnet.learning.trainbr import (
    BRNetwork,
    evidence_fixed_point,
    forward,
    jacobian,
    n_params,
    pack_params,
    unpack_params,
)


@pytest.fixture(autouse=True, scope="module")
def _one_torch_thread():
    """Small problems gain nothing from threads, and shared cores make OpenMP hand-offs slow."""
    old = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(old)


def converter_like(n, seed=0):
    """3 inputs shaped like the MPC log (vref ~95, vc 70..100, il 0..40), 0/1 switch target."""
    rng = np.random.default_rng(seed)
    vref = 95.0 + rng.normal(0.0, 0.5, n)
    vc = rng.uniform(70.0, 100.0, n)
    il = rng.uniform(0.0, 40.0, n)
    X = np.column_stack([vref, vc, il])
    return X, (il < 10.0 * (vref - vc) + 6.5).astype(int)


def matlab_sine(seed=0):
    """MATLAB's trainbr doc example: p = -1:0.05:1, t = sin(2 pi p) + 0.1 randn."""
    rng = np.random.default_rng(seed)
    p = np.linspace(-1.0, 1.0, 41)
    return p[:, None], np.sin(2 * np.pi * p) + 0.1 * rng.standard_normal(p.size)


# ------------------------------------------------------------------------------------------------
# MapMinMax
# ------------------------------------------------------------------------------------------------
def test_mapminmax_matches_matlab_rule_and_inverts():
    x = np.array([[0.0, 5.0, -2.0], [10.0, 5.0, 2.0], [5.0, 5.0, 0.0]])
    s = MapMinMax().fit(x)
    y = s.transform(x)
    np.testing.assert_allclose(y[:, 0], [-1.0, 1.0, 0.0])
    np.testing.assert_allclose(y[:, 2], [-1.0, 1.0, 0.0])
    np.testing.assert_allclose(y[:, 1], [-1.0, -1.0, -1.0])  # constant column: gain 1
    np.testing.assert_allclose(s.transform([[0.0, 7.0, 0.0]])[0, 1], 1.0)  # -1 + (7 - 5)
    np.testing.assert_allclose(s.inverse_transform(y), x, atol=1e-14)
    np.testing.assert_allclose(s.x_min_, [0.0, 5.0, -2.0])
    np.testing.assert_allclose(s.x_max_, [10.0, 5.0, 2.0])
    np.testing.assert_array_equal(MapMinMax().fit_transform(x), y)  # the estimator convention
    t = MapMinMax().fit(np.array([0.0, 1.0, 1.0]))  # 1-D in, 1-D out
    assert t.transform(np.array([0.0, 1.0])).tolist() == [-1.0, 1.0]


# ------------------------------------------------------------------------------------------------
# Jacobian and evidence updates against independent oracles
# ------------------------------------------------------------------------------------------------
def test_closed_form_jacobian_matches_jacrev():
    rng = np.random.default_rng(3)
    d, h, n = 3, 4, 25
    theta = torch.from_numpy(rng.normal(size=n_params(d, h)))
    Xs = torch.from_numpy(rng.uniform(-1.0, 1.0, size=(n, d)))
    y, J = jacobian(theta, Xs, h)
    J_ref = torch.func.jacrev(lambda th: forward(th, Xs, h))(theta)
    assert J.shape == (n, n_params(d, h))
    torch.testing.assert_close(y, forward(theta, Xs, h), rtol=0, atol=1e-12)
    assert float((J - J_ref).abs().max()) < 1e-10


def test_parameter_packing_order():
    d, h = 3, 2
    theta = np.arange(n_params(d, h), dtype=float)
    W1, b1, W2, b2 = unpack_params(theta, d, h)
    assert W1.tolist() == [[0, 1, 2], [3, 4, 5]]  # row-major W1 first
    assert b1.tolist() == [6, 7] and W2.tolist() == [8, 9] and b2.tolist() == [10]
    np.testing.assert_array_equal(pack_params(W1, b1, W2, b2), theta)


def test_evidence_updates_match_bayesian_ridge():
    rng = np.random.default_rng(1)
    n, p = 200, 6
    Phi = rng.normal(size=(n, p))
    t = Phi @ rng.normal(size=p) + 0.3 * rng.normal(size=n)
    br = BayesianRidge(
        fit_intercept=False,
        alpha_1=0.0,
        alpha_2=0.0,
        lambda_1=0.0,
        lambda_2=0.0,
        tol=1e-14,
        max_iter=100_000,
        compute_score=True,
    ).fit(Phi, t)
    ours = evidence_fixed_point(Phi, t)
    assert ours["converged"]
    np.testing.assert_allclose(ours["w"], br.coef_, rtol=1e-6)
    np.testing.assert_allclose(2.0 * ours["beta"], br.alpha_, rtol=1e-6)  # noise precision
    np.testing.assert_allclose(2.0 * ours["alpha"], br.lambda_, rtol=1e-6)  # weight precision
    assert 0.0 <= ours["gamma"] <= p
    # Same Laplace log evidence as BayesianRidge's log marginal likelihood (exact for linear models).
    np.testing.assert_allclose(ours["log_evidence"], br.scores_[-1], rtol=1e-9)


# ------------------------------------------------------------------------------------------------
# Training behaviour
# ------------------------------------------------------------------------------------------------
def test_history_and_gamma_bounds_every_epoch():
    X, y = converter_like(600, seed=2)
    m = BRNetwork(hidden=6, epochs=40, random_state=0).fit(X, y)
    h = m.history_
    lengths = {len(v) for v in h.values()}
    assert lengths == {m.n_epochs_ + 1}  # epoch 0 (initial state) + one row per accepted step
    assert h["epoch"] == list(range(m.n_epochs_ + 1))
    for key in ("epoch", "mse", "ssx", "gamma", "alpha", "beta", "mu", "gradient"):
        assert key in h
    g = np.array(h["gamma"])
    assert np.all(g >= 0.0) and np.all(g <= m.n_params_)
    assert m.n_params_ == 6 * 3 + 2 * 6 + 1
    assert np.all(np.isfinite(h["mse"])) and np.all(np.array(h["alpha"]) > 0)
    assert 0 < m.gamma_ <= m.n_params_ and m.stop_reason_ in {"epochs", "min_grad", "mu_max"}


def test_matlab_sine_example_effective_parameters_and_noise():
    """trainbr doc claim: gamma stays roughly constant as the net grows; residual ~ noise.

    The evidence framework has init-dependent local optima. Measured on this data (init seeds
    0-5): 5 neurons -> gamma 1.9 (collapsed near-linear fit, residual var 0.47) or 12.5;
    20 neurons -> gamma 12.5 or 31 (over-fit, residual var 0.0014). The log evidence prefers the
    gamma ~12.5 runs by > 40 nats at both sizes, so we pick the best-evidence restart per size, as
    MacKay's framework prescribes, and assert: Np grows 3.8x while gamma changes by < 25 %, and the
    noise-variance estimate SSE / (N - gamma) is within a factor 2 of the true 0.01.
    """
    p, t = matlab_sine(seed=0)
    best = {}
    for h in (5, 20):
        runs = [BRNetwork(hidden=h, random_state=s).fit(p, t) for s in range(6)]
        best[h] = max(runs, key=lambda m: m.log_evidence_)
        assert all(0.0 <= m.gamma_ <= m.n_params_ for m in runs)
    g5, g20 = best[5].gamma_, best[20].gamma_
    assert best[20].n_params_ / best[5].n_params_ > 3.8
    assert 0.8 < g20 / g5 < 1.25, (g5, g20)
    for m in best.values():
        r = t - m.decision_function(p)
        noise_var = float(r @ r) / (p.shape[0] - m.gamma_)
        assert 0.005 < noise_var < 0.02, noise_var


def test_learns_separable_three_input_problem():
    X, y = converter_like(4000, seed=5)
    m = BRNetwork(hidden=5, epochs=150, random_state=1).fit(X[:3000], y[:3000])
    assert m.score(X[3000:], y[3000:]) >= 0.98
    assert set(np.unique(m.predict(X))) <= {0, 1}
    assert m.classes_.tolist() == [0, 1]


def test_random_state_determinism():
    X, y = converter_like(300, seed=4)
    a = BRNetwork(hidden=4, epochs=15, random_state=7).fit(X, y)
    b = BRNetwork(hidden=4, epochs=15, random_state=7).fit(X, y)
    c = BRNetwork(hidden=4, epochs=15, random_state=8).fit(X, y)
    for k in ("W1_", "b1_", "W2_"):
        np.testing.assert_array_equal(getattr(a, k), getattr(b, k))
    assert a.b2_ == b.b2_ and a.history_ == b.history_
    assert not np.array_equal(a.W1_, c.W1_)


def test_stop_reasons():
    X, y = converter_like(200, seed=6)
    m = BRNetwork(hidden=3, epochs=3, random_state=0).fit(X, y)
    assert (m.stop_reason_, m.n_epochs_) == ("epochs", 3)
    m = BRNetwork(hidden=3, epochs=50, min_grad=1e12, random_state=0).fit(X, y)
    assert (m.stop_reason_, m.n_epochs_) == ("min_grad", 0)
    m = BRNetwork(hidden=3, epochs=50, mu=1.0, mu_max=0.5, random_state=0).fit(X, y)
    assert (m.stop_reason_, m.n_epochs_) == ("mu_max", 0)


# ------------------------------------------------------------------------------------------------
# Export, sklearn plumbing, validation
# ------------------------------------------------------------------------------------------------
def test_round_trip_and_numpy_forward(tmp_path):
    X, y = converter_like(500, seed=3)
    m = BRNetwork(hidden=5, epochs=30, random_state=2).fit(X, y)
    meta = json.loads(json.dumps(m.metadata()))  # JSON-serialisable
    assert meta["hyperparameters"] == m.get_params() and meta["gamma"] == m.gamma_
    network.save_network(
        tmp_path / "w", network.br_to_network(m), {"model": "br", "features": ["a", "b", "c"]}
    )
    loaded, _ = network.load_network(tmp_path / "w")
    Xq, _ = converter_like(300, seed=9)
    np.testing.assert_array_equal(network.decide(loaded, Xq), m.predict(Xq))
    assert np.max(np.abs(network.forward(loaded, Xq) - m.decision_function(Xq))) < 1e-12


def test_clone_and_params():
    m = BRNetwork(hidden=7, epochs=5, random_state=3)
    c = clone(m)
    assert c.get_params() == m.get_params() and c is not m
    c.set_params(hidden=9)
    assert c.hidden == 9 and m.hidden == 7


def test_works_in_grid_search():
    X, y = converter_like(400, seed=8)
    gs = GridSearchCV(BRNetwork(epochs=20, random_state=0), {"hidden": [2, 4]}, cv=2).fit(X, y)
    assert gs.best_params_["hidden"] in (2, 4) and gs.best_score_ > 0.8


def test_n_threads_is_restored_after_fit():
    X, y = converter_like(100)
    before = torch.get_num_threads()
    BRNetwork(hidden=2, epochs=2, n_threads=2).fit(X, y)
    assert torch.get_num_threads() == before


@pytest.mark.parametrize(
    "params, name",
    [
        ({"hidden": 0}, "hidden"),
        ({"hidden": 2.5}, "hidden"),
        ({"epochs": 0}, "epochs"),
        ({"mu": -1.0}, "mu"),
        ({"mu_dec": 1.5}, "mu_dec"),
        ({"mu_inc": 0.5}, "mu_inc"),
        ({"random_state": -1}, "random_state"),
        ({"n_threads": 0}, "n_threads"),
        ({"remove_constant": "yes"}, "remove_constant"),
        ({"min_grad_on": "F"}, "min_grad_on"),
    ],
)
def test_bad_hyperparameters_raise(params, name):
    X, y = converter_like(20)
    with pytest.raises(ValueError) as err:
        BRNetwork(**params).fit(X, y)
    msg = str(err.value)
    assert msg.startswith(f"{name}=") and repr(params[name]) in msg and "expected" in msg


# ------------------------------------------------------------------------------------------------
# MATLAB's input processing and min_grad (issue 16)
# ------------------------------------------------------------------------------------------------
def test_removeconstantrows_is_the_fit_without_the_constant_input():
    """Oracle: with a constant Vref, the fit is exactly the fit on (vc, il) alone; Vref gets a
    zero weight column, and 3-h-1 has 4h + 1 parameters (MATLAB's 25 for h = 6), not 5h + 1."""
    X, y = converter_like(400, seed=9)
    X[:, 0] = 95.0
    full = BRNetwork(hidden=6, epochs=20, random_state=3).fit(X, y)
    two = BRNetwork(hidden=6, epochs=20, random_state=3).fit(X[:, 1:], y)
    assert full.n_params_ == 4 * 6 + 1 == two.n_params_ == 25
    np.testing.assert_array_equal(full.W1_[:, 0], 0.0)
    np.testing.assert_array_equal(full.W1_[:, 1:], two.W1_)
    assert full.history_ == two.history_ and full.removed_inputs_.tolist() == [0]
    shifted = X.copy()
    shifted[:, 0] = 100.0  # the removed input is ignored at inference too
    np.testing.assert_array_equal(full.decision_function(shifted), full.decision_function(X))
    assert full.metadata()["architecture"]["removed_inputs"] == [0]
    kept = BRNetwork(hidden=6, epochs=20, random_state=3, remove_constant=False).fit(X, y)
    assert kept.n_params_ == 5 * 6 + 1 and kept.removed_inputs_.tolist() == []
    assert np.any(kept.W1_[:, 0] != 0.0)  # the earlier behaviour: trained like any weight


def test_min_grad_tests_the_recorded_data_gradient_as_matlab():
    """The stop comes at the first history row whose gradient_data (2||J'e||, MATLAB's recorded
    `gradient`) is <= min_grad; testing ||dF/dtheta|| instead runs on past it."""
    X, y = converter_like(300, seed=2)
    ref = BRNetwork(hidden=3, epochs=60, random_state=0, min_grad=0.0).fit(X, y)
    g = np.array(ref.history_["gradient_data"])
    level = float(np.quantile(g[5:], 0.3))  # crossed somewhere inside the 60 epochs
    first = int(np.argmax(g <= level))
    m = BRNetwork(hidden=3, epochs=60, random_state=0, min_grad=level).fit(X, y)
    assert (m.stop_reason_, m.n_epochs_) == ("min_grad", first)
    assert m.history_["gradient_data"][-1] <= level < min(m.history_["gradient_data"][:-1])
    obj = BRNetwork(hidden=3, epochs=60, random_state=0, min_grad=level, min_grad_on="objective").fit(X, y)
    assert np.all(np.array(obj.history_["gradient"][:-1]) > level)
    assert obj.n_epochs_ != first or obj.stop_reason_ != "min_grad"
