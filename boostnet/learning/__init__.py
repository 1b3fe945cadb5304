"""Learning: MATLAB-style mapminmax scaling and the trainbr (Bayesian-regularised LM) network."""

from boostnet.learning.scaling import MapMinMax
from boostnet.learning.trainbr import (
    BRNetwork,
    evidence_fixed_point,
    evidence_update,
    forward_numpy,
    log_evidence,
)

__all__ = ["BRNetwork", "MapMinMax", "evidence_fixed_point", "evidence_update", "forward_numpy", "log_evidence"]
