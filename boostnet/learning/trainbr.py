"""MATLAB ``trainbr`` (Bayesian-regularised Levenberg-Marquardt) for a one-hidden-layer net.

Network (all in mapminmax-scaled units, float64):

    y = W2 . tanh(W1 x + b1) + b2          x in R^d, W1 (h, d), b1 (h,), W2 (h,), b2 scalar

Parameter vector ordering (``theta``, length Np = h*d + 2h + 1, d the inputs that vary)::

    theta = [ W1 row-major (h*d) | b1 (h) | W2 (h) | b2 (1) ]

i.e. ``theta[j*d + k] = W1[j, k]``. This is the column order of the Jacobian too.

Algorithm (Foresee & Hagan 1997, as in MATLAB's trainbr, see docs/paper-notes.md section 4):
    F = beta * E_D + alpha * E_W,   E_D = sum (t - y)^2 (scaled target units), E_W = theta'theta
    start: gamma = Np, beta = (N - gamma) / (2 E_D) (1 if <= 0), alpha = gamma / (2 E_W), mu = 0.005
    epoch: dX = (beta J'J + (mu + alpha) I)^-1 (beta J'e - alpha theta), J = dy/dtheta, e = t - y;
           accept if F drops and the step is finite (mu <- max(mu * mu_dec, 1e-20)),
           else mu <- mu * mu_inc and retry; stop with 'mu_max' once mu > mu_max.
    after acceptance (J recomputed at the accepted point, alpha/beta still the old ones, as MATLAB):
           gamma = sum_i lambda_i / (lambda_i + alpha), lambda = eig(beta J'J)   (in [0, Np])
           alpha = gamma / (2 E_W);  beta = max(N - gamma, 1) / (2 E_D)

Choices where MATLAB is silent or not reproducible here (documented in the report):
- Initialisation: MATLAB's initnw. Hidden layer: Nguyen-Widrow with tansig's active range
  [-2, 2] (weights 2 * 0.7 h^(1/r) * normr(rands(h, r)), biases spread by linspace(-1, 1, h)
  times the sign of the first weight), input range [-1, 1] after mapminmax, zero weights for
  constant inputs. Output layer: purelin has an infinite active range, so initnw falls back to
  ``rands``: W2 and b2 uniform on [-1, 1]. Random numbers come from numpy's default_rng
  (MATLAB's own stream cannot be reproduced anyway).
- Input processing (MATLAB's defaults for feedforwardnet): removeconstantrows, then mapminmax.
  A constant input (Vref in the paper's data) is no input of the trained network: 3-h-1 on
  constant-Vref data has 4h + 1 parameters; it is stored as a zero column of W1, so the exported
  network and the controller ignore it the same way. ``remove_constant=False``: the constant input
  kept, with zero initial weights that training then moves (this project's earlier behaviour).
- Gradient: the history records ``gradient`` = ||dF/dtheta|| = ||2 (alpha theta - beta J'e)||
  (the objective being minimised) and ``gradient_data`` = ||2 J'e||, the gradient of the data term
  E_D (sum-of-squares) alone, both after the alpha/beta update. MATLAB records and tests the
  latter: trainbr.m (R2010b) takes ``gradient`` from ``nntraining.perfs_jejj`` and stops on
  ``elseif (gradient <= param.min_grad), tr.stop = 'Minimum gradient reached.'``. So does this
  port (``min_grad_on="data"``); ``min_grad_on="objective"`` tests ||dF/dtheta||, which stays
  large at a regularised optimum (this project's earlier behaviour: every fit ran all epochs).
- A failed Cholesky factorisation counts like MATLAB's "singular matrix" warning: the step is
  rejected and mu is increased.
- Extra (not in MATLAB): ``log_evidence_``, MacKay's Laplace estimate of ln p(D | alpha, beta, net)
  at the end of training. The evidence framework has local optima (a collapsed near-linear fit, or
  an over-fitted one) that depend on the initialisation; the log evidence is the framework's own
  criterion for choosing among restarts.
"""

