"""Small helpers on the composed Hydra config (an OmegaConf DictConfig)."""

from __future__ import annotations

from omegaconf import DictConfig, OmegaConf


def to_dict(node) -> dict:
    """A config section (DictConfig, or a plain mapping) as plain, resolved Python containers."""
    return OmegaConf.to_container(node, resolve=True) if isinstance(node, DictConfig) else dict(node)


def experiment_config(cfg: DictConfig) -> dict:
    """The resolved config without ``paths``: where artifacts go is not what they contain."""
    d = to_dict(cfg)
    d.pop("paths", None)
    return d
