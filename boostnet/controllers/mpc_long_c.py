"""The C search of :class:`~boostnet.controllers.mpc_long.LongHorizonMPC` (``search: bnb``).

``mpc_long.c`` searches each state's move tree depth first with the numpy enumeration's own block
maps (passed in per scenario) and its arithmetic order, by full enumeration or by branch and bound
on the partial cost; both return the enumeration's decision. The source is compiled once per
process, on first use, with ``$CC`` (else ``cc``) into a temporary folder removed at exit.
"""

from __future__ import annotations

import atexit
import ctypes
import os
import shlex
import shutil
import subprocess
import tempfile
import threading
from pathlib import Path

import numpy as np

from ..artifact_io import pid_alive
from ..errors import ConfigError
from .base import ControlContext

SOURCE = Path(__file__).with_name("mpc_long.c")
MODES = {"enumerate": 0, "bnb": 1}
# -std=c99 and -ffp-contract=off: no fused multiply-add, which would round unlike numpy.
CFLAGS = ("-std=c99", "-O2", "-ffp-contract=off", "-shared", "-fPIC")

_f64 = ctypes.POINTER(ctypes.c_double)
_i64 = ctypes.POINTER(ctypes.c_int64)


class _Problem(ctypes.Structure):
    """Mirror of ``Problem`` in mpc_long.c (same fields, same order)."""

    _fields_ = [
        ("B", ctypes.c_int64),
        ("N", ctypes.c_int64),
        ("rows", ctypes.c_int64),
        ("has_limit", ctypes.c_int64),
        ("feedforward", ctypes.c_int64),
        ("t_s", ctypes.c_double),
        ("w_v", ctypes.c_double),
        ("w_i", ctypes.c_double),
        ("w_sw", ctypes.c_double),
        ("k_a_per_v", ctypes.c_double),
        ("i_bias", ctypes.c_double),
        ("i_max", ctypes.c_double),
        ("i_limit", ctypes.c_double),
        ("piece_start", _i64),
        ("piece_len", _i64),
        ("on", _f64),
        ("table", _f64),
        ("l_h", _f64),
        ("c_f", _f64),
        ("rl", _f64),
        ("g", _f64),
        ("vin", _f64),
        ("vref", _f64),
        ("move_w", _f64),
    ]


_lock = threading.Lock()
_lib = None
_failed: Exception | None = None


def _no_compiler() -> ConfigError:
    return ConfigError(
        "expert.search", "bnb", "a C compiler (cc or $CC) for the C search; or search: enumerate"
    )


def _library():
    """The compiled search, built on first use (a failure is remembered: no rebuild per call)."""
    global _lib, _failed
    with _lock:
        if _lib is not None:
            return _lib
        if _failed is not None:
            raise _no_compiler() from _failed
        try:
            _lib = _build()
        except (OSError, subprocess.SubprocessError, RuntimeError) as exc:
            _failed = exc
            raise _no_compiler() from exc
        return _lib


PREFIX = "boostnet-mpc-long-"


def clean_stale(tmp: str | None = None) -> list[str]:
    """Remove the compiled folders that killed runs of this user left in the temp dir (atexit does
    not run on SIGKILL): ``boostnet-mpc-long-<pid>-*`` of a pid no longer alive, owned by this user,
    not a link. The removed paths."""
    import stat

    tmp = tmp or tempfile.gettempdir()
    gone = []
    try:
        names = os.listdir(tmp)
    except OSError:
        return gone
    for name in names:
        pid = name[len(PREFIX) :].split("-", 1)[0] if name.startswith(PREFIX) else ""
        if not pid.isdigit() or pid_alive(int(pid)):
            continue
        path = os.path.join(tmp, name)
        try:
            st = os.lstat(path)
        except OSError:
            continue
        if stat.S_ISDIR(st.st_mode) and st.st_uid == os.getuid():
            shutil.rmtree(path, ignore_errors=True)
            gone.append(path)
    return gone


