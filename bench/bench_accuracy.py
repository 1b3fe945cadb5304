"""Plant accuracy vs cost: the exact per-mode discretisation against forward Euler with k sub-steps.

Reference: scipy ``solve_ivp`` (DOP853, rtol = atol = 1e-12) of the switched ODE, integrated
interval by interval (switch ON / OFF pieces of each period), the diode turn-off found by a
terminal event on i = 0 and the rest of the interval integrated in discontinuous conduction. It
shares no code with ``boostnet.plant``.

Euler (written here): k sub-steps per period, split at the PWM switching instant (each interval
gets round(k * fraction) sub-steps, at least one), with the diode clamp: in an OFF interval the
current is clipped at 0 after each sub-step, and with i <= 0 and v >= Vin the inductor is held at 0.

Errors are the largest |difference| from the reference at the 200 period ends (sample instants).
Cost: wall time per period at batch 1 (one scenario) and per scenario-period at batch 1000.
"""

from __future__ import annotations

import time

import numpy as np
from scipy.integrate import solve_ivp

from boostnet.controllers import MPC
from boostnet.plant import ModeMaps, PlantParams, step_pwm, step_switch
from boostnet.scenario import parse_scenario
from boostnet.simulation import simulate

from . import load, quick_main, stats, table

T_S = 50e-6
VIN, VREF = 70.0, 95.0
PLANTS = {
    "C=100mF": dict(l_h=10e-3, c_f=0.1, rl_ohm=0.08),
    "C=100uF": dict(l_h=10e-3, c_f=100e-6, rl_ohm=0.08),
}
EULER_K = (1, 10, 100)


# ---------------------------------------------------------------------------------------------
# Switching sequences
# ---------------------------------------------------------------------------------------------
def sequences(plant: dict, n: int) -> list[dict]:
    """PWM in CCM, the N = 1 MPC's own start-up sequence on this plant, and PWM in DCM."""
    model = dict(plant, fs_hz=1.0 / T_S, vin_v=VIN)
    sc = parse_scenario(
        dict(
            name="acc",
            duration_s=n * T_S,
            vref_v=[[0, VREF]],
            load_ohm=[[0, 20.0]],
            initial=dict(vc_v=VIN, il_a=0.0),
        )
    )
    s = simulate([sc], MPC(), model).s[:n, 0]
    return [
        dict(name="PWM D=0.3, 20 ohm, CCM", pwm=True, u=np.full(n, 0.3), r_ohm=20.0, i0=0.0, v0=VIN),
        dict(
            name="MPC N=1 switching, 20 ohm, start-up",
            pwm=False,
            u=s.astype(np.float64),
            r_ohm=20.0,
            i0=0.0,
            v0=VIN,
        ),
        dict(name="PWM D=0.1, 450 ohm, DCM", pwm=True, u=np.full(n, 0.1), r_ohm=450.0, i0=0.0, v0=VREF),
    ]


def intervals(pwm: bool, u: float) -> list[tuple[bool, float]]:
    """(switch on?, fraction of the period) pieces of one period."""
    if not pwm:
        return [(u > 0.5, 1.0)]
    d = min(max(u, 0.0), 1.0)
    return [(on, f) for on, f in ((True, d), (False, 1.0 - d)) if f > 0]


# ---------------------------------------------------------------------------------------------
# Reference (solve_ivp), exact plant, Euler
# ---------------------------------------------------------------------------------------------
def _ivp(f, t1, y0, **kw):
    sol = solve_ivp(f, (0.0, t1), y0, method="DOP853", rtol=1e-12, atol=1e-12, **kw)
    if not sol.success:  # pragma: no cover
        raise RuntimeError(sol.message)
    return sol


