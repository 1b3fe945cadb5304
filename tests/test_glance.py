"""tools/glance.py --check: README's glance table against the claims.json it quotes (issue 28,
item 9: README's numbers were stale, rendered at an earlier commit, and nothing said so)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CLAIMS = [
    {"claim": "No transient | when the load is disconnected", "paper": "no transient", "measured": "0.67 %",
     "criterion": "≤ 1.0 % of Vref", "verdict": "reproduced"},
    {"claim": "Reaches Vref in ≈ 20 ms", "paper": "≈ 20 ms", "measured": "171.2 ms (ann_br)",
     "criterion": "|t − 20 ms| ≤ 10 ms", "verdict": "not reproduced"},
]  # fmt: skip
TABLE = [
    "| claim | paper | measured here | rule | verdict |",
    "| --- | --- | --- | --- | --- |",
    "| No transient \\| when the load is disconnected | no transient | 0.67 % | ≤ 1.0 % of Vref | reproduced |",
    "| Reaches Vref in ≈ 20 ms | ≈ 20 ms | 171.2 ms (ann_br) | \\|t − 20 ms\\| ≤ 10 ms | not reproduced |",
]


def glance(*args):
    return subprocess.run(
        [sys.executable, str(ROOT / "tools" / "glance.py"), *map(str, args)], capture_output=True, text=True
    )


def files(tmp_path, rows):
    claims = tmp_path / "claims.json"
    claims.write_text(json.dumps({"claims": CLAIMS}))
    readme = tmp_path / "README.md"
    readme.write_text(
        "# x\n\n## Results at a glance\n\nFrom make all:\n\n" + "\n".join(rows) + "\n\nMore text.\n"
    )
    return readme, claims


def test_render_is_the_table(tmp_path):
    _, claims = files(tmp_path, TABLE)
    r = glance(claims)
    assert r.returncode == 0 and r.stdout.splitlines() == TABLE


def test_check_passes_on_the_same_numbers_and_fails_on_stale_ones(tmp_path):
    readme, claims = files(tmp_path, TABLE)
    r = glance("--check", readme, claims)
    assert r.returncode == 0, r.stdout + r.stderr
    stale = [*TABLE[:3], TABLE[3].replace("171.2 ms", "160.1 ms")]  # README rendered at an earlier commit
    readme, claims = files(tmp_path, stale)
    r = glance("--check", readme, claims)
    assert r.returncode == 1
    out = r.stdout.splitlines()
    assert "differs" in out[0]
    assert f"-{stale[3]}" in out and f"+{TABLE[3]}" in out
    # a missing row is a difference too
    readme, claims = files(tmp_path, TABLE[:3])
    assert glance("--check", readme, claims).returncode == 1


def test_check_without_a_table_or_a_file_is_refused(tmp_path):
    readme, claims = files(tmp_path, TABLE)
    readme.write_text("# x\n\n## Results at a glance\n\nno table\n\n## Next\n\n" + "\n".join(TABLE) + "\n")
    r = glance("--check", readme, claims)
    assert r.returncode == 2 and "has no table" in r.stderr
    r = glance("--check", readme, tmp_path / "none.json")
    assert r.returncode == 2 and r.stderr.startswith("error:")


def test_the_full_scale_bench_run_checks_readme(tmp_path):
    """make bench's full-scale pipeline run compares README with the claims.json it just made."""
    from bench.bench_pipeline import glance_check

    _, claims = files(tmp_path, TABLE)
    got = glance_check(claims)
    assert got["rc"] == 1 and "README.md: the glance table differs" in got["lines"][0]
