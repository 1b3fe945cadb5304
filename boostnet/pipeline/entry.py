"""The command line's overrides as one line and exit 2 when they do not compose.

Hydra reports a composition error (a mistyped key, an unknown group option, a malformed
override) in several lines and exits 1. ``stages/<name>.py`` runs its Hydra main through
:func:`run_checked`, which turns such an error into the project's one line (``key=value is not
allowed: expected ...``), exit status 2, before anything is imported or written. A command line
that composes is composed by Hydra alone: the project's own composition runs only once Hydra's
has failed, to say why. A multirun is checked first (:func:`check_overrides`), at the first
value of each sweep, before any job starts. Command lines with flags it does not know
(``--help``, ``--info``, ``--shell-completion``, ...) are left to Hydra.
"""

from __future__ import annotations

import difflib
import os
import re
import sys
from pathlib import Path

from .paths import CONF_DIR, ROOT

#: Hydra flags that take no argument / one argument, and still compose the same config.
_FLAGS = {"-m", "--multirun", "--resolve"}
_FLAGS_WITH_VALUE = {"-c", "--cfg", "-p", "--package", "-cn", "--config-name"}


def overrides_of(argv: list[str]) -> tuple[list[str], str | None, bool] | None:
    """(the overrides, ``--config-name`` if given, multirun), or None when a flag is not one of
    ours to check."""
    out, name, i = [], None, 0
    multirun = any(a in ("-m", "--multirun") for a in argv)
    while i < len(argv):
        a = argv[i]
        if a in _FLAGS_WITH_VALUE:
            if i + 1 >= len(argv):
                return None
            if a in ("-cn", "--config-name"):
                name = argv[i + 1]
            i += 2
            continue
        if a in _FLAGS:
            i += 1
            continue
        if a.startswith("-"):
            return None
        out.append(a)
        i += 1
    return out, name, multirun


class _SweepWithoutMultirun(Exception):
    pass


def _first_values(overrides: list[str], multirun: bool) -> list[str]:
    """Each sweep override (``a=1,2``, ``a=range(3)``, ...) at its first value: what the first job
    composes. Without ``-m`` a sweep is refused (Hydra would say it is ambiguous)."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    parsed = OverridesParser.create().parse_overrides(overrides)
    out = []
    for text, o in zip(overrides, parsed):
        if o.is_sweep_override() and not multirun:
            raise _SweepWithoutMultirun(text)
        if o.is_sweep_override():
            first = next(iter(o.sweep_string_iterator()), None)
            if first is None:
                continue
            out.append(f"{o.get_key_element()}={first}")
        else:
            out.append(text)
    return out


def check_overrides(config_name: str = "config", argv: list[str] | None = None) -> None:
    """Compose ``config_name`` with the command line's overrides; one line and exit 2 if Hydra cannot."""
    if argv is None:
        check_package(sys.argv[0])
    argv = sys.argv[1:] if argv is None else list(argv)
    parsed = overrides_of(argv)
    if parsed is None:
        return
    overrides, name, multirun = parsed
    line = composition_error(name or config_name, overrides, multirun)
    if line is not None:
        print(f"error: {line}", file=sys.stderr)
        sys.exit(2)


#: Whether a stage's body has started in this process (:func:`job_started`), and the user's own
#: HYDRA_FULL_ERROR, which :func:`run_checked` sets while Hydra composes.
_STATE = {"started": False, "set": False, "full_error": None}


def run_checked(main, config_name: str = "config") -> None:
    """Run a stage's Hydra ``main``; a command line that does not compose gets one line, exit 2.

    While Hydra composes, HYDRA_FULL_ERROR=1 lets its composition error through to here instead of
    Hydra's several lines; the stage's body restores the user's setting first thing
    (:func:`job_started`), so an error inside the body is reported as Hydra reports it."""
    check_package(sys.argv[0])
    parsed = overrides_of(sys.argv[1:])
    if parsed is None or parsed[2]:  # Hydra's own flags, and multiruns: checked before Hydra runs
        check_overrides(config_name)
        main()
        return
    _STATE["full_error"], _STATE["set"] = os.environ.get("HYDRA_FULL_ERROR"), True
    os.environ["HYDRA_FULL_ERROR"] = "1"
    try:
        main()
    except Exception:
        if _STATE["started"]:
            raise  # the body's own error, with the user's HYDRA_FULL_ERROR=1
        _restore_full_error()
        overrides, name, _ = parsed
        line = composition_error(name or config_name, overrides)
        if line is None:
            raise  # Hydra failed where the project's composition does not: its traceback, exit 1
        print(f"error: {line}", file=sys.stderr)
        sys.exit(2)
    finally:
        _restore_full_error()


def job_started() -> None:
    """Called by a stage's body as it starts: Hydra has composed; errors from here on are the
    body's, and HYDRA_FULL_ERROR is the user's again."""
    _STATE["started"] = True
    _restore_full_error()


def _restore_full_error() -> None:
    if not _STATE["set"]:
        return
    _STATE["set"] = False
    if _STATE["full_error"] is None:
        os.environ.pop("HYDRA_FULL_ERROR", None)
    else:
        os.environ["HYDRA_FULL_ERROR"] = _STATE["full_error"]