from __future__ import annotations

import contextlib
import math
import numbers
import time

import numpy as np
import torch
from sklearn.base import BaseEstimator, ClassifierMixin

from boostnet.constraints import validate_parameters
from boostnet.errors import ConfigError, check_random_state
from boostnet.learning import params
from boostnet.learning.scaling import MapMinMax

DTYPE = torch.float64
MU_FLOOR = 1e-20  # MATLAB: mu = max(mu * mu_dec, 1e-20)
TANSIG_ACTIVE = (-2.0, 2.0)  # MATLAB tansig('active')
HISTORY_COLUMNS = (
    "epoch",
    "mse",
    "ssx",
    "gamma",
    "alpha",
    "beta",
    "mu",
    "gradient",
    "gradient_data",
    "trials",
)
ARRAY_KEYS = ("W1", "b1", "W2", "b2", "x_min", "x_max", "y_min", "y_max")
FORMAT_NAME = "boostnet.BRNetwork"
FORMAT_VERSION = 1


# ---------------------------------------------------------------------------------------------
# Parameter vector layout
# ---------------------------------------------------------------------------------------------
def n_params(n_inputs: int, hidden: int) -> int:
    return hidden * n_inputs + 2 * hidden + 1


def param_slices(n_inputs: int, hidden: int) -> dict[str, slice]:
    """Where each block lives in theta (see module docstring)."""
    hd = hidden * n_inputs
    return {
        "W1": slice(0, hd),
        "b1": slice(hd, hd + hidden),
        "W2": slice(hd + hidden, hd + 2 * hidden),
        "b2": slice(hd + 2 * hidden, hd + 2 * hidden + 1),
    }


def unpack_params(theta, n_inputs: int, hidden: int):
    """Views (W1 (h, d), b1 (h,), W2 (h,), b2 (1,)) into theta; works for torch and numpy."""
    s = param_slices(n_inputs, hidden)
    return theta[s["W1"]].reshape(hidden, n_inputs), theta[s["b1"]], theta[s["W2"]], theta[s["b2"]]


def pack_params(W1, b1, W2, b2) -> np.ndarray:
    return np.concatenate([np.ravel(W1), np.ravel(b1), np.ravel(W2), np.ravel(b2)]).astype(np.float64)


# ---------------------------------------------------------------------------------------------
# Forward pass and closed-form Jacobian (torch, vectorised over samples)
# ---------------------------------------------------------------------------------------------
def forward(theta: torch.Tensor, Xs: torch.Tensor, hidden: int) -> torch.Tensor:
    """Network output in scaled units, shape (N,)."""
    W1, b1, W2, b2 = unpack_params(theta, Xs.shape[1], hidden)
    return torch.tanh(torch.addmm(b1, Xs, W1.T)) @ W2 + b2


def jacobian(theta: torch.Tensor, Xs: torch.Tensor, hidden: int) -> tuple[torch.Tensor, torch.Tensor]:
    """(y, J) with J[n, p] = dy_n / dtheta_p in the documented parameter order."""
    ws = _Workspace(Xs, torch.zeros(Xs.shape[0], dtype=Xs.dtype), hidden)
    ws.sse(theta)
    ws.fill_jacobian(theta)
    return ws.y.clone(), ws.J.clone()


