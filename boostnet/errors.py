"""One error type for bad input: it renders as a single line naming key, value and what is allowed."""

from __future__ import annotations


class ConfigError(ValueError):
    """Invalid configuration or input file. ``str(err)`` is the one line shown to the user."""

    def __init__(self, key: str, value, allowed: str):
        self.key, self.value, self.allowed = key, value, allowed
        msg = f"{key}={value!r} is not allowed: expected {allowed}"
        # One line whatever the input holds (names from files may contain line breaks).
        super().__init__(msg.replace("\r", "\\r").replace("\n", "\\n"))

    def __reduce__(self):  # survives pickling (joblib workers send it back to the stage)
        return ConfigError, (self.key, self.value, self.allowed)

    def within(self, prefix: str) -> ConfigError:
        """The same error with its key as the caller knows it (``horizon`` -> ``expert.horizon``)."""
        return ConfigError(f"{prefix}.{self.key}", self.value, self.allowed)


class OverrideError(ConfigError):
    """Overrides that do not compose, as the one line the composer made of it (it names the override
    the user typed and what is allowed; the caller's own overrides are not echoed)."""

    def __init__(self, line: str):
        self.key, self.value, self.allowed = "overrides", line, line
        ValueError.__init__(self, line.replace("\r", "\\r").replace("\n", "\\n"))

    def __reduce__(self):
        return OverrideError, (self.value,)

    def within(self, prefix: str) -> OverrideError:
        return self


class within:
    """``with within("expert"): MPC(**cfg)``: a ConfigError raised inside names ``expert.<key>``.

    The library names its own parameters; the layer that read them from a config section says which.
    """

    def __init__(self, prefix: str):
        self.prefix = prefix

    def __enter__(self):
        return self

    def __exit__(self, kind, exc, tb):
        if isinstance(exc, ConfigError):
            raise exc.within(self.prefix) from None
        return False


class MissingArtifactError(FileNotFoundError):
    """An input artifact is missing or unreadable; names the stage that makes it."""

    def __init__(self, path, stage: str, why: str = "missing"):
        self.path, self.stage, self.why = str(path), stage, why
        msg = f"{path} is {why}: run the '{stage}' stage first"
        super().__init__(msg.replace("\r", "\\r").replace("\n", "\\n"))  # one line, whatever a path holds

    def __reduce__(self):  # survives pickling (joblib workers send it back to the stage)
        return MissingArtifactError, (self.path, self.stage, self.why)


class CheckFailed(RuntimeError):
    """A stage finished and wrote its evidence, but a check it ran did not pass (exit status 1)."""


class SimulationError(RuntimeError):
    """Non-finite or runaway state in a run that was not allowed to diverge."""


def finite_float(value) -> float | None:
    """``float(value)`` when that is finite, else None: also for an integer too large for a float
    (``10**400``, which ``float()`` refuses with an OverflowError) and a non-number."""
    import math

    try:
        x = float(value)
    except (OverflowError, TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def check_number(key: str, value, ok, allowed: str, kind=(int, float)) -> float:
    """``value`` as a finite float satisfying ``ok``, else a ConfigError naming ``key``.

    ``kind``: the accepted types (``isinstance``; bool never), e.g. ``numbers.Real`` to accept numpy
    scalars too, ``numbers.Integral`` for integer parameters.
    """

    if isinstance(value, bool) or not isinstance(value, kind):
        raise ConfigError(key, value, allowed)
    x = finite_float(value)
    if x is None or not ok(x):
        raise ConfigError(key, value, allowed)
    return x


def check_random_state(value, generators: bool = False):
    """An estimator's ``random_state``: None or an integer >= 0 (with ``generators``, also a numpy
    Generator or SeedSequence); else a ConfigError naming ``random_state``."""
    import numbers

    import numpy as np

    if generators and isinstance(value, (np.random.Generator, np.random.SeedSequence)):
        return value
    if not (
        value is None or (isinstance(value, numbers.Integral) and not isinstance(value, bool) and value >= 0)
    ):
        raise ConfigError(
            "random_state",
            value,
            "None, an integer >= 0 or a numpy Generator" if generators else "None or an integer >= 0",
        )
    return value
