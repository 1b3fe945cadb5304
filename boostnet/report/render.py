"""A tiny document model rendered twice: Markdown (figures as files) and self-contained HTML.

Inline markup in text: ``**bold**`` and ```code```. HTML embeds every figure as a base64 PNG data
URI and has no external references (no scripts, style sheets, fonts or links off the page).
"""

from __future__ import annotations

import base64
import html as _html
import re
from dataclasses import dataclass
from pathlib import Path

from .tables import Table


@dataclass
class Heading:
    level: int
    text: str
    anchor: str = ""


@dataclass
class Para:
    text: str


@dataclass
class Bullets:
    items: list


@dataclass
class Fig:
    name: str  # file name under figures/
    png: bytes
    caption: str
    number: int = 0
    path: str | None = None  # set for figures written by others (relative to the report); else figures/<name>
    external: bool = False

    def href(self, fig_dir: str) -> str:
        return self.path or f"{fig_dir}/{self.name}"


@dataclass
class Tab:
    table: Table


@dataclass
class Raw:
    """Markdown from elsewhere (bench.md): headings demoted by ``demote``; images relative to base."""

    text: str
    base: Path | None = None
    demote: int = 2


# ---------------------------------------------------------------------------------------------
# Markdown
# ---------------------------------------------------------------------------------------------
def _md_cell(s: str) -> str:
    return str(s).replace("|", "\\|").replace("\n", " ")


def table_md(t: Table) -> str:
    out = []
    if t.caption:
        out.append(f"*{t.caption}*\n")
    out.append("| " + " | ".join(_md_cell(c) for c in t.columns) + " |")
    out.append("|" + "|".join("---:" if a == "r" else ":---" for a in t.align) + "|")
    for r in t.rows:
        out.append("| " + " | ".join(_md_cell(c) for c in r) + " |")
    return "\n".join(out)


_IMG = re.compile(r"!\[([^\]]*)\]\(([^)\s]+)\)")


def _raw_lines(r: Raw):
    for line in r.text.splitlines():
        m = re.match(r"^(#{1,6})\s+(.*)$", line)
        if m:
            yield "#" * min(6, len(m.group(1)) + r.demote) + " " + m.group(2)
        else:
            yield line


def raw_md(r: Raw, figures_present: set[str]) -> str:
    def img(m):
        path = m.group(2)
        ok = r.base is not None and (r.base / path).is_file() and not re.match(r"^[a-z]+:", path)
        return (
            m.group(0) if ok or path in figures_present else f"({m.group(1) or 'figure'}: {path} not found)"
        )

    return "\n".join(_IMG.sub(img, line) for line in _raw_lines(r))


def to_markdown(blocks, title: str, fig_dir: str = "figures") -> str:
    out = [f"# {title}", ""]
    names = {b.href(fig_dir) for b in blocks if isinstance(b, Fig)}
    for b in blocks:
        if isinstance(b, Heading):
            out += ["#" * b.level + " " + b.text, ""]
        elif isinstance(b, Para):
            out += [b.text, ""]
        elif isinstance(b, Bullets):
            out += [f"- {x}" for x in b.items] + [""]
        elif isinstance(b, Fig):
            out += [f"![Figure {b.number}]({b.href(fig_dir)})", "", f"*Figure {b.number}: {b.caption}*", ""]
        elif isinstance(b, Tab):
            out += [table_md(b.table), ""]
        elif isinstance(b, Raw):
            out += [raw_md(b, names), ""]
    return "\n".join(out).rstrip() + "\n"


# ---------------------------------------------------------------------------------------------
# HTML
# ---------------------------------------------------------------------------------------------
CSS = """
body { font-family: -apple-system, "Segoe UI", Helvetica, Arial, sans-serif; max-width: 1180px; margin: 2em auto;
       padding: 0 1.2em; color: #1d1d1d; line-height: 1.45; }
h1 { font-size: 1.7em; border-bottom: 2px solid #ccc; padding-bottom: .2em; }
h2 { font-size: 1.35em; border-bottom: 1px solid #ddd; padding-bottom: .15em; margin-top: 1.8em; }
h3 { font-size: 1.12em; margin-top: 1.4em; }
table { border-collapse: collapse; margin: .6em 0 1.2em; font-size: .86em; }
th, td { border: 1px solid #ccc; padding: .25em .5em; vertical-align: top; }
th { background: #f0f3f7; }
td.r { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
tr.ok td { background: #eef8ec; } tr.warn td { background: #fdf6e3; } tr.bad td { background: #fbeceb; }
tr.hl td { background: #eaf2fb; font-weight: 600; }
caption { caption-side: top; text-align: left; font-style: italic; padding-bottom: .3em; color: #444; }
figure { margin: 1em 0 1.6em; } figure img { max-width: 100%; height: auto; border: 1px solid #eee; }
figcaption { font-size: .9em; color: #333; margin-top: .3em; }
code { background: #f4f4f4; padding: 0 .2em; border-radius: 3px; }
pre { background: #f6f6f6; padding: .6em; overflow-x: auto; }
nav ol { columns: 2; font-size: .92em; }
"""


def inline_html(text: str) -> str:
    s = _html.escape(str(text), quote=False)
    s = re.sub(r"`([^`]+)`", r"<code>\1</code>", s)
    s = re.sub(r"\*\*([^*]+)\*\*", r"<strong>\1</strong>", s)
    s = re.sub(r"(?<![*\w])\*([^*]+)\*(?![*\w])", r"<em>\1</em>", s)
    return s