class _Workspace:
    """Preallocated buffers for the hot path: one Jacobian buffer reused every epoch.

    The Jacobian is built from the activations A of the last forward pass:
        dy/dW1[j,k] = W2_j (1 - A_j^2) x_k,  dy/db1[j] = W2_j (1 - A_j^2),  dy/dW2[j] = A_j,  dy/db2 = 1
    """

    def __init__(self, Xs: torch.Tensor, t: torch.Tensor, hidden: int):
        n, d = Xs.shape
        self.Xs, self.t, self.h, self.d = Xs, t, hidden, d
        self.np = n_params(d, hidden)
        self.Z = torch.empty(n, hidden, dtype=DTYPE)  # pre-activations
        self.A = torch.empty(n, hidden, dtype=DTYPE)  # tanh activations of the last forward
        self.D = torch.empty(n, hidden, dtype=DTYPE)  # W2 * (1 - A^2)
        self.y = torch.empty(n, dtype=DTYPE)
        self.e = torch.empty(n, dtype=DTYPE)
        self.J = torch.empty(n, self.np, dtype=DTYPE)
        self.J[:, -1] = 1.0  # d y / d b2 never changes
        self.JJ = torch.empty(self.np, self.np, dtype=DTYPE)
        s = param_slices(d, hidden)
        self._jw1 = self.J[:, s["W1"]].view(n, hidden, d)
        self._jb1 = self.J[:, s["b1"]]
        self._jw2 = self.J[:, s["W2"]]

    def sse(self, theta: torch.Tensor) -> float:
        """Forward pass into the buffers; returns E_D = sum of squared errors."""
        W1, b1, W2, b2 = unpack_params(theta, self.d, self.h)
        torch.addmm(b1, self.Xs, W1.T, out=self.Z)
        torch.tanh(self.Z, out=self.A)
        torch.mv(self.A, W2, out=self.y)
        self.y.add_(b2)
        torch.sub(self.t, self.y, out=self.e)
        return float(self.e @ self.e)

    def fill_jacobian(self, theta: torch.Tensor) -> None:
        """J from the activations of the last sse() call (which must have been at theta)."""
        W2 = unpack_params(theta, self.d, self.h)[2]
        torch.mul(self.A, self.A, out=self.D)
        self.D.neg_().add_(1.0).mul_(W2)
        torch.mul(self.D.unsqueeze(2), self.Xs.unsqueeze(1), out=self._jw1)
        self._jb1.copy_(self.D)
        self._jw2.copy_(self.A)

    def normal_equations(self) -> tuple[torch.Tensor, torch.Tensor]:
        """(J'J, J'e) at the last forward point; J'J with a single matmul."""
        torch.matmul(self.J.T, self.J, out=self.JJ)
        return self.JJ, self.J.T @ self.e


@contextlib.contextmanager
def _torch_threads(n: int | None):
    """Temporarily set torch's intra-op thread count (None: leave it); switching costs ~0.1 us."""
    old = torch.get_num_threads()
    if n is None or n == old:
        yield
        return
    torch.set_num_threads(n)
    try:
        yield
    finally:
        torch.set_num_threads(old)


def _one_thread():
    """Small (Np x Np) LAPACK calls run on one thread.

    Multi-threaded MKL on a 76 x 76 Cholesky/eigen problem gains nothing and, when the cores are
    shared with other processes, OpenMP hand-offs cost milliseconds per call (measured 0.02 ms
    on one thread vs ~5 ms on two under load).
    """
    return _torch_threads(1)


# ---------------------------------------------------------------------------------------------
# The two building blocks shared by the network trainer and the linear-model evidence helper
# ---------------------------------------------------------------------------------------------
def lm_step(
    JJ: torch.Tensor, Je: torch.Tensor, theta: torch.Tensor, alpha: float, beta: float, mu: float
) -> torch.Tensor | None:
    """dX = (beta J'J + (mu + alpha) I)^-1 (beta J'e - alpha theta) by Cholesky; None if that fails.

    The matrix is symmetric positive definite whenever mu + alpha > 0, so a failed factorisation
    only happens numerically; it is treated like MATLAB's singular-matrix flag (reject the step).
    """
    A = beta * JJ
    A.diagonal().add_(mu + alpha)
    L, info = torch.linalg.cholesky_ex(A)
    if int(info) != 0:
        return None
    rhs = (beta * Je - alpha * theta).unsqueeze(1)
    dX = torch.cholesky_solve(rhs, L).squeeze(1)
    if not bool(torch.isfinite(dX).all()):
        return None
    return dX


