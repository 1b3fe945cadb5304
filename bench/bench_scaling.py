"""Trainer cost (issue 7 part 3) and scaling with the data size (part 6).

``trainer``: the trainbr trainer through ``bench/bench_trainer.py`` (its synthetic data,
``fit_timing`` and ``per_epoch_ms``: wall time of a fit / epochs, LM retries and setup included)
- 1000 epochs of 3-15-1 on 18 000 samples (target <= 15 s) beside scikit-learn's
  MLPClassifier(lbfgs, tanh) fitted to convergence at the same size (the project's MLP baseline
  settings: max_iter 2000, alpha 1e-4, tol 1e-6);
- BR ms per epoch and MLP ms per L-BFGS iteration over hidden 5/15/30 x samples 5k/18k/100k.
BR and MLP alternate within each repeat, so each ratio compares measurements under the same load.

``scaling``: ``simulate`` (MPC N=1, record=True) on the training episode stretched to 1.5 s,
15 s and 150 s (30k, 300k, 3M samples; the load levels scale with the duration, 10 per 1.5 s,
so events per sample stay the same), then BR training (3-15-1) on the samples it logged. Each
step runs in its own child process, so its peak resident memory is measured alone (wait4). BR
time per epoch is read inside the fit (the interval between consecutive Jacobian fills, one per
accepted epoch), so the one-off setup (scaling, buffers, first Jacobian, final evidence) is
reported apart; the spread is over all epochs of all runs.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from boostnet.text import plural

from . import load, ratio_stats, run_measured, stats, table

ROOT = Path(__file__).resolve().parents[1]
T_S = 50e-6


def _threads(n: int):
    from threadpoolctl import threadpool_limits

    return threadpool_limits(limits=n)


# ---------------------------------------------------------------------------------------------
# Part 3: trainer
# ---------------------------------------------------------------------------------------------
def _mlp_fit(hidden: int, X, y, max_iter: int, tol: float, threads: int):
    from boostnet.learning.mlp import MLPNetwork

    with _threads(threads):
        return MLPNetwork(
            hidden=hidden, solver="lbfgs", max_iter=max_iter, alpha=1e-4, tol=tol, random_state=0
        ).fit(X, y)


def trainer(
    quick: bool = False,
    repeats: int | None = None,
    threads: int = 1,
    epochs: int = 1000,
    grid_epochs: int | None = None,
) -> dict:
    from bench.bench_trainer import fit_timing, per_epoch_ms, synthetic, trials_per_epoch

    before = load()
    reps = repeats or (1 if quick else 3)
    if quick:
        target_n, target_epochs, hiddens, sizes, g_epochs, mlp_iter = 2000, 5, (5,), (1000, 2000), 3, 20
    else:
        target_n, target_epochs, hiddens, sizes = 18_000, epochs, (5, 15, 30), (5_000, 18_000, 100_000)
        g_epochs, mlp_iter = grid_epochs or 20, 100
    goal_s = 15.0 * target_epochs / 1000

    # -- target case ------------------------------------------------------------------------------
    Xt, yt = synthetic(target_n)
    br_s, br_ep, mlp_s, mlp_it, info = [], [], [], [], {}
    for _ in range(reps):
        m = fit_timing(15, target_n, target_epochs, threads)
        br_s.append(m.fit_time_s_)
        br_ep.append(per_epoch_ms(m))
        mm = _mlp_fit(15, Xt, yt, 2000 if not quick else 50, 1e-6, threads)
        mlp_s.append(mm.fit_time_s_)
        mlp_it.append(1e3 * mm.fit_time_s_ / max(mm.n_iter_, 1))
        info = {
            "br_epochs": m.n_epochs_,
            "br_stop": m.stop_reason_,
            "br_trials_per_epoch": trials_per_epoch(m),
            "br_train_acc": float(m.score(Xt, yt)),
            "mlp_iterations": mm.n_iter_,
            "mlp_stop": mm.stop_reason_,
            "mlp_train_acc": float(np.mean(mm.predict(Xt) == yt)),
        }
    rows = [
        [
            "BR (trainbr) 3-15-1",
            target_n,
            f"{info['br_epochs']} epochs ({info['br_stop']})",
            stats(br_s, "s"),
            stats(br_ep, "ms"),
            f"<= {goal_s:g} s",
            bool(np.median(br_s) <= goal_s),
            round(info["br_train_acc"], 4),
        ],
        [
            "sklearn MLP lbfgs 3-15-1",
            target_n,
            f"{info['mlp_iterations']} iterations ({info['mlp_stop']})",
            stats(mlp_s, "s"),
            stats(mlp_it, "ms"),
            "-",
            None,
            round(info["mlp_train_acc"], 4),
        ],
    ]
    summary = {
        "target": {
            "br_fit_s": stats(br_s, "s"),
            "br_ms_per_epoch": stats(br_ep, "ms"),
            "mlp_fit_s": stats(mlp_s, "s"),
            "mlp_ms_per_iteration": stats(mlp_it, "ms"),
            "br_over_mlp_fit_time": ratio_stats(br_s, mlp_s),
            "goal_s": goal_s,
            "meets_goal": bool(not quick and np.median(br_s) <= goal_s),
            **info,
        },
        "threads": threads,
    }

    # -- grid -------------------------------------------------------------------------------------
    grid = {}
    for h in hiddens:
        for n in sizes:
            X, y = synthetic(n)
            b, mlp = [], []
            for _ in range(reps):
                m = fit_timing(h, n, g_epochs, threads)
                b.append(per_epoch_ms(m))
                mm = _mlp_fit(h, X, y, mlp_iter, 1e-12, threads)
                mlp.append(1e3 * mm.fit_time_s_ / max(mm.n_iter_, 1))
            grid[(h, n)] = (b, mlp, m.n_params_, trials_per_epoch(m))
    lin = {}
    for h in hiddens:
        lo, hi = sizes[0], sizes[-1]
        per = [np.median(grid[(h, n)][0]) / n * 1e6 for n in sizes]  # ns per sample-epoch
        lin[h] = {
            "ns_per_sample_epoch": dict(zip(sizes, per)),
            "time_ratio_vs_size_ratio": float(
                np.median(grid[(h, hi)][0]) / np.median(grid[(h, lo)][0]) / (hi / lo)
            ),
        }
    summary["grid"] = {
        f"h={h},n={n}": {
            "br_ms_per_epoch": stats(v[0], "ms"),
            "mlp_ms_per_iteration": stats(v[1], "ms"),
            "br_over_mlp_per_step": ratio_stats(v[0], v[1]),
            "n_params": v[2],
            "lm_trials_per_epoch": v[3],
        }
        for (h, n), v in grid.items()
    }
    summary["linearity_in_samples"] = lin
    lin_txt = ", ".join(f"h={h}: {v['time_ratio_vs_size_ratio']:.2f}" for h, v in lin.items())
    step_ratio = [float(np.median(v[0]) / np.median(v[1])) for v in grid.values()]
    trials = [v[3] for v in grid.values()]
    tgt = summary["target"]
    note = (
        f"Median [min-max] of {plural(reps, 'repeat')}, torch and BLAS on {plural(threads, 'thread')}. BR ms/epoch = fit time "
        "/ "
        "epochs (bench_trainer.per_epoch_ms: LM retries and setup included, so the short grid fits show more "
        "per epoch than the 1000-epoch target fit); MLP = sklearn L-BFGS, ms per iteration. Grid: "
        f"{g_epochs} BR epochs and up to {mlp_iter} MLP iterations per cell. Linearity in samples, "
        f"(ms/epoch at the largest N / at the smallest) / (size ratio): {lin_txt} (1 = linear). Side by "
        f"side, a BR epoch costs {min(step_ratio):.2g}-{max(step_ratio):.2g}x an L-BFGS iteration (more for "
        "larger Np: J'J is N Np^2 flops against ~N Np for a gradient), and at the target size the whole BR "
        f"fit ({tgt['br_epochs']} epochs) takes {tgt['br_over_mlp_fit_time']['median']:.2g}x the MLP fit "
        f"({tgt['mlp_iterations']} iterations, {tgt['mlp_stop']}). What limits it: the N x Np Jacobian fill "
        "and "
        "J'J, linear in N and memory-bound on one core; the fixed per-epoch Np x Np work (Cholesky, "
        "eigvalsh, "
        f"LM retries at {min(trials):.2g}-{max(trials):.2g} trials per epoch) only shows at small N."
    )
    cols = [
        "model",
        "samples",
        "work",
        "fit time (s)",
        "ms per epoch / iteration",
        "target",
        "meets",
        "train acc",
    ]
    fixed = rows[:2]
    for (h, n), v in grid.items():
        fixed.append(
            [
                f"BR 3-{h}-1 (Np={v[2]})",
                n,
                f"{g_epochs} epochs, {v[3]:.2f} LM trials/epoch",
                None,
                stats(v[0], "ms"),
                "-",
                None,
                None,
            ]
        )
        fixed.append(
            [f"MLP lbfgs 3-{h}-1", n, f"<= {mlp_iter} iterations", None, stats(v[1], "ms"), "-", None, None]
        )
    return table(
        "trainer",
        "Trainer: BR (trainbr) epoch time vs sklearn MLP (lbfgs)",
        cols,
        fixed,
        note,
        targets={"br_1000_epochs_3_15_1_18k_s": 15.0},
        summary=summary,
        load_before=before,
    )


# ---------------------------------------------------------------------------------------------
# Part 6: scaling (child processes)
# ---------------------------------------------------------------------------------------------
def _model() -> dict:
    import yaml

    return yaml.safe_load((ROOT / "conf" / "plant" / "paper.yaml").read_text())


def train_scenario(duration_s: float):
    import yaml

    from boostnet.scenario import parse_scenario

    raw = yaml.safe_load((ROOT / "conf" / "scenario" / "train.yaml").read_text())
    base = float(raw["duration_s"])
    raw["duration_s"] = float(duration_s)
    raw["random_load"] = dict(
        raw["random_load"], levels=max(1, int(round(raw["random_load"]["levels"] * duration_s / base)))
    )
    return parse_scenario(raw, rng=np.random.default_rng(0), default_vin_v=70.0)


def child_sim(samples: int, out: str) -> dict:
    from boostnet.controllers import MPC
    from boostnet.simulation import simulate

    model = _model()
    sc = train_scenario((samples - 1) * T_S)
    t0 = time.perf_counter()
    res = simulate([sc], MPC(), model, record=True)
    wall = time.perf_counter() - t0
    n = int(res.n_steps[0]) + 1
    X = np.column_stack([res.vref_v[:n, 0], res.vc_meas_v[:n, 0], res.il_meas_a[:n, 0]])
    y = res.decision[:n, 0].astype(np.int64)
    np.savez(out, X=X, y=y)
    return {
        "wall_s": wall,
        "samples": n,
        "periods": n - 1,
        "on_fraction": float(y.mean()),
        "load_levels": len(sc.load_ohm.value),
    }


def train_bytes(n: int, hidden: int, d: int = 3) -> int:
    """Bytes of the trainer's per-sample buffers: J (N x Np), Z, A, D (N x h), y, e, t, Xs."""
    np_ = hidden * d + 2 * hidden + 1
    return 8 * n * (np_ + 3 * hidden + 3 + 2 * d)


