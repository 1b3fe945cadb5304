"""Layering: what the closed-loop side of the package may import."""

from __future__ import annotations

import subprocess
import sys

from .stagehelp import ROOT


def test_network_format_imports_no_torch():
    """The controllers and the network format (numpy forward pass) run without torch or scikit-learn."""
    code = (
        "import boostnet.controllers, boostnet.controllers.ann, boostnet.network; import sys; "
        "assert 'torch' not in sys.modules and 'sklearn' not in sys.modules, "
        "sorted(m for m in sys.modules if m.split('.')[0] in ('torch', 'sklearn'))[:5]"
    )
    r = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120, check=False
    )
    assert r.returncode == 0, r.stderr