def reference(seq: dict, plant: dict, n: int) -> tuple[np.ndarray, np.ndarray]:
    l_h, c_f, rl = plant["l_h"], plant["c_f"], plant["rl_ohm"]
    g = 1.0 / seq["r_ohm"]

    def on(t, y):
        return [(VIN - rl * y[0]) / l_h, -g * y[1] / c_f]

    def off(t, y):
        return [(VIN - rl * y[0] - y[1]) / l_h, (y[0] - g * y[1]) / c_f]

    def dcm(t, y):
        return [0.0, -g * y[1] / c_f]

    def zero_current(t, y):
        return y[0]

    zero_current.terminal, zero_current.direction = True, -1
    i, v = seq["i0"], seq["v0"]
    ti, tv = [i], [v]
    for k in range(n):
        for is_on, frac in intervals(seq["pwm"], seq["u"][k]):
            tau = frac * T_S
            if is_on:
                i, v = _ivp(on, tau, [i, v]).y[:, -1]
            elif i <= 0.0 and v >= VIN:
                i, v = 0.0, _ivp(dcm, tau, [0.0, v]).y[1, -1]
            else:
                sol = _ivp(off, tau, [i, v], events=zero_current)
                if sol.status == 1:  # diode turned off at t_e: DCM for the rest of the interval
                    te = float(sol.t_events[0][0])
                    v_e = float(sol.y_events[0][0][1])
                    i, v = 0.0, (_ivp(dcm, tau - te, [0.0, v_e]).y[1, -1] if tau - te > 0 else v_e)
                else:
                    i, v = sol.y[:, -1]
        ti.append(float(i))
        tv.append(float(v))
    return np.array(ti), np.array(tv)


def _params(plant: dict, batch: int, r_ohm: float):
    p = PlantParams.broadcast(batch, plant["l_h"], plant["c_f"], plant["rl_ohm"])
    return p, np.full(batch, 1.0 / r_ohm), np.full(batch, VIN)


def exact(seq: dict, plant: dict, n: int, batch: int = 1) -> tuple[np.ndarray, np.ndarray]:
    p, g, vin = _params(plant, batch, seq["r_ohm"])
    maps = ModeMaps.build(p, g, T_S)
    step = step_pwm if seq["pwm"] else step_switch
    i, v = np.full(batch, seq["i0"]), np.full(batch, seq["v0"])
    ti, tv = [i[0]], [v[0]]
    for k in range(n):
        i, v = step(i, v, np.full(batch, seq["u"][k]), vin, maps, p, g, T_S)
        ti.append(i[0])
        tv.append(v[0])
    return np.array(ti), np.array(tv)


