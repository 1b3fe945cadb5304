"""The report's first screen: a conclusion written from the verdicts, the scale, what each verdict means.

Nothing here is hand-written about outcomes: :func:`conclusion` counts and names the claims by
verdict, in three groups (the abstract's claims, the closed-loop claims, the rest), so a verdict
that changes changes the sentences. The verdict words' rules are ``claims.VERDICT_RULES``.
"""

from __future__ import annotations

from .claims import (
    CONFIG_FIXED,
    DIFFERS,
    NOT_MEASURED,
    NOT_REPRODUCED,
    REPRODUCED,
    SETUP,
    VERDICT_RULES,
    VERDICTS,
    Claim,
    episode_count,
    fmt_num,
)
from .render import md_code, md_text

#: the claims that are not about the network in closed loop: the data set, the search, eq. (6)
OFFLINE = ("dataset_rows", "class_balance", "split", "hidden", "search_resolves")


def group(c: Claim) -> str:
    """``abstract`` (the paper's abstract states it: its central claims), ``offline`` (data set, grid
    search, eq. (6) as printed) or ``closed_loop`` (the networks and controllers on the scenarios)."""
    if c.source.startswith("abstract"):
        return "abstract"
    if c.key in OFFLINE or c.key.startswith("literal"):
        return "offline"
    return "closed_loop"


def _are(n: int, verdict: str) -> str:
    """'1 is reproduced', '2 differ', '3 are not measured', '1 is a setting'."""
    one = n == 1
    if verdict == DIFFERS:
        return f"{n} {'differs' if one else 'differ'}"
    if verdict == SETUP:
        return f"{n} {'is a setting' if one else 'are settings'} (setup)"
    return f"{n} {'is' if one else 'are'} {verdict}"


def _names(cs: list[Claim]) -> str:
    return ", ".join(f"“{c.claim}”" for c in cs)


def _join(parts: list[str]) -> str:
    return parts[0] if len(parts) == 1 else ", ".join(parts[:-1]) + " and " + parts[-1]


def _by_verdict(cs: list[Claim], named=VERDICTS) -> list[str]:
    """'2 are reproduced (“a”, “b”)', ... for each verdict present, in VERDICTS order; claims named
    for the verdicts in ``named``."""
    parts = []
    for v in VERDICTS:
        sub = [c for c in cs if c.verdict == v]
        if sub:
            parts.append(_are(len(sub), v) + (f" ({_names(sub)})" if v in named else ""))
    return parts


def conclusion(claims: list[Claim], scale: str | None = None) -> list[str]:
    """Three sentences from the verdicts: the abstract's claims (each named), the closed-loop claims
    (those not reproduced named), the rest (the setup rows said to be the configuration's)."""
    groups = {g: [c for c in claims if group(c) == g] for g in ("abstract", "closed_loop", "offline")}
    out = []
    a = groups["abstract"]
    if a:
        out.append(f"Of the {len(a)} claims of the paper's abstract, {_join(_by_verdict(a))}.")
    else:
        out.append("No claim of the paper's abstract was checked.")
    cl = groups["closed_loop"]
    if cl:
        ok = sum(c.verdict == REPRODUCED for c in cl)
        rest = _by_verdict([c for c in cl if c.verdict != REPRODUCED])
        out.append(
            f"In closed loop, {ok} of the {len(cl)} claims on the paper's scenarios "
            f"{'is' if ok == 1 else 'are'} reproduced" + (f"; {_join(rest)}" if rest else "") + "."
        )
    else:
        out.append("No closed-loop claim was checked.")
    off = groups["offline"]
    if off:
        s = f"Of the {len(off)} claims on the data set, the grid search and eq. (6), " + _join(
            _by_verdict(off, named=(DIFFERS, NOT_REPRODUCED, NOT_MEASURED))
        )
        n_setup = sum(c.verdict == SETUP for c in off)
        if n_setup:
            where = f" at scale {md_code(scale)}" if scale else ""
            s += f": the setup rows are the configuration's numbers{where}, not results"
        out.append(s + ".")
    else:
        out.append("No claim on the data set or the grid search was checked.")
    return out


def verdict_lines(claims: list[Claim]) -> list[str]:
    """One line per verdict word: its count here and its rule."""
    return [
        f"**{v}** ({sum(c.verdict == v for c in claims)}): {VERDICT_RULES[v]}"
        for v in (REPRODUCED, DIFFERS, NOT_REPRODUCED, NOT_MEASURED, SETUP)
    ]


def scale_line(scale: str | None, art, ev) -> str:
    """The scale the data was made at and what it sets, read from the artifacts."""
    sc = art.simulate_meta.get("scenario") or {}
    dur, rows = sc.get("duration_s"), int(art.simulate_meta["rows"])
    s = art.search
    by = art.selected.get("select_by", "br")
    sub = s[s["model"] == by] if "model" in s.columns else s
    grid = sorted(int(x) for x in sub["hidden"].unique()) if len(sub) else []
    seeds = int(sub["seed"].nunique()) if len(sub) and "seed" in sub.columns else 0
    bits = []
    k = episode_count(art.simulate_meta)
    if dur is not None and k > 1:
        bits.append(f"{k} training episodes of {fmt_num(float(dur), 3, 's')} ({fmt_num(rows, 0)} samples)")
    elif dur is not None:
        bits.append(f"a {fmt_num(float(dur), 3, 's')} training episode ({fmt_num(rows, 0)} samples)")
    else:
        bits.append(f"{fmt_num(rows, 0)} samples")
    if grid:
        shown = ", ".join(map(str, grid)) if len(grid) <= 8 else f"{grid[0]}–{grid[-1]} ({len(grid)} sizes)"
        bits.append(f"a grid of {shown} neurons × {seeds} seed{'s' if seeds != 1 else ''}")
    bits.append(f"{len(ev.scenarios)} closed-loop scenario{'s' if len(ev.scenarios) != 1 else ''}")
    name = md_code(scale) if scale else "unknown"
    what = {"ci": "small and fast, for CI", "full": "the paper's sizes"}.get(str(scale), md_text(scale))
    fixed = _join([label for label, _ in CONFIG_FIXED.values()])
    return (
        f"**Scale {name}** ({what}): {', '.join(bits)}. What the configuration fixes is *setup* at every "
        f"scale: {fixed}" + ("; `scale=full` runs the paper's sizes." if scale == "ci" else ".")
    )


__all__ = ["conclusion", "group", "scale_line", "verdict_lines", "NOT_MEASURED", "NOT_REPRODUCED"]
