"""Compare two artifact trees: every .parquet/.json/.npz byte for byte.

usage: python tools/artifact_diff.py A B [-v] [--config-record]
A, B: two data (or reports) folders, e.g. of the same config before and after a refactor. Prints
'same' (with -v), 'DIFF', 'only in A' or 'only in B' per file, then a summary.
Files that differ byte for byte are compared again with the documented timing fields removed
(timing.json files; fit_time_s columns/keys; wall_time_s; decision_time, the cost stage's C times)
and reported 'same but timing' then.
--config-record: a JSON file that still differs is compared once more without the config it records
(keys config, config_read, config_sha256, meta_sha256) and with every sha256 digest made equal (the hashes of
files that record it), reported 'same but config record': for two commits whose configs differ only
by keys that change no result (a key added with the old behaviour as its default).
"""

import hashlib
import json
import re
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


CONFIG_RECORD = {"config", "config_read", "config_sha256", "meta_sha256"}
SHA256 = re.compile(r"[0-9a-f]{64}")


def unrecorded(o):
    """``o`` without the config it records, every sha256 digest one placeholder."""
    if isinstance(o, dict):
        return {k: unrecorded(v) for k, v in o.items() if k not in CONFIG_RECORD}
    if isinstance(o, list):
        return [unrecorded(v) for v in o]
    return "<sha256>" if isinstance(o, str) and SHA256.fullmatch(o) else o


def same_but_config_record(a, b) -> bool:
    if a.suffix != ".json":
        return False
    return unrecorded(strip(json.loads(a.read_text()))) == unrecorded(strip(json.loads(b.read_text())))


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
    paths = [a for a in argv[1:] if not a.startswith("-")]
    flags = set(argv[1:]) - set(paths)
    if len(paths) != 2 or flags - {"-v", "--config-record"} or not all(Path(p).is_dir() for p in paths):
        print(__doc__, file=sys.stderr)
        return 2
    A, B = files(paths[0]), files(paths[1])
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
        elif "--config-record" in flags and same_but_config_record(A[k], B[k]):
            r = "same but config record"
        else:
            r = "DIFF"
        counts[r] = counts.get(r, 0) + 1
        if r != "same" or "-v" in flags:
            print(f"{r:16s} {k}")
    print("summary:", ", ".join(f"{v} {k}" for k, v in sorted(counts.items())))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