def child_train(data: str, hidden: int, epochs: int, threads: int) -> dict:
    from boostnet.learning.trainbr import BRNetwork

    z = np.load(data)
    X, y = z["X"], z["y"]
    # warm-up on a few samples: first-call costs of torch/LAPACK must not land in the timed fits
    step = max(1, len(y) // 500)
    BRNetwork(hidden=hidden, epochs=2, min_grad=0.0, random_state=0, n_threads=threads).fit(
        X[::step], y[::step]
    )
    # Per-epoch wall times, read off the trainer itself: every accepted epoch ends with one Jacobian
    # fill, so the intervals between consecutive fills are whole epochs (LM trials + fill + J'J +
    # eigvalsh). Only this child process is patched.
    from boostnet.learning import trainbr

    stamps: list[float] = []
    original = trainbr._Workspace.fill_jacobian

    def timed_fill(self, theta):
        stamps.append(time.perf_counter())
        return original(self, theta)

    trainbr._Workspace.fill_jacobian = timed_fill
    try:
        m = BRNetwork(hidden=hidden, epochs=epochs, min_grad=0.0, random_state=0, n_threads=threads).fit(X, y)
    finally:
        trainbr._Workspace.fill_jacobian = original
    per_epoch = np.diff(stamps).tolist()
    return {
        "samples": len(y),
        "fit_s": m.fit_time_s_,
        "epochs": m.n_epochs_,
        "epoch_s": per_epoch,
        "setup_s": m.fit_time_s_ - float(np.sum(per_epoch)),
        "lm_trials_per_epoch": float(np.mean(m.history_["trials"][1:])) if m.n_epochs_ else float("nan"),
    }


def _run_child(args: list[str]) -> tuple[dict | None, float | None, str]:
    """Run ``python -m bench.bench_scaling --child ...``; (result, peak RSS in MB, error text)."""
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        r = run_measured(
            [sys.executable, "-m", "bench.bench_scaling", "--child", *args],
            cwd=ROOT,
            env=env,
            stdout=out,
            stderr=err,
        )
        out.seek(0)
        err.seek(0)
        text, etext = out.read().decode(), err.read().decode()
    if r["rc"] != 0:
        return None, r["max_rss_mb"], (etext.strip().splitlines() or [f"exit {r['rc']}"])[-1]
    return json.loads(text.strip().splitlines()[-1]), r["max_rss_mb"], ""


def mem_available_bytes() -> int | None:
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except OSError:
        pass
    return None


def scaling(
    quick: bool = False,
    repeats: int | None = None,
    threads: int = 1,
    epochs: int = 5,
    max_samples: int | None = None,
    hidden: int = 15,
) -> dict:
    before = load()
    sizes = (2_001,) if quick else (30_001, 300_001, 3_000_001)
    if max_samples:
        sizes = tuple(s for s in sizes if s <= max_samples) or sizes[:1]
    reps = repeats or (1 if quick else 3)
    ep = 2 if quick else epochs
    rows, summary = [], {"threads": threads, "hidden": hidden, "epochs": ep}
    sim_per, tr_per = {}, {}
    with tempfile.TemporaryDirectory(prefix="bench_scaling_") as tmp:
        for n in sizes:
            data = str(Path(tmp) / f"samples_{n}.npz")
            sims, sim_mem, err = [], [], ""
            for _ in range(reps):
                r, mem, err = _run_child(["sim", "--samples", str(n), "--out", data])
                if r is None:
                    break
                sims.append(r)
                sim_mem.append(mem)
            cell = {"sim_repeats": len(sims)}
            if sims:
                wall = [s["wall_s"] for s in sims]
                per = [1e6 * s["wall_s"] / s["periods"] for s in sims]
                sim_per[n] = float(np.median(per))
                rows.append(
                    [
                        f"simulate MPC N=1 (record=True), {sims[0]['load_levels']} load levels",
                        sims[0]["samples"],
                        stats(wall, "s"),
                        stats(per, "us/sample"),
                        stats(sim_mem, "MB"),
                        None,
                    ]
                )
                cell.update(
                    sim_wall_s=stats(wall, "s"),
                    sim_us_per_sample=stats(per, "us"),
                    sim_peak_rss_mb=stats(sim_mem, "MB"),
                    on_fraction=sims[0]["on_fraction"],
                )
            else:
                rows.append(
                    ["simulate MPC N=1 (record=True)", n, None, None, stats(sim_mem, "MB"), f"failed: {err}"]
                )
                cell["sim_error"] = err
                summary[str(n)] = cell
                continue
            need = train_bytes(n, hidden)
            avail = mem_available_bytes()
            if avail is not None and need > 0.7 * avail:
                msg = (
                    f"skipped: the trainer's buffers need ~{need / 2**30:.1f} GiB, "
                    f"{avail / 2**30:.1f} GiB available"
                )
                rows.append([f"BR 3-{hidden}-1 epoch", n, None, None, None, msg])
                cell["train_skipped"] = msg
                summary[str(n)] = cell
                continue
            trains, tr_mem = [], []
            for _ in range(reps):
                r, mem, err = _run_child(
                    [
                        "train",
                        "--data",
                        data,
                        "--hidden",
                        str(hidden),
                        "--epochs",
                        str(ep),
                        "--threads",
                        str(threads),
                    ]
                )
                if r is None:
                    break
                trains.append(r)
                tr_mem.append(mem)
            if trains:
                per_ep = [e for t in trains for e in t["epoch_s"]]  # all epochs of all runs
                ns = [1e9 * e / n for e in per_ep]
                tr_per[n] = float(np.median(ns))
                rows.append(
                    [
                        f"BR 3-{hidden}-1 epoch ({plural(len(trains), 'run')} x {plural(trains[0]['epochs'], 'epoch')})",
                        n,
                        stats(per_ep, "s/epoch"),
                        stats(ns, "ns/sample-epoch"),
                        stats(tr_mem, "MB"),
                        (
                            f"setup {np.median([t['setup_s'] for t in trains]):.3g} s, "
                            f"{np.mean([t['lm_trials_per_epoch'] for t in trains]):.2f} LM trials/epoch; "
                            f"buffers ~{need / 2**20:.0f} MB"
                        ),
                    ]
                )
                cell.update(
                    train_s_per_epoch=stats(per_ep, "s"),
                    train_ns_per_sample_epoch=stats(ns, "ns"),
                    train_peak_rss_mb=stats(tr_mem, "MB"),
                    train_buffers_mb=need / 2**20,
                    train_setup_s=float(np.median([t["setup_s"] for t in trains])),
                )
            else:
                rows.append([f"BR 3-{hidden}-1 epoch", n, None, None, stats(tr_mem, "MB"), f"failed: {err}"])
                cell["train_error"] = err
            summary[str(n)] = cell

    def growth(d):
        ks = sorted(d)
        return {f"{ks[j]}->{ks[j + 1]}": d[ks[j + 1]] / d[ks[j]] for j in range(len(ks) - 1)}

    summary["sim_per_sample_growth"] = growth(sim_per)
    summary["train_per_sample_growth"] = growth(tr_per)

    def trend(gr: dict) -> str:
        if not gr:
            return "one size only"
        parts = []
        for k, v in gr.items():
            word = "flat" if 0.8 <= v <= 1.25 else ("rises" if v > 1 else "falls")
            parts.append(f"{k}: x{v:.2f} ({word})")
        return ", ".join(parts)

    gb = train_bytes(1, hidden)
    note = (
        f"Median [min-max] of {plural(reps, 'run')} at every size; each run a fresh child "
        "process (peak RSS of that process from wait4 in a small launcher, interpreter and libraries "
        f"included). BR: {plural(ep, 'epoch')} per run on {plural(threads, 'thread')}, median [min-max] over all epochs of all "
        "runs. Per-sample cost between sizes (x1 = flat): simulate "
        f"{trend(summary['sim_per_sample_growth'])}; "
        f"BR {trend(summary['train_per_sample_growth'])}. What limits it: simulate at B = 1 pays a fixed "
        "numpy "
        "call cost per period (flat in the length; traces preallocated, 9 x 8 bytes per sample). A BR epoch "
        "streams J (N x Np doubles: 18 MB at 30k, 1.8 GB at 3M for 3-15-1) through the Jacobian fill and "
        "J'J, so it is memory-bandwidth bound once J no longer fits the caches (expect a step up from 30k to "
        "300k, then flat); the fixed Np x Np work (Cholesky, eigvalsh, Python) matters only at small N. "
        f"Trainer memory is linear in N (~{gb} bytes per sample for 3-{hidden}-1), so RAM is the limit: 3M "
        f"samples need ~{3e6 * gb / 2**30:.1f} GiB of buffers, 30M would need ~{3e7 * gb / 2**30:.0f} GiB "
        "(accumulating J'J and J'e over chunks of samples would remove it)."
    )
    return table(
        "scaling",
        "Scaling with data size: simulate (record=True) and BR epoch",
        ["step", "samples", "time", "per sample", "peak RSS (MB)", "notes"],
        rows,
        note,
        targets={"per_sample_cost": "flat or falling with N"},
        summary=summary,
        load_before=before,
    )


def _child_main(argv: list[str]) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("what", choices=["sim", "train"])
    ap.add_argument("--samples", type=int)
    ap.add_argument("--out")
    ap.add_argument("--data")
    ap.add_argument("--hidden", type=int, default=15)
    ap.add_argument("--epochs", type=int, default=5)
    ap.add_argument("--threads", type=int, default=1)
    a = ap.parse_args(argv)
    if a.what == "sim":
        r = child_sim(a.samples, a.out)
    else:
        with _threads(a.threads):
            r = child_train(a.data, a.hidden, a.epochs, a.threads)
    print(json.dumps(r))


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        _child_main(sys.argv[2:])
    else:
        ap = argparse.ArgumentParser(description=__doc__)
        ap.add_argument("--quick", action="store_true")
        ap.add_argument("part", choices=["trainer", "scaling"])
        args = ap.parse_args()
        fn = trainer if args.part == "trainer" else scaling
        print(json.dumps(fn(args.quick), indent=1, default=str))
