"""The mutation check's mutants still apply: each snippet occurs exactly once in its file.

``make mutate`` refuses to run otherwise; this catches a refactor or reformat that moved a snippet
in CI, long before somebody runs the (slow) mutation check.
"""

import sys

from .stagehelp import ROOT


def test_every_mutant_snippet_occurs_once():
    sys.path.insert(0, str(ROOT / "tools"))
    try:
        import mutate
    finally:
        sys.path.remove(str(ROOT / "tools"))
    problems = []
    for m in mutate.MUTANTS:
        text = (ROOT / m.file).read_text()
        problems += [f"{m.id}: {old!r} x{text.count(old)}" for old, _ in m.edits if text.count(old) != 1]
        problems += [f"{m.id}: no test file {t}" for t in m.tests if not (ROOT / t.split("::")[0]).is_file()]
    assert problems == [] and len(mutate.MUTANTS) >= 30
