"""What a parameter may be, declared once, in the manner of scikit-learn's ``Interval`` and
``StrOptions``: each constraint checks a value (``check(key, value)`` returns it, or raises a
ConfigError naming the key, the value and ``allowed``) and can list values it must refuse and
values it must take, from which the tests generate their bad-value cases.

``Real(0, None, closed="neither")`` is a finite number > 0; ``Integer(1, 14)`` an integer in 1..14;
``Options(("random", "blocked"))`` one of those strings; ``Boolean()`` true or false; ``Text()`` a
non-empty string. ``none_ok=True`` adds null. The one finite-number rule
(:func:`boostnet.errors.check_number`: no bool, no NaN or infinity, no integer past a float) is the
numbers' check.
"""

from __future__ import annotations

import math
import numbers

from .errors import ConfigError, check_number, finite_float

#: Values no number, integer, string or boolean constraint takes (besides its own out-of-range ones).
_HUGE = 10**400  # past a float: the OverflowError of issue 33, refused in one line


def _g(x) -> str:
    return f"{x:g}" if isinstance(x, float) else str(x)


class Constraint:
    """Base: ``allowed`` is the message's "expected ..." text."""

    allowed = ""
    none_ok = False

    def __call__(self, key: str, value):
        if value is None and self.none_ok:
            return None
        return self.check(key, value)

    def check(self, key: str, value):  # pragma: no cover - every subclass has its own
        raise NotImplementedError

    def bad_values(self) -> list:
        """Values the constraint must refuse (each with a ConfigError naming the key)."""
        return [] if self.none_ok else [None]

    def good_values(self) -> list:
        """Values it must take."""
        return [None] if self.none_ok else []

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.allowed!r})"


class Real(Constraint):
    """A finite real number in an interval; ``closed``: which ends belong (left, right, both, neither)."""

    def __init__(
        self, lo=None, hi=None, closed: str = "both", *, none_ok: bool = False, allowed: str | None = None
    ):
        if closed not in ("left", "right", "both", "neither"):
            raise ValueError(f"closed={closed!r}")
        self.lo, self.hi, self.closed, self.none_ok = lo, hi, closed, none_ok
        self.allowed = (allowed or self._describe()) + (" or null" if none_ok and not allowed else "")

    def _describe(self) -> str:
        lo_in, hi_in = self.closed in ("left", "both"), self.closed in ("right", "both")
        if self.lo is None and self.hi is None:
            return "a finite number"
        if self.hi is None:
            return f"a finite number {'>=' if lo_in else '>'} {_g(self.lo)}"
        if self.lo is None:
            return f"a finite number {'<=' if hi_in else '<'} {_g(self.hi)}"
        return (
            f"a finite number in {'[' if lo_in else '('}{_g(self.lo)}, {_g(self.hi)}{']' if hi_in else ')'}"
        )

    def ok(self, x: float) -> bool:
        lo_in, hi_in = self.closed in ("left", "both"), self.closed in ("right", "both")
        if self.lo is not None and not (x >= self.lo if lo_in else x > self.lo):
            return False
        return self.hi is None or (x <= self.hi if hi_in else x < self.hi)

    def check(self, key, value):
        check_number(key, value, self.ok, self.allowed, kind=numbers.Real)
        return value  # as given: an integer stays an integer in the recorded config

    def bad_values(self) -> list:
        out = [*super().bad_values(), True, "1", [1.0], math.nan, math.inf, -math.inf, _HUGE, -_HUGE]
        for end, inside in (
            (self.lo, self.closed in ("left", "both")),
            (self.hi, self.closed in ("right", "both")),
        ):
            if end is not None and not inside:
                out.append(end)
        if self.lo is not None:
            out.append(self.lo - max(1.0, abs(self.lo)))
        if self.hi is not None:
            out.append(self.hi + max(1.0, abs(self.hi)))
        return out

    def good_values(self) -> list:
        if self.lo is not None and self.hi is not None:
            mid = (self.lo + self.hi) / 2
        elif self.lo is not None:
            mid = self.lo + 1.0
        elif self.hi is not None:
            mid = self.hi - 1.0
        else:
            mid = 0.5
        return [*super().good_values(), mid]


