"""The closed-loop selection over pipeline seeds: one row per data folder (docs/pipeline.md, "Choosing the
network in closed loop").

usage: python tools/seed_table.py DATA_DIR [DATA_DIR ...]   (each a full pipeline's data folder
with its report's claims.json at DATA_DIR/../reports/claims.json) -> a Markdown table on stdout.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from boostnet import imitation  # noqa: E402
from boostnet.scenario import PAPER_SCENARIOS  # noqa: E402


def row(d: Path) -> list[str]:
    sel = json.loads((d / "search" / "selected.json").read_text())
    tr = json.loads((d / "train" / "br" / "metrics.json").read_text())
    claims = json.loads((d.parent / "reports" / "claims.json").read_text())["claims"]
    like = next(c for c in claims if c["key"] == "like_mpc")
    m = pd.read_parquet(d / "evaluate" / "metrics.parquet")
    m = m[m["scenario"].isin(PAPER_SCENARIOS)]
    margins = (sel.get("config") or {}).get("imitation", {}).get("margins") or {}
    checks = imitation.compare(
        m[m.controller == "ann_br"].assign(candidate=0), m[m.controller == "mpc"], margins
    )

    def get(c, s, metric, g=0):
        v = m[(m.controller == c) & (m.scenario == s) & (m.metric == metric) & (m.segment == g)]["value"]
        return float(v.iloc[0]) if len(v) else float("nan")

    sse = checks[checks["check"] == "steady_state_error_v"]
    return [
        str(sel.get("config", {}).get("seed", "?")),
        str(tr["hidden"]),
        str(tr["seed"]),
        f"{100 * tr['test_accuracy']:.2f}",
        f"{1e3 * get('ann_br', 'paper_normal', 'settling_time_s'):.1f} / {1e3 * get('mpc', 'paper_normal', 'settling_time_s'):.1f}",
        f"{(sse['value'] - sse['expert']).abs().max():.3f}",
        f"{checks['use'].max():.2f}",
        f"{int((~checks['ok']).sum())} / {len(checks)}",
        like["verdict"],
    ]


def main(argv: list[str]) -> int:
    if not argv:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    head = [
        "seed",
        "hidden",
        "restart",
        "test acc (%)",
        "settling ANN / MPC (ms)",
        "max abs sse gap (V)",
        "margin use",
        "checks failed",
        "performs like the MPC",
    ]
    rows = [row(Path(a)) for a in argv]
    print("| " + " | ".join(head) + " |")
    print("| " + " | ".join("---" for _ in head) + " |")
    for r in rows:
        print("| " + " | ".join(r) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
