"""C99 export of a trained network: one source and one header, weights as const arrays.

Generated API (``prefix`` = ``boostnet_ann``; one ``double`` argument per feature, in model.json
order, normally ``vref_v, vc_v, il_a``)::

    int    boostnet_ann_decide(double vref_v, double vc_v, double il_a);   /* 1 = switch ON */
    double boostnet_ann_score(double vref_v, double vc_v, double il_a);    /* network output */
    void   boostnet_ann_decide_batch(const double *vref_v, const double *vc_v, const double *il_a,
                                     int *out, int n);
    void   boostnet_ann_score_batch(const double *vref_v, ..., double *out, int n);

No dynamic memory, no globals that change, no dependency beyond ``math.h`` (``tanh``). Arithmetic
is ``double`` unless compiled with ``-DBOOSTNET_ANN_FLOAT32`` (then ``float`` and ``tanhf``, weights
rounded to float32 by the generator, for microcontrollers with a single-precision FPU); the
interface stays ``double`` either way. A NaN input gives a NaN score and the decision 0 (OFF).
The same weights give the same bytes (weights printed as shortest round-trip decimals).
"""

from __future__ import annotations

import hashlib
import os
import re
import shlex
import shutil
import subprocess
from pathlib import Path

import numpy as np

from ..network import ARRAY_KEYS, C_ACTIVATIONS, as_arrays
from .reference import input_gain

CFLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-O2")
SHARED_FLAGS = ("-shared", "-fPIC")
FLOAT32_FLAGS = ("-Wdouble-promotion",)  # proves the float32 build does no double arithmetic
_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
#: The hidden layer's activation: ``tansig`` (MATLAB's, libm's tanh; the default) or ``rational``,
#: tanh's [7/6] continued-fraction (Lambert) rational, clamped to +-1 beyond |z| = 4.97 where it
#: reaches 1: max |error| ~1e-4, no libm call (5 multiply-adds and one divide).
ACTIVATIONS = C_ACTIVATIONS
#: Max |activation - tanh| beyond rounding, which the verification adds to its bound (rational:
#: 9.64e-5 at the clamp, z = 4.97; tests/test_export.py measures it against numpy's tanh).
ACTIVATION_ERROR = {"tansig": 0.0, "rational": 1e-4}
_RATIONAL = (
    "/* tanh(z) by its [7/6] continued-fraction rational, +-1 beyond |z| = 4.97 (|error| <= 1e-4);\n"
    " * a NaN passes through. Chosen at export (activation=rational) instead of libm's tanh. */\n"
    "static bn_real bn_act(bn_real z)\n{\n"
    "    bn_real z2;\n"
    "    if (z > (bn_real)4.97)\n        return (bn_real)1;\n"
    "    if (z < (bn_real)-4.97)\n        return (bn_real)-1;\n"
    "    z2 = z * z;\n"
    "    return z * ((bn_real)135135 + z2 * ((bn_real)17325 + z2 * ((bn_real)378 + z2)))\n"
    "           / ((bn_real)135135 + z2 * ((bn_real)62370 + z2 * ((bn_real)3150 + z2 * (bn_real)28)));\n"
    "}\n\n"
)


class CompileError(RuntimeError):
    pass


def weights_sha256(arrays: dict) -> str:
    """Digest of the float64 weights (key order of the common format): names the exported network."""
    a = as_arrays(arrays)
    h = hashlib.sha256()
    for k in ARRAY_KEYS:
        h.update(k.encode() + b"\0" + repr(a[k].shape).encode() + b"\0")
        h.update(np.ascontiguousarray(a[k], dtype="<f8").tobytes())
    return h.hexdigest()


def _lit(v: float, precision: str) -> str:
    if precision == "float64":
        return repr(float(v))
    s = str(np.float32(v))  # shortest decimal that round-trips to this float32
    if not any(c in s for c in ".e"):
        s += ".0"
    return s + "f"


def _table(name: str, values, precision: str, per_line: int = 4) -> str:
    vals = [_lit(v, precision) for v in np.asarray(values, dtype=np.float64).ravel()]
    lines = [", ".join(vals[i : i + per_line]) for i in range(0, len(vals), per_line)]
    return f"static const bn_real {name} = {{\n    " + ",\n    ".join(lines) + "\n};\n"