class Integer(Constraint):
    """An integer (not a bool) in ``lo..hi`` (either end open when None)."""

    def __init__(self, lo=None, hi=None, *, none_ok: bool = False, allowed: str | None = None):
        self.lo, self.hi, self.none_ok = lo, hi, none_ok
        if allowed is not None:
            self.allowed = allowed
            return
        if lo is not None and hi is not None:
            allowed = f"an integer in {lo}..{hi}"
        else:
            allowed = "an integer" + (f" >= {lo}" if lo is not None else "")
        self.allowed = allowed + (" or null" if none_ok else "")

    def check(self, key, value):
        if (
            isinstance(value, bool)
            or not isinstance(value, numbers.Integral)
            or finite_float(value) is None  # past a float: the one finite-number rule
            or (self.lo is not None and value < self.lo)
            or (self.hi is not None and value > self.hi)
        ):
            raise ConfigError(key, value, self.allowed)
        return int(value)

    def bad_values(self) -> list:
        out = [*super().bad_values(), True, 1.5, "1", math.nan]
        if self.hi is None:
            out.append(_HUGE)
        if self.lo is not None:
            out.append(self.lo - 1)
        if self.hi is not None:
            out.append(self.hi + 1)
        return out

    def good_values(self) -> list:
        v = self.lo if self.lo is not None else (self.hi if self.hi is not None else 0)
        return [*super().good_values(), v]


class Options(Constraint):
    """One of the given strings."""

    def __init__(self, choices, *, none_ok: bool = False, allowed: str | None = None):
        self.choices, self.none_ok = tuple(choices), none_ok
        self.allowed = allowed or f"one of {list(self.choices)}"

    def check(self, key, value):
        if not isinstance(value, str) or value not in self.choices:
            raise ConfigError(key, value, self.allowed)
        return value

    def bad_values(self) -> list:
        return [*super().bad_values(), "", "not-an-option", 1, True, self.choices[0].upper() + "_"]

    def good_values(self) -> list:
        return [*super().good_values(), *self.choices]


class Text(Constraint):
    """A non-empty string."""

    def __init__(self, *, none_ok: bool = False):
        self.none_ok = none_ok
        self.allowed = "a non-empty string" + (" or null" if none_ok else "")

    def check(self, key, value):
        if not isinstance(value, str) or not value.strip():
            raise ConfigError(key, value, self.allowed)
        return value

    def bad_values(self) -> list:
        return [*super().bad_values(), "", "  ", 1, True, ["a"]]

    def good_values(self) -> list:
        return [*super().good_values(), "a"]


class Boolean(Constraint):
    """true or false (not 0, 1 or a string)."""

    allowed = "true or false"

    def check(self, key, value):
        if not isinstance(value, bool):
            raise ConfigError(key, value, self.allowed)
        return value

    def bad_values(self) -> list:
        return [None, 0, 1, "true", "yes"]

    def good_values(self) -> list:
        return [True, False]


class Pair(Constraint):
    """A ``[low, high]`` pair of finite numbers, low <= high, each end taken by ``item`` (a Real)."""

    def __init__(self, item: Real):
        self.item = item
        self.allowed = "a [low, high] pair of finite numbers"

    def check(self, key, value):
        if not isinstance(value, (list, tuple)) or len(value) != 2:
            raise ConfigError(key, value, self.allowed)
        try:
            lo, hi = (check_number(key, x, lambda _: True, self.allowed, kind=numbers.Real) for x in value)
        except ConfigError:
            raise ConfigError(key, value, self.allowed) from None  # the pair, not the one number
        if not (self.item.ok(lo) and self.item.ok(hi) and lo <= hi):
            raise ConfigError(key, value, f"{self.allowed}, low <= high, each {self.item.allowed}")
        return [lo, hi]

    def bad_values(self) -> list:
        out = [*super().bad_values(), 1.0, [1.0], [1.0, 2.0, 3.0], [True, 1.0], [math.nan, 1.0], [1.0, _HUGE]]
        g = self.item.good_values()[-1]
        out.append([g + 1.0, g])  # high below low
        if self.item.lo is not None:
            out.append([self.item.lo - max(1.0, abs(self.item.lo)), g])
        return out

    def good_values(self) -> list:
        g = self.item.good_values()[-1]
        return [*super().good_values(), [g, g], [g, g + 0.5] if self.item.ok(g + 0.5) else [g, g]]


def validate_parameters(constraints: dict, params: dict) -> dict:
    """Each parameter checked by its constraint (scikit-learn's ``_parameter_constraints`` manner):
    ``{name: checked value}``, or the first bad one's ConfigError naming it."""
    return {name: c(name, params[name]) for name, c in constraints.items()}
