"""Registries: the controllers a stage can run (name -> factory) and the network models it trains.

One list each, read by the settings (allowed names), the stages and the report.
"""

from __future__ import annotations

from dataclasses import asdict

#: The network models (their estimators: boostnet.learning.search.ESTIMATORS, which imports torch)
#: and the closed-loop controller that runs each one.
MODELS = {"br": "ann_br", "mlp": "ann_mlp"}
ANN_CONTROLLERS = {c: m for m, c in MODELS.items()}


def network_folder(name: str, settings) -> tuple[str, str]:
    """(folder under the data folder, producing stage) of an ANN controller's network.

    ``general.controller_source: dagger`` (dataset=general) makes ``ann_br`` the DAgger network.
    """
    model = ANN_CONTROLLERS[name]
    if name == "ann_br" and settings.general is not None and settings.general.controller_source == "dagger":
        return "dagger/dagger", "dagger"
    return f"train/{model}", "train"


def _mpc(settings, inputs):
    from boostnet.controllers import make_expert

    return make_expert(asdict(settings.expert))


def _ann(name):
    def make(settings, inputs):
        from boostnet.controllers.ann import ANNController

        folder, stage = network_folder(name, settings)
        arrays, meta = inputs.network(folder, stage)  # read (and hashed) through lineage
        return ANNController(arrays, meta["features"], name=name)

    return make


def _gains(cls_path: str, section: str):
    def make(settings, inputs):
        import importlib

        module, _, cls = cls_path.partition(":")
        return getattr(importlib.import_module(module), cls)(**asdict(getattr(settings.controllers, section)))

    return make


#: name -> factory(settings, inputs) -> Controller. ANN controllers read their network through
#: ``inputs`` (a boostnet.pipeline.lineage.Inputs), which records what was read.
CONTROLLERS = {
    "mpc": _mpc,
    **{c: _ann(c) for c in MODELS.values()},
    "pi_paper": _gains("boostnet.controllers.pi:PIPaper", "pi_paper"),
    "pi_tuned": _gains("boostnet.controllers.pi:PICascade", "pi_tuned"),
    "fixed_duty": _gains("boostnet.controllers.fixed:FixedDuty", "fixed_duty"),
}


def make_controller(name: str, settings, inputs):
    return CONTROLLERS[name](settings, inputs)
