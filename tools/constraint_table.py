"""docs/robustness.md's constraint tables: every settings key, and every scalar field of a scenario or
bus file, declared with a constraint (boostnet.constraints), what it takes, and the values it
refuses, the same values tests/test_constraints.py checks are refused in one line.

usage: python tools/constraint_table.py                       # print the tables
       python tools/constraint_table.py --check docs/robustness.md
       python tools/constraint_table.py --write docs/robustness.md  # rewrite the page's tables

``--check``: exit 0 when each table under its heading is the declared one, 1 (with a unified diff)
when one is not, 2 when the page lacks a table.
"""

import difflib
import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from boostnet.dcbus import CONVERTER_FIELDS  # noqa: E402
from boostnet.pipeline.settings import declared_constraints  # noqa: E402
from boostnet.scenario import FIELDS  # noqa: E402


def _files():
    return [(f"scenario: {k}", c) for k, c in FIELDS.items()] + [
        (f"bus: converters[*].{k}", c) for k, c in CONVERTER_FIELDS.items()
    ]


#: (heading, the header row, the declarations) of each table.
TABLES = (
    (
        "## What each setting may be",
        "| key | takes | refused in one line (the tests' cases) |",
        declared_constraints,
    ),
    (
        "## What a scenario or bus file's fields may be",
        "| field | takes | refused in one line (the tests' cases) |",
        _files,
    ),
)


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


def render(header: str, entries) -> list[str]:
    lines = [header, "| --- | --- | --- |"]
    for key, c in entries():
        refused = ", ".join(f"`{show(v)}`" for v in c.bad_values())
        lines.append(f"| `{key}` | {c.allowed} | {refused} |")
    return lines


def page_table(text: str, heading: str) -> list[str] | None:
    lines = text.splitlines()
    if heading not in lines:
        return None
    i = lines.index(heading) + 1
    while i < len(lines) and not lines[i].startswith("|"):
        i += 1
    out = []
    while i < len(lines) and lines[i].startswith("|"):
        out.append(lines[i])
        i += 1
    return out or None


def _read(page: str) -> str | None:
    try:
        return Path(page).read_text(encoding="utf-8")
    except OSError as exc:
        print(f"error: {page}: {exc.strerror}", file=sys.stderr)
        return None


def check(page: str) -> int:
    text = _read(page)
    if text is None:
        return 2
    status = 0
    for heading, header, entries in TABLES:
        have, want = page_table(text, heading), render(header, entries)
        if have is None:
            print(f"error: {page} has no table under {heading!r}", file=sys.stderr)
            return 2
        if have == want:
            print(f"{page}: {heading[3:]!r} is current ({len(want) - 2} keys)")
            continue
        sys.stdout.writelines(
            difflib.unified_diff([x + "\n" for x in have], [x + "\n" for x in want], page, "declared")
        )
        status = 1
    return status


def write(page: str) -> int:
    """The page with each table replaced by the declared one (the rest of the page as it is)."""
    text = _read(page)
    if text is None:
        return 2
    for heading, header, entries in TABLES:
        have = page_table(text, heading)
        if have is None:
            print(f"error: {page} has no table under {heading!r}", file=sys.stderr)
            return 2
        lines = text.splitlines(keepends=True)
        start = lines.index(heading + "\n")
        start = next(i for i in range(start, len(lines)) if lines[i].rstrip("\n") == have[0])
        lines[start : start + len(have)] = [x + "\n" for x in render(header, entries)]
        text = "".join(lines)
    Path(page).write_text(text, encoding="utf-8")
    print(f"{page}: {len(TABLES)} tables written")
    return 0


def main(argv: list[str]) -> int:
    if len(argv) == 2 and argv[0] in ("--check", "--write"):
        return check(argv[1]) if argv[0] == "--check" else write(argv[1])
    if argv:
        print(__doc__, file=sys.stderr)
        return 2
    for heading, header, entries in TABLES:
        print("\n".join([heading, "", *render(header, entries), ""]))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
