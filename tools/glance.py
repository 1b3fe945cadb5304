"""README's "Results at a glance": the report's claims table, rendered from ``reports/claims.json``.

usage: python tools/glance.py [reports/claims.json]
Prints the Markdown table (claim | paper | measured here | rule | verdict) from the same Claim
objects the report's verdicts come from, so README quotes no number the code did not produce.
"""

import json
import sys
from pathlib import Path


def cell(s: str) -> str:
    return str(s).replace("\n", " ").replace("|", "\\|")


def main(argv) -> int:
    path = Path(argv[1] if len(argv) > 1 else "reports/claims.json")
    claims = json.loads(path.read_text())["claims"]
    print("| claim | paper | measured here | rule | verdict |")
    print("| --- | --- | --- | --- | --- |")
    for c in claims:
        print(
            f"| {cell(c['claim'])} | {cell(c['paper'])} | {cell(c['measured'])} | {cell(c['criterion'])} | {cell(c['verdict'])} |"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