def _build():
    cc = shlex.split(os.environ.get("CC") or "cc")
    clean_stale()
    folder = tempfile.mkdtemp(prefix=f"{PREFIX}{os.getpid()}-")
    atexit.register(shutil.rmtree, folder, True)
    lib_path = os.path.join(folder, "mpc_long.so")
    cmd = [*cc, *CFLAGS, str(SOURCE), "-o", lib_path, "-lm"]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    if res.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({res.returncode}): {res.stderr.strip()}")
    lib = ctypes.CDLL(lib_path)
    lib.mpc_long_decide.argtypes = [ctypes.POINTER(_Problem), _f64, _f64, ctypes.c_int64, _i64, _f64, _i64]
    lib.mpc_long_decide.restype = None
    lib.mpc_long_time.argtypes = [ctypes.POINTER(_Problem), _f64, _f64, ctypes.c_int64, ctypes.c_int64, _i64]
    lib.mpc_long_time.restype = ctypes.c_int64
    return lib


# --- marshalling --------------------------------------------------------------------------------
def _vector(x, b: int, name: str) -> np.ndarray:
    """``x`` as a C-contiguous float64 array of shape (b,) (a copy only where needed)."""
    a = np.ascontiguousarray(x, dtype=np.float64)
    if a.shape != (b,):
        raise ValueError(f"{name}: shape {a.shape}, expected ({b},) (one value per scenario)")
    return a


def _ptr(a: np.ndarray, kind=_f64):
    return a.ctypes.data_as(kind)


def _maps_arrays(ctrl, ctx: ControlContext) -> dict:
    """The controller's block maps in the C layout, kept while its maps object is the same one."""
    maps = ctrl.block_maps(ctx)
    cached = getattr(ctrl, "_c_arrays", None)
    if cached is not None and cached[0] is maps:
        return cached[1]
    b = ctx.batch
    on = np.ascontiguousarray(
        np.stack([np.stack([np.broadcast_to(x, (b,)) for x in maps["on"][m]]) for m in ctrl.blocks]),
        dtype=np.float64,
    )
    # The six OFF coefficient rows, then the DCM decay over k whole periods, in numpy's own
    # expression (off_block's), so that C need not reproduce numpy's exp.
    p, g, t_s = ctx.model, np.asarray(ctx.g_s, dtype=np.float64), float(ctx.t_s)
    k = np.arange(maps["table"][0].shape[0])[:, None]
    decay = np.exp(-g * (k * t_s) / p.c_f)
    table = np.ascontiguousarray(np.stack([*maps["table"], decay]), dtype=np.float64)
    pieces = [list(maps["pieces"][m]) for m in ctrl.blocks]
    start = np.cumsum([0] + [len(ps) for ps in pieces]).astype(np.int64)
    lengths = np.array([n for ps in pieces for n in ps], dtype=np.int64)
    rows = table.shape[1]
    if on.shape != (len(ctrl.blocks), 3, b) or table.shape != (7, rows, b):
        raise ValueError(f"block maps of shape {on.shape} and {table.shape} for {b} scenarios")
    if lengths.size == 0 or lengths.min() < 1 or lengths.max() >= rows:
        raise ValueError(f"OFF pieces {pieces} need table rows 1..{rows - 1}")
    arrays = {"on": on, "table": table, "start": start, "lengths": lengths}
    ctrl._c_arrays = (maps, arrays)
    return arrays


