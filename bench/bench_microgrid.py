"""DC-microgrid loads in the simulator: what they cost the resistor-only path, what the ZIP path
costs, and the error of its per-period linearisation.

1. Resistor-only throughput, today's simulator against the one before the microgrid change (the
   code at :data:`BASELINE`, extracted with ``git archive`` into a temporary folder): the workload
   of bench/bench_sim.py at B = 10 000 (the N = 1 MPC in the loop, ``record=False``, setup
   included), each measurement in its own fresh ``python -P -c`` so each imports its own
   ``boostnet`` cleanly, the two interleaved repeat by repeat (alternating which goes first). The
   children also hash their final states, so the row says whether both give byte-identical
   results. Without git or without the baseline commit (a tarball) the row is skipped, and the
   note says so.
2. The cost of the ZIP path: the same workload with the load as a constant-power load
   (``load_w`` = P_b, ``load_cutout_v`` 50 V) and as a mixed ZIP load (a third of P_b each as
   resistor, constant current and constant power at 95 V), rate against the resistor-only rate of
   the same repeat (in this process).
3. The ZIP integrator's error: the simulator (``FixedDuty``, a few hundred periods) against
   ``scipy.integrate.solve_ivp`` (DOP853, rtol = atol = 1e-10) of the nonlinear ODE
   ``C dv/dt = (i if the diode conducts) - v/R - I - P/v``, integrated per switching
   sub-interval with a terminal event at the diode's turn-off, at the period ends; and the wall
   time of each for the same run. A resistor-only row with the same power at 95 V shows the
   comparison's own floor (the simulator is exact there).
"""

from __future__ import annotations

import time

import numpy as np
from scipy.integrate import solve_ivp

from boostnet.controllers import MPC, FixedDuty
from boostnet.scenario import parse_scenario
from boostnet.simulation import simulate
from boostnet.text import plural

from . import baseline, load, quick_main, ratio_stats, stats, table, wall
from . import bench_sim as bs

#: The commit before the microgrid loads (f150a02): "today's" resistor-only simulator.
BASELINE = "1f65b06"
CUTOUT_V = 50.0
T_S = 1.0 / bs.MODEL["fs_hz"]
PLANTS = {
    "C=100uF": dict(l_h=10e-3, c_f=100e-6, rl_ohm=0.08),
    "C=100mF": dict(l_h=10e-3, c_f=0.1, rl_ohm=0.08),
}

# One measurement in a fresh interpreter: a warm-up call (first-call costs out of the timing),
# then bench_sim's workload timed as bench_sim times it, a hash of the final states, and (after,
# untimed by the rate) the schedule's and the microgrid rows' setup (private helpers, to explain it).
_CHILD = r"""
import gc, hashlib, json, sys, time
import numpy as np
import boostnet
from bench import bench_sim as bs
b, n = int(sys.argv[1]), int(sys.argv[2])
bs.run_vectorised(bs.make_scenarios(8, 20))
sc = bs.make_scenarios(b, n)
gc.collect()
t0 = time.perf_counter()
il, vc = bs.run_vectorised(sc)
dt = time.perf_counter() - t0
h = hashlib.sha256(np.ascontiguousarray(vc, np.float64).tobytes() + np.ascontiguousarray(il, np.float64).tobytes())
# The per-scenario Python setup inside that time: the event schedule and the microgrid rows.
from boostnet import simulation as S
t_s = 1.0 / bs.MODEL["fs_hz"]
true_p = S.plant_batch(sc, bs.MODEL)[0]  # the same in both: outside the setup's timing
schedule = getattr(S, "event_schedule", None) or S._schedule  # its name before 814ee78
t0 = time.perf_counter()
if hasattr(S, "_microgrid_rows"):
    rows = S._microgrid_rows(sc)
    schedule(sc, t_s, rows)
    S._Microgrid(sc, true_p, t_s, n, rows)
else:
    schedule(sc, t_s)
setup = time.perf_counter() - t0
print(json.dumps({"wall_s": dt, "setup_s": setup, "sha256": h.hexdigest(), "boostnet": boostnet.__file__}))
"""