def check_package(stage_file: str) -> None:
    """The stage file and the ``boostnet`` package it imports belong to one project (one line and
    exit 2 otherwise): ``python other/stages/x.py`` run beside another checkout's installed
    package would mix that checkout's code with this one's config."""
    path = Path(stage_file).resolve()
    if path.suffix != ".py" or path.parent.name != "stages":
        return
    if path.parents[1] != ROOT:
        print(
            f"error: {path} is not the project of the boostnet package it imports ({ROOT}): expected "
            f"to run it from its own project (cd {path.parents[1]} && python -m stages.{path.stem}), "
            "or that project installed (pip install -e .)",
            file=sys.stderr,
        )
        sys.exit(2)


def composition_error(config_name: str, overrides: list[str], multirun: bool = False) -> str | None:
    """None when the overrides compose, else the one line that says why not."""
    return compose_config(config_name, overrides, multirun)[1]


def compose_config(config_name: str, overrides: list[str], multirun: bool = False):
    """(the composed config, None), or (None, the one line that says why it does not compose).
    With ``multirun`` each sweep is taken at its first value."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from hydra.errors import HydraException, OverrideParseException
    from omegaconf.errors import OmegaConfBaseException

    GlobalHydra.instance().clear()
    try:
        try:
            checked = _first_values(overrides, multirun)
        except OverrideParseException as exc:
            return None, _parse_line(overrides, exc)
        except _SweepWithoutMultirun as exc:
            return None, (
                f"{exc} is not allowed: expected one value (key=[a,b] for a list, key='a,b' for a "
                "string, or -m to sweep over the values)"
            )
        with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
            try:
                return compose(config_name, overrides=checked), None
            except (HydraException, OmegaConfBaseException, ValueError) as exc:
                return None, _line(config_name, checked, exc)
            except (AttributeError, AssertionError, TypeError, KeyError, RecursionError) as exc:
                # Hydra's own settings given a value of another shape (hydra.sweeper.params={a:1})
                # fail inside Hydra, not with its errors: still one line
                return (
                    None,
                    f"the command line's overrides do not compose: {type(exc).__name__}: {_first_line(exc)}",
                )
    finally:
        GlobalHydra.instance().clear()


def _parse_line(overrides: list[str], exc) -> str:
    from hydra.core.override_parser.overrides_parser import OverridesParser

    parser = OverridesParser.create()
    for o in overrides:
        try:
            parser.parse_overrides([o])
        except Exception:  # noqa: BLE001 - the first override the parser refuses is the one to name
            return f"{o!r} is not a valid override: expected key=value (Hydra's grammar: {_first_line(exc)})"
    return f"the overrides are not valid: {_first_line(exc)}"


def _first_line(exc) -> str:
    text = " ".join(str(exc).split())  # one line whatever Hydra wrote
    return text.replace(
        "Set the environment variable HYDRA_FULL_ERROR=1 for a complete stack trace.", ""
    ).strip()


def _line(config_name: str, overrides: list[str], exc) -> str:
    msg, cause = str(exc), exc.__cause__
    while cause is not None:  # Hydra wraps OmegaConf's reason ("Key 'x' is not in struct")
        msg, cause = f"{msg}\n{cause}", cause.__cause__
    given = {o.split("=", 1)[0].lstrip("+~"): o for o in overrides if "=" in o}
    m = re.search(r"Could not override '([^']+)'", msg)
    if m and "not in struct" in msg:
        key = m.group(1)
        parent, _, leaf = key.rpartition(".")
        known = _keys(config_name, parent)
        close = difflib.get_close_matches(leaf, known, n=1)
        hint = f"; did you mean {parent + '.' if parent else ''}{close[0]}?" if close else ""
        where = f"a key of {parent}" if parent else "a top-level key"
        listed = f" (one of {known})" if known else ""
        return f"{given.get(key, key)} is not allowed: expected {where}{listed}{hint}"
    m = re.search(r"Could not find '([^']+)'", msg)
    if m:
        group, _, option = m.group(1).rpartition("/")
        opts = re.findall(r"^\t(\S+)$", msg, flags=re.M)
        shown = given.get(group, f"{group}={option}") if group else m.group(1)
        if opts:
            return f"{shown} is not allowed: expected one of {opts} (conf/{group}/<name>.yaml)"
        return f"{shown} is not allowed: expected a config file conf/{m.group(1)}.yaml"
    # Hydra's reason names the key ("An item is already at 'seed'", "plant appears more than once"):
    # the override the user typed first, the reason after it
    for key, o in given.items():
        if re.search(rf"'{re.escape(key)}'|(^|\s){re.escape(key)} appears", msg):
            return f"{o} is not allowed: expected an override that composes ({_first_line(exc)})"
    return f"the command line's overrides do not compose: {_first_line(exc)}"


def _keys(config_name: str, parent: str) -> list[str]:
    """The keys under ``parent`` in the config composed without overrides ([] if it is no mapping)."""
    from hydra import compose
    from omegaconf import DictConfig, OmegaConf

    try:
        cfg = compose(config_name, overrides=[])
        node = OmegaConf.select(cfg, parent) if parent else cfg
    except Exception:  # noqa: BLE001 - the list is a hint; the line stands without it
        return []
    return sorted(str(k) for k in node) if isinstance(node, DictConfig) else []
