"""The exported C code, compiled with the system compiler, called through ctypes.

:class:`CompiledANN` wraps the shared library (batch and per-call entry points);
:class:`CtypesANNController` is the closed-loop :class:`~boostnet.controllers.base.Controller`
on top of it: one ``*_decide_batch`` call per switching period for the whole batch of scenarios.
"""

from __future__ import annotations

import ctypes
import tempfile
from pathlib import Path

import numpy as np

from ..controllers.ann import FeatureController
from ..controllers.base import ControlContext
from ..errors import ConfigError
from .c_export import compile_c

_DP = ctypes.POINTER(ctypes.c_double)


class CompiledANN:
    """A loaded shared library built from ``<prefix>.c`` with ``n_inputs`` feature arguments."""

    def __init__(self, lib_path, n_inputs: int, *, prefix: str = "boostnet_ann", keep=None):
        self.path = Path(lib_path)
        self.n_inputs = int(n_inputs)
        self._keep = keep  # a TemporaryDirectory holding the library, alive as long as we are
        self.lib = ctypes.CDLL(str(self.path))
        d = self.n_inputs
        self._decide = getattr(self.lib, f"{prefix}_decide")
        self._decide.argtypes, self._decide.restype = [ctypes.c_double] * d, ctypes.c_int
        self._score = getattr(self.lib, f"{prefix}_score")
        self._score.argtypes, self._score.restype = [ctypes.c_double] * d, ctypes.c_double
        self._decide_batch = getattr(self.lib, f"{prefix}_decide_batch")
        # Addresses as void pointers: ``a.ctypes.data`` is an int, where ``data_as`` builds a ctypes
        # object per argument (a closed loop calls this once a period, for every input).
        _VP = ctypes.c_void_p
        self._decide_batch.argtypes, self._decide_batch.restype = [_VP] * d + [_VP, ctypes.c_int], None
        self._score_batch = getattr(self.lib, f"{prefix}_score_batch")
        self._score_batch.argtypes, self._score_batch.restype = [_DP] * d + [_DP, ctypes.c_int], None

    @classmethod
    def build(
        cls,
        source_dir,
        n_inputs: int,
        *,
        float32: bool = False,
        cc: str | None = None,
        prefix: str = "boostnet_ann",
    ) -> CompiledANN:
        """Compile ``source_dir/<prefix>.c`` into a private temporary folder and load it."""
        tmp = tempfile.TemporaryDirectory(prefix="boostnet_ann_")
        lib = Path(tmp.name) / (f"lib{prefix}{'_f32' if float32 else ''}.so")
        cmd = compile_c([Path(source_dir) / f"{prefix}.c"], lib, cc=cc, float32=float32, prefix=prefix)
        obj = cls(lib, n_inputs, prefix=prefix, keep=tmp)
        obj.command = cmd
        return obj

    def _columns(self, X) -> tuple[list[np.ndarray], int]:
        X = np.atleast_2d(np.asarray(X, dtype=np.float64))
        if X.shape[1] != self.n_inputs:
            raise ValueError(f"{X.shape[1]} columns for a network with {self.n_inputs} inputs")
        return [np.ascontiguousarray(X[:, j]) for j in range(self.n_inputs)], X.shape[0]

    def decide_columns(self, cols: list[np.ndarray], out: np.ndarray | None = None) -> np.ndarray:
        """Decisions for contiguous float64 feature columns (no copies): int32 array."""
        n = cols[0].shape[0]
        if n > np.iinfo(np.int32).max:
            raise ValueError("batch too large for the C int count")
        out = np.empty(n, dtype=np.intc) if out is None else out
        for c in cols:
            if c.dtype != np.float64 or not c.flags.c_contiguous or c.shape[0] != n:
                raise ValueError("columns must be contiguous float64 arrays of one length")
        if out.dtype != np.intc or not out.flags.c_contiguous or out.shape[0] != n:
            raise ValueError("out must be a contiguous int32 array of the columns' length")
        self._decide_batch(*[c.ctypes.data for c in cols], out.ctypes.data, n)
        return out

    def decide_batch(self, X) -> np.ndarray:
        cols, _ = self._columns(X)
        return self.decide_columns(cols).astype(np.int64)

    def score_batch(self, X) -> np.ndarray:
        cols, n = self._columns(X)
        out = np.empty(n, dtype=np.float64)
        self._score_batch(*(c.ctypes.data_as(_DP) for c in cols), out.ctypes.data_as(_DP), n)
        return out

    def decide(self, *x: float) -> int:
        return int(self._decide(*x))

    def score(self, *x: float) -> float:
        return float(self._score(*x))


class CtypesANNController(FeatureController):
    """The compiled C network in closed loop; same features and decisions as ANNController."""

    def __init__(self, compiled: CompiledANN, features: list[str], name: str = "ann_c"):
        super().__init__(features, name)
        if len(features) != compiled.n_inputs:
            raise ConfigError("features", list(features), f"{compiled.n_inputs} names (the network's inputs)")
        self.compiled = compiled

    @classmethod
    def from_export(
        cls,
        export_dir,
        features: list[str],
        *,
        float32: bool = False,
        cc: str | None = None,
        name: str = "ann_c",
    ) -> CtypesANNController:
        """Compile ``export_dir/boostnet_ann.c`` (the export stage's output) and wrap it."""
        return cls(CompiledANN.build(export_dir, len(features), float32=float32, cc=cc), features, name=name)

    def decide(self, vc_v, il_a, vref_v, ctx: ControlContext) -> np.ndarray:
        shape = np.shape(vc_v)
        cols = [
            x
            if type(x) is np.ndarray and x.shape == shape and x.dtype == np.float64 and x.flags.c_contiguous
            else np.ascontiguousarray(np.broadcast_to(x, shape), dtype=np.float64)
            for x in self.feature_values(vc_v, il_a, vref_v, ctx)
        ]
        return self.compiled.decide_columns(cols).astype(np.float64)
