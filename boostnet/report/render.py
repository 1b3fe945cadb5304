"""A tiny document model rendered twice: Markdown (figures as files) and self-contained HTML.

Inline markup in text: ``**bold**``, ``*em*``, ```code``` and backslash escapes (``\\*`` is a literal
``*``). Strings from data or config enter the text through :func:`md_text` / :func:`md_code`, which
escape that markup; both renderers also escape HTML and drop control characters in *every* text
themselves, so no string can add a tag, a line or a table cell (defence in depth). HTML embeds every
figure as a base64 PNG data URI and has no external references (no scripts, style sheets, fonts or
links off the page). Images of ``Raw`` blocks (bench.md) come only from regular PNG files inside
the report's folder (:func:`local_png`).
"""

from __future__ import annotations

import base64
import html as _html
import re
from dataclasses import dataclass, field
from pathlib import Path


def safe_file_name(name: str) -> str:
    """``name`` as a plain file name (letters, digits, ``_.-``; no leading dot), e.g. for a figure
    named after a scenario: no folder, no ``..``, nothing a Markdown link would break on."""
    s = re.sub(r"[^A-Za-z0-9_.-]", "_", str(name)).lstrip(".")
    return s or "_"


@dataclass
class Table:
    """A table as plain data (header + rows of strings); tables.py builds them (it imports this module)."""

    columns: list[str]
    rows: list[list[str]]
    align: list[str] = field(default_factory=list)  # "l" / "r" per column; default: first l, rest r
    caption: str = ""
    marks: list[str] = field(default_factory=list)  # per row: "" or a CSS class (e.g. "bad")

    def __post_init__(self):
        if not self.align:
            self.align = ["l"] + ["r"] * (len(self.columns) - 1)
        if not self.marks:
            self.marks = [""] * len(self.rows)


@dataclass
class Heading:
    level: int
    text: str
    anchor: str = ""


@dataclass
class Para:
    text: str


@dataclass
class Lead(Para):
    """The opening paragraph (the conclusion): a paragraph, set apart in HTML."""


@dataclass
class Bullets:
    items: list
    css: str = ""  # an HTML class ("verdicts"); letters only

    def __post_init__(self):
        if not re.fullmatch("[a-z]*", self.css):
            raise ValueError(f"Bullets.css must be lower-case letters, not {self.css!r}")


@dataclass
class Fig:
    name: str  # file name under figures/
    png: bytes
    caption: str
    number: int = 0
    path: str | None = None  # set for figures written by others (relative to the report); else figures/<name>
    external: bool = False

    def __post_init__(self):
        if not self.external:  # written as figures/<name>: a plain file name, whatever data it names
            self.name = safe_file_name(self.name)

    def href(self, fig_dir: str) -> str:
        return self.path or f"{fig_dir}/{self.name}"


@dataclass
class Tab:
    table: Table


@dataclass
class Toc:
    """Where the HTML's table of contents goes (the level-2 headings); without one it opens the page.
    Markdown has none (its viewers list the headings themselves)."""


@dataclass
class Raw:
    """Markdown from elsewhere (bench.md): headings demoted by ``demote``; images relative to base."""

    text: str
    base: Path | None = None
    demote: int = 2


# ---------------------------------------------------------------------------------------------
# Text from data: one line, markup escaped
# ---------------------------------------------------------------------------------------------
#: C0/C1 controls (\r, \n, \t included: every text of a block is one line), line/paragraph
#: separators and the byte-order mark; \x00 and \x01 are therefore free to mark tokens below.
_CONTROL = re.compile("[\x00-\x1f\x7f-\x9f\u2028\u2029\ufeff]")
#: the document model's inline tokens: a code span, or a backslash escape of ASCII punctuation
_TOKEN = re.compile(r"(`[^`]+`)|(\\[!-/:-@\[-`{-~])")
#: markup characters; "_" only where it could open or close emphasis (paper_normal stays as it is)
_DATA_MARKUP = re.compile(r"([\\`*\[\]|~<>&]|(?<![A-Za-z0-9])_|_(?![A-Za-z0-9]))")
_CODE_UNSAFE = re.compile(r"[\\|<>&]")  # inside a Markdown code span these cannot be escaped
_ENTITY = {"<": "&lt;", ">": "&gt;", "&": "&amp;"}
_MD_PLAIN = {"\\": "\\\\", "`": "\\`", "|": "\\|", "[": "\\[", "]": "\\]", **_ENTITY}


def clean(s) -> str:
    """``str(s)`` on one line: control characters become spaces."""
    return _CONTROL.sub(" ", str(s))


def md_text(s) -> str:
    """A string from data or config (a name, a description, free text) as literal text of a block:
    one line, every markup character escaped, so it shows as itself in Markdown and HTML."""
    return _DATA_MARKUP.sub(r"\\\1", clean(s))


def md_code(s) -> str:
    """A name as a code span where Markdown can show it verbatim; otherwise as escaped text."""
    s = clean(s)
    return f"`{s}`" if s.strip() and not _CODE_UNSAFE.search(s) and "`" not in s else md_text(s)


