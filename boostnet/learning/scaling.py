"""MATLAB ``mapminmax`` as a small numpy transformer.

Each column is mapped linearly so that the training minimum goes to ``ymin`` and the
training maximum to ``ymax`` (default [-1, 1]):

    y = (ymax - ymin) * (x - x_min) / (x_max - x_min) + ymin

Where a column is constant (or its range is not finite) MATLAB uses a gain of 1, so
``y = ymin + (x - x_min)``: the training values map to ``ymin`` and the map stays invertible.
"""

from __future__ import annotations

import numpy as np

from boostnet.errors import ConfigError
from boostnet.network import mapminmax_gain


class MapMinMax:
    """Column-wise min-max map to [ymin, ymax]; 1-D input is treated as one column."""

    def __init__(self, ymin: float = -1.0, ymax: float = 1.0):
        if not (np.isfinite(ymin) and np.isfinite(ymax) and ymax > ymin):
            raise ConfigError("ymin/ymax", (ymin, ymax), "finite numbers with ymin < ymax")
        self.ymin = float(ymin)
        self.ymax = float(ymax)

    # -- fitting -----------------------------------------------------------------------------
    def fit(self, x) -> MapMinMax:
        x2 = self._as_2d(x)
        if x2.shape[0] == 0:
            raise ConfigError("x", f"array of shape {np.shape(x)}", "at least one row")
        if not np.all(np.isfinite(x2)):
            raise ConfigError("x", "array with NaN/inf", "finite values only")
        self.x_min_ = x2.min(axis=0)
        self.x_max_ = x2.max(axis=0)
        return self

    @property
    def gain_(self) -> np.ndarray:
        return mapminmax_gain(self.x_min_, self.x_max_, self.ymin, self.ymax)

    # -- mapping -----------------------------------------------------------------------------
    def transform(self, x) -> np.ndarray:
        x2 = self._as_2d(x)
        self._check_width(x2)
        y = (x2 - self.x_min_) * self.gain_ + self.ymin
        return y.ravel() if np.ndim(x) == 1 else y

    def inverse_transform(self, y) -> np.ndarray:
        y2 = self._as_2d(y)
        self._check_width(y2)
        x = (y2 - self.ymin) / self.gain_ + self.x_min_
        return x.ravel() if np.ndim(y) == 1 else x

    def fit_transform(self, x) -> np.ndarray:
        return self.fit(x).transform(x)

    # -- helpers -----------------------------------------------------------------------------
    @staticmethod
    def _as_2d(x) -> np.ndarray:
        a = np.asarray(x, dtype=np.float64)
        if a.ndim == 1:
            return a.reshape(-1, 1)
        if a.ndim != 2:
            raise ConfigError("x", f"array of shape {a.shape}", "a 1-D or 2-D array")
        return a

    def _check_width(self, x2: np.ndarray) -> None:
        if not hasattr(self, "x_min_"):
            raise RuntimeError("MapMinMax is not fitted: call fit() first")
        if x2.shape[1] != self.x_min_.shape[0]:
            raise ConfigError("x", f"{x2.shape[1]} columns", f"{self.x_min_.shape[0]} columns (as fitted)")
