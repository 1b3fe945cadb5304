"""CI: the report and its figures exist, and the report references only files that exist."""

import re
import sys
from pathlib import Path

reports = Path(sys.argv[1])
problems = []
for name in ("report.md", "report.html", "metrics.json"):
    if not (reports / name).is_file():
        problems.append(f"missing {name}")
md = (reports / "report.md").read_text() if (reports / "report.md").is_file() else ""
refs = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md)
if not refs:
    problems.append("report.md references no figure")
for ref in refs:
    if not (reports / ref).is_file():
        problems.append(f"report.md references {ref}, which does not exist")
html = (reports / "report.html").read_text() if (reports / "report.html").is_file() else ""
for src in re.findall(r'<img[^>]+src="([^"]+)"', html):
    if not src.startswith("data:image/"):
        problems.append(f"report.html loads an external image {src[:60]}")
if len(html.encode()) > 2_000_000:
    problems.append(f"report.html is {len(html.encode())} bytes (> 2 MB)")
figs = sorted(p.name for p in (reports / "figures").glob("*.png"))
if len(figs) < 5:
    problems.append(f"only {len(figs)} figures: {figs}")
for p in problems:
    print(f"check_report: {p}")
print(
    f"check_report: {len(refs)} figure references, {len(figs)} figures, html {len(html.encode()) / 1e6:.2f} MB"
    + ("" if problems else ", all present")
)
sys.exit(1 if problems else 0)