# ---------------------------------------------------------------------------------------------
# 1. Resistor-only throughput: baseline commit against the working tree, fresh processes
# ---------------------------------------------------------------------------------------------
def side_by_side(batch: int, periods: int, reps: int) -> dict:
    """Rates (scen-periods/s) of the baseline and current simulators, interleaved, with the hashes."""
    got = baseline.side_by_side([BASELINE], [(batch, periods)], reps, code=_CHILD)
    if "skipped" in got:
        return got
    row = got["sizes"][f"B={batch}"]
    rate = {"baseline": row["rate"][BASELINE], "current": row["rate"]["current"]}
    setup = {"baseline": row["extra"][BASELINE], "current": row["extra"]["current"]}
    hashes = {"baseline": set(row["sha256"][BASELINE]), "current": set(row["sha256"]["current"])}
    ratio = ratio_stats(rate["current"], rate["baseline"])
    return {
        "batch": batch,
        "periods": periods,
        "repeats": reps,
        "rate_baseline": rate["baseline"],
        "rate_current": rate["current"],
        "ratio": ratio,
        "setup_s": {k: stats([x["setup_s"] for x in v], "s") for k, v in setup.items()},
        "within_10pct": bool(ratio["median"] >= 0.9),
        "sha256": {k: sorted(v) for k, v in hashes.items()},
        "byte_identical": len(hashes["baseline"] | hashes["current"]) == 1,
    }


# ---------------------------------------------------------------------------------------------
# 2. The ZIP path's cost on the same workload
# ---------------------------------------------------------------------------------------------
def make_zip_scenarios(batch: int, periods: int, kind: str) -> list:
    """bench_sim's scenarios with the load P_b as a CPL (``cpl``) or a third each Z, I, P (``zip``)."""
    out = []
    for b, p in enumerate(bs.load_powers(batch)):
        raw = dict(
            name=f"{kind}{b}",
            duration_s=periods * T_S,
            vref_v=[[0.0, bs.VREF]],
            vin_v=[[0.0, bs.VIN]],
            load_cutout_v=CUTOUT_V,
            initial=dict(vc_v=bs.VREF - 0.1, il_a=p / bs.VIN),
        )
        if kind == "cpl":
            raw["load_w"] = [[0.0, p]]
        else:
            third = p / 3.0
            raw.update(
                load_ohm=[[0.0, bs.VREF**2 / third]],
                load_a=[[0.0, third / bs.VREF]],
                load_w=[[0.0, third]],
            )
        out.append(parse_scenario(raw))
    return out


def zip_cost(batch: int, periods: int, reps: int) -> dict:
    scen = {
        "resistor": bs.make_scenarios(batch, periods),
        "cpl": make_zip_scenarios(batch, periods, "cpl"),
        "zip": make_zip_scenarios(batch, periods, "zip"),
    }
    rate = {k: [] for k in scen}
    last = {}

    def one(sc, k):
        last[k] = simulate(sc, MPC(), bs.MODEL, record=False)

    for k in scen:  # warm-up: the first call's one-off costs stay out of the timings
        one(scen[k][:8], k)
    for _ in range(reps):
        for k, sc in scen.items():
            rate[k].append(batch * periods / wall(one, sc, k))
    checks = {}
    for k, res in last.items():
        vc = res.final["vc_v"]
        checks[k] = {
            "diverged": int(res.diverged.sum()),
            "cut_out_rows": 0 if res.load_cuts is None else int((res.load_cuts > 0).sum()),
            "final_vc_v": [float(vc.min()), float(vc.max())],
        }
    return {
        "batch": batch,
        "periods": periods,
        "repeats": reps,
        "rate": rate,
        "ratio_vs_resistor": {k: ratio_stats(rate[k], rate["resistor"]) for k in ("cpl", "zip")},
        "checks": checks,
    }


# ---------------------------------------------------------------------------------------------
# 3. The linearisation's error against solve_ivp of the nonlinear ODE
# ---------------------------------------------------------------------------------------------
def error_cases() -> list[dict]:
    """(name, R, I, P, duty, initial state): CCM with a CPL steadied by a resistor (R = V^2 / 2P, so
    the small-signal conductance g - P/V^2 stays positive and the fixed-duty loop is stable), a DCM
    case, and the resistor-only twin of the 1 kW case (same power at 95 V) as the floor."""
    v = bs.VREF
    out = []
    for p in (500.0, 1000.0):
        out.append(
            dict(name=f"CPL {p:.0f} W + R {v * v / (2 * p):.3g} ohm, CCM", r=v * v / (2 * p), i=0.0, p=p)
        )
    out.append(dict(name="resistor only, 3 kW at 95 V (floor)", r=v * v / 3000.0, i=0.0, p=0.0))
    out.append(dict(name="CPL 20 W + R 450 ohm, D=0.1, DCM", r=450.0, i=0.0, p=20.0, duty=0.1, v0=v, i0=0.0))
    return out


