"""Before make re-runs a stage in a data folder: refuse to replace what another config made.

make decides to re-run a stage when the overrides of the keys it reads differ from those of the
last make (``<data>/.make/<stage>.args``, or there is no such record). That cannot tell a change
the user means (``ARGS="plant=paper_100uF"``) from an override the user forgot (``make sweep
DATA=<a scale=ci folder>`` without ``ARGS=scale=ci`` would rebuild that folder at full scale). So
before it writes anything (the stamps included), make runs this guard on those stages: each one
whose folder has a ``meta.json`` is compared with the config make is about to run it with
(``config_read`` against :func:`~boostnet.pipeline.lineage.stage_config`, as the lineage check
does). A key whose value differs is accepted only where the overrides set it: the key itself (or a
section above it, ``simulate.duration_s=0.5``, ``plant.c_f=0.12``), or a config group that decides
it (``scale=ci`` decides ``scale.name``, ``simulate.duration_s`` and the other keys
``conf/scale/ci.yaml`` sets). A difference in any other key is refused in one line naming the
folder, the keys with both values and how to go on: the overrides it was made with, the key in
ARGS, or ``FORCE=1``. Where the overrides do not compose, that is said instead (the stages would
refuse them too).

    python -m boostnet.pipeline.make_guard [--make] DATA STAGE ... -- OVERRIDE ...

``--make``: the refusal on stdout without ``error:`` and exit status 0 (make's ``$(shell)`` reads
it and stops with ``$(error)``); else ``error: ...`` on stderr and exit status 2. Nothing is written.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from .graph import STAGES
from .lineage import META, config_differences, override_value, short_value, stage_config
from .paths import CONF_DIR

#: How many differing keys the line names by value (the rest are counted).
SHOWN = 3


def _is_group(key: str) -> bool:
    return bool(key) and (CONF_DIR / key).is_dir()


def _parsed(overrides: list[str]):
    from hydra.core.override_parser.overrides_parser import OverridesParser

    return OverridesParser.create().parse_overrides(overrides)


def typed_and_alternatives(overrides: list[str]) -> tuple[set[str], list]:
    """(the dotted keys the overrides set by name, the configs of the group choices' alternatives).

    A group choice (``scale=ci``, ``plant=paper_100uF``, ``+sweep=mismatch``) decides the keys its
    file sets: the alternatives are the config without that override and with each other option
    of the group; a key the choice decides is one whose made value an alternative gives back."""
    from .entry import compose_config

    typed: set[str] = set()
    alternatives = []
    for text, o in zip(overrides, _parsed(overrides)):
        key = o.key_or_group
        if not _is_group(key):
            typed.add(key)
            continue
        if key.split("/")[0] in ("hydra", "paths"):
            continue  # where things go and how they run: no stage's config
        rest = [x for x in overrides if x is not text]
        prefix = text[: len(text) - len(text.lstrip("+~"))]
        chosen = None if o.is_delete() else str(o.value())
        options = [p.stem for p in sorted((CONF_DIR / key).glob("*.yaml"))]
        for alt in [rest, *([*rest, f"{prefix}{key}={w}"] for w in options if w != chosen)]:
            other, _ = compose_config("config", alt)
            if other is not None:  # an option that does not compose with the rest decides nothing
                alternatives.append(other)
    return typed, alternatives


def _not_decided(stage: str, made: dict, diffs: list, alternatives: list) -> set[str]:
    """The differing keys no group choice decides: no alternative gives the made value back."""
    keys = {d[0] for d in diffs}
    for alt in alternatives:
        keys &= {k for k, _, _ in config_differences(stage, made, stage_config(alt, stage))}
    return keys


def _covered(key: str, given: set[str]) -> bool:
    return any(key == g or key.startswith(g + ".") or g.startswith(key + ".") for g in given)


def _as_override(key: str, value) -> str:
    """``scale.name=ci`` as the group choice ``scale=ci`` where conf/scale/ci.yaml exists."""
    group, _, leaf = key.rpartition(".")
    if leaf == "name" and _is_group(group) and (CONF_DIR / group / f"{value}.yaml").is_file():
        return f"{group}={value}"
    return f"{key}={override_value(value)}"


def _stamp(data: Path, stage: str) -> str | None:
    """The overrides of the last make of ``stage`` (``<data>/.make/<stage>.args``), if recorded."""
    try:
        text = (data / ".make" / f"{stage}.args").read_text(encoding="utf-8").strip()
    except (OSError, UnicodeDecodeError):
        return None
    return text if text and "\n" not in text and len(text) <= 500 else None


def refusal(data: Path, stages: list[str], overrides: list[str]) -> str | None:
    """The one line refusing to re-run ``stages`` in ``data`` with ``overrides``, None if nothing refuses."""
    from .entry import compose_config

    cfg, line = compose_config("config", overrides)
    if line is not None:
        return f"{line} (make checked the overrides before re-running stages in {data}; nothing was run)"
    typed = alternatives = None
    for name in [s for s in STAGES if s in stages]:  # pipeline order
        if not STAGES[name].target.startswith("data:"):
            continue
        try:
            made = json.loads((data / name / META).read_text(encoding="utf-8")).get("config_read")
        except (OSError, ValueError, UnicodeDecodeError, AttributeError, RecursionError):
            continue  # missing or broken: nothing valid to keep, the re-run repairs it
        if not isinstance(made, dict):
            continue  # adopted files record no config
        diffs = config_differences(name, made, stage_config(cfg, name))
        if not diffs:
            continue
        if typed is None:
            typed, alternatives = typed_and_alternatives(overrides)
        left = _not_decided(name, made, diffs, alternatives)
        unset = [d for d in diffs if not _covered(d[0], typed) and d[0] in left]
        if not unset:
            continue
        # the group choices first (scale.name=ci says more than the keys conf/scale/ci.yaml sets)
        unset.sort(key=lambda d: (not d[0].endswith(".name"), d[0]))
        (k, was, now), rest = unset[0], unset[1:]
        also = "; ".join(f"{kk}: {short_value(a)} -> {short_value(b)}" for kk, a, b in rest[: SHOWN - 1])
        more = len(rest) - min(len(rest), SHOWN - 1)
        extra = f" (also {also}{f'; {more} more' if more else ''})" if rest else ""
        shown = unset[:SHOWN]
        stamp = _stamp(data, name)
        keep = (
            f'give ARGS="{stamp}" (what the last make of it had, {data}/.make/{name}.args)'
            if stamp
            else "add " + " ".join(dict.fromkeys(_as_override(kk, a) for kk, a, _ in shown)) + " to ARGS"
        )
        set_now = " ".join(dict.fromkeys(_as_override(kk, b) for kk, _, b in shown))
        return (
            f"{data / name} was made with {k}={short_value(was)}, this make has {k}={short_value(now)}{extra}, "
            f"which its overrides do not set: make refuses to re-run '{name}' (nothing was run). To keep "
            f"it, {keep}; to re-run it so, set {'the key' if not rest else 'the keys'} in ARGS ({set_now}"
            f"{' ...' if len(unset) > SHOWN else ''}) or add FORCE=1"
        ).replace("\n", " ")
    return None


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    as_make = bool(argv) and argv[0] == "--make"
    if as_make:
        argv = argv[1:]
    cut = argv.index("--") if "--" in argv else len(argv)
    head, overrides = argv[:cut], argv[cut + 1 :]
    if not head:
        print(
            "usage: python -m boostnet.pipeline.make_guard [--make] DATA STAGE ... -- OVERRIDE ...",
            file=sys.stderr,
        )
        return 2
    data, stages = Path(head[0]), head[1:]
    unknown = [s for s in stages if s not in STAGES]
    if unknown:
        print(f"error: stage={unknown[0]!r} is not allowed: expected one of {list(STAGES)}", file=sys.stderr)
        return 2
    line = refusal(data, stages, overrides)
    if line is None:
        return 0
    if as_make:
        print(line)
        return 0
    print(f"error: {line}", file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main())
