"""Whole-config validation, run before any stage does any work (``one_line_errors`` calls it).

Every stage checks the whole composed config, not only its own section, so a bad value anywhere
is reported at once with one line (key, value, what is allowed) and nothing is written.
"""

from __future__ import annotations

import numpy as np
from omegaconf import DictConfig, OmegaConf

from boostnet.controllers import FixedDuty, make_expert
from boostnet.controllers.ann import FEATURES
from boostnet.errors import ConfigError
from boostnet.learning.split import check_fractions
from boostnet.scenario import load_scenario

from ._common import ROOT, SCENARIO_DIR, check_seed, plant_model, to_dict


def validate_config(cfg: DictConfig) -> None:
    seed = check_seed(cfg)
    model = plant_model(cfg)
    make_expert(to_dict(cfg.expert))
    if OmegaConf.select(cfg, "split") is not None:
        check_fractions({p: cfg.split[p] for p in ("train", "val", "test")})
    feats = OmegaConf.select(cfg, "features")
    if feats is not None:
        for f in feats:
            if f not in FEATURES:
                raise ConfigError("features", f, f"names from {sorted(FEATURES)}")
    if OmegaConf.select(cfg, "search") is not None:
        from .search import check_config as search_check
        search_check(cfg)
    if OmegaConf.select(cfg, "train") is not None:
        from .train import check_config as train_check
        train_check(cfg)
    ctrl = OmegaConf.select(cfg, "controllers")
    if ctrl is not None:
        from boostnet.controllers.pi import PICascade, PIPaper
        for key, cls in (("pi_paper", PIPaper), ("pi_tuned", PICascade), ("fixed_duty", FixedDuty)):
            if key in ctrl:
                try:
                    cls(**to_dict(ctrl[key]))
                except TypeError as exc:  # unknown or missing gain names
                    raise ConfigError(f"controllers.{key}", to_dict(ctrl[key]), f"the keys of {cls.__name__} ({exc})") from None
    ev = OmegaConf.select(cfg, "evaluate")
    if ev is not None:
        from .evaluate import CONTROLLERS
        for name in ev.controllers:
            if name not in CONTROLLERS:
                raise ConfigError("evaluate.controllers", name, f"names from {list(CONTROLLERS)}")
        for ref in ev.scenarios:
            load_scenario(ref, SCENARIO_DIR, ROOT, rng=np.random.default_rng(seed), default_vin_v=model["vin_v"])
        for key in ("band", "steady_window_s", "diverge_v"):
            val = ev.get(key)
            if isinstance(val, bool) or not isinstance(val, (int, float)) or not np.isfinite(val) or val <= 0:
                raise ConfigError(f"evaluate.{key}", val, "a finite number > 0")