def evidence_update(
    eig_jtj, e_d: float, e_w: float, alpha: float, beta: float, n_errors: int
) -> tuple[float, float, float]:
    """One MacKay/Foresee-Hagan re-estimation: returns (gamma, alpha_new, beta_new).

    gamma = Np - alpha tr((beta J'J + alpha I)^-1) = sum lambda_i / (lambda_i + alpha) with
    lambda = eig(beta J'J); eigenvalues are clipped at 0 so gamma stays in [0, Np] despite rounding.
    alpha = gamma / (2 E_W) (1 if E_W == 0), beta = max(N - gamma, 1) / (2 E_D) (1 if E_D == 0).
    """
    lam = beta * np.clip(np.asarray(eig_jtj, dtype=np.float64), 0.0, None)
    gamma = float(np.sum(lam / (lam + alpha)))
    alpha_new = gamma / (2.0 * e_w) if e_w > 0 else 1.0
    beta_new = max(n_errors - gamma, 1.0) / (2.0 * e_d) if e_d > 0 else 1.0
    return gamma, alpha_new, beta_new


def log_evidence(
    eig_jtj, e_d: float, e_w: float, alpha: float, beta: float, n_errors: int, hidden: int | None = None
) -> float:
    """Laplace/Gauss-Newton log evidence ln p(D | alpha, beta, net) (MacKay 1992), scaled units.

    With F = beta E_D + alpha E_W (E_D = sum e^2), prior normaliser (pi/alpha)^(Np/2), noise
    normaliser (pi/beta)^(N/2) and Hessian 2 (beta J'J + alpha I):
        ln ev = -F - 1/2 sum ln(lambda_i + alpha) + Np/2 ln alpha + N/2 ln beta - N/2 ln pi
    plus, when ``hidden`` is given, ln(h!) + h ln 2 for the equivalent hidden-unit permutations
    and sign flips. Use it to pick among restarts on the same data (higher is better).
    """
    lam = beta * np.clip(np.asarray(eig_jtj, dtype=np.float64), 0.0, None)
    n_par = lam.size
    val = (
        -(beta * e_d + alpha * e_w)
        - 0.5 * float(np.sum(np.log(lam + alpha)))
        + 0.5 * n_par * math.log(alpha)
        + 0.5 * n_errors * math.log(beta)
        - 0.5 * n_errors * math.log(math.pi)
    )
    if hidden is not None:
        val += math.lgamma(hidden + 1) + hidden * math.log(2.0)
    return val


