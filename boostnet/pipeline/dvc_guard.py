"""Before ``dvc repro``: refuse to replace artifacts that another config made (``make dvc-repro``).

make and DVC write the same folders (``data/``, ``reports/``; dvc.yaml's outputs). A ``make all``
at full scale followed by ``make dvc-repro ARGS="scale=ci"`` would replace the full-scale results
with ci ones, and make would then find nothing to do. So ``make dvc-repro`` runs this first: every
stage folder in ``data/`` whose ``meta.json`` records a config (``config_read``) that differs from
``params.yaml`` in a results-relevant leaf is named, and nothing runs. Folders made with the same
config are left to DVC (a re-run gives the same artifacts, timing fields apart).

    python -m boostnet.pipeline.dvc_guard [params.yaml] [data]
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from .graph import STAGES
from .lineage import META, config_difference, short_value, stage_config


def conflicts(params: dict, data: Path) -> list[str]:
    """'<stage>: made with k=a, params.yaml has k=b' for each stage folder another config made."""
    from omegaconf import OmegaConf

    cfg = OmegaConf.create(params)
    out = []
    for name, st in STAGES.items():
        if not st.target.startswith("data:"):
            continue
        meta_path = data / name / META
        if not meta_path.is_file():
            continue
        try:
            made = json.loads(meta_path.read_text(encoding="utf-8")).get("config_read")
        except (ValueError, UnicodeDecodeError, OSError, AttributeError, RecursionError):
            out.append(f"{data / name}: unreadable {META} (made by neither with this config)")
            continue
        if not isinstance(made, dict):
            continue  # adopted files record no config: nothing to compare
        now = stage_config(cfg, name)
        try:
            d = config_difference(name, made, now)
        except RecursionError:
            out.append(f"{data / name}: {META} nested too deep to compare (made by neither with this config)")
            continue
        if d:
            k, was, new = d
            out.append(
                f"{data / name} was made with {k}={short_value(was)}, params.yaml has {k}={short_value(new)}"
            )
    return out


MAX_PARAMS_BYTES = 1_000_000  # `make params` writes some kB


def main(argv: list[str] | None = None) -> int:
    from boostnet.errors import ConfigError
    from boostnet.scenario import strict_yaml

    argv = sys.argv[1:] if argv is None else argv
    params_path = Path(argv[0] if argv else "params.yaml")
    data = Path(argv[1] if len(argv) > 1 else "data")

    def refuse(why: str) -> int:
        line = f"error: {params_path}: {why}: expected `make params` output (a YAML mapping)"
        print(line.replace("\r", "\\r").replace("\n", "\\n"), file=sys.stderr)
        return 2

    try:
        if params_path.stat().st_size > MAX_PARAMS_BYTES:
            return refuse(f"larger than {MAX_PARAMS_BYTES} bytes")
        # the strict loader of scenario files: no aliases (a 360-byte alias bomb), no deep nesting
        params = strict_yaml(params_path.read_text(encoding="utf-8"), "params.yaml")
    except (OSError, UnicodeDecodeError) as exc:
        return refuse(f"unreadable ({type(exc).__name__})")
    except ConfigError as exc:
        return refuse(str(exc))
    if not isinstance(params, dict):
        return refuse(f"a {type(params).__name__}, not a mapping" if params is not None else "empty")
    try:
        found = conflicts(params, data)
    except RecursionError:
        return refuse("nested too deep")
    if found:
        more = f" (and {len(found) - 1} more)" if len(found) > 1 else ""
        print(
            f"error: {found[0]}{more}: dvc repro would replace them. Keep make's and DVC's results "
            "apart: move data/ and reports/ away (or `make clean`), or give dvc-repro the ARGS they were "
            "made with",
            file=sys.stderr,
        )
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