def _tables(a: dict, precision: str) -> str:
    d = a["W1"].shape[1]
    out = [
        _table("X_MIN[N_IN]", a["x_min"], precision),
        _table("X_GAIN[N_IN]", input_gain(a), precision),
        _table("W1[N_HID * N_IN]", a["W1"], precision, per_line=d if d <= 6 else 4),
        _table("B1[N_HID]", a["b1"], precision),
        _table("W2[N_HID]", a["W2"], precision),
    ]
    for k, name in (("b2", "B2"), ("y_gain", "Y_GAIN"), ("y_offset", "Y_OFFSET"), ("threshold", "THRESHOLD")):
        out.append(f"static const bn_real {name} = {_lit(float(a[k]), precision)};\n")
    return "".join(out)


def generate(
    arrays: dict,
    features: list[str],
    *,
    prefix: str = "boostnet_ann",
    source_note: str = "",
    activation: str = "tansig",
) -> tuple[str, str]:
    """(C source, header) of the network; ``prefix`` names the functions and the header;
    ``activation`` one of :data:`ACTIVATIONS` (the default's bytes do not depend on the option)."""
    if activation not in ACTIVATIONS:
        raise ValueError(f"activation {activation!r}: expected one of {list(ACTIVATIONS)}")
    a = as_arrays(arrays)
    h, d = a["W1"].shape
    features = list(features)
    if len(features) != d:
        raise ValueError(f"{len(features)} features for a network with {d} inputs")
    for name in [prefix, *features]:
        if not _IDENT.match(name):
            raise ValueError(f"{name!r} is not a C identifier")
    import boostnet

    P = prefix.upper()
    digest = weights_sha256(a)
    args = ", ".join(f"double {f}" for f in features)
    pargs = ", ".join(f"const double *{f}" for f in features)
    units = ", ".join(features)
    note = f" * {source_note}\n" if source_note else ""
    if activation != "tansig":
        note += f" * Activation: {activation} (an approximation of tanh, not MATLAB's tansig).\n"
    act = "BN_TANH" if activation == "tansig" else "bn_act"
    head = (
        f"/* {prefix}.h - generated by boostnet {boostnet.__version__} (stage export); do not edit.\n"
        f" * {d}-{h}-1 tanh network that replaces the boost converter's MPC: inputs ({units}) in\n"
        f" * physical units (V, A), output the switch state for the next period (1 = ON).\n"
        f"{note}"
        f" * Weights sha256: {digest}\n"
        f" * Arithmetic is double; compile {prefix}.c with -D{P}_FLOAT32 for float (tanhf).\n"
        f" */\n"
    )
    header = (
        head
        + f"#ifndef {P}_H\n#define {P}_H\n\n"
        + '#ifdef __cplusplus\nextern "C" {\n#endif\n\n'
        + f"#define {P}_N_INPUTS {d}\n#define {P}_N_HIDDEN {h}\n\n"
        + "/* Switch state (1 = ON) at the measured state; a NaN input gives 0. */\n"
        + f"int {prefix}_decide({args});\n\n"
        + f"/* Network output in target units; the decision is score >= threshold ({float(a['threshold'])!r}). */\n"
        + f"double {prefix}_score({args});\n\n"
        + f"/* out[k] = {prefix}_decide(...[k]) for k = 0..n-1. */\n"
        + f"void {prefix}_decide_batch({pargs}, int *out, int n);\n\n"
        + f"void {prefix}_score_batch({pargs}, double *out, int n);\n\n"
        + "#ifdef __cplusplus\n}\n#endif\n\n"
        + f"#endif /* {P}_H */\n"
    )
    load = "".join(f"    x[{j}] = (bn_real){f};\n" for j, f in enumerate(features))
    load_k = "".join(f"        x[{j}] = (bn_real){f}[k];\n" for j, f in enumerate(features))
    source = (
        head.replace(f"{prefix}.h -", f"{prefix}.c -", 1)
        + f'#include "{prefix}.h"\n\n#include <math.h>\n\n'
        + f"#ifdef {P}_FLOAT32\ntypedef float bn_real;\n#define BN_TANH tanhf\n"
        + "#else\ntypedef double bn_real;\n#define BN_TANH tanh\n#endif\n\n"
        + f"#define N_IN {d}\n#define N_HID {h}\n\n"
        + "/* xs = (x - X_MIN) * X_GAIN - 1 (mapminmax to [-1, 1]); W1 row-major (N_HID x N_IN). */\n"
        + f"#ifdef {P}_FLOAT32\n"
        + _tables(a, "float32")
        + "#else\n"
        + _tables(a, "float64")
        + "#endif\n\n"
        + (_RATIONAL if activation == "rational" else "")
        + "static bn_real bn_score(const bn_real x[N_IN])\n{\n"
        + "    bn_real xs[N_IN];\n    bn_real y = (bn_real)0;\n    int i, j;\n"
        + "    for (j = 0; j < N_IN; ++j)\n        xs[j] = (x[j] - X_MIN[j]) * X_GAIN[j] - (bn_real)1;\n"
        + "    for (i = 0; i < N_HID; ++i) {\n        bn_real z = (bn_real)0;\n"
        + "        for (j = 0; j < N_IN; ++j)\n            z += W1[i * N_IN + j] * xs[j];\n"
        + f"        y += W2[i] * {act}(z + B1[i]);\n    }}\n"
        + "    return (y + B2) * Y_GAIN + Y_OFFSET;\n}\n\n"
        + f"int {prefix}_decide({args})\n{{\n    bn_real x[N_IN];\n{load}"
        + "    return bn_score(x) >= THRESHOLD;\n}\n\n"
        + f"double {prefix}_score({args})\n{{\n    bn_real x[N_IN];\n{load}"
        + "    return (double)bn_score(x);\n}\n\n"
        + f"void {prefix}_decide_batch({pargs}, int *out, int n)\n{{\n    bn_real x[N_IN];\n    int k;\n"
        + f"    for (k = 0; k < n; ++k) {{\n{load_k}        out[k] = bn_score(x) >= THRESHOLD;\n    }}\n}}\n\n"
        + f"void {prefix}_score_batch({pargs}, double *out, int n)\n{{\n    bn_real x[N_IN];\n    int k;\n"
        + f"    for (k = 0; k < n; ++k) {{\n{load_k}        out[k] = (double)bn_score(x);\n    }}\n}}\n"
    )
    return source, header