def evidence_fixed_point(
    Phi, t, alpha: float | None = None, beta: float | None = None, max_iter: int = 10_000, tol: float = 1e-14
) -> dict:
    """Evidence maximisation for the linear model t = Phi w + noise, with the trainer's update code.

    For a linear model one LM step with mu = 0 lands exactly on the MAP weights for the current
    (alpha, beta), so iterating ``lm_step`` + ``evidence_update`` is MacKay's fixed point, the one
    scikit-learn's BayesianRidge computes (its alpha_ = 2 beta, lambda_ = 2 alpha).
    Defaults mimic BayesianRidge's start: noise precision 1/var(t), weight precision 1.
    Returns dict(w, alpha, beta, gamma, log_evidence, n_iter, converged).
    """
    Phi_t = torch.as_tensor(np.asarray(Phi, dtype=np.float64))
    t_t = torch.as_tensor(np.asarray(t, dtype=np.float64))
    n, p = Phi_t.shape
    beta = 0.5 / float(np.var(np.asarray(t, dtype=np.float64))) if beta is None else float(beta)
    alpha = 0.5 if alpha is None else float(alpha)
    JJ = Phi_t.T @ Phi_t
    eig = torch.linalg.eigvalsh(JJ).numpy()
    w = torch.zeros(p, dtype=DTYPE)
    gamma, converged, it = float(p), False, 0
    for it in range(1, max_iter + 1):  # noqa: B007 - the count is read after the loop
        e = t_t - Phi_t @ w
        dX = lm_step(JJ, Phi_t.T @ e, w, alpha, beta, mu=0.0)
        if dX is None:
            raise FloatingPointError("evidence_fixed_point: Cholesky failed (alpha too small?)")
        w = w + dX
        e = t_t - Phi_t @ w
        gamma, a_new, b_new = evidence_update(eig, float(e @ e), float(w @ w), alpha, beta, n)
        done = abs(a_new - alpha) <= tol * abs(a_new) and abs(b_new - beta) <= tol * abs(b_new)
        alpha, beta = a_new, b_new
        if done:
            converged = True
            break
    # Final MAP weights for the final hyperparameters (as BayesianRidge does after its loop).
    dX = lm_step(JJ, Phi_t.T @ (t_t - Phi_t @ w), w, alpha, beta, mu=0.0)
    if dX is None:
        raise FloatingPointError("evidence_fixed_point: Cholesky failed (alpha too small?)")
    w = w + dX
    e = t_t - Phi_t @ w
    ev = log_evidence(eig, float(e @ e), float(w @ w), alpha, beta, n)
    return {
        "w": w.numpy(),
        "alpha": alpha,
        "beta": beta,
        "gamma": gamma,
        "log_evidence": ev,
        "n_iter": it,
        "converged": converged,
    }


