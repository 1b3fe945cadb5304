"""What each estimator parameter may be, declared once (boostnet.constraints), in the manner of
scikit-learn's ``_parameter_constraints``: the estimators (:class:`boostnet.learning.trainbr.BRNetwork`,
:class:`boostnet.learning.mlp.MLPNetwork`) check their parameters with these, and the settings'
``models.br.*`` / ``models.mlp.*`` keys are declared with the same objects. Torch-free: the settings
import it before any model is built. ``random_state`` is boostnet.errors.check_random_state's.
"""

from __future__ import annotations

from boostnet.constraints import Boolean, Integer, Options, Real

SOLVERS = ("lbfgs", "adam", "sgd")

#: BRNetwork (MATLAB trainbr's parameters, boostnet.learning.trainbr).
BR = {
    "hidden": Integer(1),
    "epochs": Integer(1),
    "mu": Real(0, None, "neither"),
    "mu_dec": Real(0, 1, "neither", allowed="a number in (0, 1)"),
    "mu_inc": Real(1, None, "neither", allowed="a number > 1"),
    "mu_max": Real(0, None, "neither"),
    "min_grad": Real(0, None, "left"),
    "threshold": Real(),
    "remove_constant": Boolean(),
    "min_grad_on": Options(("data", "objective")),
    "n_threads": Integer(1, none_ok=True),
}

#: MLPNetwork (scikit-learn's MLPClassifier's, boostnet.learning.mlp).
MLP = {
    "hidden": Integer(1),
    "max_iter": Integer(1),
    "alpha": Real(0, None, "left"),
    "tol": Real(0, None, "neither"),
    "solver": Options(SOLVERS),
}