# ---------------------------------------------------------------------------------------------
# Markdown
# ---------------------------------------------------------------------------------------------
def _md_plain(s: str) -> str:
    return "".join(_MD_PLAIN.get(ch, ch) for ch in s)


def inline_md(text) -> str:
    """Block text -> Markdown: ``**``/``*`` emphasis and safe code spans kept; HTML, pipes, brackets
    and stray backticks escaped; control characters dropped. Whatever the text, the result is one line
    that holds no HTML and no unescaped ``|``."""
    text, out, pos = clean(text), [], 0
    for m in _TOKEN.finditer(text):
        out.append(_md_plain(text[pos : m.start()]))
        code, esc = m.groups()
        if code:
            out.append(code if not _CODE_UNSAFE.search(code) else _md_plain(code[1:-1]))
        else:
            out.append(_ENTITY.get(esc[1], esc))  # entities: some renderers ignore "\<"
        pos = m.end()
    out.append(_md_plain(text[pos:]))
    return "".join(out)


def _md_line(text) -> str:
    """inline_md for a paragraph or list item: a leading block marker (#, =, -, +, 1.) escaped."""
    s = inline_md(text).lstrip()
    m = re.match(r"^(\d+)([.)])", s)
    if m:
        return m.group(1) + "\\" + s[len(m.group(1)) :]
    return "\\" + s if re.match(r"^[#=+\-]", s) else s


def table_md(t: Table) -> str:
    out = []
    if t.caption:
        out.append(f"*{inline_md(t.caption)}*\n")
    out.append("| " + " | ".join(inline_md(c) for c in t.columns) + " |")
    out.append("|" + "|".join("---:" if a == "r" else ":---" for a in t.align) + "|")
    for r in t.rows:
        out.append("| " + " | ".join(inline_md(c) for c in r) + " |")
    return "\n".join(out)


_IMG = re.compile(r"!\[([^\]]*)\]\(([^)\s]+)\)")
_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_SCHEME = re.compile(r"^([A-Za-z][A-Za-z0-9+.-]*:|//)")


def local_png(base: Path | None, ref: str) -> tuple[Path | None, str]:
    """(the file, "") when ``ref`` names a regular PNG file whose real path (symlinks followed) lies
    inside ``base``; else (None, why). bench.md is free text: it must not pull in other files."""
    if base is None:
        return None, "no reports folder"
    if _SCHEME.match(ref):
        return None, "not a local file"
    root = Path(base).resolve()
    try:
        p = (root / ref).resolve(strict=True)
    except (OSError, RuntimeError):  # missing, or a symlink loop
        return None, "not found"
    if not p.is_relative_to(root):
        return None, "outside reports_dir"
    if not p.is_file():
        return None, "not a regular file"
    try:
        with open(p, "rb") as fh:
            head = fh.read(len(_PNG_SIGNATURE))
    except OSError:
        return None, "not readable"
    return (p, "") if head == _PNG_SIGNATURE else (None, "not a PNG file")


def _raw_lines(r: Raw):
    for line in r.text.splitlines():
        m = re.match(r"^(#{1,6})\s+(.*)$", line)
        if m:
            yield "#" * min(6, len(m.group(1)) + r.demote) + " " + m.group(2)
        else:
            yield line


def raw_images(r: Raw, figures_present: set[str] = frozenset()) -> list[tuple[str, str, bytes | None, str]]:
    """[(alt, ref, png bytes or None, why not)] for every image that ``r`` references."""
    out = []
    for line in r.text.splitlines():
        for m in _IMG.finditer(line):
            alt, ref = m.group(1), m.group(2)
            if ref in figures_present:
                out.append((alt, ref, None, ""))
                continue
            p, why = local_png(r.base, ref)
            out.append((alt, ref, p.read_bytes() if p else None, why))
    return out


def dropped_note(alt: str, ref: str, why: str) -> str:
    return f"(image {alt or 'figure'}: {ref} dropped, {why})"


_RAW_TOKEN = re.compile(r"(!\[[^\]]*\]\([^)\s]+\))|(`[^`]+`)|(\\[!-/:-@\[-`{-~])")
_LINK = re.compile(r"\[([^\]]*)\]\(([^)\s]*)\)")


def _raw_plain(s: str) -> str:
    s = "".join(_ENTITY.get(ch, ch) for ch in s)
    # links only to the web or inside the page ("javascript:" and the like lose their brackets)
    return _LINK.sub(
        lambda m: (
            m.group(0)
            if re.match(r"^(https?:|#|$)", m.group(2)) or not _SCHEME.match(m.group(2))
            else "\\[" + m.group(1) + "\\](" + m.group(2) + ")"
        ),
        s,
    )


