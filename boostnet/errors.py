"""One error type for bad input: it renders as a single line naming key, value and what is allowed."""

from __future__ import annotations


class ConfigError(ValueError):
    """Invalid configuration or input file. ``str(err)`` is the one line shown to the user."""

    def __init__(self, key: str, value, allowed: str):
        self.key, self.value, self.allowed = key, value, allowed
        super().__init__(f"{key}={value!r} is not allowed: expected {allowed}")


class MissingArtifactError(FileNotFoundError):
    """An input artifact is missing or unreadable; names the stage that makes it."""

    def __init__(self, path, stage: str, why: str = "missing"):
        self.path, self.stage = str(path), stage
        super().__init__(f"{path} is {why}: run the '{stage}' stage first (make {stage})")


class SimulationError(RuntimeError):
    """Non-finite or runaway state in a run that was not allowed to diverge."""
