"""The grid search's selection curve at two budgets, side by side.

usage: python tools/search_budget.py A B
A, B: two search folders (``<data>/search``) of the same split, e.g. the default 300-epoch search
and one at the training's budget (``search.epochs=null``: models.br.epochs with trainbr's own
stops). Prints, per hidden size, the mean validation accuracy of each model over the seeds at each
budget, then the size each search selected and what each search cost (search/timing.json).
"""

import json
import sys
from pathlib import Path

import pandas as pd


def main(argv) -> int:
    a, b = Path(argv[1]), Path(argv[2])
    ra, rb = pd.read_parquet(a / "results.parquet"), pd.read_parquet(b / "results.parquet")
    sa, sb = (json.loads((p / "selected.json").read_text()) for p in (a, b))
    ta, tb = (json.loads((p / "timing.json").read_text()) for p in (a, b))
    ba, bb = sa.get("budget", {}), sb.get("budget", {})
    models = sorted(set(ra.model) & set(rb.model))
    head = ["hidden"] + [f"{m} val % ({ba.get(m)} / {bb.get(m)})" for m in models]
    head += [f"br epochs run ({bb.get('br')})", "br stops"] if "br" in models else []
    print("| " + " | ".join(head) + " |")
    print("|" + " --- |" * len(head))
    for h in sorted(set(ra.hidden) & set(rb.hidden)):
        row = [str(h)]
        for m in models:
            x = ra[(ra.model == m) & (ra.hidden == h)].val_accuracy.mean()
            y = rb[(rb.model == m) & (rb.hidden == h)].val_accuracy.mean()
            row.append(f"{100 * x:.2f} / {100 * y:.2f}")
        if "br" in models:
            sub = rb[(rb.model == "br") & (rb.hidden == h)]
            row.append(f"{sub.epochs.mean():.0f}")
            row.append(", ".join(f"{k} {v}" for k, v in sub.stop_reason.value_counts().sort_index().items()))
        print("| " + " | ".join(row) + " |")
    print()
    print(
        f"selected: {sa['hidden']} ({sa.get('rule')}; best {sa.get('best_hidden')}) at {ba}, "
        f"{sb['hidden']} ({sb.get('rule')}; best {sb.get('best_hidden')}) at {bb}"
    )
    print(
        f"search wall time: {ta['wall_time_s']:.0f} s and {tb['wall_time_s']:.0f} s "
        f"({ta.get('fits')} / {tb.get('fits')} fits, n_jobs {ta.get('n_jobs')} / {tb.get('n_jobs')})"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
