"""Execute a notebook top to bottom (nbclient, the notebook's own kernel); exit 1 on the first error.

    python tools/run_notebook.py examples/quickstart.ipynb --data-dir /tmp/ci/data [--out executed.ipynb]

``--data-dir`` is passed to the notebook as BOOSTNET_DATA. Used by .ci/run on the scale=ci artifacts.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path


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
    client = NotebookClient(
        nb, timeout=args.timeout, kernel_name="python3", resources={"metadata": {"path": str(root)}}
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
    print(f"{args.notebook}: {n} code cells executed in {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
