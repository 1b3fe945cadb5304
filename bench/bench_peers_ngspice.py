"""Peers: ngspice against boostnet's simulator on the same open-loop waveform and span.

Workload: the paper's converter with C = 100 uF (conf/plant/paper_100uF.yaml), fixed duty
D = 0.3 from (0 A, 70 V), the netlist of ``boostnet/ngspice.py`` (diode IS = 1e-12 A, N = 0.05;
switch RON = 1 mOhm, ROFF = 1 GOhm; Gear-2, reltol = 1e-6, tmax = T / 100).

* one scenario: 20 ohm (CCM), ``n`` periods;
* batched: B scenarios with loads log-spaced 10 ohm - 5 kOhm (the light ones in DCM). boostnet
  runs them in one ``simulate`` call (vectorised over B, see bench/bench_sim.py); ngspice runs them
  one after the other, one ``ngspice -b`` process each (no ``.step``/``alter`` loop: each run is its
  own netlist, as the referee test runs them).

Times: ngspice's is the whole process (netlist written, ``ngspice -b``, wrdata table read back);
its start-up alone is a 1-period run. boostnet's is ``simulate(record=True)``, the states at the
period boundaries; "boostnet + grid" adds the 100-point intra-period waveform (the exact flows)
that the ripple comparison uses, the closest match to ngspice's output. Errors are ngspice minus
boostnet at the sampling instants k T (max over the span and, batched, over the scenarios), the
relative steady-state error of the mean of the last 50 samples (single CCM run), and how much
ngspice itself moves when its maximum step goes from T / 100 to T / 1000.
"""

from __future__ import annotations

import time

import numpy as np

from boostnet import ngspice as ns
from boostnet.controllers.fixed import FixedDuty
from boostnet.plant import averaged_steady_state_v
from boostnet.scenario import parse_scenario
from boostnet.simulation import simulate

from . import fmt, load, quick_main, ratio_stats, stats, table

PLANT = dict(vin_v=70.0, l_h=10e-3, rl_ohm=0.08, c_f=100e-6, fs_hz=20000.0)
DUTY, R_SINGLE, V0, I0 = 0.3, 20.0, 70.0, 0.0
STEPS_PER_PERIOD = 100


def batch_loads(batch: int) -> np.ndarray:
    return np.geomspace(10.0, 5000.0, batch)


def _ngspice(load_ohm: float, n: int, steps: int = STEPS_PER_PERIOD) -> ns.NgspiceRun:
    return ns.simulate_ngspice(PLANT, DUTY, load_ohm, n, vc0_v=V0, il0_a=I0, steps_per_period=steps)


def _scenarios(loads, n: int) -> list:
    return [
        parse_scenario(ns.scenario_raw(float(r), n, PLANT, vc0_v=V0, il0_a=I0, name=f"peer{b}"))
        for b, r in enumerate(loads)
    ]


def _boostnet(scenarios: list):
    return simulate(scenarios, FixedDuty(DUTY), PLANT)


def _timed(fn, *args):
    t0 = time.perf_counter()
    out = fn(*args)
    return time.perf_counter() - t0, out


