"""ngspice as the plant's referee (issue #19): the paper's boost converter as a SPICE netlist.

The circuit is the one :mod:`boostnet.plant` models, built from real (non-ideal) devices::

    VIN in 0 DC Vin          input source
    RL  in na rL             the inductor's series resistance
    L1  na sw L IC=i0        the inductor (its branch current l1#branch is i_L)
    S1  sw 0 ctl 0 SWM       the switch: voltage-controlled, RON / ROFF, abrupt at VT = 0.5 V
    VCTL ctl 0 PULSE(...)    trailing-edge PWM at fs: ON from k T to (k + D) T
    D1  sw out DM            the diode: Shockley junction with a small drop (see DeviceModels)
    C1  out 0 C IC=v0        the output capacitor
    RLOAD out 0 R            the load (left out for an open circuit)

``.tran`` runs with UIC from (i0, v0) and a maximum step ``T / steps_per_period``; ngspice's own
step control then only adds points (PWM edges, diode turn-off), so the comparison is not limited
by it. The gate pulse's 1 ns edges are centred on the switching instants k T and (k + D) T.

:func:`simulate_ngspice` runs ``ngspice -b`` in a temporary folder and reads back the ``wrdata``
table as arrays (t_s, vc_v, il_a); :func:`boostnet_waveform` gives boostnet's own open-loop
(:class:`~boostnet.controllers.fixed.FixedDuty`) run with the same inputs, at the period
boundaries and on a grid inside each period (the exact flows of :mod:`boostnet.plant`), and
:func:`compare` the differences at the sampling instants, in the per-period ripple and in the
steady state.
"""

from __future__ import annotations

import math
import re
import shutil
import subprocess
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .controllers.fixed import FixedDuty
from .plant import PlantParams, flow_off, flow_on
from .scenario import parse_scenario
from .simulation import simulate


class NgspiceError(RuntimeError):
    """ngspice is missing, failed or timed out; ``str(err)`` is one line."""

    def __init__(self, msg: str):
        super().__init__(" ".join(str(msg).split()))


@dataclass(frozen=True)
class DeviceModels:
    """The non-ideal devices of the netlist (ngspice ``.model`` cards).

    Diode ``D(IS N RS)``: forward drop N Vt ln(1 + I/IS) + RS I, about 0.033 V at 0.1 A and
    0.038 V at 7 A with the defaults (a very small emission coefficient makes the junction
    nearly ideal while keeping its exponential, so the turn-off at i = 0 is smooth and the
    reverse leakage is IS). Switch ``SW(VT VH RON ROFF)``: RON in series with the inductor while
    ON, ROFF a leak while OFF.
    """

    diode_is_a: float = 1e-12
    diode_n: float = 0.05
    diode_rs_ohm: float = 0.0
    switch_ron_ohm: float = 1e-3
    switch_roff_ohm: float = 1e9
    edge_s: float = 1e-9

    def diode_card(self) -> str:
        return f".model DM D(IS={_f(self.diode_is_a)} N={_f(self.diode_n)} RS={_f(self.diode_rs_ohm)})"

    def switch_card(self) -> str:
        return f".model SWM SW(VT=0.5 VH=0 RON={_f(self.switch_ron_ohm)} ROFF={_f(self.switch_roff_ohm)})"


MODELS = DeviceModels()


def _f(x: float) -> str:
    return repr(float(x))  # the shortest text that reads back as the same double


def available(binary: str = "ngspice") -> bool:
    return shutil.which(binary) is not None


def version(binary: str = "ngspice") -> str:
    """ngspice's version line, e.g. ``ngspice-39``."""
    out = _run_text([binary, "-v"], 10.0, binary)
    m = re.search(r"ngspice-\S+", out)
    return m.group(0) if m else out.strip().splitlines()[0]


def _check_inputs(plant: dict, duty: float, load_ohm: float, n_periods: int) -> None:
    for key in ("vin_v", "l_h", "rl_ohm", "c_f", "fs_hz"):
        x = plant.get(key)
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x) or x < 0:
            raise ValueError(f"plant.{key}={x!r} is not allowed: expected a finite number >= 0")
    if not 0.0 <= duty <= 1.0:
        raise ValueError(f"duty={duty!r} is not allowed: expected a number in [0, 1]")
    if not load_ohm > 0:
        raise ValueError(f"load_ohm={load_ohm!r} is not allowed: expected a number > 0 (inf: open circuit)")
    if int(n_periods) != n_periods or n_periods < 1:
        raise ValueError(f"n_periods={n_periods!r} is not allowed: expected an integer >= 1")


