"""Compare two artifact trees: every .parquet/.json/.npz byte for byte.

usage: python tools/artifact_diff.py A B [-v]
A, B: two data (or reports) folders, e.g. of the same config before and after a refactor. Prints
'same' (with -v), 'DIFF', 'only in A' or 'only in B' per file, then a summary.
Files that differ byte for byte are compared again with the documented timing fields removed
(timing.json files; fit_time_s columns/keys; wall_time_s; decision_time, the cost stage's C times)
and reported 'same but timing' then.
"""

import hashlib
import json
import sys
from pathlib import Path


def files(root):
    root = Path(root)
    return {
        p.relative_to(root).as_posix(): p
        for p in root.rglob("*")
        if p.is_file() and p.suffix in (".parquet", ".json", ".npz") and "/.make/" not in p.as_posix()
    }


def sha(p):
    return hashlib.sha256(p.read_bytes()).hexdigest()


TIMING = {"fit_time_s", "wall_time_s", "fit_time_s_total", "decision_time"}  # = lineage.TIMING_KEYS


def strip(o):
    if isinstance(o, dict):
        return {k: strip(v) for k, v in o.items() if k.rsplit(".", 1)[-1] not in TIMING}
    if isinstance(o, list):
        return [strip(v) for v in o]
    return o


def normalised_equal(a, b):
    if a.name == "timing.json":
        return True
    if a.suffix == ".json":
        return strip(json.loads(a.read_text())) == strip(json.loads(b.read_text()))
    if a.suffix == ".parquet":
        import pandas as pd

        da, db = pd.read_parquet(a), pd.read_parquet(b)
        da = da.drop(columns=[c for c in TIMING if c in da.columns])
        db = db.drop(columns=[c for c in TIMING if c in db.columns])
        return da.equals(db)
    return False


def same_but_timing(a, b) -> bool:
    """Equal byte for byte, or once the documented timing fields are removed (tests/test_slurm.py
    compares a SLURM sweep's artifacts with joblib's through this)."""
    return sha(a) == sha(b) or normalised_equal(a, b)


def main(argv) -> int:
    A, B = files(argv[1]), files(argv[2])
    counts = {}
    for k in sorted(set(A) | set(B)):
        if k not in B:
            r = "only in A"
        elif k not in A:
            r = "only in B"
        elif sha(A[k]) == sha(B[k]):
            r = "same"
        elif normalised_equal(A[k], B[k]):
            r = "same but timing"
        else:
            r = "DIFF"
        counts[r] = counts.get(r, 0) + 1
        if r != "same" or "-v" in argv:
            print(f"{r:16s} {k}")
    print("summary:", ", ".join(f"{v} {k}" for k, v in sorted(counts.items())))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
