"""How many start-ups does the long expert's network need? (issue 29; docs/long-expert.md)

Draws K episodes of the training scenario (each with its own random loads, one stream per K), cut
to ``duration`` seconds, keeps every ``stride``-th sample, splits 60/20 at random, fits BR networks
of the given sizes at the training budget (``models.br``, 1000 epochs) with restarts 0..R-1, and
runs every fit in closed loop on the validation scenarios of ``imitation.scenarios`` against the
expert, with the imitation margins (the search stage's closed-loop judge). Prints one line per fit:
validation accuracy, passed, worst margin use and the first failures.

    python -m bench.long_episodes K DURATION STRIDE SIZES RESTARTS
    python -m bench.long_episodes 8 0.375 2 8,10,12 5     # the run docs/long-expert.md cites

Runs behind docs/long-expert.md's "Why eight start-ups", with the code of 4c9f7cf (25 Dec 2026):
``8 0.375 1 4,6,8,10 3`` (h = 10 restart 0 passed), ``8 0.1875 1 4,6,8,10 3`` (none),
``16 0.375 2 4,6,8,10 3`` (h = 10 restart 0 passed) and ``8 0.375 2 8,10,12 5`` (1 of 5 at h = 10,
3 of 5 at h = 12). A single episode (``1 1.5 1 ...``) is the paper's data.
"""

from __future__ import annotations

import sys
import tempfile
import time
from dataclasses import asdict

import numpy as np
import pandas as pd


def main(argv: list[str]) -> int:
    if len(argv) != 5:
        print(__doc__, file=sys.stderr)
        return 2
    k, dur, stride = int(argv[0]), float(argv[1]), int(argv[2])
    sizes, restarts = [int(x) for x in argv[3].split(",")], int(argv[4])

    from boostnet.controllers import make_expert
    from boostnet.learning import search as grid
    from boostnet.pipeline import selection, settings
    from boostnet.pipeline.paths import ROOT, SCENARIO_DIR
    from boostnet.pipeline.simulate import samples_frame
    from boostnet.scenario import load_scenario
    from boostnet.simulation import simulate
    from boostnet.trial import compose

    st = settings.load(compose(["variant=long"], data_dir=tempfile.mkdtemp(prefix="long_episodes_")))
    plant = asdict(st.plant)
    eps = []
    for e in range(k):
        rng = np.random.default_rng([0, 77, e]) if k > 1 else np.random.default_rng(0)
        eps.append(
            load_scenario("train", SCENARIO_DIR, ROOT, rng=rng, default_vin_v=plant["vin_v"]).truncated(dur)
        )
    res = simulate(eps, make_expert(asdict(st.expert)), plant, seed=0)
    df = pd.concat([samples_frame(res, b).iloc[::stride] for b in range(k)], ignore_index=True)
    print(f"{len(df)} samples from {k} episodes of {dur} s, every {stride}", flush=True)
    perm = np.random.default_rng(0).permutation(len(df))
    n = len(df)
    parts = {"train": df.iloc[perm[: int(0.6 * n)]], "val": df.iloc[perm[int(0.6 * n) : int(0.8 * n)]]}
    feats = list(st.features)
    data = grid.load_split(parts, feats)
    scen = selection.validation_scenarios(st)
    expert = selection.expert_metrics(st, scen)
    params = {"br": grid.model_params(asdict(st.models), "br")}
    for h in sizes:
        t0 = time.perf_counter()
        rows = grid.run_fits(
            [("br", h, j) for j in range(restarts)], params, data, n_jobs=1, keep=True, desc=f"h={h}"
        )
        _, summ = selection.judge([r["_arrays"] for r in rows], feats, st, scen, expert)
        for r, (_, s) in zip(rows, summ.iterrows()):
            print(
                f"h={h} seed={r['seed']} val={r['val_accuracy']:.4f} passed={s.passed} use={s.worst_use:.2f} "
                f"n_failed={s.n_failed} | {s.failures[:160]}",
                flush=True,
            )
        print(f"h={h}: {time.perf_counter() - t0:.1f} s", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