def euler(seq: dict, plant: dict, n: int, k_sub: int, batch: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Forward Euler, k_sub sub-steps per period, diode clamp (see module docstring)."""
    l_h, c_f, rl = plant["l_h"], plant["c_f"], plant["rl_ohm"]
    g = 1.0 / seq["r_ohm"]
    i, v = np.full(batch, float(seq["i0"])), np.full(batch, float(seq["v0"]))
    ti, tv = [i[0]], [v[0]]
    for k in range(n):
        for is_on, frac in intervals(seq["pwm"], seq["u"][k]):
            m = max(1, int(round(k_sub * frac)))
            h = frac * T_S / m
            for _ in range(m):
                if is_on:
                    i, v = i + h * (VIN - rl * i) / l_h, v - h * g * v / c_f
                else:
                    blocked = (i <= 0.0) & (v >= VIN)
                    di = np.where(blocked, 0.0, (VIN - rl * i - v) / l_h)
                    i, v = np.maximum(i + h * di, 0.0), v + h * (i - g * v) / c_f
        ti.append(i[0])
        tv.append(v[0])
    return np.array(ti), np.array(tv)


def _time_per_period(fn, n: int, reps: int, batch: int) -> list[float]:
    out = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn(n, batch)
        out.append((time.perf_counter() - t0) / n / batch)
    return out


def run(quick: bool = False, repeats: int | None = None) -> dict:
    before = load()
    n = 20 if quick else 200
    n_time = 10 if quick else 100
    reps = repeats or (1 if quick else 3)
    batch_big = 20 if quick else 1000
    rows, summary = [], {}
    for pname, plant in PLANTS.items():
        for seq in sequences(plant, n):
            t0 = time.perf_counter()
            ri, rv = reference(seq, plant, n)
            ref_s = (time.perf_counter() - t0) / n
            methods = [("exact (plant.py)", lambda nn, b, s=seq, p=plant: exact(s, p, nn, b))]
            methods += [
                (f"Euler k={k}", lambda nn, b, s=seq, p=plant, kk=k: euler(s, p, nn, kk, b)) for k in EULER_K
            ]
            cell = {}
            for name, fn in methods:
                ti, tv = fn(n, 1)
                ei, ev = float(np.max(np.abs(ti - ri))), float(np.max(np.abs(tv - rv)))
                t1 = stats(_time_per_period(fn, n_time, reps, 1), "us/period", 1e6)
                tb = stats(_time_per_period(fn, n_time, reps, batch_big), "ns/scen-period", 1e9)
                rows.append([pname, seq["name"], name, ei, ev, t1, tb])
                cell[name] = {
                    "max_abs_di_a": ei,
                    "max_abs_dv_v": ev,
                    "us_per_period_b1": t1,
                    f"ns_per_scen_period_b{batch_big}": tb,
                }
            rows.append(
                [pname, seq["name"], "solve_ivp reference", 0.0, 0.0, stats([ref_s], "us", 1e6), None]
            )
            cell["reference_us_per_period"] = ref_s * 1e6
            cell["state_range"] = {
                "i_a": [float(ri.min()), float(ri.max())],
                "v_v": [float(rv.min()), float(rv.max())],
            }
            summary[f"{pname} | {seq['name']}"] = cell
    # what the numbers say, for the note: exact error level, Euler order, cost of exact vs Euler
    exact_err = max(
        max(c["exact (plant.py)"]["max_abs_di_a"], c["exact (plant.py)"]["max_abs_dv_v"])
        for c in summary.values()
    )
    order = [
        c["Euler k=10"]["max_abs_dv_v"] / c["Euler k=100"]["max_abs_dv_v"]
        for c in summary.values()
        if c["Euler k=100"]["max_abs_dv_v"] > 0
    ]
    cost = {}
    for key, c in summary.items():
        kind = "DCM" if "DCM" in key else "CCM/MPC"
        t_ex = c["exact (plant.py)"]["us_per_period_b1"]["median"]
        cost.setdefault(kind, []).append(t_ex / c["Euler k=10"]["us_per_period_b1"]["median"])
    cost_txt = ", ".join(f"{k} rows {np.median(v):.2g}x" for k, v in cost.items())
    worst_euler = {k: max(c[f"Euler k={k}"]["max_abs_dv_v"] for c in summary.values()) for k in EULER_K}
    summary["_findings"] = {
        "exact_max_error": exact_err,
        "euler_error_ratio_k10_over_k100": order,
        "exact_over_euler10_time_b1": {k: float(np.median(v)) for k, v in cost.items()},
        "euler_worst_dv_v": worst_euler,
    }
    note = (
        f"{n} periods per sequence; errors against solve_ivp (DOP853, rtol=atol=1e-12), deterministic; times "
        "median "
        f"[min-max] of {reps} runs of {n_time} periods. The exact maps stay at rounding level (worst "
        f"{exact_err:.1e}) on "
        "every sequence; Euler is first order (error k=10 / k=100 = "
        f"{np.median(order) if order else float('nan'):.3g}) "
        f"and its worst voltage error is {worst_euler[1]:.2g} / {worst_euler[10]:.2g} / "
        f"{worst_euler[100]:.2g} V at "
        "k = 1 / 10 / 100 (the 100 uF plant moves fast enough to show it; at k = 1 the period is two "
        "sub-steps and the "
        "diode turn-off is only a clamp). Cost at batch 1, exact / Euler k=10: "
        + cost_txt
        + ". What limits it: at "
        "batch 1 every variant is numpy call overhead (~1 us per call), so cost follows the number of calls: "
        "the exact "
        "step is a fixed handful, PWM recomputes the closed-form coefficients for its two interval lengths "
        "each period, "
        "and in DCM the bracketed Newton search for the diode turn-off (up to 8 closed-form evaluations) "
        "makes it cost "
        + ("more" if np.median(cost.get("DCM", [0.0])) > 1 else "less")
        + " than Euler k=10, while Euler grows linearly in k; at batch 1000 the same calls are memory "
        "passes."
    )
    return table(
        "accuracy",
        "Plant accuracy vs cost (exact ZOH maps vs forward Euler)",
        [
            "plant",
            "sequence",
            "method",
            "max |di| (A)",
            "max |dv| (V)",
            "us per period (B=1)",
            f"ns per scen-period (B={batch_big})",
        ],
        rows,
        note,
        targets={"exact_error": "at reference accuracy (~1e-9 or better)"},
        summary=summary,
        load_before=before,
    )


if __name__ == "__main__":
    quick_main(run, __doc__)
