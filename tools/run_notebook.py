"""Execute a notebook top to bottom (nbclient, the notebook's own kernel); exit 1 on the first error.

    python tools/run_notebook.py examples/quickstart.ipynb --data-dir /tmp/ci/data [--out executed.ipynb]

``--data-dir`` is passed to the notebook as BOOSTNET_DATA. Used by .ci/run on the scale=ci artifacts.
The kernel runs in the notebook's own folder, as Jupyter starts it (``examples/`` for the
quickstart, which imports ``examples/hysteresis.py`` from there).

Figures must show, as they do in Jupyter: the kernel runs with Jupyter's inline backend (an
``MPLBACKEND`` of the calling shell is not passed on), and every code cell that shows or draws a
figure must leave an ``image/png`` output. Such a cell is one that calls a pyplot function
(``plt.subplots(...)``, ``plt.plot(...)``, ``plt.show()``, ...: ``plt`` or whatever name
``matplotlib.pyplot`` is imported as; ``plt.close``, ``plt.rc``, ``plt.ioff``/``ion`` and
``plt.switch_backend`` excepted), ``<anything>.show()`` (``fig.show()``) or ``Image(...)``
(IPython.display). A cell that draws only to save a file can opt out with the cell tag
``no-image``. A figure that does not show (the library switched the backend, ``fig.show()``
outside a GUI) fails the run: exit 1, one line naming the cell (cells counted from 1, markdown
cells included) and the call.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

#: pyplot functions that draw nothing.
QUIET = {"close", "rc", "rc_context", "ioff", "ion", "switch_backend", "get_backend", "isinteractive"}


def pyplot_names(cells) -> set[str]:
    """The names ``matplotlib.pyplot`` is imported as anywhere in the notebook (``plt`` always)."""
    import ast

    names = {"plt"}
    for src in cells:
        for node in ast.walk(_parse(src) or ast.Module(body=[], type_ignores=[])):
            if isinstance(node, ast.Import):
                names |= {a.asname for a in node.names if a.name == "matplotlib.pyplot" and a.asname}
            elif isinstance(node, ast.ImportFrom) and node.module == "matplotlib":
                names |= {a.asname or a.name for a in node.names if a.name == "pyplot"}
    return names


def _parse(src: str):
    """A cell's code as a syntax tree (IPython magics and shell lines blanked), None if it does not parse."""
    import ast

    code = "\n".join("" if ln.lstrip().startswith(("%", "!")) else ln for ln in src.splitlines())
    try:
        return ast.parse(code)
    except SyntaxError:
        return None


def draws(src: str, pyplot: set[str]) -> str | None:
    """The first call in ``src`` that shows or draws a figure (see the module's rule), else None."""
    import ast

    tree = _parse(src)
    if tree is None:
        return None
    for node in ast.walk(tree):
        if not isinstance(node, ast.Call):
            continue
        f = node.func
        if isinstance(f, ast.Attribute) and isinstance(f.value, ast.Name) and f.value.id in pyplot:
            if f.attr not in QUIET:
                return f"{f.value.id}.{f.attr}()"
        elif isinstance(f, ast.Attribute) and f.attr == "show" and not node.args:
            return f"{ast.unparse(f.value)}.show()"
        elif isinstance(f, ast.Name) and f.id == "Image":
            return "Image()"
    return None


def missing_images(nb) -> list[str]:
    """'cell N (what it calls)' for every code cell that shows or draws a figure and has no image/png."""
    code = [c for c in nb.cells if c.cell_type == "code"]
    pyplot = pyplot_names(c.source for c in code)
    out = []
    for n, c in enumerate(nb.cells, 1):
        if c.cell_type != "code" or "no-image" in c.get("metadata", {}).get("tags", []):
            continue
        call = draws(c.source, pyplot)
        shown = any("image/png" in o.get("data", {}) for o in c.get("outputs", []))
        if call is not None and not shown:
            out.append(f"cell {n} ({call})")
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("notebook")
    ap.add_argument("--data-dir", default="data")
    ap.add_argument("--out", default=None, help="write the executed notebook here")
    ap.add_argument("--timeout", type=int, default=600, help="seconds per cell")
    args = ap.parse_args(argv)

    import json
    import re

    import nbformat
    from nbclient import NotebookClient
    from nbclient.exceptions import CellExecutionError

    def refuse(line: str) -> int:
        line = re.sub(r"\x1b\[[0-9;]*[A-Za-z]", "", line)  # no raw terminal colour codes
        print(line.replace("\r", "\\r").replace("\n", "\\n"), file=sys.stderr)
        return 2

    root = Path(__file__).resolve().parents[1]
    if args.out:
        import stat

        try:
            mode = os.lstat(args.out).st_mode
        except FileNotFoundError:
            mode = None
        if mode is not None and not (stat.S_ISREG(mode) or stat.S_ISLNK(mode)):
            return refuse(f"error: --out={args.out!r} is not allowed: expected a regular file or a new path")
    try:
        nb = nbformat.read(args.notebook, as_version=4)
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, nbformat.reader.NotJSONError) as exc:
        why = getattr(exc, "strerror", None) or type(exc).__name__
        return refuse(f"error: notebook={args.notebook!r} is not allowed: expected a readable .ipynb ({why})")
    except Exception as exc:  # noqa: BLE001 - nbformat's validation errors have no common base
        return refuse(f"error: notebook={args.notebook!r} is not allowed: expected a valid notebook ({exc})")
    os.environ["BOOSTNET_DATA"] = str(Path(args.data_dir).resolve())
    os.environ.pop("MPLBACKEND", None)  # the kernel's inline backend, as in Jupyter
    here = Path(args.notebook).resolve().parent  # the kernel's folder, as in Jupyter: the notebook's own
    client = NotebookClient(
        nb, timeout=args.timeout, kernel_name="python3", resources={"metadata": {"path": str(here)}}
    )
    t0 = time.perf_counter()
    try:
        client.execute()
    except CellExecutionError as exc:
        first = str(exc).strip().splitlines()
        refuse(f"error: {args.notebook}: a cell failed: {first[-1] if first else exc}")
        return 1
    finally:
        if args.out:
            sys.path.insert(0, str(root))
            from boostnet import artifact_io

            artifact_io.write_text(nbformat.writes(nb), args.out)
    n = sum(c.cell_type == "code" for c in nb.cells)
    blank = missing_images(nb)
    if blank:
        refuse(
            f"error: {args.notebook}: {', '.join(blank)} drew a figure but showed no image (no image/png "
            "output; a library that switched matplotlib's backend, or a figure never shown)"
        )
        return 1
    print(f"{args.notebook}: {n} code cells executed in {time.perf_counter() - t0:.1f} s, every figure shown")
    return 0


if __name__ == "__main__":
    sys.exit(main())
