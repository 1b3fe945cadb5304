"""trainbr's training history obeys the algorithm's invariants; gamma stays in [0, Np] (issue #21).

What the history records (boostnet/learning/trainbr.py, BRNetwork.history_): row 0 is the initial
state; row k >= 1 is written after epoch k's accepted Levenberg-Marquardt step and the evidence
update that follows it: mse_k = E_D(theta_k) / N and ssx_k = E_W(theta_k) at the accepted point,
gamma_k, alpha_k, beta_k re-estimated there, mu_k after the decrease, trials_k = LM tries.

The step of epoch k is accepted under the hyperparameters in force during that epoch, those of
row k-1, so the invariant is
    F_{k-1}(theta_k) < F_{k-1}(theta_{k-1}),   F_{k-1} = beta_{k-1} E_D + alpha_{k-1} E_W.
(F with each row's own alpha/beta is not monotone: the evidence update moves the objective.)
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

from boostnet.learning.trainbr import MU_FLOOR, BRNetwork, evidence_update, lm_step


def boost_like_data(n=500, seed=0):
    """A 3-input classification like the MPC log's: switch ON below a current reference."""
    rng = np.random.default_rng(seed)
    v = rng.uniform(70, 100, n)
    i = rng.uniform(0, 40, n)
    vref = np.full(n, 95.0)
    vref[: n // 2] = 90.0
    y = (i < np.clip(10 * (vref - v) + 6.5, 0, 40)).astype(int)
    flip = rng.uniform(size=n) < 0.03  # label noise: the fit cannot be exact
    y[flip] = 1 - y[flip]
    return np.column_stack([vref, v, i]), y


@pytest.fixture(scope="module", params=[(5, 0), (8, 3)], ids=["h5-seed0", "h8-seed3"])
def fitted(request):
    hidden, seed = request.param
    X, y = boost_like_data(seed=seed)
    m = BRNetwork(hidden=hidden, epochs=120, random_state=seed, n_threads=1).fit(X, y)
    return m, X.shape[0]


def history(m):
    return {k: np.asarray(v) for k, v in m.history_.items()}


def test_objective_decreases_at_every_accepted_step(fitted):
    m, n = fitted
    h = history(m)
    e_d, e_w, a, b = n * h["mse"], h["ssx"], h["alpha"], h["beta"]
    assert len(e_d) >= 30  # enough accepted steps to mean something
    f_before = b[:-1] * e_d[:-1] + a[:-1] * e_w[:-1]
    f_after = b[:-1] * e_d[1:] + a[:-1] * e_w[1:]
    rise = f_after - f_before
    assert np.all(rise < 1e-12 * np.abs(f_before)), (
        np.argmax(rise) + 1,
        rise.max() / f_before[np.argmax(rise)],
    )


def test_history_rows_follow_the_update_rules(fitted):
    m, n = fitted
    h = history(m)
    k = len(h["epoch"])
    assert h["epoch"].tolist() == list(range(k)) and k - 1 == m.n_epochs_
    np_ = m.n_params_
    # start values (MATLAB initializeTraining): gamma = Np, alpha = Np / (2 E_W), beta = (N - Np) / (2 E_D)
    assert h["gamma"][0] == np_ and h["trials"][0] == 0 and h["mu"][0] == m.mu
    assert h["alpha"][0] == pytest.approx(np_ / (2 * h["ssx"][0]), rel=1e-12)
    assert h["beta"][0] == pytest.approx((n - np_) / (2 * n * h["mse"][0]), rel=1e-10)
    # after each accepted step: the evidence re-estimation at the accepted point
    g = h["gamma"][1:]
    assert np.all((g >= 0) & (g <= np_))
    np.testing.assert_allclose(h["alpha"][1:], g / (2 * h["ssx"][1:]), rtol=1e-12)
    np.testing.assert_allclose(h["beta"][1:], np.maximum(n - g, 1) / (2 * n * h["mse"][1:]), rtol=1e-10)
    # mu: times mu_inc per rejected try, then times mu_dec at the acceptance (floor 1e-20)
    assert np.all(h["trials"][1:] >= 1)
    for j in range(1, k):
        mu = h["mu"][j - 1]
        for _ in range(int(h["trials"][j]) - 1):
            mu *= m.mu_inc
        assert h["mu"][j] == max(mu * m.mu_dec, MU_FLOOR), j
    assert (h["trials"][1:] > 1).any()  # some steps were rejected: the acceptance test was exercised
    # the final estimator is the last row
    assert m.gamma_ == h["gamma"][-1] and m.alpha_ == h["alpha"][-1] and m.beta_ == h["beta"][-1]


def gamma_oracle(eig, alpha, beta):
    """sum over the (non-negative) eigenvalues of beta J'J of lambda / (lambda + alpha)."""
    return sum(beta * max(x, 0.0) / (beta * max(x, 0.0) + alpha) for x in eig)


@pytest.mark.parametrize(
    "eig,alpha,beta",
    [
        ([-1e-9, 0.5, 2.0], 1e-12, 1.0),  # |lambda| > alpha: unguarded, that term is > 1
        ([-1e-15, 0.0, 0.0], 1e-12, 1.0),  # |lambda| < alpha: unguarded, that term is < 0
        ([-3e-13, 1e-13, 4.0, 9.0], 1e-13, 2.0),
    ],
)
def test_gamma_stays_in_range_with_a_negative_rounding_eigenvalue(eig, alpha, beta):
    gamma, a_new, b_new = evidence_update(eig, e_d=2.0, e_w=3.0, alpha=alpha, beta=beta, n_errors=100)
    assert 0.0 <= gamma <= len(eig)
    assert gamma == pytest.approx(gamma_oracle(eig, alpha, beta), rel=1e-12, abs=1e-15)
    assert a_new == pytest.approx(gamma / 6.0, rel=1e-12, abs=1e-15)
    assert b_new == pytest.approx((100 - gamma) / 4.0, rel=1e-12)


def test_gamma_in_range_for_a_rank_deficient_jacobian():
    """Duplicated Jacobian columns: J'J is singular and eigvalsh returns rounding-level eigenvalues of
    either sign; with alpha below them, unguarded negative ones would each add more than 1."""
    rng = np.random.default_rng(4)
    J = rng.normal(size=(60, 6)) * 1e3
    J = np.column_stack([J, J[:, :4], -J[:, 1:3]])  # 12 columns, rank 6
    eig = np.linalg.eigvalsh(J.T @ J)
    neg = eig[eig < 0]
    assert neg.size >= 1 and np.abs(eig[:6]).max() < 1e-12 * eig.max()
    alpha = np.abs(neg).min() / 10
    gamma, _, _ = evidence_update(eig, e_d=1.0, e_w=1.0, alpha=alpha, beta=1.0, n_errors=60)
    assert 0.0 <= gamma <= 12.0
    assert gamma == pytest.approx(gamma_oracle(eig, alpha, 1.0), rel=1e-12)
    assert 6.0 <= gamma <= 12.0 - neg.size  # negatives count 0, never above 1


def test_gamma_equals_the_trace_formula_on_full_rank():
    rng = np.random.default_rng(1)
    J = rng.normal(size=(40, 7))
    jj = J.T @ J
    alpha, beta = 0.7, 3.0
    want = 7 - alpha * np.trace(np.linalg.inv(beta * jj + alpha * np.eye(7)))
    gamma, _, _ = evidence_update(np.linalg.eigvalsh(jj), 5.0, 2.0, alpha, beta, 40)
    assert gamma == pytest.approx(want, rel=1e-12)


def test_beta_stays_positive_when_gamma_exceeds_the_data():
    """N - gamma < 1 (fewer errors than well-determined parameters): beta = 1 / (2 E_D)."""
    gamma, _, beta = evidence_update([1e6, 1e6, 1e6], e_d=0.5, e_w=1.0, alpha=1e-3, beta=1.0, n_errors=2)
    assert gamma == pytest.approx(3.0, rel=1e-6)
    assert beta == pytest.approx(1.0)
    _, alpha_zero_w, beta_zero_d = evidence_update([1.0], e_d=0.0, e_w=0.0, alpha=1.0, beta=1.0, n_errors=5)
    assert alpha_zero_w == 1.0 and beta_zero_d == 1.0


@pytest.mark.parametrize("mu", [0.0, 0.3])
def test_lm_step_is_the_documented_regularised_step(mu):
    """dX = (beta J'J + (mu + alpha) I)^-1 (beta J'e - alpha theta). For a linear model and mu = 0,
    theta + dX is the MAP weight vector of F = beta E_D + alpha E_W, from any starting theta."""
    rng = np.random.default_rng(2)
    phi, t = rng.normal(size=(50, 6)), rng.normal(size=50)
    theta = rng.normal(size=6) * 3
    alpha, beta = 0.8, 2.5
    e = t - phi @ theta
    dx = lm_step(
        torch.from_numpy(phi.T @ phi), torch.from_numpy(phi.T @ e), torch.from_numpy(theta), alpha, beta, mu
    )
    a = beta * phi.T @ phi + (mu + alpha) * np.eye(6)
    np.testing.assert_allclose(dx.numpy(), np.linalg.solve(a, beta * phi.T @ e - alpha * theta), rtol=1e-10)
    if mu == 0.0:
        w_map = np.linalg.solve(beta * phi.T @ phi + alpha * np.eye(6), beta * phi.T @ t)
        np.testing.assert_allclose(theta + dx.numpy(), w_map, rtol=1e-10)