# ---------------------------------------------------------------------------------------------
# The system compiler
# ---------------------------------------------------------------------------------------------
def find_compiler(cc: str | None = None) -> list[str] | None:
    """The compiler command (``cc`` argument, else $CC, else ``cc``) or None when it is not there."""
    cmd = shlex.split(cc or os.environ.get("CC") or "cc")
    if not cmd or shutil.which(cmd[0]) is None:
        return None
    return cmd


def compiler_version(cmd: list[str]) -> str:
    try:
        r = subprocess.run([*cmd, "--version"], check=False, capture_output=True, text=True, timeout=30)
        return (r.stdout or r.stderr).splitlines()[0].strip()
    except (OSError, subprocess.SubprocessError, IndexError):
        return "unknown"


def compile_c(
    sources,
    out: Path,
    *,
    cc: str | None = None,
    float32: bool = False,
    shared: bool = True,
    prefix: str = "boostnet_ann",
    extra=(),
) -> list[str]:
    """Compile with the strict flags (CFLAGS); returns the command. Raises CompileError."""
    cmd = find_compiler(cc)
    if cmd is None:
        raise CompileError(f"no C compiler found ({cc or os.environ.get('CC') or 'cc'})")
    flags = [*CFLAGS, *(SHARED_FLAGS if shared else ())]
    if float32:
        flags += [f"-D{prefix.upper()}_FLOAT32", *FLOAT32_FLAGS]
    full = [*cmd, *flags, *extra, "-o", str(out), *map(str, sources), "-lm"]
    r = subprocess.run(full, check=False, capture_output=True, text=True, timeout=300)
    if r.returncode != 0:
        raise CompileError(f"{shlex.join(full)} failed:\n{r.stderr.strip()}")
    return full