def gate_source(duty: float, period_s: float, edge_s: float) -> str:
    """The PWM gate: 1 V (switch ON) from k T to (k + D) T, each edge's midpoint on the instant."""
    if duty <= 0.0:
        return "DC 0"
    if duty >= 1.0:
        return "DC 1"
    if not edge_s < min(duty, 1.0 - duty) * period_s:
        raise ValueError(f"duty={duty!r} is not allowed: ON and OFF must each last more than {edge_s:g} s")
    td = duty * period_s - edge_s / 2.0
    pw = (1.0 - duty) * period_s - edge_s
    return f"PULSE(1 0 {_f(td)} {_f(edge_s)} {_f(edge_s)} {_f(pw)} {_f(period_s)})"


def netlist(
    plant: dict,
    duty: float,
    load_ohm: float,
    n_periods: int,
    *,
    vc0_v: float,
    il0_a: float,
    models: DeviceModels = MODELS,
    steps_per_period: int = 100,
    reltol: float = 1e-6,
) -> str:
    """The netlist text: ``n_periods`` of open-loop PWM at ``duty`` from (il0_a, vc0_v).

    plant: ``vin_v, l_h, rl_ohm, c_f, fs_hz`` (a conf/plant/*.yaml mapping). ``load_ohm`` = inf
    leaves the load out. Tolerances: ``reltol`` (ngspice's default is 1e-3), abstol 1e-12 A,
    vntol 1e-9 V; integration by Gear order 2 (L-stable on the stiff L / ROFF mode while the diode
    blocks; trapezoidal changes the test's waveforms by at most 1.3e-4 V). ``wrdata`` writes time,
    v(out), i(L1) to out.txt.
    """
    _check_inputs(plant, duty, load_ohm, n_periods)
    period_s = 1.0 / plant["fs_hz"]
    tmax_s = period_s / steps_per_period
    load = "" if math.isinf(load_ohm) else f"RLOAD out 0 {_f(load_ohm)}\n"
    return (
        f"* boostnet referee: boost converter, D = {duty:g}, R = {load_ohm:g} ohm, {n_periods} periods\n"
        f"VIN in 0 DC {_f(plant['vin_v'])}\n"
        f"RL in na {_f(plant['rl_ohm'])}\n"
        f"L1 na sw {_f(plant['l_h'])} IC={_f(il0_a)}\n"
        "S1 sw 0 ctl 0 SWM\n"
        f"{models.switch_card()}\n"
        f"VCTL ctl 0 {gate_source(duty, period_s, models.edge_s)}\n"
        "D1 sw out DM\n"
        f"{models.diode_card()}\n"
        f"C1 out 0 {_f(plant['c_f'])} IC={_f(vc0_v)}\n"
        f"{load}"
        f".options reltol={_f(reltol)} abstol=1e-12 vntol=1e-9 method=gear maxord=2\n"
        f".tran {_f(tmax_s)} {_f(n_periods * period_s)} 0 {_f(tmax_s)} UIC\n"
        ".control\n"
        "set wr_singlescale\n"
        "set wr_vecnames\n"
        "option numdgt=15\n"
        "run\n"
        "wrdata out.txt v(out) l1#branch\n"
        "quit\n"
        ".endc\n"
        ".end\n"
    )


def _run_text(cmd: list[str], timeout_s: float, binary: str, cwd=None) -> str:
    if shutil.which(binary) is None:
        raise NgspiceError(f"{binary} not found on PATH: install it (apt-get install ngspice)")
    try:
        r = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=timeout_s, check=False)
    except subprocess.TimeoutExpired:
        raise NgspiceError(f"{binary} did not finish within {timeout_s:g} s") from None
    text = r.stdout + r.stderr
    if r.returncode != 0:
        raise NgspiceError(f"{binary} failed (exit status {r.returncode}): {_error_line(text)}")
    return text


def _error_line(text: str) -> str:
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    for ln in lines:
        if "error" in ln.lower():
            return ln
    return lines[-1] if lines else "no output"


