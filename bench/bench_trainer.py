"""Benchmark of the trainbr trainer (BRNetwork): wall time per epoch, retries included.

Usage (from the repository root):
    .venv/bin/python bench/bench_trainer.py [--threads 1,2] [--epochs 1000] [--grid-epochs 50]

1. The target case: 1000 epochs of the 3-15-1 net on 18 000 samples (goal <= 15 s, 15 ms/epoch).
2. ms/epoch vs hidden size (5, 15, 30) x sample count (5 000, 18 000, 100 000).
3. Where one epoch's time goes for 3-15-1 on 18 000 samples.
Each part runs once per torch thread count in --threads. The machine's load average is printed
with the timings: other processes on the same cores slow multi-threaded torch a lot.
Synthetic data shaped like the MPC log: vref ~ 95 V, vc in 70..100 V, il in 0..40 A, target
S = il < 10 (vref - vc) + 6.5 (the current-reference law of docs/paper-notes.md section 3).
Not run by the tests.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

import numpy as np
import torch

from boostnet.learning.trainbr import BRNetwork, _one_thread, _Workspace, initial_theta, lm_step


def synthetic(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    vref = 95.0 + rng.normal(0.0, 0.5, n)
    vc = rng.uniform(70.0, 100.0, n)
    il = rng.uniform(0.0, 40.0, n)
    return np.column_stack([vref, vc, il]), (il < 10.0 * (vref - vc) + 6.5).astype(int)


def fit_timing(hidden: int, n: int, epochs: int, threads: int, seed: int = 0) -> BRNetwork:
    X, y = synthetic(n, seed)
    # min_grad = 0 so only the epoch budget (or mu_max) stops the run.
    return BRNetwork(hidden=hidden, epochs=epochs, min_grad=0.0, random_state=seed, n_threads=threads).fit(
        X, y
    )


def per_epoch_ms(m: BRNetwork) -> float:
    return 1e3 * m.fit_time_s_ / max(m.n_epochs_, 1)


def trials_per_epoch(m: BRNetwork) -> float:
    return float(np.mean(m.history_["trials"][1:])) if m.n_epochs_ else float("nan")


def load() -> str:
    return "load avg {:.2f} {:.2f} {:.2f}".format(*os.getloadavg())


def _small(f, *a):
    with _one_thread():  # as the trainer does for Np x Np LAPACK calls
        return f(*a)


def component_times(threads: int, hidden: int = 15, n: int = 18_000, reps: int = 50) -> dict[str, float]:
    torch.set_num_threads(threads)
    X, y = synthetic(n)
    Xs = torch.from_numpy((X - X.min(0)) / (X.max(0) - X.min(0)) * 2 - 1)
    t = torch.from_numpy(2.0 * y - 1.0)
    theta = torch.from_numpy(initial_theta(3, hidden, np.random.default_rng(0)))
    ws = _Workspace(Xs, t, hidden)
    ws.sse(theta)
    ws.fill_jacobian(theta)
    JJ, Je = ws.normal_equations()

    def tm(f):  # best single call: robust to other processes sharing the cores
        f()
        best = float("inf")
        for _ in range(reps):
            t0 = time.perf_counter()
            f()
            best = min(best, time.perf_counter() - t0)
        return 1e3 * best

    return {
        "forward + SSE (one trial)": tm(lambda: ws.sse(theta)),
        "Jacobian fill": tm(lambda: ws.fill_jacobian(theta)),
        "J'J and J'e": tm(ws.normal_equations),
        "eigvalsh(J'J) (1 thread)": tm(lambda: _small(torch.linalg.eigvalsh, JJ)),
        "Cholesky step (1 thread)": tm(lambda: _small(lm_step, JJ, Je, theta, 0.1, 10.0, 0.005)),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--threads", default="1,2", help="comma-separated torch thread counts")
    ap.add_argument("--epochs", type=int, default=1000, help="epochs for the target case")
    ap.add_argument("--grid-epochs", type=int, default=50, help="epochs per grid cell")
    ap.add_argument("--repeats", type=int, default=2, help="grid: best of this many fits")
    args = ap.parse_args()
    threads = [int(v) for v in args.threads.split(",")]
    print(f"torch {torch.__version__}, cpus={os.cpu_count()}, {load()}")

    print(f"\n[target] 3-15-1, N=18000, {args.epochs} epochs (goal <= {15.0 * args.epochs / 1000:.1f} s)")
    for th in threads:
        m = fit_timing(15, 18_000, args.epochs, th)
        ok = "OK" if m.fit_time_s_ <= 15.0 * args.epochs / 1000 else "SLOW"
        print(
            f"  threads={th}: {m.fit_time_s_:6.2f} s, {per_epoch_ms(m):6.2f} ms/epoch, "
            f"{trials_per_epoch(m):.2f} LM trials/epoch, {m.n_epochs_} epochs, stop={m.stop_reason_}, "
            f"gamma={m.gamma_:.1f}/{m.n_params_}, train acc={m.score(*synthetic(18_000)):.4f} -> {ok}"
            f"  [{load()}]"
        )

    hiddens, sizes = (5, 15, 30), (5_000, 18_000, 100_000)
    for th in threads:
        print(
            f"\n[grid] threads={th}: ms per epoch (retries included; LM trials/epoch in brackets), "
            f"{args.grid_epochs} epochs per cell, best of {args.repeats}"
        )
        print(f"{'hidden':>6} {'Np':>4} " + " ".join(f"{'N=' + str(n):>16}" for n in sizes))
        for h in hiddens:
            row = []
            for n in sizes:
                fits = [fit_timing(h, n, args.grid_epochs, th) for _ in range(args.repeats)]
                mm = min(fits, key=per_epoch_ms)
                row.append(f"{per_epoch_ms(mm):9.2f} [{trials_per_epoch(mm):4.2f}]")
            print(f"{h:>6} {mm.n_params_:>4} " + " ".join(row))
        print(f"[{load()}]")

    for th in threads:
        print(f"\n[components] threads={th}, 3-15-1, N=18000, best ms per call")
        for name, ms in component_times(th).items():
            print(f"  {name:<28} {ms:7.3f}")


if __name__ == "__main__":
    main()
