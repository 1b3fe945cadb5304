"""tools/artifact_diff.py, the before/after comparison of artifact trees: timing fields and, on
request, the recorded config are set aside; a result that differs is still a DIFF."""

from __future__ import annotations

import json
import subprocess
import sys

from .stagehelp import ROOT

TOOL = str(ROOT / "tools" / "artifact_diff.py")


def _tree(root, value, extra_key):
    root.mkdir()
    meta = {
        "rows": value,
        "config": {"simulate": {"scenario": "train", **extra_key}},
        "wall_time_s": value * 0.1,
    }
    meta["config_sha256"] = ("a" if extra_key else "b") * 64
    (root / "meta.json").write_text(json.dumps(meta))
    (root / "same.json").write_text(json.dumps({"x": 1}))
    return root


def _run(*args):
    return subprocess.run([sys.executable, TOOL, *map(str, args)], capture_output=True, text=True)


def test_a_config_record_is_set_aside_only_on_request_and_a_result_change_stays_a_diff(tmp_path):
    a = _tree(tmp_path / "a", 10, {})
    b = _tree(tmp_path / "b", 10, {"episodes": 1})  # a key added, its default the old behaviour
    c = _tree(tmp_path / "c", 11, {"episodes": 1})  # ... and a result that changed
    r = _run(a, b)
    assert r.returncode == 0 and "DIFF             meta.json" in r.stdout, r.stdout
    r = _run(a, b, "--config-record")
    assert "same but config record meta.json" in r.stdout and "DIFF" not in r.stdout, r.stdout
    assert r.stdout.strip().endswith("summary: 1 same, 1 same but config record")
    r = _run(a, c, "--config-record")
    assert "DIFF             meta.json" in r.stdout, r.stdout


def test_bad_arguments_print_the_usage_and_exit_2(tmp_path):
    for args in ([], ["--help"], [tmp_path, tmp_path / "missing"], [tmp_path, tmp_path, "--nope"]):
        r = _run(*args)
        assert r.returncode == 2 and "usage:" in r.stderr and "Traceback" not in r.stderr, (args, r.stderr)