@dataclass
class NgspiceRun:
    """ngspice's output points (not uniform: its own time steps) and the run's wall time."""

    t_s: np.ndarray
    vc_v: np.ndarray
    il_a: np.ndarray
    wall_s: float

    def at(self, t_s) -> tuple[np.ndarray, np.ndarray]:
        """(vc_v, il_a) linearly interpolated at the times ``t_s``."""
        return np.interp(t_s, self.t_s, self.vc_v), np.interp(t_s, self.t_s, self.il_a)


def run_netlist(
    text: str, *, vc0_v: float, il0_a: float, timeout_s: float = 60.0, binary: str = "ngspice"
) -> NgspiceRun:
    """Run ``ngspice -b`` on ``text`` (a :func:`netlist`) in a temporary folder; its wrdata table.

    The initial state (t = 0, which wrdata leaves out after a UIC start) is put back in front.
    """
    with tempfile.TemporaryDirectory(prefix="boostnet-ngspice-") as tmp:
        cir = Path(tmp) / "circuit.cir"
        cir.write_text(text)
        t0 = time.perf_counter()
        log = _run_text([binary, "-b", cir.name], timeout_s, binary, cwd=tmp)
        wall_s = time.perf_counter() - t0
        out = Path(tmp) / "out.txt"
        if not out.is_file():
            raise NgspiceError(f"{binary} wrote no output table: {_error_line(log)}")
        try:
            data = np.loadtxt(out, skiprows=1, ndmin=2)
        except ValueError as err:
            raise NgspiceError(f"{binary}'s output table is unreadable: {err}") from None
    if data.shape[1] != 3 or data.shape[0] < 2 or not np.all(np.isfinite(data)):
        raise NgspiceError(f"{binary}'s output table has shape {data.shape} or non-finite values")
    t, v, i = data.T
    if t[0] > 0.0:
        t, v, i = np.r_[0.0, t], np.r_[vc0_v, v], np.r_[il0_a, i]
    return NgspiceRun(t_s=t, vc_v=v, il_a=i, wall_s=wall_s)


def simulate_ngspice(
    plant: dict,
    duty: float,
    load_ohm: float,
    n_periods: int,
    *,
    vc0_v: float,
    il0_a: float,
    models: DeviceModels = MODELS,
    steps_per_period: int = 100,
    reltol: float = 1e-6,
    timeout_s: float = 60.0,
    binary: str = "ngspice",
) -> NgspiceRun:
    """:func:`netlist` run by :func:`run_netlist`."""
    text = netlist(
        plant,
        duty,
        load_ohm,
        n_periods,
        vc0_v=vc0_v,
        il0_a=il0_a,
        models=models,
        steps_per_period=steps_per_period,
        reltol=reltol,
    )
    return run_netlist(text, vc0_v=vc0_v, il0_a=il0_a, timeout_s=timeout_s, binary=binary)


def measure_diode_drop(
    current_a, models: DeviceModels = MODELS, *, timeout_s: float = 30.0, binary: str = "ngspice"
) -> np.ndarray:
    """The diode model's forward drop (V) at each current of ``current_a``, by an ngspice ``.op``."""
    cur = np.atleast_1d(np.asarray(current_a, dtype=np.float64))
    cards = "".join(f"I{k} 0 a{k} DC {_f(x)}\nD{k} a{k} 0 DM\n" for k, x in enumerate(cur))
    prints = "".join(f"print v(a{k})\n" for k in range(cur.size))
    text = f"* diode drop\n{cards}{models.diode_card()}\n.control\nop\n{prints}quit\n.endc\n.end\n"
    with tempfile.TemporaryDirectory(prefix="boostnet-ngspice-") as tmp:
        (Path(tmp) / "diode.cir").write_text(text)
        log = _run_text([binary, "-b", "diode.cir"], timeout_s, binary, cwd=tmp)
    out = np.full(cur.size, np.nan)
    for k in range(cur.size):
        m = re.search(rf"^v\(a{k}\)\s*=\s*(\S+)", log, flags=re.MULTILINE)
        if m is None:
            raise NgspiceError(f"{binary} printed no v(a{k}): {_error_line(log)}")
        out[k] = float(m.group(1))
    return out


