"""tools/doc_blocks.py, the runner of the pages' command blocks (CI runs it on its ci-scale project):
how it reads a page, what it runs, skips and checks. The run itself is CI's (.ci/run)."""

from __future__ import annotations

import subprocess
import sys

import pytest

from .stagehelp import ROOT

sys.path.insert(0, str(ROOT / "tools"))
import doc_blocks as db  # noqa: E402


def test_commands_of_a_block_join_continuations_and_open_quotes():
    text = (
        "# a comment\n"
        "make try   # trailing words\n"
        "PYTHONPATH=examples python -m stages.evaluate \\\n"
        "  'evaluate.controllers=[mpc,my]' \\\n"
        "  '+controllers.my={_target_:m.C}'\n"
        'python -c "\n'
        "print(1)\n"
        '"\n'
    )
    cmds = db.split_commands(text)
    assert cmds[0] == "make try   # trailing words"
    assert cmds[1] == (
        "PYTHONPATH=examples python -m stages.evaluate 'evaluate.controllers=[mpc,my]' "
        "'+controllers.my={_target_:m.C}'"
    )
    assert cmds[2] == 'python -c "\nprint(1)\n"'
    assert len(cmds) == 3


def test_a_stage_gets_the_datas_overrides_unless_it_sets_them():
    cmd = "python -m stages.evaluate scale=ci 'evaluate.controllers=[mpc]'  # as made"
    out = db.prepared(cmd, ["scale=ci", "search.hidden=[2,4]"], "/py")
    assert out == "python -m stages.evaluate scale=ci 'evaluate.controllers=[mpc]' 'search.hidden=[2,4]'"
    assert (
        db.prepared("python -m boostnet.try --list", ["scale=ci"], "/py") == "python -m boostnet.try --list"
    )
    mk = db.prepared('PYTHONPATH=examples make try TRY="a b"', [], "/py")
    assert mk == 'PYTHONPATH=examples make --no-print-directory -o .venv/.installed PY=/py try TRY="a b"'


@pytest.mark.parametrize(
    "cmd,skipped",
    [
        ("make all", True),
        ("make test   # the suite", True),
        ('make all ARGS="scale=ci"', True),
        ('PYTHONPATH=examples make all ARGS="controllers=mine"', True),
        ("make long", True),
        ("make try", False),
        ("python -m boostnet.try --list", False),
    ],
)
def test_what_is_not_run_has_a_reason(cmd, skipped):
    assert (db.skip_reason(cmd) is not None) is skipped


def test_directives_and_excerpts(tmp_path):
    (tmp_path / "docs").mkdir()
    (tmp_path / "m.py").write_text("class A:\n    x = 1  # why\n\n    y = 2\n")
    page = tmp_path / "docs" / "p.md"
    page.write_text(
        "<!-- doc-blocks: excerpt m.py -->\n```python\nclass A:\n    x = 1\n```\n\n"
        "<!-- doc-blocks: file conf/x.yaml -->\n```yaml\na: 1\n```\n\n"
        "```text\nnot a command\n```\n\n"
        "<!-- doc-blocks: excerpt m.py -->\n```python\n    y = 2\n    x = 1\n```\n"
    )
    blocks = db.blocks_of(page, tmp_path)
    assert [(b.lang, b.directive) for b in blocks] == [
        ("python", ("excerpt", "m.py")),
        ("yaml", ("file", "conf/x.yaml")),
        ("python", ("excerpt", "m.py")),
    ]
    assert db.check_excerpt(blocks[0], tmp_path, tmp_path) is None  # a trailing comment may differ
    assert "not in m.py" in db.check_excerpt(blocks[2], tmp_path, tmp_path)  # out of order


def test_every_command_block_of_the_pages_is_run_or_skipped_with_a_reason():
    r = subprocess.run(
        [sys.executable, str(ROOT / "tools" / "doc_blocks.py"), "--list"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=60,
        check=True,
    )
    lines = [ln for ln in r.stdout.splitlines() if ln.startswith("[doc-blocks] ") and ": " in ln]
    assert any("docs/your-controller.md" in ln and "would run" in ln for ln in lines)
    assert any("README.md" in ln and "would run python block" in ln for ln in lines)
    for ln in lines[:-1]:
        assert (
            ("would run" in ln) or ("skipped" in ln and "(" in ln) or ("file " in ln) or ("excerpt of" in ln)
        ), ln
    ran = sum("would run" in ln for ln in lines)
    assert ran >= 15, r.stdout


def test_a_project_without_data_is_refused_in_one_line(tmp_path):
    r = subprocess.run(
        [sys.executable, str(ROOT / "tools" / "doc_blocks.py"), "--project", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "--project=" in r.stderr
