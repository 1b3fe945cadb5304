"""README and the documentation site (docs/, mkdocs.yml): README fits a reader, every page is in the
site's navigation, and the commands and repository paths the pages name exist (issue 32).

The commands are checked without running them (the pipeline's own tests and CI run them): a
`make X` names a target of the Makefile, a `python -m X` an importable module, a `python X.py` or
a path in backticks an existing file. Paths under data/, reports/, multirun/, outputs/, site/ and
/tmp are what the commands write, so they are not checked.
"""

from __future__ import annotations

import importlib.util
import re
import subprocess
import sys

import pytest

from .stagehelp import ROOT

PAGES = sorted(p.name for p in (ROOT / "docs").glob("*.md"))
TEXTS = {"README.md": ROOT / "README.md", **{f"docs/{p}": ROOT / "docs" / p for p in PAGES}}
GENERATED = ("data/", "reports/", "multirun/", "outputs/", "site/", "/tmp", "$", "~", "<", ".venv")
REPO_PATH = re.compile(
    r"`((?:boostnet|stages|conf|tests|tools|bench|examples|docs|\.ci)/[A-Za-z0-9_./-]+\.(?:py|yaml|md|ipynb|c|h|json|png))`"
)


def targets() -> set[str]:
    text = (ROOT / "Makefile").read_text() + (ROOT / "stages.mk").read_text()
    names = set(re.findall(r"^([A-Za-z][\w.-]*)\s*:(?!=)", text, flags=re.M))
    for line in re.findall(r"^\.PHONY:(.*)$", text, flags=re.M):
        names |= set(line.split())
    return names


def code_lines(text: str) -> list[str]:
    """Lines of fenced and indented code blocks, and inline code spans."""
    out, fence = [], False
    for line in text.splitlines():
        if line.startswith("```"):
            fence = not fence
            continue
        if fence or line.startswith("    "):
            out.append(line.strip())
    out += re.findall(r"`([^`\n]+)`", text)
    return out


def test_readme_fits_a_reader():
    lines = (ROOT / "README.md").read_text().splitlines()
    assert len(lines) < 300, f"README.md has {len(lines)} lines: move sections into docs/"
    for heading in ("## Results at a glance", "## Quickstart", "## Where to read on"):
        assert any(line.startswith(heading) for line in lines), heading


def test_every_page_is_in_the_navigation_and_every_link_resolves():
    nav = re.findall(r":\s*([\w-]+\.md)\s*$", (ROOT / "mkdocs.yml").read_text(), flags=re.M)
    assert sorted(nav) == PAGES, "docs/*.md and mkdocs.yml's nav differ"
    for name, path in TEXTS.items():
        base = path.parent
        for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", path.read_text()):
            if "://" in target:
                continue
            assert (base / target).exists(), f"{name} links to {target}, which does not exist"


@pytest.mark.parametrize("name", sorted(TEXTS))
def test_the_commands_and_paths_a_page_names_exist(name):
    text = TEXTS[name].read_text()
    known = targets()
    bad = []
    for line in code_lines(text):
        line = line.split(" # ")[0].split("  #")[0]  # a shell comment is prose
        for m in re.finditer(r"(?:^|[;&|(]\s*)make\s+((?:-\S+\s+)*)([a-z][\w-]*)", line):
            if "=" not in m.group(2) and m.group(2) not in known:
                bad.append(f"make {m.group(2)}: no such target")
        for m in re.finditer(r"python3?\s+-m\s+([\w.]+)", line):
            mod = m.group(1).rstrip(".")  # "python -m stages.<stage>" names the package
            if mod not in ("pip", "venv", "pytest") and importlib.util.find_spec(mod) is None:
                bad.append(f"python -m {mod}: no such module")
        for m in re.finditer(r"python3?\s+([\w./-]+\.py)", line):
            if not (ROOT / m.group(1)).is_file() and not m.group(1).startswith(GENERATED):
                bad.append(f"python {m.group(1)}: no such file")
    for m in REPO_PATH.finditer(text):
        p = m.group(1)
        if not p.startswith(GENERATED) and "*" not in p and not (ROOT / p).exists():
            bad.append(f"{p}: no such file")
    assert not bad, f"{name}: " + "; ".join(sorted(set(bad)))