def run(quick: bool = False, repeats: int | None = None) -> dict:
    before = load()
    if not ns.available():
        return table(
            "peers_ngspice",
            "Peers: ngspice vs boostnet (open-loop PWM)",
            ["case", "B", "periods", "ngspice (s)", "boostnet (s)", "ratio ngspice/boostnet"],
            [],
            "ngspice is not installed (apt-get install ngspice): nothing measured.",
            summary={"available": False},
            load_before=before,
        )
    # 30 ms: the start-up transient and the steady state (damping time ~4 ms); quick: 10 ms, not
    # settled (no steady-state figure)
    n = 200 if quick else 600
    batch = 2 if quick else 8
    reps = repeats or (1 if quick else 3)
    loads = batch_loads(batch)
    sc1, scb = _scenarios([R_SINGLE], n), _scenarios(loads, n)
    times = {k: [] for k in ("ng_start", "ng_1", "bn_1", "bn_grid_1", "ng_b", "bn_b")}
    for _ in range(reps):  # interleaved: every repeat times every variant
        times["ng_start"].append(_timed(_ngspice, R_SINGLE, 1)[0])
        dt, ng1 = _timed(_ngspice, R_SINGLE, n)
        times["ng_1"].append(dt)
        dt, res1 = _timed(_boostnet, sc1)
        times["bn_1"].append(dt)
        dt, bn1 = _timed(lambda: ns.boostnet_waveform(PLANT, DUTY, R_SINGLE, n, vc0_v=V0, il0_a=I0))
        times["bn_grid_1"].append(dt)
        t0 = time.perf_counter()
        ngb = [_ngspice(float(r), n) for r in loads]
        times["ng_b"].append(time.perf_counter() - t0)
        dt, resb = _timed(_boostnet, scb)
        times["bn_b"].append(dt)
    c1 = ns.compare(ng1, bn1)
    # batched errors at the sampling instants, per scenario
    dv_b, di_b = [], []
    for b, ng in enumerate(ngb):
        v_k, i_k = ng.at(resb.t_s)
        dv_b.append(float(np.max(np.abs(v_k - resb.vc_v[:, b]))))
        di_b.append(float(np.max(np.abs(i_k - resb.il_a[:, b]))))
    # ngspice's own step control: tmax T/100 against T/1000 on the single run
    fine = _ngspice(R_SINGLE, n, 1000)
    v_f, i_f = fine.at(res1.t_s)
    v_c, i_c = ng1.at(res1.t_s)
    step_dv, step_di = float(np.max(np.abs(v_f - v_c))), float(np.max(np.abs(i_f - i_c)))
    # the averaged model's steady-state shift from the diode drop at the operating current
    i_op = averaged_steady_state_v(PLANT["vin_v"], DUTY, PLANT["rl_ohm"], R_SINGLE) / (R_SINGLE * (1 - DUTY))
    vd = float(ns.measure_diode_drop([i_op])[0])
    shift = -(1 - DUTY) * vd / PLANT["vin_v"] - DUTY * ns.MODELS.switch_ron_ohm / (
        (1 - DUTY) ** 2 * R_SINGLE + PLANT["rl_ohm"]
    )
    s = {k: stats(v, "s") for k, v in times.items()}
    r1 = ratio_stats(times["ng_1"], times["bn_1"])
    rg = ratio_stats(times["ng_1"], times["bn_grid_1"])
    rb = ratio_stats(times["ng_b"], times["bn_b"])
    dv1, di1 = c1["max_abs_dv_v"], c1["max_abs_di_a"]
    steady = None if quick else c1["steady_rel_dv"]
    rows = [
        ["one scenario (20 ohm, CCM)", 1, n, s["ng_1"], s["bn_1"], r1, dv1, di1, steady],
        ["one scenario, boostnet + grid", 1, n, s["ng_1"], s["bn_grid_1"], rg, dv1, di1, steady],
        [
            "batched (10-5000 ohm, ngspice sequential)",
            batch,
            n,
            s["ng_b"],
            s["bn_b"],
            rb,
            max(dv_b),
            max(di_b),
            None,
        ],  # fmt: skip
        ["ngspice start-up (1 period)", 1, 1, s["ng_start"], None, None, None, None, None],
    ]
    summary = {
        "available": True,
        "ngspice_version": ns.version(),
        "periods": n,
        "batch": batch,
        "loads_ohm": [float(x) for x in loads],
        "times_s": s,
        "ratio_single": r1,
        "ratio_single_grid": rg,
        "ratio_batched": rb,
        "single": {k: v for k, v in c1.items() if not isinstance(v, np.ndarray)},
        "batched_max_abs_dv_v": dv_b,
        "batched_max_abs_di_a": di_b,
        "ngspice_rows_single": int(ng1.t_s.size),
        "ngspice_step_check": {"max_abs_dv_v": step_dv, "max_abs_di_a": step_di},
        "diode_drop_v_at_op": vd,
        "predicted_steady_rel_dv": shift,
    }
    note = (
        f"Median [min-max] of {reps} interleaved repeats; ngspice times are whole processes (its start-up "
        f"alone: {s['ng_start']['median']:.3f} s), boostnet's are simulate() calls in this process. Over "
        f"{n} periods ngspice stores {ng1.t_s.size} points ({ng1.t_s.size / n:.0f} per period: tmax = T/"
        f"{STEPS_PER_PERIOD} plus the PWM edges) where boostnet steps once per period in closed form; "
        f"batched, ngspice's time is {s['ng_b']['median'] / s['ng_1']['median']:.2g}x its single run "
        f"(B = {batch} sequential processes), boostnet's vectorised call "
        f"{s['bn_b']['median'] / s['bn_1']['median']:.2g}x. The errors are the circuits' difference, not "
        f"numerical error: ngspice's diode drops {vd:.4f} V at {i_op:.2f} A, so "
        + (
            f"(quick: {n} periods, not settled, no steady-state figure) "
            if quick
            else f"its steady-state v is {100 * c1['steady_rel_dv']:.4f} % off boostnet's where "
        )
        + f"-(1-D) Vd / Vin - D RON / ((1-D)^2 R + rL) predicts {100 * shift:.4f} %; its step refinement "
        f"T/100 -> T/1000 moves it by "
        f"{step_dv:.1e} V / {step_di:.1e} A only."
    )
    return table(
        "peers_ngspice",
        "Peers: ngspice vs boostnet (open-loop PWM, D = 0.3, C = 100 uF)",
        [
            "case",
            "B",
            "periods",
            "ngspice (s)",
            "boostnet (s)",
            "ratio ngspice/boostnet",
            "max |dv| at kT (V)",
            "max |di| at kT (A)",
            "steady-state rel. dv",
        ],
        rows,
        note,
        summary=summary,
        load_before=before,
    )


def markdown(result: dict) -> list[str]:
    """The section's table lines (header, rule, rows) and its note, as bench/run.py renders them."""
    cols = result["columns"]
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    lines += ["| " + " | ".join(fmt(c).replace("|", "/") for c in r) + " |" for r in result["rows"]]
    return lines + ["", f"*Notes:* {result['note']}"]


if __name__ == "__main__":
    quick_main(run, __doc__)