def _steady(case: dict, plant: dict) -> tuple[float, float, float]:
    """Duty, inductor current and voltage of the averaged CCM steady state at Vref (v0 3 V below)."""
    v, vin, rl = bs.VREF, bs.VIN, plant["rl_ohm"]
    i_load = v / case["r"] + case["i"] + case["p"] / v
    x = (vin + np.sqrt(vin * vin - 4.0 * v * rl * i_load)) / (2.0 * v)  # 1 - D
    return 1.0 - x, i_load / x, v - 3.0


def _setup(case: dict, plant: dict) -> dict:
    if "duty" in case:
        return dict(case)
    d, i0, v0 = _steady(case, plant)
    return dict(case, duty=float(d), i0=float(i0), v0=float(v0))


def simulator_run(case: dict, plant: dict, n: int) -> tuple[np.ndarray, np.ndarray]:
    raw = dict(
        name="err",
        duration_s=n * T_S,
        vref_v=[[0.0, bs.VREF]],
        vin_v=[[0.0, bs.VIN]],
        load_ohm=[[0.0, case["r"]]],
        initial=dict(vc_v=case["v0"], il_a=case["i0"]),
    )
    if case["p"] > 0:
        raw["load_w"] = [[0.0, case["p"]]]
    if case["i"] > 0:
        raw["load_a"] = [[0.0, case["i"]]]
    if case["p"] > 0 or case["i"] > 0:
        raw["load_cutout_v"] = CUTOUT_V
    model = dict(plant, fs_hz=1.0 / T_S, vin_v=bs.VIN)
    res = simulate([parse_scenario(raw)], FixedDuty(case["duty"]), model)
    if res.load_cuts is not None and res.load_cuts[0]:
        raise RuntimeError(f"{case['name']}: the load cut out; the reference has no cut-out")
    return res.il_a[:, 0].copy(), res.vc_v[:, 0].copy()


def reference_run(case: dict, plant: dict, n: int, rtol: float = 1e-10) -> tuple[np.ndarray, np.ndarray]:
    """solve_ivp of the nonlinear switched ODE, sub-interval by sub-interval (shares no plant code)."""
    l_h, c_f, rl = plant["l_h"], plant["c_f"], plant["rl_ohm"]
    g, i_a, p_w, vin = 1.0 / case["r"], case["i"], case["p"], bs.VIN

    def sink(v):
        return g * v + i_a + p_w / v

    def on(t, y):
        return [(vin - rl * y[0]) / l_h, -sink(y[1]) / c_f]

    def off(t, y):
        return [(vin - rl * y[0] - y[1]) / l_h, (y[0] - sink(y[1])) / c_f]

    def dcm(t, y):
        return [0.0, -sink(y[1]) / c_f]

    def zero_current(t, y):
        return y[0]

    zero_current.terminal, zero_current.direction = True, -1

    def ivp(f, tau, y0, **kw):
        sol = solve_ivp(f, (0.0, tau), y0, method="DOP853", rtol=rtol, atol=rtol, **kw)
        if not sol.success:  # pragma: no cover
            raise RuntimeError(sol.message)
        return sol

    i, v = case["i0"], case["v0"]
    ti, tv = [i], [v]
    t_on = case["duty"] * T_S
    for _ in range(n):
        if t_on > 0:
            i, v = ivp(on, t_on, [i, v]).y[:, -1]
        tau = T_S - t_on
        if tau > 0:
            if i <= 0.0 and v >= vin:
                i, v = 0.0, ivp(dcm, tau, [0.0, v]).y[1, -1]
            else:
                sol = ivp(off, tau, [i, v], events=zero_current)
                if sol.status == 1:  # the diode turns off at t_e: DCM for the rest
                    te, v_e = float(sol.t_events[0][0]), float(sol.y_events[0][0][1])
                    i, v = 0.0, (ivp(dcm, tau - te, [0.0, v_e]).y[1, -1] if tau - te > 0 else v_e)
                else:
                    i, v = sol.y[:, -1]
        ti.append(float(i))
        tv.append(float(v))
    tv_a = np.array(tv)
    if case["p"] > 0 or case["i"] > 0:
        assert tv_a.min() > CUTOUT_V, (case["name"], tv_a.min())
    return np.array(ti), tv_a


