"""Deployment of a trained network: ONNX model, C99 source, and their verification.

- :mod:`.reference`: the numpy reference, per-sample rounding bounds, the disagreement analysis.
- :mod:`.onnx_export`: the ONNX graph (scaling and threshold inside) and an onnxruntime runner.
- :mod:`.c_export`: the C99 source/header pair and the system compiler.
- :mod:`.ctypes_controller`: the compiled C code as a closed-loop :class:`Controller`.
- :mod:`.deploy`: write the files of one network, verify them, compare closed loops.
- :mod:`.synthetic`: a hand-built network and data for tests and benchmarks.

``onnx`` and ``onnxruntime`` are optional (the ``export`` extra); :func:`require` imports one or
raises a one-line :class:`MissingDependencyError`.
"""

from __future__ import annotations

import importlib

from ..errors import ConfigError


class MissingDependencyError(ConfigError):
    """An optional package is not installed (one line, like every ConfigError)."""

    def __init__(self, package: str, extra: str = "export"):
        self.key, self.value, self.allowed = "package", package, f"the '{extra}' extra"
        ValueError.__init__(self, f"{package} is not installed: pip install -e '.[{extra}]'")


def require(package: str):
    try:
        return importlib.import_module(package)
    except ModuleNotFoundError as exc:
        if exc.name != package:
            raise
        raise MissingDependencyError(package) from None


__all__ = ["MissingDependencyError", "require"]
