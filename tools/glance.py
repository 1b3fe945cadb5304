"""README's "Results at a glance": the report's claims table, rendered from ``reports/claims.json``.

usage: python tools/glance.py [reports/claims.json]
       python tools/glance.py --check README.md [reports/claims.json]

Prints the Markdown table (claim | paper | measured here | rule | verdict) from the same Claim
objects the report's verdicts come from, so README quotes no number the code did not produce.

``--check``: compare the table under README's "## Results at a glance" heading with the one
``claims.json`` renders, row by row; exit 0 when they are the same, 1 (with a unified diff of the
rows on stdout) when they differ, 2 when README has no such table or a file cannot be read. Run it
before any README edit that quotes results; ``make bench``'s full-scale pipeline run runs it on its
own ``claims.json``.
"""

import difflib
import json
import sys
from pathlib import Path

HEADING = "## Results at a glance"
HEADER = "| claim | paper | measured here | rule | verdict |"


def cell(s: str) -> str:
    return str(s).replace("\n", " ").replace("|", "\\|")


def render(claims: list[dict]) -> list[str]:
    """The table's lines (header, rule, one row per claim)."""
    lines = [HEADER, "| --- | --- | --- | --- | --- |"]
    for c in claims:
        lines.append(
            f"| {cell(c['claim'])} | {cell(c['paper'])} | {cell(c['measured'])} | {cell(c['criterion'])} | {cell(c['verdict'])} |"
        )
    return lines


def readme_table(text: str) -> list[str] | None:
    """The table lines under README's glance heading (None when there is none)."""
    lines = text.splitlines()
    try:
        start = lines.index(HEADING)
    except ValueError:
        return None
    for i in range(start + 1, len(lines)):
        if lines[i].startswith("## "):
            return None
        if lines[i].strip() == HEADER:
            out = []
            for ln in lines[i:]:
                if not ln.startswith("|"):
                    break
                out.append(ln.rstrip())
            return out
    return None


def check(readme: Path, claims_path: Path) -> tuple[int, list[str]]:
    """(exit status, message lines) of the comparison."""
    try:
        text = readme.read_text()
        claims = json.loads(claims_path.read_text())["claims"]
    except (OSError, ValueError, KeyError) as exc:
        return 2, [f"error: {exc}"]
    have = readme_table(text)
    if have is None:
        return 2, [f"error: {readme} has no table under {HEADING!r} starting {HEADER!r}"]
    want = render(claims)
    if have == want:
        return 0, [f"{readme}: the glance table matches {claims_path} ({len(want) - 2} claims)"]
    diff = difflib.unified_diff(have, want, f"{readme} (glance table)", str(claims_path), lineterm="", n=0)
    return 1, [f"{readme}: the glance table differs from {claims_path}:", *diff]


def main(argv) -> int:
    args = list(argv[1:])
    if args and args[0] == "--check":
        if len(args) not in (2, 3):
            print("usage: python tools/glance.py --check README.md [reports/claims.json]", file=sys.stderr)
            return 2
        rc, lines = check(Path(args[1]), Path(args[2] if len(args) == 3 else "reports/claims.json"))
        print("\n".join(lines), file=sys.stderr if rc == 2 else sys.stdout)
        return rc
    path = Path(args[0] if args else "reports/claims.json")
    claims = json.loads(path.read_text())["claims"]
    print("\n".join(render(claims)))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
