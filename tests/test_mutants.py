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
        for t in m.tests:
            path, _, name = t.partition("::")
            if not (ROOT / path).is_file():
                problems.append(f"{m.id}: no test file {path}")
            elif name and f"def {name.split('[')[0]}(" not in (ROOT / path).read_text():
                problems.append(f"{m.id}: no test {name} in {path}")
    assert problems == [] and len(mutate.MUTANTS) >= 30