def raw_md(r: Raw, figures_present: set[str]) -> str:
    """bench.md as Markdown: its markup kept, HTML escaped (code spans with <, >, & become text), and
    images only from :func:`local_png` (others replaced by a visible note)."""

    def img(m):
        alt, ref = re.match(r"!\[([^\]]*)\]\(([^)\s]+)\)", m).groups()
        if ref in figures_present:
            return m
        p, why = local_png(r.base, ref)
        if p is None:
            return _md_plain(dropped_note(alt, ref, why))
        rel = p.relative_to(Path(r.base).resolve()).as_posix()
        return f"![{_raw_plain(alt)}]({_raw_plain(rel)})"

    def line_md(line: str) -> str:
        line = clean(line)
        if re.match(r"^\s*\[[^\]]*\]:", line):  # a link reference definition: shown as text
            line = "\\" + line.lstrip()
        out, pos = [], 0
        for m in _RAW_TOKEN.finditer(line):
            out.append(_raw_plain(line[pos : m.start()]))
            image, code, esc = m.groups()
            if image:
                out.append(img(image))
            elif code:
                out.append(code if not re.search(r"[<>&]", code) else _md_plain(code[1:-1]))
            else:
                out.append(_ENTITY.get(esc[1], esc))
            pos = m.end()
        out.append(_raw_plain(line[pos:]))
        return "".join(out)

    return "\n".join(line_md(line) for line in _raw_lines(r))


def to_markdown(blocks, title: str, fig_dir: str = "figures") -> str:
    out = [f"# {inline_md(title)}", ""]
    names = {b.href(fig_dir) for b in blocks if isinstance(b, Fig)}
    for b in blocks:
        if isinstance(b, Heading):
            out += ["#" * b.level + " " + inline_md(b.text), ""]
        elif isinstance(b, Para):
            out += [_md_line(b.text), ""]
        elif isinstance(b, Bullets):
            out += [f"- {_md_line(x)}" for x in b.items] + [""]
        elif isinstance(b, Fig):
            out += [
                f"![Figure {b.number}]({_md_plain(clean(b.href(fig_dir)))})",
                "",
                f"*Figure {b.number}: {inline_md(b.caption)}*",
                "",
            ]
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
nav ol { columns: 2; font-size: .92em; list-style: none; padding-left: 1.2em; }
p.lead { font-size: 1.06em; border-left: 4px solid #4a7ab5; padding: .3em .8em; background: #f5f8fc; }
ul.verdicts { font-size: .92em; margin-top: .2em; }
"""


def inline_html(text) -> str:
    """Block text -> HTML: everything escaped, then ``**``, ``*`` and code spans turned into tags.
    Code spans and backslash escapes are set aside first (as \\x00n\\x01, which :func:`clean` makes
    free), so markup characters inside them stay literal."""
    held: list[str] = []

    def hold(m):
        code, esc = m.groups()
        held.append(
            "<code>" + _html.escape(code[1:-1], quote=False) + "</code>"
            if code
            else _html.escape(esc[1], quote=False)
        )
        return f"\x00{len(held) - 1}\x01"

    s = _html.escape(_TOKEN.sub(hold, clean(text)), quote=False)
    s = re.sub(r"\*\*([^*]+)\*\*", r"<strong>\1</strong>", s)
    s = re.sub(r"(?<![*\w])\*([^*]+)\*(?![*\w])", r"<em>\1</em>", s)
    return re.sub("\x00(\\d+)\x01", lambda m: held[int(m.group(1))], s)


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


def raw_html(r: Raw, embedded: dict[str, bytes]) -> str:  # noqa: C901 (tools/complexity.txt)
    """Markdown subset (headings, tables, lists, code fences, images, paragraphs) -> HTML."""
    lines = list(_raw_lines(r))
    out, para, j = [], [], 0

    def img(m):
        alt, path = m.group(1), m.group(2)
        data, why = embedded.get(path), "not found"
        if data is None:
            p, why = local_png(r.base, path)
            data = p.read_bytes() if p else None
        if data is None:
            return _html.escape(dropped_note(alt, path, why))
        return f'<img src="{data_uri(data)}" alt="{_html.escape(alt)}">'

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
    nav = (
        "<nav><ol>"
        + "".join(f'<li><a href="#{b.anchor}">{inline_html(b.text)}</a></li>' for b in toc)
        + "</ol></nav>"
    )
    if toc and not any(isinstance(b, Toc) for b in blocks):
        out.append(nav)
    for b in blocks:
        if isinstance(b, Toc):
            if toc:
                out.append(nav)
        elif isinstance(b, Lead):
            out.append(f'<p class="lead">{inline_html(b.text)}</p>')
        elif isinstance(b, Heading):
            anchor = f' id="{b.anchor}"' if b.anchor else ""
            out.append(f"<h{b.level}{anchor}>{inline_html(b.text)}</h{b.level}>")
        elif isinstance(b, Para):
            out.append(f"<p>{inline_html(b.text)}</p>")
        elif isinstance(b, Bullets):
            cls = f' class="{b.css}"' if b.css else ""
            out.append(f"<ul{cls}>" + "".join(f"<li>{inline_html(x)}</li>" for x in b.items) + "</ul>")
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