# ---------------------------------------------------------------------------------------------
# boostnet's side of the comparison
# ---------------------------------------------------------------------------------------------
@dataclass
class BoostnetRun:
    """boostnet's open-loop run: states at the period boundaries k T (n+1,) and on a grid of
    ``m`` points inside each period (n, m) from k T to (k+1) T, the switching instant included."""

    t_s: np.ndarray
    vc_v: np.ndarray
    il_a: np.ndarray
    grid_t_s: np.ndarray
    grid_vc_v: np.ndarray
    grid_il_a: np.ndarray


def scenario_raw(load_ohm: float, n_periods: int, plant: dict, *, vc0_v, il0_a, name="ref") -> dict:
    """The scenario mapping of an open-loop run (the duty is the controller's; the reference,
    which an open-loop controller ignores, is set above Vin as a scenario requires)."""
    return dict(
        name=name,
        duration_s=n_periods / plant["fs_hz"],
        vref_v=[[0.0, 2.0 * plant["vin_v"]]],
        load_ohm=[[0.0, load_ohm]],
        vin_v=[[0.0, plant["vin_v"]]],
        initial=dict(vc_v=vc0_v, il_a=il0_a),
    )


def flows(plant: dict, duty: float, load_ohm: float, il_a, vc_v, tau_s, *, vd_v=0.0, ron_ohm=0.0):
    """States at ``tau_s`` into a PWM period from its start states (il_a, vc_v), all arrays of
    one shape: the exact flows of :mod:`boostnet.plant` (ON to D T, then OFF, diode turn-off
    included). ``vd_v`` and ``ron_ohm``: a constant diode drop (the OFF mode sees Vin - vd_v, and
    the diode blocks while v >= Vin - vd_v) and a switch resistance (rL + ron_ohm while ON): the
    first-order model of ngspice's devices; both 0 is boostnet's plant."""
    period_s = 1.0 / plant["fs_hz"]
    i0, v0 = np.broadcast_arrays(*(np.asarray(x, np.float64).ravel() for x in (il_a, vc_v)))
    t = np.broadcast_to(np.asarray(tau_s, np.float64), np.shape(il_a)).ravel()
    n = t.size
    p_off = PlantParams.broadcast(n, plant["l_h"], plant["c_f"], plant["rl_ohm"])
    p_on = PlantParams.broadcast(n, plant["l_h"], plant["c_f"], plant["rl_ohm"] + ron_ohm)
    g = np.full(n, 0.0 if math.isinf(load_ohm) else 1.0 / load_ohm)
    vin = np.full(n, float(plant["vin_v"]))
    t_on = np.minimum(t, duty * period_s)
    i1, v1 = flow_on(i0, v0, t_on, vin, p_on, g)
    i2, v2 = flow_off(i1, v1, t - t_on, vin - vd_v, p_off, g)
    return i2.reshape(np.shape(il_a)), v2.reshape(np.shape(il_a))


def intra_period(plant: dict, duty: float, load_ohm: float, il_a, vc_v, points: int = 100, **drops):
    """States inside each period from its start states (il_a, vc_v) (n,) by :func:`flows` at
    ``points`` + 2 instants per period (uniform from k T to (k + 1) T, plus (k + D) T).
    Returns (tau_s (m,), il (n, m), vc (n, m))."""
    period_s = 1.0 / plant["fs_hz"]
    tau = np.unique(np.r_[np.linspace(0.0, period_s, points + 1), duty * period_s])
    il_a, vc_v = np.asarray(il_a, np.float64), np.asarray(vc_v, np.float64)
    shape = (il_a.size, tau.size)
    i, v = flows(
        plant,
        duty,
        load_ohm,
        np.broadcast_to(il_a[:, None], shape),
        np.broadcast_to(vc_v[:, None], shape),
        np.broadcast_to(tau, shape),
        **drops,
    )
    return tau, i, v


def _with_grid(plant, duty, load_ohm, t_s, il, vc, points, **drops) -> BoostnetRun:
    tau, gi, gv = intra_period(plant, duty, load_ohm, il[:-1], vc[:-1], points, **drops)
    return BoostnetRun(t_s, vc, il, t_s[:-1, None] + tau[None, :], gv, gi)


def boostnet_waveform(
    plant: dict,
    duty: float,
    load_ohm: float,
    n_periods: int,
    *,
    vc0_v: float,
    il0_a: float,
    points: int = 100,
) -> BoostnetRun:
    """boostnet's open-loop fixed-duty run (:func:`boostnet.simulation.simulate`) and its
    intra-period waveform (:func:`intra_period`)."""
    _check_inputs(plant, duty, load_ohm, n_periods)
    sc = parse_scenario(scenario_raw(load_ohm, n_periods, plant, vc0_v=vc0_v, il0_a=il0_a))
    res = simulate([sc], FixedDuty(duty), plant)
    return _with_grid(plant, duty, load_ohm, res.t_s, res.il_a[:, 0], res.vc_v[:, 0], points)


