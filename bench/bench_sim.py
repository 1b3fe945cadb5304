"""Simulator throughput: scenario-periods per second with the N = 1 MPC in the loop.

The vectorised ``boostnet.simulation.simulate`` (record=False) at batch sizes B against the
plain-Python scalar loop of ``bench/scalar_plant.py`` (same exact maps, ``math`` module, one
scenario at a time). Both run in the same process, interleaved repeat by repeat, so each ratio
is taken between measurements made under the same load.

Workload: Vref 95 V, Vin 70 V, the paper plant (C = 100 mF); scenario b has the load power
P_b = 20 + 1480 * frac(0.618034 b) W (R = 95^2 / P: 6..450 ohm, a spread-out sequence so any
prefix covers the range, light loads in discontinuous conduction included) and starts near its
operating point (95 V, P/70 A), so the timed periods are regulation, not start-up.
"""

from __future__ import annotations

import numpy as np

from boostnet.controllers import MPC
from boostnet.scenario import parse_scenario
from boostnet.simulation import simulate

from . import load, quick_main, ratio_stats, stats, table, wall
from . import scalar_plant as sp

MODEL = dict(l_h=10e-3, c_f=0.1, rl_ohm=0.08, fs_hz=20000.0, vin_v=70.0)
VREF, VIN = 95.0, 70.0


def load_powers(batch: int) -> np.ndarray:
    return 20.0 + 1480.0 * ((np.arange(batch) * 0.618034) % 1.0)


def make_scenarios(batch: int, periods: int, model: dict = MODEL) -> list:
    t_s = 1.0 / model["fs_hz"]
    out = []
    for b, p in enumerate(load_powers(batch)):
        out.append(
            parse_scenario(
                dict(
                    name=f"tp{b}",
                    duration_s=periods * t_s,
                    vref_v=[[0.0, VREF]],
                    load_ohm=[[0.0, VREF**2 / p]],
                    vin_v=[[0.0, VIN]],
                    initial=dict(vc_v=VREF - 0.1, il_a=p / VIN),
                )
            )
        )
    return out


def run_vectorised(scenarios: list, model: dict = MODEL) -> tuple[np.ndarray, np.ndarray]:
    res = simulate(scenarios, MPC(), model, record=False)
    return res.final["il_a"], res.final["vc_v"]


def run_scalar(n_scen: int, periods: int, model: dict = MODEL) -> tuple[list, list]:
    """The scalar loop over the first ``n_scen`` scenarios of :func:`make_scenarios`."""
    t_s = 1.0 / model["fs_hz"]
    il, vc = [], []
    for p in load_powers(n_scen):
        i, v = sp.run_mpc(
            model["l_h"],
            model["c_f"],
            model["rl_ohm"],
            float(p / VREF**2),
            VIN,
            VREF,
            periods,
            i0=float(p / VIN),
            v0=VREF - 0.1,
            t_s=t_s,
        )
        il.append(i)
        vc.append(v)
    return il, vc


def agreement(n_scen: int = 20, periods: int = 400) -> dict:
    """Max |difference| of the final states, scalar loop vs vectorised simulator."""
    i_s, v_s = run_scalar(n_scen, periods)
    i_v, v_v = run_vectorised(make_scenarios(n_scen, periods))
    return {
        "scenarios": n_scen,
        "periods": periods,
        "max_abs_di_a": float(np.max(np.abs(np.array(i_s) - i_v))),
        "max_abs_dv_v": float(np.max(np.abs(np.array(v_s) - v_v))),
    }


def run(quick: bool = False, repeats: int | None = None) -> dict:
    before = load()
    if quick:
        plan = [(1, 100), (10, 100), (100, 50)]
        scalar_scen, scalar_periods, reps = 5, 200, repeats or 2
    else:
        # periods chosen so each timed run lasts 0.1-0.5 s; setup (schedule, maps) is included.
        plan = [(1, 4000), (100, 2000), (10_000, 500)]
        scalar_scen, scalar_periods, reps = 50, 2000, repeats or 5
    scen = {b: make_scenarios(b, n) for b, n in plan}
    scalar_rate, vec_rate = [], {b: [] for b, _ in plan}
    for _ in range(reps):  # interleaved: every repeat measures the scalar loop and every B
        dt = wall(run_scalar, scalar_scen, scalar_periods)
        scalar_rate.append(scalar_scen * scalar_periods / dt)
        for b, n in plan:
            dt = wall(run_vectorised, scen[b])
            vec_rate[b].append(b * n / dt)
    s_scalar = stats(scalar_rate, "M scen-periods/s", 1e-6)
    rows, summary = [], {"scalar_rate_per_s": stats(scalar_rate, "scen-periods/s")}
    for b, n in plan:
        rate = stats(vec_rate[b], "M scen-periods/s", 1e-6)
        ratio = ratio_stats(vec_rate[b], scalar_rate)
        ns = stats([1e9 / r for r in vec_rate[b]], "ns/scen-period")
        target = ">= 10 M/s and >= 100x scalar" if b == max(p[0] for p in plan) else "-"
        rows.append([b, n, rate, ns, s_scalar, ratio, target])
        summary[f"B={b}"] = {
            "periods": n,
            "rate_per_s": stats(vec_rate[b], "scen-periods/s"),
            "ratio_vs_scalar": ratio,
        }
    big = max(p[0] for p in plan)
    summary["meets_10M_at_B10000"] = bool(not quick and summary[f"B={big}"]["rate_per_s"]["median"] >= 1e7)
    summary["meets_100x_scalar"] = bool(not quick and summary[f"B={big}"]["ratio_vs_scalar"]["median"] >= 100)
    summary["agreement"] = agreement(5 if quick else 20, 100 if quick else 400)
    note = (
        "Median [min-max] of %d interleaved repeats; rate = B x periods / wall time of "  # noqa: UP031
        "simulate(record=False), "
        "setup included. Scalar: the plain-Python loop of bench/scalar_plant.py over %d scenarios x %d "
        "periods "
        "(the same on every row; ratio = vectorised rate / scalar rate of the same repeat). Limits: at small "
        "B "
        "every period costs a fixed ~50 numpy calls (microseconds of interpreter and dispatch each), so B = "
        "1 "
        "is far slower than the scalar loop; at large B each of those calls is one memory pass over (B,) "
        "arrays with temporaries, so the rate saturates at memory bandwidth (%.0f ns per scenario-period at "
        "B = %d). The scalar loop is itself cheap (%.2f us per period: two "
        "affine maps and a compare per step), so 100x would need a fused compiled kernel (numba/C), not more "
        "numpy. Scalar and vectorised final states agree to %.1e V."
        % (
            reps,
            scalar_scen,
            scalar_periods,
            1e9 / summary[f"B={big}"]["rate_per_s"]["median"],
            big,
            1e6 / summary["scalar_rate_per_s"]["median"],
            summary["agreement"]["max_abs_dv_v"],
        )
    )
    return table(
        "sim",
        "Simulator throughput (MPC N=1 in the loop)",
        [
            "B",
            "periods",
            "vectorised (M scen-periods/s)",
            "ns per scen-period",
            "scalar loop (M scen-periods/s)",
            "ratio vectorised/scalar",
            "target",
        ],
        rows,
        note,
        targets={"rate_B10000_per_s": 1e7, "ratio_vs_scalar": 100.0},
        summary=summary,
        load_before=before,
    )