def integrator_error(plants: dict, n: int, reps: int) -> list[dict]:
    out = []
    for pname, plant in plants.items():
        for c in error_cases():
            case = _setup(c, plant)
            t0 = time.perf_counter()
            ri, rv = reference_run(case, plant, n)
            ivp_s = time.perf_counter() - t0
            si, sv = simulator_run(case, plant, n)
            sim_s = [wall(simulator_run, case, plant, n) for _ in range(reps)]
            out.append(
                dict(
                    plant=pname,
                    case=case["name"],
                    duty=case["duty"],
                    periods=n,
                    max_abs_dv_v=float(np.max(np.abs(sv - rv))),
                    max_abs_di_a=float(np.max(np.abs(si - ri))),
                    # simulator - reference at the last sample: what is left once the transient is over
                    end_dv_v=float(sv[-1] - rv[-1]),
                    end_di_a=float(si[-1] - ri[-1]),
                    v_range=[float(rv.min()), float(rv.max())],
                    i_range=[float(ri.min()), float(ri.max())],
                    dcm_periods=int(np.sum(ri[1:] == 0.0)),
                    ivp_s=ivp_s,
                    sim_s=stats(sim_s, "s"),
                )
            )
    return out


# ---------------------------------------------------------------------------------------------
def run(quick: bool = False, repeats: int | None = None) -> dict:
    before = load()
    if quick:
        (b_big, n_big), reps, plants, n_err, reps_err = (
            (200, 50),
            repeats or 1,
            {"C=100uF": PLANTS["C=100uF"]},
            20,
            1,
        )
    else:
        (b_big, n_big), reps, plants, n_err, reps_err = (10_000, 500), repeats or 7, PLANTS, 300, 3
    size = f"{b_big} x {n_big}"
    rows = []
    side = side_by_side(b_big, n_big, reps)
    if "skipped" not in side:
        rb = stats(side["rate_baseline"], "M scen-periods/s", 1e-6)
        rc = stats(side["rate_current"], "M scen-periods/s", 1e-6)
        rows.append(
            ["throughput", f"resistor only, baseline {BASELINE}", size, rb, None, None, None, None, None, "-"]
        )
        verdict = "within 10 %" if side["within_10pct"] else "NOT within 10 %"
        if quick:
            verdict += " (quick: not the B = 10 000 target)"
        ident = "byte-identical" if side["byte_identical"] else "DIFFERENT"
        rows.append(
            [
                "throughput",
                "resistor only, current",
                size,
                rc,
                side["ratio"],
                None,
                None,
                None,
                None,
                f"{verdict}; final states {ident}",
            ]
        )
    cost = zip_cost(b_big, n_big, max(reps - 2, 1) if not quick else reps)
    labels = {
        "resistor": "resistor only (this process)",
        "cpl": f"CPL load_w = P_b, cut-out {CUTOUT_V:g} V",
        "zip": "ZIP: P_b / 3 each as R, I and P",
    }
    for k, label in labels.items():
        ch = cost["checks"][k]
        rows.append(
            [
                "ZIP cost",
                label,
                size,
                stats(cost["rate"][k], "M scen-periods/s", 1e-6),
                cost["ratio_vs_resistor"].get(k),
                None,
                None,
                None,
                None,
                f"diverged {ch['diverged']}, cut out {ch['cut_out_rows']}, final vc "
                f"{ch['final_vc_v'][0]:.2f}-{ch['final_vc_v'][1]:.2f} V",
            ]
        )
    err = integrator_error(plants, n_err, reps_err)
    for e in err:
        rows.append(
            [
                "ZIP error",
                f"{e['plant']}, {e['case']} (D={e['duty']:.3f})",
                f"1 x {e['periods']}",
                None,
                None,
                e["max_abs_dv_v"],
                e["max_abs_di_a"],
                stats([e["ivp_s"]], "s"),
                e["sim_s"],
                f"at the end dv {e['end_dv_v']:+.1e} V, di {e['end_di_a']:+.1e} A; solve_ivp / simulator "
                f"{e['ivp_s'] / e['sim_s']['median']:.3g}x; periods ending at i = 0: {e['dcm_periods']}",
            ]
        )
    summary = {"side_by_side": side, "zip_cost": cost, "integrator_error": err}
    cpl_r = cost["ratio_vs_resistor"]["cpl"]["median"]
    zip_r = cost["ratio_vs_resistor"]["zip"]["median"]
    floor = max(max(e["max_abs_dv_v"], e["max_abs_di_a"]) for e in err if "floor" in e["case"])
    worst = max(err, key=lambda e: e["max_abs_dv_v"] if "floor" not in e["case"] else -1.0)
    if "skipped" in side:
        side_txt = side["skipped"] + "."
    else:
        batch_s = b_big * n_big / float(np.median(side["rate_current"]))
        side_txt = (
            f"Throughput rows: {plural(reps, 'repeat')}, each run in a fresh `python -P -c` (baseline: boostnet of "
            f"commit {BASELINE} from git archive; current: this tree), interleaved with alternating order, "
            "one warm-up call in each, then bench_sim's workload (N = 1 MPC, record=False, setup included) "
            "timed; ratio = current / baseline of the same repeat "
            f"(median {side['ratio']['median']:.3f}, {'within' if side['within_10pct'] else 'NOT within'} "
            f"10 %); the sha256 of the final vc/il bytes is "
            + (
                "the same in every run of both."
                if side["byte_identical"]
                else "NOT the same: " + str(side["sha256"])
            )
            + " What limits it: the per-scenario Python setup inside the timed call (the event schedule, "
            "now over six signals, and the microgrid rows' flags; plant parameters excluded), "
            f"{side['setup_s']['baseline']['median'] * 1e3:.1f} ms at the baseline and "
            f"{side['setup_s']['current']['median'] * 1e3:.1f} ms now (median, timed apart in the same "
            f"children), against a {batch_s * 1e3:.0f} ms run; the per-period loop of a resistor-only batch "
            "skips the microgrid code."
        )
    note = (
        side_txt
        + f" ZIP cost rows: {plural(cost['repeats'], 'interleaved repeat')} in this process (after a warm-up), ratio = rate / the "
        f"resistor-only rate of the same repeat (CPL {cpl_r:.3g}x, ZIP {zip_r:.3g}x). What limits it: "
        "a row with an I or P part is relinearised every period, so both the plant's and the "
        "controller's one-period maps of those rows (the 2x2 matrix exponential, the sink terms) are "
        "rebuilt and scattered back every period (ModeMaps.update, most of the time), where a "
        "resistor-only row builds them once. "
        f"ZIP error rows: FixedDuty for {n_err} periods from 3 V below the averaged steady state at "
        f"{bs.VREF:g} V (DCM: from {bs.VREF:g} V, i = 0), against solve_ivp of the nonlinear ODE (DOP853, "
        "rtol = atol = 1e-10, per sub-interval, diode turn-off by event); max |difference| at the period "
        f"ends. The resistor-only rows (the simulator exact there) give the comparison's floor, {floor:.1e}; "
        f"the largest ZIP error is {worst['max_abs_dv_v']:.2e} V / {worst['max_abs_di_a']:.2e} A "
        f"({worst['plant']}, {worst['case']}): the tangent at each period's start voltage leaves "
        "P dv^2 / v^3 of the load current, dv the change of v inside the period (the ripple: volts on "
        "the 100 uF plant, millivolts on the paper's 100 mF one), always below the true P/v, so the "
        "simulated CPL draws slightly less (the 'at the end' columns: the bias left once the transient is "
        "over). solve_ivp's wall time is one run; the simulator's the median of "
        f"{reps_err} (B = 1, record=True, setup included): at B = 1 both are interpreter-bound, and a ZIP "
        "row rebuilds its maps every period, so the simulator's advantage is the batch, not one run."
    )
    return table(
        "microgrid",
        "DC-microgrid loads: resistor-only throughput vs the baseline, ZIP cost and error",
        [
            "part",
            "case",
            "B x periods",
            "rate (M scen-periods/s)",
            "ratio",
            "max abs dv (V)",
            "max abs di (A)",
            "solve_ivp (s)",
            "simulator (s)",
            "result",
        ],
        rows,
        note,
        targets={"resistor_only_ratio_vs_baseline": ">= 0.9"},
        summary=summary,
        load_before=before,
    )


if __name__ == "__main__":
    quick_main(run, __doc__)
