"""Run the code blocks of README.md and docs/*.md that are commands, in a project folder with data.

    python tools/doc_blocks.py --project DIR [--data-args "scale=ci ..."] [--list] [--only PAGE]

A fenced ``bash`` block is split into its commands (continuation lines and multi-line quotes
joined); a ``python`` block runs as a script. Both run in ``--project`` (a copy of the repository
that holds ``data/``, as a make all leaves it; CI passes the suite's ci-scale project), in page
order, with this interpreter's folder first on PATH (``python`` is this one) and ``make`` told
not to install (``-o .venv/.installed PY=<this python>``).

What a page asks of its reader is done the same way:
- ``python -m stages.<stage> ...`` gets ``--data-args`` (the overrides the data was made with:
  "scale= as your data was made", as README says) unless it sets that key itself;
- an HTML comment right above a block, invisible on the site, says what else it is:
  ``<!-- doc-blocks: file PATH -->`` (save it as PATH in the project: a module or config file the
  next blocks use), ``<!-- doc-blocks: excerpt PATH -->`` (its lines must appear in PATH, in that
  order), ``<!-- doc-blocks: needs MODULE -->`` (skipped, with the reason, where MODULE cannot be
  imported, unless BOOSTNET_REQUIRE_PEERS=1 as in CI) or ``<!-- doc-blocks: skip REASON -->``.

Commands that make the whole pipeline or the suite are not run here, each with its reason
(SKIPPED: CI runs them itself, or they run at full scale). Every other block runs; the first
failure ends the run with exit 1 and the command's output. A summary line counts what ran and
what was skipped, and ``--list`` prints every block's fate without running anything.
"""

from __future__ import annotations

import argparse
import os
import re
import shlex
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAGES = ("README.md", "docs")
FENCE = re.compile(r"^```(\w*)\s*$")
DIRECTIVE = re.compile(r"^<!--\s*doc-blocks:\s*(file|excerpt|skip|needs)\s+(.+?)\s*-->\s*$")
LANGS = {"bash": "bash", "sh": "bash", "python": "python"}

#: (pattern on a command, why it is not run here)
SKIPPED = (
    (
        re.compile(r"^make (all|test)\s*(#.*)?$"),
        "the whole pipeline at full scale or the suite: CI runs make test",
    ),
    (re.compile(r"^make all ARGS=\"scale=ci\""), "CI's suite runs this make all (tests/test_engines.py)"),
    (
        re.compile(r"^(PYTHONPATH=\S+ )?make all ARGS="),
        "the whole pipeline again with other settings: its stages run in the blocks beside it",
    ),
    (
        re.compile(r"^make (long|bench|sweep|general|slurm|dvc|embedded|mutate)\b"),
        "minutes to hours: run by hand",
    ),
)


@dataclass
class Block:
    page: str
    line: int
    lang: str
    text: str
    directive: tuple[str, str] | None = None
    commands: list[str] = field(default_factory=list)


def pages(root: Path) -> list[Path]:
    out = [root / "README.md"]
    out += sorted((root / "docs").glob("*.md"))
    return [p for p in out if p.is_file()]


def blocks_of(path: Path, root: Path) -> list[Block]:
    lines = path.read_text(encoding="utf-8").splitlines()
    out, i = [], 0
    while i < len(lines):
        m = FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        lang, start = m.group(1), i
        j = i + 1
        while j < len(lines) and not lines[j].startswith("```"):
            j += 1
        d = DIRECTIVE.match(lines[start - 1]) if start > 0 else None
        if lang in LANGS or d:
            b = Block(str(path.relative_to(root)), start + 1, lang, "\n".join(lines[start + 1 : j]) + "\n")
            b.directive = (d.group(1), d.group(2)) if d else None
            if LANGS.get(lang) == "bash":
                b.commands = split_commands(b.text)
            out.append(b)
        i = j + 1
    return out


def split_commands(text: str) -> list[str]:
    """Logical commands of a shell block: comments dropped, ``\\`` continuations and quotes that
    span lines joined."""
    cmds, cur, cont = [], "", False
    for raw in text.splitlines():
        if not cur and (not raw.strip() or raw.lstrip().startswith("#")):
            continue
        cur = (cur + raw.lstrip() if cont else f"{cur}\n{raw}") if cur else raw
        cont = cur.endswith("\\")
        if cont:
            cur = cur[:-1].rstrip() + " "
            continue
        try:
            shlex.split(cur, comments=True)
        except ValueError:  # an open quote: the command goes on
            continue
        cmds.append(cur.strip())
        cur = ""
    if cur.strip():
        cmds.append(cur.strip())
    return cmds


def skip_reason(cmd: str) -> str | None:
    return next((why for pat, why in SKIPPED if pat.search(cmd)), None)


def _strip_comment(cmd: str) -> str:
    """The command without a trailing shell comment (a ``#`` inside quotes stays)."""
    for m in re.finditer(r"\s#", cmd):
        head = cmd[: m.start()]
        try:
            shlex.split(head)
        except ValueError:
            continue  # inside quotes
        return head.rstrip()
    return cmd


def prepared(cmd: str, data_args: list[str], python: str) -> str:
    """The command as run here: the data's overrides on a stage, make told not to install."""
    cmd = _strip_comment(cmd)
    words = cmd.split()
    if re.search(r"(^|\s)python -m stages\.\w+", cmd):
        have = {a.split("=", 1)[0].lstrip("+") for a in shlex.split(cmd) if "=" in a}
        extra = [a for a in data_args if a.split("=", 1)[0] not in have]
        cmd = cmd + "".join(f" {shlex.quote(a)}" for a in extra)
    if "make" in words:  # the word make, not a name that holds it
        flags = f"make --no-print-directory -o .venv/.installed PY={shlex.quote(python)}"
        cmd = re.sub(r"(?<!\S)make(?!\S)", lambda _: flags, cmd, count=1)
    return cmd


