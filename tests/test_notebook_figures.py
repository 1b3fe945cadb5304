"""Plots show in a notebook (issue 32, item 3): the library never switches matplotlib's backend,
and tools/run_notebook.py fails a run in which a cell that draws a figure shows no image."""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys

import pytest

from .stagehelp import ROOT, is_fifo, make_fifo

spec = importlib.util.spec_from_file_location("run_notebook", ROOT / "tools" / "run_notebook.py")
run_notebook = importlib.util.module_from_spec(spec)
spec.loader.exec_module(run_notebook)

TINY = """name: tiny_nb
duration_s: 0.01
vref_v: [[0.0, 95.0]]
load_ohm: [[0.0, 20.0]]
initial: {vc_v: 94.0, il_a: 5.0}
"""


def test_importing_the_library_and_drawing_its_figures_leaves_the_backend_alone(tmp_path):
    """In a fresh interpreter whose backend is not Agg: import every report module and draw a trial
    figure; the backend is still the one it started with (here the SVG backend, set beforehand)."""
    (tmp_path / "tiny_nb.yaml").write_text(TINY)
    code = f"""
import matplotlib
matplotlib.use("svg")
import boostnet.report.figures, boostnet.report.sweep, boostnet.report.general, boostnet.report.build
from boostnet.trial import run
png, _ = run(["fixed_duty"], {str(tmp_path / "tiny_nb.yaml")!r}).figure(dpi=20)
assert png.startswith(b"\\x89PNG")
import matplotlib.pyplot as plt
print(matplotlib.get_backend(), plt.get_backend())
"""
    r = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=tmp_path
    )
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["svg", "svg"]


def test_no_matplotlib_use_in_the_library():
    hits = [
        f"{p.relative_to(ROOT)}:{n}"
        for p in sorted((ROOT / "boostnet").rglob("*.py"))
        for n, line in enumerate(p.read_text().splitlines(), 1)
        if "matplotlib.use(" in line
        or "import matplotlib.pyplot" in line
        or "from matplotlib import pyplot" in line
    ]
    assert hits == []


@pytest.mark.parametrize(
    "src,call",
    [
        ("import matplotlib.pyplot as plt\nfig, ax = plt.subplots()\nax.plot([1])", "plt.subplots()"),
        ("from matplotlib import pyplot as P\nP.plot([1, 2])", "P.plot()"),
        ("fig.show()", "fig.show()"),
        ("%matplotlib inline\nImage(png)", "Image()"),
        ("plt.close('all')", None),
        ("trial.plot('x.png')\nprint(trial.table())", None),
        ("df.plot  # no call", None),
    ],
)
def test_the_rule_for_a_cell_that_draws(src, call):
    names = run_notebook.pyplot_names([src, "import matplotlib.pyplot as plt"])
    assert run_notebook.draws(src, names) == call


def test_a_cell_tagged_no_image_is_exempt():
    nbformat = pytest.importorskip("nbformat")
    nb = nbformat.v4.new_notebook()
    nb.cells = [
        nbformat.v4.new_code_cell("import matplotlib.pyplot as plt\nplt.plot([1])\nplt.savefig('a.png')"),
        nbformat.v4.new_code_cell("plt.plot([2])"),
    ]
    nb.cells[0].metadata["tags"] = ["no-image"]
    assert run_notebook.missing_images(nb) == ["cell 2 (plt.plot())"]


def test_a_pyplot_cell_after_trial_figure_shows_and_one_without_an_image_fails(tmp_path):
    """The notebook runner end to end (one kernel): cell 2 draws with pyplot after ``trial.figure()``
    imported the report's figures and must leave an image; cell 3 switches the backend first, as
    the library used to, and its figure vanishes: the run fails, naming cell 3 only."""
    nbformat = pytest.importorskip("nbformat")
    pytest.importorskip("nbclient")
    pytest.importorskip("ipykernel")
    (tmp_path / "tiny_nb.yaml").write_text(TINY)
    nb = nbformat.v4.new_notebook()
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nb.cells = [
        nbformat.v4.new_code_cell(
            "from boostnet.trial import run\n"
            f"png, note = run(['fixed_duty'], {str(tmp_path / 'tiny_nb.yaml')!r}).figure(dpi=20)"
        ),
        nbformat.v4.new_code_cell(
            "import matplotlib.pyplot as plt\nfig, ax = plt.subplots(figsize=(2, 1))\nax.plot([0, 1])\nplt.show()"
        ),
        nbformat.v4.new_code_cell(
            "import matplotlib\nmatplotlib.use('Agg')\nfig, ax = plt.subplots(figsize=(2, 1))\nax.plot([1, 0])\nplt.show()"
        ),
    ]
    path = tmp_path / "tiny.ipynb"
    nbformat.write(nb, path)
    out = tmp_path / "executed.ipynb"
    r = subprocess.run(
        [
            sys.executable,
            str(ROOT / "tools" / "run_notebook.py"),
            str(path),
            "--out",
            str(out),
            "--timeout",
            "120",
        ],
        capture_output=True,
        text=True,
        timeout=240,
        cwd=tmp_path,
        env={**os.environ, "MPLBACKEND": "Agg"},  # the runner gives the kernel Jupyter's own
    )
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith("error:")]
    assert r.returncode == 1 and len(lines) == 1, r.stderr
    assert "cell 3 (plt.subplots())" in lines[0] and "cell 2" not in lines[0]
    done = nbformat.read(out, as_version=4)
    kinds = [[k for o in c.outputs for k in o.get("data", {})] for c in done.cells]
    assert "image/png" in kinds[1] and "image/png" not in kinds[2]


def _notebook(*args, cwd):
    return subprocess.run(
        [sys.executable, str(ROOT / "tools" / "run_notebook.py"), *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_the_notebook_runner_refuses_a_fifo_a_missing_and_a_non_json_notebook(tmp_path):
    p = make_fifo(tmp_path)
    (tmp_path / "bad.ipynb").write_text("{")
    for args in (
        ["missing.ipynb"],
        ["bad.ipynb"],
        [str(ROOT / "examples" / "quickstart.ipynb"), "--out", str(p)],
    ):
        r = _notebook(*args, cwd=tmp_path)
        lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
        assert r.returncode == 2 and len(lines) == 1 and lines[0].startswith("error: "), (args, r.stderr)
        assert "\x1b[" not in r.stderr
    assert is_fifo(p)
