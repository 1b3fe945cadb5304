"""docs/robustness.md's "What each setting may be": every settings key declared with a constraint
(boostnet.constraints), what it takes, and the values it refuses, the same values
tests/test_constraints.py checks are refused in one line.

usage: python tools/constraint_table.py                       # print the table
       python tools/constraint_table.py --check docs/robustness.md
       python tools/constraint_table.py --write docs/robustness.md  # rewrite the page's table

``--check``: exit 0 when the table under the page's heading is the one the settings declare, 1
(with a unified diff) when it is not, 2 when the page has no such table.
"""

import difflib
import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from boostnet.pipeline.settings import declared_constraints  # noqa: E402

HEADING = "## What each setting may be"
HEADER = "| key | takes | refused in one line (the tests' cases) |"


def show(v) -> str:
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(show(x) for x in v) + "]"
    if v is None:
        return "null"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return repr(v)
    if isinstance(v, int) and abs(v) > 10**300:
        return "-10^400" if v < 0 else "10^400"
    if isinstance(v, float) and math.isnan(v):
        return "nan"
    if isinstance(v, float):
        return f"{v:g}"
    return str(v).replace("|", "\\|")


def render() -> list[str]:
    lines = [HEADER, "| --- | --- | --- |"]
    for key, c in declared_constraints():
        refused = ", ".join(f"`{show(v)}`" for v in c.bad_values())
        lines.append(f"| `{key}` | {c.allowed} | {refused} |")
    return lines


def page_table(text: str) -> list[str] | None:
    lines = text.splitlines()
    if HEADING not in lines:
        return None
    i = lines.index(HEADING) + 1
    while i < len(lines) and not lines[i].startswith("|"):
        i += 1
    out = []
    while i < len(lines) and lines[i].startswith("|"):
        out.append(lines[i])
        i += 1
    return out or None


def write(path: Path) -> int:
    """The page with its table replaced by the declared one (the rest of the page as it is)."""
    text = path.read_text(encoding="utf-8")
    have = page_table(text)
    if have is None:
        print(f"error: {path} has no table under {HEADING!r}", file=sys.stderr)
        return 2
    lines = text.splitlines(keepends=True)
    start = next(i for i, ln in enumerate(lines) if ln.rstrip("\n") == have[0])
    lines[start : start + len(have)] = [x + "\n" for x in render()]
    path.write_text("".join(lines), encoding="utf-8")
    print(f"{path}: {len(render()) - 2} keys")
    return 0


def main(argv: list[str]) -> int:
    if argv[:1] == ["--write"] and len(argv) == 2:
        return write(Path(argv[1]))
    if argv[:1] == ["--check"]:
        if len(argv) != 2:
            print(__doc__, file=sys.stderr)
            return 2
        try:
            have = page_table(Path(argv[1]).read_text(encoding="utf-8"))
        except OSError as exc:
            print(f"error: {argv[1]}: {exc.strerror}", file=sys.stderr)
            return 2
        if have is None:
            print(f"error: {argv[1]} has no table under {HEADING!r}", file=sys.stderr)
            return 2
        want = render()
        if have == want:
            print(f"{argv[1]}: the constraint table is current ({len(want) - 2} keys)")
            return 0
        sys.stdout.writelines(
            difflib.unified_diff([x + "\n" for x in have], [x + "\n" for x in want], argv[1], "settings")
        )
        return 1
    if argv:
        print(__doc__, file=sys.stderr)
        return 2
    print("\n".join(render()))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