def test_the_site_builds_without_warnings(tmp_path):
    if importlib.util.find_spec("mkdocs") is None:
        pytest.skip("mkdocs is not installed (pip install -e '.[docs]')")
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "mkdocs",
            "build",
            "--strict",
            "--quiet",
            "--site-dir",
            str(tmp_path / "site"),
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stdout + r.stderr
    assert (tmp_path / "site" / "index.html").is_file()


def _top_level_names(cell: str) -> list[str]:
    """The backticked names of a contract cell outside parentheses (those hold allowed values)."""
    out, depth = [], 0
    for m in re.finditer(r"\(|\)|`([^`]+)`", cell):
        if m.group(0) == "(":
            depth += 1
        elif m.group(0) == ")":
            depth -= 1
        elif depth == 0:
            out.append(m.group(1).split(".")[0].split("{")[0])
    return out


def test_the_contracts_section_keys_are_generated_from_settings(tmp_path):
    """docs/contract.md 4.1 is the table tools/constraint_table.py makes from settings; a copy with a
    key renamed fails the check (exit 1, with the diff), and the tool refuses a page it knows no
    table of (exit 2)."""
    tool, page = str(ROOT / "tools" / "constraint_table.py"), ROOT / "docs" / "contract.md"
    r = subprocess.run([sys.executable, tool, "--check", str(page)], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    stale = tmp_path / "contract.md"
    text = page.read_text()
    assert "`stride` (" in text
    stale.write_text(text.replace("`stride` (", "`strides` (", 1))
    r = subprocess.run([sys.executable, tool, "--check", str(stale)], capture_output=True, text=True)
    assert r.returncode == 1 and "+| `simulate.*`" in r.stdout and "`strides`" in r.stdout, r.stdout
    other = tmp_path / "other.md"
    other.write_text("# nothing\n")
    r = subprocess.run([sys.executable, tool, "--check", str(other)], capture_output=True, text=True)
    assert r.returncode == 2 and "no generated tables" in r.stderr


def test_the_contracts_config_key_rows_name_the_settings_fields():
    """docs/contract.md's `section.*` rows list exactly the keys boostnet.pipeline.settings declares
    (settings is the one declaration; a key added there must reach the contract, and back)."""
    import typing
    from dataclasses import fields

    from boostnet.pipeline import settings as S

    rows = {}
    for line in (ROOT / "docs" / "contract.md").read_text().splitlines():
        m = re.match(r"^\| `([a-z_.]+)\.\*` \| (.*?) \| (.*) \|$", line)
        if m:
            rows[m.group(1)] = _top_level_names(m.group(2))
    assert len(rows) >= 11, sorted(rows)
    for section, listed in rows.items():
        tp = typing.get_type_hints(S.Settings)[section.split(".")[0]]
        for part in section.split(".")[1:]:
            tp = typing.get_type_hints(S._section_type(tp))[part]
        declared = [f.name for f in fields(S._section_type(tp))]
        assert sorted(set(listed)) == sorted(declared), section


def test_the_docs_the_code_cites_are_in_the_repository():
    """Issue 18: the notes the README, the report and the code point to ship with the repository."""
    import re

    assert (ROOT / "docs" / "paper-notes.md").is_file() and (ROOT / "docs" / "contract.md").is_file()
    notes = (ROOT / "docs" / "paper-notes.md").read_text()
    sections = set(re.findall(r"^##+ (\d+(?:\.\d+)?)[. ]", notes, flags=re.M))
    files = [
        p for d in ("boostnet", "bench", "conf", "stages", "tests", "tools") for p in (ROOT / d).rglob("*.py")
    ]
    files += [*(ROOT / "conf").rglob("*.yaml"), ROOT / "README.md", *(ROOT / "docs").glob("*.md")]
    for path in files:
        text = path.read_text(encoding="utf-8")
        if path.name == "test_docs.py":
            continue
        assert "PAPER-NOTES" not in text and "CONTRACT.md" not in text, path
        for sec in re.findall(r"docs/paper-notes\.md,? sections? (\d+(?:\.\d+)?)", text):
            assert sec in sections, (path, sec)
