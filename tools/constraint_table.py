"""The docs' tables generated from the declarations in boostnet/pipeline/settings.py:
- docs/robustness.md: every settings key, and every scalar field of a scenario or bus file, declared
  with a constraint (boostnet.constraints), what it takes, and the values it refuses, the same
  values tests/test_constraints.py checks are refused in one line;
- docs/contract.md: the config keys of every settings section (section 4.1), with each field's note
  and each section's docstring as its meaning.

usage: python tools/constraint_table.py                       # print the tables
       python tools/constraint_table.py --check docs/robustness.md   # (or docs/contract.md)
       python tools/constraint_table.py --write docs/robustness.md   # rewrite the page's tables

``--check``: exit 0 when each table under its heading is the declared one, 1 (with a unified diff)
when one is not, 2 when the page lacks a table.
"""

import difflib
import math
import sys
from dataclasses import fields
from pathlib import Path
from typing import get_type_hints

import yaml

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from boostnet.constraints import Options  # noqa: E402
from boostnet.dcbus import CONVERTER_FIELDS  # noqa: E402
from boostnet.pipeline.paths import CONF_DIR  # noqa: E402
from boostnet.pipeline.settings import Settings, _section_type, declared_constraints  # noqa: E402
from boostnet.scenario import FIELDS  # noqa: E402


def _files():
    return [(f"scenario: {k}", c) for k, c in FIELDS.items()] + [
        (f"bus: converters[*].{k}", c) for k, c in CONVERTER_FIELDS.items()
    ]


def _section_doc(cls) -> str:
    doc = cls.__doc__ or ""
    if doc.startswith(cls.__name__ + "("):  # the dataclass's own signature: no docstring written
        raise SystemExit(f"error: boostnet.pipeline.settings.{cls.__name__} has no docstring (its meaning)")
    return " ".join(doc.split())


def _key_cell(f, default) -> str:
    note, check = f.metadata.get("note"), f.metadata.get("check")
    if note is None and isinstance(check, Options):
        note = ", ".join(f"`{c}`" + (" default" if c == default else "") for c in check.choices)
    return f"`{f.name}`" + (f" ({note})" if note else "")


def _section_rows(cls, path: str, defaults) -> list[str]:
    """One row for a section of keys (a nested section as ``name.{a, b}``); a section made only of
    sections (``models``, ``controllers``) gives one row per part. ``defaults``: conf/config.yaml's
    mapping of the section where it is written there (marks an option's default)."""
    hints = get_type_hints(cls)
    fs = [f for f in fields(cls) if not f.metadata.get("entries")]
    subs = {f.name: _section_type(hints[f.name]) for f in fs if "check" not in f.metadata}
    defaults = defaults if isinstance(defaults, dict) else {}
    if all(subs.get(f.name) for f in fs):
        return [r for f in fs for r in _section_rows(subs[f.name], f"{path}.{f.name}", defaults.get(f.name))]
    cells = [
        f"`{f.name}.{{{', '.join(g.name for g in fields(subs[f.name]))}}}`"
        if subs.get(f.name)
        else _key_cell(f, defaults.get(f.name))
        for f in fs
    ]
    return [f"| `{path}.*` | {', '.join(cells)} | {_section_doc(cls)} |"]


def contract_keys() -> list[str]:
    conf = yaml.safe_load((CONF_DIR / "config.yaml").read_text())
    hints = get_type_hints(Settings)
    lines = ["| section | keys | meaning |", "| --- | --- | --- |"]
    for f in fields(Settings):
        sub = _section_type(hints[f.name])
        if sub is not None and "check" not in f.metadata:
            lines += _section_rows(sub, f.name, conf.get(f.name))
    return lines


def _constraint_rows(header: str, entries):
    return lambda: render(header, entries)


#: page name -> (heading, the table's lines) of each table on it.
PAGES = {
    "robustness.md": (
        (
            "## What each setting may be",
            _constraint_rows(
                "| key | takes | refused in one line (the tests' cases) |", declared_constraints
            ),
        ),
        (
            "## What a scenario or bus file's fields may be",
            _constraint_rows("| field | takes | refused in one line (the tests' cases) |", _files),
        ),
    ),
    "contract.md": (("### 4.1 Section keys", contract_keys),),
}


def _tables(page: str):
    name = Path(page).name
    if name not in PAGES:
        print(f"error: {page}: no generated tables (known pages: {sorted(PAGES)})", file=sys.stderr)
        return None
    return PAGES[name]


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
    tables, text = _tables(page), _read(page)
    if tables is None or text is None:
        return 2
    status = 0
    for heading, table in tables:
        have, want = page_table(text, heading), table()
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
    tables, text = _tables(page), _read(page)
    if tables is None or text is None:
        return 2
    for heading, table in tables:
        have = page_table(text, heading)
        if have is None:
            print(f"error: {page} has no table under {heading!r}", file=sys.stderr)
            return 2
        lines = text.splitlines(keepends=True)
        start = lines.index(heading + "\n")
        start = next(i for i in range(start, len(lines)) if lines[i].rstrip("\n") == have[0])
        lines[start : start + len(have)] = [x + "\n" for x in table()]
        text = "".join(lines)
    Path(page).write_text(text, encoding="utf-8")
    print(f"{page}: {len(tables)} table{'s' if len(tables) > 1 else ''} written")
    return 0


def main(argv: list[str]) -> int:
    if len(argv) == 2 and argv[0] in ("--check", "--write"):
        return check(argv[1]) if argv[0] == "--check" else write(argv[1])
    if argv:
        print(__doc__, file=sys.stderr)
        return 2
    for tables in PAGES.values():
        for heading, table in tables:
            print("\n".join([heading, "", *table(), ""]))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