#: The simulators this tree's is timed against (issue 33's speed regression): 26110ce, the last one
#: before the regression was measured; ef54423, the commit before the regression was undone;
#: 4c9f7cf, the one before the loop was made of parts (adafe6c).
COMMITS = {
    "26110ce": "before the regression (MPC without the diode in its prediction)",
    "ef54423": "the commit before the fix",
    "4c9f7cf": "the commit before the loop's parts",
}


def run_commits(quick: bool = False, repeats: int | None = None) -> dict:
    """The same workload at B = 1, 100 and 10 000 under each commit of :data:`COMMITS` and this tree,
    each measurement in a fresh process (bench/baseline.py), interleaved."""
    from . import baseline

    before = load()
    if quick:  # the code path only: one commit, one size, one repeat
        commits, sizes, reps = ["ef54423"], [(1, 200)], repeats or 1
    else:
        commits, sizes, reps = list(COMMITS), [(1, 4000), (100, 2000), (10_000, 500)], repeats or 5
    got = baseline.side_by_side(commits, sizes, reps)
    # ZIP loads (bench_microgrid's mixed load) against the commit before the fix only: 26110ce has none
    zip_commits = [c for c in commits if c != "26110ce"]
    got_zip = baseline.side_by_side(zip_commits, sizes[1:] or sizes, reps, kind="zip") if zip_commits else {}
    rows = []
    for load_kind, res in (("resistor", got), ("ZIP", got_zip)):
        if not res or "skipped" in res:
            continue
        for key, r in res["sizes"].items():
            b = int(key.split("=")[1])
            for name in [*res["commits"], "current"]:
                rate = stats(r["rate"][name], "M scen-periods/s", 1e-6)
                ns = r["ns_per_scen_period"][name]
                us = stats([b / x * 1e6 for x in r["rate"][name]], "us/period")
                vs = {c: r["ratio_vs"][c] for c in res["commits"]} if name == "current" else {}
                same = "-" if name == "current" else ("yes" if r["identical_to_current"][name] else "no")
                rows.append(
                    [load_kind, b, r["periods"], name, rate, ns, us, *(vs.get(c) for c in commits), same]
                )
    note = (
        f"Median [min-max] of {reps} repeats; each measurement one fresh `python -P -c` running bench_sim's "
        "workload (this tree's bench/) with that commit's boostnet from `git archive` first on the path; "
        "sides interleaved, the order rotating each repeat. Ratio = this tree's rate / the commit's, of the "
        "same repeat (> 1: this tree is faster). 'same states': the final states hash equal to this tree's. "
        "ZIP: bench_microgrid's mixed load (a third of P_b each as resistor, constant current and constant "
        "power), against the commits that have it. "
        + "; ".join(f"{c}: {why}" for c, why in COMMITS.items() if c in commits)
        + ". At 26110ce the MPC predicted the OFF period without the diode: its decisions may differ where "
        "a light load reaches discontinuous conduction ('same states' says whether they did on this workload)."
    )
    if "skipped" in got:
        note = f"{got['skipped']}. " + note
    return table(
        "sim_commits",
        "Simulator throughput against earlier commits (fresh processes)",
        [
            "loads",
            "B",
            "periods",
            "simulator",
            "M scen-periods/s",
            "ns per scen-period",
            "us per period",
            *(f"ratio vs {c}" for c in commits),
            "same states",
        ],
        rows,
        note,
        targets={f"ratio_vs_{c}_B1_B100": ">= 1" for c in commits if c == "26110ce"},
        summary={"resistor": got, "zip": got_zip},
        load_before=before,
    )


if __name__ == "__main__":
    quick_main(run, __doc__)
