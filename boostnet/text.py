"""Counted words in the lines the package prints and the report writes: "1 controller", "2 controllers"."""

from __future__ import annotations


def noun(n, word: str, many: str | None = None) -> str:
    """``word`` for one, its plural (``many``, default ``word + "s"``) for any other count."""
    return word if n == 1 else (many or word + "s")


def plural(n, word: str, many: str | None = None) -> str:
    """``"{n} {word}"`` with the word in the number ``n`` asks for: plural(1, "run") == "1 run"."""
    return f"{n} {noun(n, word, many)}"