def data_uri(png: bytes) -> str:
    return "data:image/png;base64," + base64.b64encode(png).decode("ascii")


def table_html(t: Table) -> str:
    out = ["<table>"]
    if t.caption:
        out.append(f"<caption>{inline_html(t.caption)}</caption>")
    out.append(
        "<thead><tr>" + "".join(f"<th>{inline_html(c)}</th>" for c in t.columns) + "</tr></thead><tbody>"
    )
    for r, mark in zip(t.rows, t.marks):
        cls = f' class="{mark}"' if mark else ""
        cells = "".join(f'<td class="{a}">{inline_html(c)}</td>' for c, a in zip(r, t.align))
        out.append(f"<tr{cls}>{cells}</tr>")
    out.append("</tbody></table>")
    return "\n".join(out)


def _md_table_html(lines: list[str]) -> str:
    def cells(line):
        line = line.strip().strip("|")
        return [c.strip().replace("\\|", "|") for c in re.split(r"(?<!\\)\|", line)]

    head = cells(lines[0])
    body = (
        [cells(x) for x in lines[2:]]
        if len(lines) > 1 and re.match(r"^\s*\|?[\s:|-]+\|?\s*$", lines[1])
        else [cells(x) for x in lines[1:]]
    )
    return table_html(Table(head, body, ["l"] * len(head)))


def raw_html(r: Raw, embedded: dict[str, bytes]) -> str:
    """Markdown subset (headings, tables, lists, code fences, images, paragraphs) -> HTML."""
    lines = list(_raw_lines(r))
    out, para, j = [], [], 0

    def img(m):
        path = m.group(2)
        data = embedded.get(path)
        if (
            data is None
            and r.base is not None
            and not re.match(r"^[a-z]+:", path)
            and (r.base / path).is_file()
        ):
            data = (r.base / path).read_bytes()
        if data is None or not path.lower().endswith(".png"):
            return _html.escape(f"({m.group(1) or 'figure'}: {path} not embedded)")
        return f'<img src="{data_uri(data)}" alt="{_html.escape(m.group(1))}">'

    def inl(text):
        parts, pos = [], 0
        for m in _IMG.finditer(text):
            parts.append(inline_html(text[pos : m.start()]))
            parts.append(img(m))
            pos = m.end()
        parts.append(inline_html(text[pos:]))
        return "".join(parts)

    def flush():
        if para:
            out.append("<p>" + inl(" ".join(para)) + "</p>")
            para.clear()

    while j < len(lines):
        line = lines[j]
        if line.startswith("```"):
            flush()
            k = j + 1
            while k < len(lines) and not lines[k].startswith("```"):
                k += 1
            out.append("<pre>" + _html.escape("\n".join(lines[j + 1 : k])) + "</pre>")
            j = k + 1
            continue
        m = re.match(r"^(#{1,6})\s+(.*)$", line)
        if m:
            flush()
            n = len(m.group(1))
            out.append(f"<h{n}>{inl(m.group(2))}</h{n}>")
        elif line.lstrip().startswith("|"):
            flush()
            k = j
            while k < len(lines) and lines[k].lstrip().startswith("|"):
                k += 1
            out.append(_md_table_html(lines[j:k]))
            j = k
            continue
        elif re.match(r"^\s*[-*]\s+", line):
            flush()
            k, items = j, []
            while k < len(lines) and re.match(r"^\s*[-*]\s+", lines[k]):
                items.append(re.sub(r"^\s*[-*]\s+", "", lines[k]))
                k += 1
            out.append("<ul>" + "".join(f"<li>{inl(x)}</li>" for x in items) + "</ul>")
            j = k
            continue
        elif not line.strip():
            flush()
        else:
            para.append(line.strip())
        j += 1
    flush()
    return "\n".join(out)


def to_html(blocks, title: str, fig_dir: str = "figures") -> str:
    embedded = {b.href(fig_dir): b.png for b in blocks if isinstance(b, Fig)}
    toc = [b for b in blocks if isinstance(b, Heading) and b.level == 2]
    out = [
        "<!DOCTYPE html>",
        '<html lang="en">',
        "<head>",
        '<meta charset="utf-8">',
        f"<title>{_html.escape(title)}</title>",
        f"<style>{CSS}</style>",
        "</head>",
        "<body>",
        f"<h1>{inline_html(title)}</h1>",
    ]
    if toc:
        out.append(
            "<nav><ol>"
            + "".join(f'<li><a href="#{b.anchor}">{inline_html(b.text)}</a></li>' for b in toc)
            + "</ol></nav>"
        )
    for b in blocks:
        if isinstance(b, Heading):
            anchor = f' id="{b.anchor}"' if b.anchor else ""
            out.append(f"<h{b.level}{anchor}>{inline_html(b.text)}</h{b.level}>")
        elif isinstance(b, Para):
            out.append(f"<p>{inline_html(b.text)}</p>")
        elif isinstance(b, Bullets):
            out.append("<ul>" + "".join(f"<li>{inline_html(x)}</li>" for x in b.items) + "</ul>")
        elif isinstance(b, Fig):
            out.append(
                f'<figure><img src="{data_uri(b.png)}" alt="Figure {b.number}">'
                f"<figcaption><strong>Figure {b.number}.</strong> {inline_html(b.caption)}</figcaption></figure>"
            )
        elif isinstance(b, Tab):
            out.append(table_html(b.table))
        elif isinstance(b, Raw):
            out.append(raw_html(b, embedded))
    out += ["</body>", "</html>"]
    return "\n".join(out) + "\n"