def drop_model_waveform(
    plant: dict,
    duty: float,
    load_ohm: float,
    n_periods: int,
    *,
    vc0_v: float,
    il0_a: float,
    vd_v: float,
    ron_ohm: float,
    points: int = 100,
) -> BoostnetRun:
    """The same run with a constant diode drop ``vd_v`` and switch resistance ``ron_ohm``
    (:func:`flows`), period by period: what ngspice's devices should change, to first order."""
    _check_inputs(plant, duty, load_ohm, n_periods)
    period_s = 1.0 / plant["fs_hz"]
    il, vc = np.empty(n_periods + 1), np.empty(n_periods + 1)
    il[0], vc[0] = il0_a, vc0_v
    drops = dict(vd_v=vd_v, ron_ohm=ron_ohm)
    for k in range(n_periods):
        i, v = flows(plant, duty, load_ohm, il[k : k + 1], vc[k : k + 1], period_s, **drops)
        il[k + 1], vc[k + 1] = i[0], v[0]
    t_s = np.arange(n_periods + 1) * period_s
    return _with_grid(plant, duty, load_ohm, t_s, il, vc, points, **drops)


def ripple(x: np.ndarray) -> np.ndarray:
    """Peak-to-peak of each row (one period's samples)."""
    return x.max(axis=1) - x.min(axis=1)


def compare(ng: NgspiceRun, bn: BoostnetRun, steady_periods: int = 50) -> dict:
    """Differences ngspice - boostnet: at the sampling instants k T, in the per-period ripple
    (both on boostnet's intra-period grid, ngspice interpolated there) and in the mean of the
    last ``steady_periods`` periods' samples (relative to boostnet's)."""
    v_k, i_k = ng.at(bn.t_s)
    gv, gi = ng.at(bn.grid_t_s)
    rip_v_ng, rip_i_ng = ripple(gv), ripple(gi)
    rip_v_bn, rip_i_bn = ripple(bn.grid_vc_v), ripple(bn.grid_il_a)
    s = slice(-steady_periods, None)
    vs_bn, is_bn = float(np.mean(bn.vc_v[s])), float(np.mean(bn.il_a[s]))
    return {
        "max_abs_dv_v": float(np.max(np.abs(v_k - bn.vc_v))),
        "max_abs_di_a": float(np.max(np.abs(i_k - bn.il_a))),
        "steady_vc_v": vs_bn,
        "steady_il_a": is_bn,
        "steady_rel_dv": float(np.mean(v_k[s])) / vs_bn - 1.0,
        "steady_rel_di": float(np.mean(i_k[s])) / is_bn - 1.0 if is_bn else float("nan"),
        "ripple_v_v": float(np.median(rip_v_bn[s])),
        "ripple_i_a": float(np.median(rip_i_bn[s])),
        "max_rel_dripple_v": float(np.max(np.abs(rip_v_ng / rip_v_bn - 1.0))),
        "max_rel_dripple_i": float(np.max(np.abs(rip_i_ng / rip_i_bn - 1.0))),
        "dv_v": v_k - bn.vc_v,
        "di_a": i_k - bn.il_a,
        "ripple_v_ng_v": rip_v_ng,
        "ripple_v_bn_v": rip_v_bn,
        "ripple_i_ng_a": rip_i_ng,
        "ripple_i_bn_a": rip_i_bn,
    }


def as_points(run: BoostnetRun) -> NgspiceRun:
    """A :class:`BoostnetRun`'s grid as a point list, so :func:`compare` can take it as ``ng``."""
    t = np.r_[run.grid_t_s.ravel(), run.t_s[-1]]
    v = np.r_[run.grid_vc_v.ravel(), run.vc_v[-1]]
    i = np.r_[run.grid_il_a.ravel(), run.il_a[-1]]
    keep = np.r_[np.diff(t) > 0, True]  # a period's end is the next one's start
    return NgspiceRun(t_s=t[keep], vc_v=v[keep], il_a=i[keep], wall_s=float("nan"))