def problem(ctrl, vc_v, il_a, vref_v, ctx: ControlContext):
    """The ctypes problem and the arrays it points into (keep them alive while C runs)."""
    b = ctx.batch
    m = _maps_arrays(ctrl, ctx)
    keep = dict(m)
    p = ctx.model
    for name, x in (
        ("vc_v", vc_v),
        ("il_a", il_a),
        ("vref_v", vref_v),
        ("l_h", p.l_h),
        ("c_f", p.c_f),
        ("rl_ohm", p.rl_ohm),
        ("g_s", ctx.g_s),
        ("vin_v", ctx.vin_v),
    ):
        keep[name] = _vector(x, b, name)
    keep["move_w"] = np.ascontiguousarray(ctrl.move_weights, dtype=np.float64)
    limit = ctrl.i_limit_a
    prob = _Problem(
        B=b,
        N=len(ctrl.blocks),
        rows=m["table"].shape[1],
        has_limit=int(limit is not None),
        feedforward=int(ctrl.load_feedforward),
        t_s=float(ctx.t_s),
        w_v=ctrl.w_v,
        w_i=ctrl.w_i,
        w_sw=ctrl.w_sw,
        k_a_per_v=ctrl.k_a_per_v,
        i_bias=ctrl.i_bias_a,
        i_max=ctrl.i_max_a,
        i_limit=0.0 if limit is None else float(limit),
        piece_start=_ptr(m["start"], _i64),
        piece_len=_ptr(m["lengths"], _i64),
        on=_ptr(m["on"]),
        table=_ptr(m["table"]),
        l_h=_ptr(keep["l_h"]),
        c_f=_ptr(keep["c_f"]),
        rl=_ptr(keep["rl_ohm"]),
        g=_ptr(keep["g_s"]),
        vin=_ptr(keep["vin_v"]),
        vref=_ptr(keep["vref_v"]),
        move_w=_ptr(keep["move_w"]),
    )
    return prob, keep


def _mode(search: str) -> int:
    if search not in MODES:
        raise ConfigError("search", search, f"one of {list(MODES)}")
    return MODES[search]


# --- public -------------------------------------------------------------------------------------
def solve_c(ctrl, vc_v, il_a, vref_v, ctx: ControlContext, search: str = "bnb"):
    """Per state: (sequence index, its cost (NaN where no sequence is feasible), nodes), int64,
    float64 and int64 arrays of shape (B,). The decision is ``index % 2``."""
    mode = _mode(search)
    lib = _library()
    prob, keep = problem(ctrl, vc_v, il_a, vref_v, ctx)
    b = ctx.batch
    idx = np.zeros(b, dtype=np.int64)
    cost = np.zeros(b)
    nodes = np.zeros(b, dtype=np.int64)
    lib.mpc_long_decide(
        ctypes.byref(prob),
        _ptr(keep["il_a"]),
        _ptr(keep["vc_v"]),
        mode,
        _ptr(idx, _i64),
        _ptr(cost),
        _ptr(nodes, _i64),
    )
    return idx, cost, nodes


def decide_c(ctrl, vc_v, il_a, vref_v, ctx: ControlContext, search: str = "bnb"):
    """(decisions (B,) float64 in {0, 1}, nodes evaluated per decision (B,) int64)."""
    idx, _, nodes = solve_c(ctrl, vc_v, il_a, vref_v, ctx, search)
    return (idx % 2).astype(np.float64), nodes


def decide_bnb(ctrl, vc_v, il_a, vref_v, ctx: ControlContext) -> np.ndarray:
    """``LongHorizonMPC.decide`` for ``search: bnb``."""
    return decide_c(ctrl, vc_v, il_a, vref_v, ctx, "bnb")[0]


def time_decisions(
    ctrl, vc_v, il_a, vref_v, ctx: ControlContext, search: str = "bnb", repeat: int = 10
) -> dict:
    """Time the C search alone: ``repeat`` passes over all B states, clocked inside C.

    Returns ns_per_decision (wall time / (repeat B)), nodes_per_decision (mean over the states),
    decisions (B) and repeat."""
    mode = _mode(search)
    if isinstance(repeat, bool) or not isinstance(repeat, int) or repeat < 1:
        raise ConfigError("repeat", repeat, "an integer >= 1")
    lib = _library()
    prob, keep = problem(ctrl, vc_v, il_a, vref_v, ctx)
    b = ctx.batch
    nodes = ctypes.c_int64(0)
    ns = lib.mpc_long_time(
        ctypes.byref(prob), _ptr(keep["il_a"]), _ptr(keep["vc_v"]), mode, repeat, ctypes.byref(nodes)
    )
    return {
        "ns_per_decision": ns / (repeat * b),
        "nodes_per_decision": nodes.value / b,
        "decisions": b,
        "repeat": repeat,
    }