# ---------------------------------------------------------------------------------------------
# Initialisation (MATLAB initnw)
# ---------------------------------------------------------------------------------------------
def nguyen_widrow(
    n_inputs: int, hidden: int, rng: np.random.Generator, variable: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """MATLAB calcnw for a tansig layer whose inputs range over [-1, 1] (after mapminmax).

    ``variable`` marks non-constant inputs; constant ones get zero weights (as calcnw does).
    """
    variable = np.ones(n_inputs, dtype=bool) if variable is None else np.asarray(variable, dtype=bool)
    r = int(variable.sum())
    W1 = np.zeros((hidden, n_inputs))
    if r == 0:
        return W1, np.zeros(hidden)
    w_mag = 0.7 * hidden ** (1.0 / r)
    w_dir = rng.uniform(-1.0, 1.0, size=(hidden, r))  # rands
    w_dir /= np.linalg.norm(w_dir, axis=1, keepdims=True)  # normr
    w = w_mag * w_dir
    b = np.zeros(hidden) if hidden == 1 else w_mag * np.linspace(-1.0, 1.0, hidden) * np.sign(w[:, 0])
    # net-input range [-1, 1] -> tansig's active range [nmin, nmax]
    half, mid = 0.5 * (TANSIG_ACTIVE[1] - TANSIG_ACTIVE[0]), 0.5 * (TANSIG_ACTIVE[1] + TANSIG_ACTIVE[0])
    W1[:, variable] = half * w
    return W1, half * b + mid


def initial_theta(
    n_inputs: int, hidden: int, rng: np.random.Generator, variable: np.ndarray | None = None
) -> np.ndarray:
    W1, b1 = nguyen_widrow(n_inputs, hidden, rng, variable)
    W2 = rng.uniform(-1.0, 1.0, size=hidden)  # initnw -> rands for purelin
    b2 = rng.uniform(-1.0, 1.0, size=1)
    return pack_params(W1, b1, W2, b2)


# ---------------------------------------------------------------------------------------------
# Estimator
# ---------------------------------------------------------------------------------------------
class BRNetwork(ClassifierMixin, BaseEstimator):
    """d -> tanh(hidden) -> linear network trained like MATLAB ``trainbr``; predicts 0/1 switch states.

    ``predict`` thresholds the output (original target units) at ``threshold``; ``score`` is accuracy.
    ``n_threads``: torch intra-op threads during ``fit`` (restored afterwards); None keeps the
    current ``torch.get_num_threads()``. Use 1 when fits run in parallel processes or the cores
    are shared: oversubscribed OpenMP threads made epochs ~10x slower in our measurements.
    Determinism: the same random_state and thread count give bit-identical weights; a different
    thread count changes float summation order, and LM trajectories then drift apart.

    Fitted attributes: W1_ (hidden, d), b1_ (hidden,), W2_ (hidden,), b2_ (float), x_scaler_,
    y_scaler_ (MapMinMax), gamma_, alpha_, beta_, log_evidence_, n_params_, n_epochs_,
    stop_reason_ ('epochs' | 'min_grad' | 'mu_max'), history_ (dict of equal-length lists, row 0 =
    initial state), classes_, n_features_in_, fit_time_s_.
    """

    def __init__(
        self,
        hidden=15,
        epochs=1000,
        mu=0.005,
        mu_dec=0.1,
        mu_inc=10.0,
        mu_max=1e10,
        min_grad=1e-7,
        threshold=0.5,
        random_state=None,
        n_threads=None,
        remove_constant=True,
        min_grad_on="data",
    ):
        self.hidden = hidden
        self.epochs = epochs
        self.mu = mu
        self.mu_dec = mu_dec
        self.mu_inc = mu_inc
        self.mu_max = mu_max
        self.min_grad = min_grad
        self.threshold = threshold
        self.random_state = random_state
        self.n_threads = n_threads
        self.remove_constant = remove_constant
        self.min_grad_on = min_grad_on

    # -- validation ------------------------------------------------------------------------------
    #: What each parameter may be (boostnet.learning.params.BR; random_state: check_random_state).
    parameter_constraints = params.BR

    def _validate_params(self):
        validate_parameters(self.parameter_constraints, self.get_params())
        check_random_state(self.random_state, generators=True)

    @staticmethod
    def _check_X(X, n_features=None) -> np.ndarray:
        X = np.asarray(X, dtype=np.float64)
        if X.ndim != 2:
            raise ConfigError("X", f"array of shape {X.shape}", "a 2-D array (n_samples, n_features)")
        if not np.all(np.isfinite(X)):
            raise ConfigError("X", "array with NaN/inf", "finite values only")
        if n_features is not None and X.shape[1] != n_features:
            raise ConfigError("X", f"{X.shape[1]} features", f"{n_features} features (as fitted)")
        return X

    # -- training --------------------------------------------------------------------------------
    def fit(self, X, y):
        self._validate_params()
        with _torch_threads(self.n_threads):
            return self._fit(X, y)

    def _fit(self, X, y):
        X = self._check_X(X)
        y = np.asarray(y, dtype=np.float64)
        if y.ndim != 1 or y.shape[0] != X.shape[0]:
            raise ConfigError("y", f"array of shape {y.shape}", f"a 1-D array of length {X.shape[0]}")
        if not np.all(np.isfinite(y)):
            raise ConfigError("y", "array with NaN/inf", "finite values only")
        if X.shape[0] < 1:
            raise ConfigError("X", "0 samples", "at least 1 sample")
        start = time.perf_counter()
        n, d = X.shape
        h = int(self.hidden)

        self.x_scaler_ = MapMinMax().fit(X)
        self.y_scaler_ = MapMinMax().fit(y)
        Xs = np.ascontiguousarray(self.x_scaler_.transform(X))
        t = torch.from_numpy(np.ascontiguousarray(self.y_scaler_.transform(y)))
        variable = self.x_scaler_.x_max_ != self.x_scaler_.x_min_
        # MATLAB's removeconstantrows: a constant input is not an input of the trained network (no
        # weights, no parameters); it comes back as a zero column of W1, which ignores it the same way.
        keep = variable if self.remove_constant else np.ones(d, dtype=bool)
        d_fit = int(keep.sum())
        if d_fit == 0:
            raise ConfigError("X", "only constant columns", "at least one input that varies")
        n_par = n_params(d_fit, h)
        Xs = torch.from_numpy(np.ascontiguousarray(Xs[:, keep]))
        rng = np.random.default_rng(self.random_state)
        theta = torch.from_numpy(initial_theta(d_fit, h, rng, variable[keep]))

        ws = _Workspace(Xs, t, h)
        e_d = ws.sse(theta)
        e_w = float(theta @ theta)
        ws.fill_jacobian(theta)
        JJ, Je = ws.normal_equations()

        # MATLAB's start values (trainbr initializeTraining).
        gamma = float(n_par)
        beta = (n - gamma) / (2.0 * e_d) if e_d > 0 else 1.0
        if beta <= 0:
            beta = 1.0
        alpha = gamma / (2.0 * e_w) if e_w > 0 else 1.0
        perf = beta * e_d + alpha * e_w
        mu = float(self.mu)

        hist = {k: [] for k in HISTORY_COLUMNS}

        def record(epoch, grad, trials):
            """One history row; returns the gradient figure that ``min_grad`` is tested against."""
            grad_data = 2.0 * float(torch.linalg.vector_norm(Je))
            row = (epoch, e_d / n, e_w, gamma, alpha, beta, mu, grad, grad_data, trials)
            for k, v in zip(HISTORY_COLUMNS, row):
                hist[k].append(int(v) if k in ("epoch", "trials") else float(v))
            return grad_data if self.min_grad_on == "data" else grad

        grad = 2.0 * float(torch.linalg.vector_norm(alpha * theta - beta * Je))
        tested = record(0, grad, 0)
        stop, epoch = "epochs", 0
        for epoch in range(1, int(self.epochs) + 1):
            # MATLAB (trainbr.m, R2010b: `elseif (gradient <= param.min_grad), tr.stop = 'Minimum
            # gradient reached.'`) tests the figure it records, `gradient` from perfs_jejj: the
            # gradient of the data term (sse) alone, 2 ||J'e||, not of F = beta E_D + alpha E_W.
            if tested <= self.min_grad:
                stop, epoch = "min_grad", epoch - 1
                break
            # Levenberg-Marquardt: raise mu until F drops.
            accepted, trials = False, 0
            while mu <= self.mu_max:
                trials += 1
                with _one_thread():
                    dX = lm_step(JJ, Je, theta, alpha, beta, mu)
                if dX is not None:
                    theta2 = theta + dX
                    e_d2 = ws.sse(theta2)
                    e_w2 = float(theta2 @ theta2)
                    perf2 = beta * e_d2 + alpha * e_w2
                    if perf2 < perf:  # NaN compares False -> rejected
                        theta, e_d, e_w = theta2, e_d2, e_w2
                        mu = max(mu * self.mu_dec, MU_FLOOR)
                        accepted = True
                        break
                mu *= self.mu_inc
            if not accepted:
                stop, epoch = "mu_max", epoch - 1
                break
            # ws holds the accepted point's activations -> Jacobian there, then the evidence update.
            ws.fill_jacobian(theta)
            JJ, Je = ws.normal_equations()
            with _one_thread():
                eig = torch.linalg.eigvalsh(JJ).numpy()
            gamma, alpha, beta = evidence_update(eig, e_d, e_w, alpha, beta, n)
            perf = beta * e_d + alpha * e_w
            grad = 2.0 * float(torch.linalg.vector_norm(alpha * theta - beta * Je))
            tested = record(epoch, grad, trials)

        W1, b1, W2, b2 = unpack_params(theta.numpy(), d_fit, h)
        W1_full = np.zeros((h, d))
        W1_full[:, keep] = W1
        self.W1_, self.b1_, self.W2_, self.b2_ = W1_full, b1.copy(), W2.copy(), float(b2[0])
        self.removed_inputs_ = np.flatnonzero(~keep)
        self.gamma_, self.alpha_, self.beta_ = gamma, alpha, beta
        with _one_thread():
            eig = torch.linalg.eigvalsh(JJ).numpy()
        self.log_evidence_ = log_evidence(eig, e_d, e_w, alpha, beta, n, h)
        self.n_params_ = n_par
        self.n_epochs_ = epoch
        self.stop_reason_ = stop
        self.history_ = hist
        self.classes_ = np.unique(y)
        self.n_features_in_ = d
        self.fit_time_s_ = time.perf_counter() - start
        return self

    # -- inference -------------------------------------------------------------------------------
    def _theta(self) -> torch.Tensor:
        return torch.from_numpy(pack_params(self.W1_, self.b1_, self.W2_, [self.b2_]))

    def _check_fitted(self):
        if not hasattr(self, "W1_"):
            raise RuntimeError("BRNetwork is not fitted: call fit() first")

    def decision_function(self, X) -> np.ndarray:
        """Network output in original target units (inverse mapminmax), float64, shape (n,)."""
        self._check_fitted()
        X = self._check_X(X, self.n_features_in_)
        Xs = torch.from_numpy(np.ascontiguousarray(self.x_scaler_.transform(X)))
        with torch.no_grad():
            ys = forward(self._theta(), Xs, int(self.W1_.shape[0])).numpy()
        return self.y_scaler_.inverse_transform(ys)

    def predict(self, X) -> np.ndarray:
        return (self.decision_function(X) >= self.threshold).astype(int)

    # -- export (arrays + JSON metadata; boostnet.network holds the common format) ----
    def to_arrays(self) -> dict[str, np.ndarray]:
        self._check_fitted()
        return {
            "W1": np.array(self.W1_, dtype=np.float64),
            "b1": np.array(self.b1_, dtype=np.float64),
            "W2": np.array(self.W2_, dtype=np.float64),
            "b2": np.array([self.b2_], dtype=np.float64),
            "x_min": self.x_scaler_.x_min_.copy(),
            "x_max": self.x_scaler_.x_max_.copy(),
            "y_min": self.y_scaler_.x_min_.copy(),
            "y_max": self.y_scaler_.x_max_.copy(),
        }

    def metadata(self) -> dict:
        """JSON-serialisable description of the fit (hyperparameters, evidence, stop reason)."""
        self._check_fitted()
        params = self.get_params()
        rs = params["random_state"]
        params["random_state"] = int(rs) if isinstance(rs, numbers.Integral) else None
        d, h = self.W1_.shape[1], self.W1_.shape[0]
        return {
            "format": FORMAT_NAME,
            "format_version": FORMAT_VERSION,
            "architecture": {
                "n_inputs": int(d),
                "hidden": int(h),
                "hidden_activation": "tanh",
                "output_activation": "linear",
                "input_scaling": "mapminmax[-1,1]",
                "input_processing": (
                    "removeconstantrows, mapminmax[-1,1]" if self.remove_constant else "mapminmax[-1,1]"
                ),
                "removed_inputs": [int(i) for i in self.removed_inputs_],
                "target_scaling": "mapminmax[-1,1]",
                "param_order": ["W1 (row-major, hidden x n_inputs)", "b1", "W2", "b2"],
            },
            "hyperparameters": {k: (float(v) if isinstance(v, float) else v) for k, v in params.items()},
            "n_params": int(self.n_params_),
            "gamma": float(self.gamma_),
            "alpha": float(self.alpha_),
            "beta": float(self.beta_),
            "log_evidence": float(self.log_evidence_),
            "n_epochs": int(self.n_epochs_),
            "stop_reason": self.stop_reason_,
            "classes": np.asarray(self.classes_).tolist(),
            "fit_time_s": float(self.fit_time_s_),
            "array_keys": list(ARRAY_KEYS),
        }
