"""Baseline: scikit-learn's MLPClassifier with the BR net's architecture, features and scaling.

d -> tanh(hidden) -> logistic output, inputs mapminmax-scaled to [-1, 1] on the training data
(the same ``MapMinMax`` as ``BRNetwork``). The decision is logit >= 0, i.e. P(s = 1) >= 0.5.

Solver: L-BFGS (``models.mlp.solver``). Measured on the 30 001 MPC samples (18 000 train, 6 000
test, base rate 73.8 %, h in {2, 5, 15, 30} x seeds 0-2): Adam at scikit-learn's defaults stays at
the base rate (73.8-74.2 % test for every size and seed); L-BFGS (max_iter 2000, tol 1e-6) reaches
97.4-99.9 % from h = 5, but single restarts can stall near the base rate (h = 5 seed 2: 75.6 %;
h = 2: 75.6 %), hence several seeds per size.
"""

from __future__ import annotations

import threading
import time
import warnings

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.exceptions import ConvergenceWarning
from sklearn.neural_network import MLPClassifier
from threadpoolctl import threadpool_limits

from boostnet import network
from boostnet.constraints import validate_parameters
from boostnet.errors import ConfigError, check_random_state
from boostnet.learning import params
from boostnet.learning.scaling import MapMinMax

FORMAT_NAME = "boostnet.MLPNetwork"


#: Serialises the warnings capture of fits run in threads (see MLPNetwork.fit).
_WARNINGS_LOCK = threading.Lock()


class MLPNetwork(ClassifierMixin, BaseEstimator):
    """``MLPClassifier((hidden,), activation='tanh')`` on mapminmax-scaled inputs; labels 0/1."""

    def __init__(self, hidden=15, solver="lbfgs", max_iter=2000, alpha=1e-4, tol=1e-6, random_state=None):
        self.hidden = hidden
        self.solver = solver
        self.max_iter = max_iter
        self.alpha = alpha
        self.tol = tol
        self.random_state = random_state

    #: What each parameter may be (boostnet.learning.params.MLP; random_state: check_random_state).
    parameter_constraints = params.MLP

    def _validate_params(self):
        validate_parameters(self.parameter_constraints, self.get_params())
        check_random_state(self.random_state)

    def fit(self, X, y):
        self._validate_params()
        X = np.asarray(X, dtype=np.float64)
        y = np.asarray(y)
        if X.ndim != 2 or not np.all(np.isfinite(X)) or len(X) < 1:
            raise ConfigError("X", f"array of shape {X.shape}", "a finite 2-D array with >= 1 row")
        if y.shape != (X.shape[0],) or not set(np.unique(y).tolist()) == {0, 1}:
            raise ConfigError(
                "y", f"labels {np.unique(y).tolist()[:5]}", "a 1-D array of 0/1 with both classes"
            )
        start = time.perf_counter()
        self.x_scaler_ = MapMinMax().fit(X)
        clf = MLPClassifier(
            hidden_layer_sizes=(int(self.hidden),),
            activation="tanh",
            solver=self.solver,
            alpha=float(self.alpha),
            max_iter=int(self.max_iter),
            tol=float(self.tol),
            random_state=self.random_state,
        )
        # One BLAS thread: the (n x 3) @ (3 x h) products are too thin to share (measured 5x faster
        # than two threads on 2 cores), and sums no longer depend on the machine's thread count.
        # Convergence is read from sklearn's ConvergenceWarning, and the warnings filters are
        # process-wide: two fits in threads would record each other's warnings (one said
        # "converged" under joblib's threads and "max_iter" alone). The lock makes the capture
        # per fit; the search's parallel fits run in processes (search.fan_out), not threads.
        with (
            _WARNINGS_LOCK,
            warnings.catch_warnings(record=True) as caught,
            threadpool_limits(limits=1, user_api="blas"),
        ):
            warnings.simplefilter("always", ConvergenceWarning)
            clf.fit(self.x_scaler_.transform(X), y.astype(np.int64))
        self.converged_ = not any(issubclass(w.category, ConvergenceWarning) for w in caught)
        self.clf_ = clf
        self.coefs_ = [c.copy() for c in clf.coefs_]  # sklearn layout: (d, h), (h, 1)
        self.intercepts_ = [b.copy() for b in clf.intercepts_]
        self.n_iter_ = int(clf.n_iter_)
        # L-BFGS can also stop early without converging (line-search failure: scipy status 2)
        self.stop_reason_ = (
            "converged"
            if self.converged_
            else "max_iter"
            if self.n_iter_ >= int(self.max_iter)
            else "not_converged"
        )
        self.loss_ = float(clf.loss_)
        self.classes_ = np.array([0, 1])
        self.n_features_in_ = X.shape[1]
        self.n_params_ = int(sum(c.size for c in self.coefs_) + sum(b.size for b in self.intercepts_))
        self.fit_time_s_ = time.perf_counter() - start
        return self

    # -- inference ---------------------------------------------------------------------------
    def _check_fitted(self):
        if not hasattr(self, "coefs_"):
            raise RuntimeError("MLPNetwork is not fitted: call fit() first")

    def decision_function(self, X) -> np.ndarray:
        """Logit of P(s = 1), shape (n,), from sklearn's own weight layout."""
        self._check_fitted()
        Xs = self.x_scaler_.transform(np.asarray(X, dtype=np.float64))
        z = np.tanh(Xs @ self.coefs_[0] + self.intercepts_[0]) @ self.coefs_[1] + self.intercepts_[1]
        return z[:, 0]

    def predict_proba(self, X) -> np.ndarray:
        p1 = 0.5 * (1.0 + np.tanh(0.5 * self.decision_function(X)))  # logistic without overflow
        return np.column_stack([1.0 - p1, p1])

    def predict(self, X) -> np.ndarray:
        return (self.decision_function(X) >= 0.0).astype(np.int64)

    # -- common network format ---------------------------------------------------------------
    def to_arrays(self) -> dict[str, np.ndarray]:
        self._check_fitted()
        return network.as_arrays(
            {
                "W1": self.coefs_[0].T,
                "b1": self.intercepts_[0],
                "W2": self.coefs_[1][:, 0],
                "b2": self.intercepts_[1][0],
                "x_min": self.x_scaler_.x_min_,
                "x_max": self.x_scaler_.x_max_,
                "y_gain": 1.0,
                "y_offset": 0.0,
                "threshold": 0.0,
            }
        )

    def metadata(self) -> dict:
        self._check_fitted()
        params = self.get_params()
        return {
            "estimator": FORMAT_NAME,
            "model": "mlp",
            "hidden": int(self.coefs_[0].shape[1]),
            "hyperparameters": params,
            "n_params": self.n_params_,
            "epochs": self.n_iter_,
            "converged": bool(self.converged_),
            "loss": self.loss_,
            "stop_reason": self.stop_reason_,
        }