def check_excerpt(block: Block, root: Path, project: Path) -> str | None:
    target = project / block.directive[1]
    if not target.is_file():
        target = root / block.directive[1]

    def code(ln: str) -> str:  # a trailing comment may differ between the page and the file
        return re.sub(r"\s+#\s.*$", "", ln).rstrip()

    have = target.read_text(encoding="utf-8").splitlines()
    want = [ln for ln in block.text.splitlines() if ln.strip() and ln.strip() != "..."]
    k = 0
    for ln in have:
        if k < len(want) and code(ln) == code(want[k]):
            k += 1
    return None if k == len(want) else f"line {want[k]!r} is not in {block.directive[1]} (in order)"


def _directive(b: Block, project: Path, listing: bool) -> tuple[str, str | None]:
    """A block with a directive: ("skipped" | "ran" | "commands", an error line or None)."""
    where = f"{b.page}:{b.line}"
    kind, arg = b.directive if b.directive else (None, None)
    if kind == "skip":
        print(f"[doc-blocks] {where}: skipped ({arg})")
        return "skipped", None
    if kind == "needs" and os.environ.get("BOOSTNET_REQUIRE_PEERS") != "1":
        import importlib.util

        if importlib.util.find_spec(arg) is None:
            print(f"[doc-blocks] {where}: skipped (needs {arg}: pip install -e '.[peers]')")
            return "skipped", None
    if kind == "file":
        print(f"[doc-blocks] {where}: file {arg}")
        if not listing:
            dest = project / arg
            dest.parent.mkdir(parents=True, exist_ok=True)
            dest.write_text(b.text, encoding="utf-8")
        return "ran", None
    if kind == "excerpt":
        print(f"[doc-blocks] {where}: excerpt of {arg}")
        bad = None if listing else check_excerpt(b, ROOT, project)
        return "ran", (f"{where}: {bad}" if bad else None)
    return "commands", None


def _run_step(argv: list[str], project: Path, env: dict, where: str, head: str, timeout: float) -> str | None:
    """One command or script in the project; an error line, or None when it exited 0."""
    t = time.perf_counter()
    try:
        r = subprocess.run(
            argv, cwd=project, env=env, capture_output=True, text=True, timeout=timeout, check=False
        )
    except subprocess.TimeoutExpired:
        return f"{where}: {head!r} ran past {timeout:.0f} s"
    if r.returncode != 0:
        print(f"{r.stdout[-3000:]}\n{r.stderr[-3000:]}", file=sys.stderr)
        return f"{where}: {head!r} exited {r.returncode}"
    print(f"[doc-blocks]   ok in {time.perf_counter() - t:.1f} s")
    return None


def run(project: Path, data_args: list[str], only: str | None, listing: bool, timeout: float) -> int:
    python = sys.executable
    env = dict(os.environ, PATH=f"{Path(python).parent}{os.pathsep}{os.environ.get('PATH', '')}")
    env["MPLBACKEND"] = "Agg"  # the commands save figures; no display here
    count = {"ran": 0, "skipped": 0}
    t0 = time.perf_counter()
    for page in pages(ROOT):
        if only and only not in str(page.relative_to(ROOT)):
            continue
        for b in blocks_of(page, ROOT):
            where = f"{b.page}:{b.line}"
            fate, err = _directive(b, project, listing)
            if err:
                print(f"error: {err}", file=sys.stderr)
                return 1
            if fate != "commands":
                count[fate] += 1
                continue
            is_py = LANGS.get(b.lang) == "python"
            steps = [("python", b.text)] if is_py else [("bash", c) for c in b.commands]
            for how, code in steps:
                head = "python block" if how == "python" else code.splitlines()[0][:90]
                why = None if how == "python" else skip_reason(code)
                if why:
                    print(f"[doc-blocks] {where}: skipped {head!r} ({why})")
                    count["skipped"] += 1
                    continue
                print(f"[doc-blocks] {where}: {'would run' if listing else 'run'} {head}", flush=True)
                count["ran"] += 1
                if listing:
                    continue
                argv = (
                    [python, "-c", code]
                    if how == "python"
                    else ["bash", "-euo", "pipefail", "-c", prepared(code, data_args, python)]
                )
                err = _run_step(argv, project, env, where, head, timeout)
                if err:
                    print(f"error: {err}", file=sys.stderr)
                    return 1
    verb = "listed" if listing else "ran"
    print(
        f"[doc-blocks] {verb} {count['ran']}, skipped {count['skipped']}, in {time.perf_counter() - t0:.0f} s"
    )
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python tools/doc_blocks.py", description=__doc__.split("\n\n")[0])
    ap.add_argument("--project", help="a project folder with data/ (a copy: the commands write into it)")
    ap.add_argument("--data-args", default="", help="the overrides the data was made with, e.g. 'scale=ci'")
    ap.add_argument("--only", help="only pages whose path contains this")
    ap.add_argument("--list", action="store_true", help="say what would run, run nothing")
    ap.add_argument("--timeout", type=float, default=300.0, help="seconds per command (default 300)")
    a = ap.parse_args(argv)
    if not a.list:
        if not a.project or not (Path(a.project) / "data").is_dir():
            print(
                f"error: --project={a.project!r}: expected a project folder that holds data/", file=sys.stderr
            )
            return 2
    try:
        data_args = shlex.split(a.data_args)
    except ValueError as exc:
        print(f"error: --data-args={a.data_args!r}: expected shell words ({exc})", file=sys.stderr)
        return 2
    return run(Path(a.project or ROOT).resolve(), data_args, a.only, a.list, a.timeout)


if __name__ == "__main__":
    sys.exit(main())
