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
    """The controller ``name``: a registry name, or a ``controllers.<name>`` entry with ``_target_``
    (your own class, constructed with the entry's other keys and run under ``name``)."""
    if name in CONTROLLERS:
        return CONTROLLERS[name](settings, inputs)
    return user_controller(name, settings.controllers.user[name])


def user_controller(name: str, entry):
    """A ``controllers.<name>`` entry (:class:`boostnet.pipeline.settings.UserEntry`) built and named."""
    from boostnet.controllers.base import named

    key = f"controllers.{name}"
    return named(build_controller(key, entry.target, dict(entry.params), f"{key}._target_"), name)


# --- Your own controllers: a Controller subclass from any importable module ------------------------
#: What a controller's name may be (the scenario names' rule): it names rows, legends and tables.
NAME_ALLOWED = "1-64 letters, digits, _ . + -, starting with a letter or digit"
TARGET_ALLOWED = (
    "module.Class or module:Class (an importable module: a .py file in the current folder or on PYTHONPATH)"
)


def check_name(key: str, name) -> str:
    """A controller's name (a registry name, a ``controllers.<name>`` entry, a Controller's ``name``)."""
    from boostnet.errors import ConfigError
    from boostnet.scenario import NAME_PATTERN

    if not isinstance(name, str) or not NAME_PATTERN.fullmatch(name):
        raise ConfigError(key, name, f"a controller name of {NAME_ALLOWED}")
    return name


def split_target(key: str, ref) -> tuple[str, str]:
    """``module.Class`` / ``module:Class`` -> (module, class name); one line otherwise."""
    import re

    from boostnet.errors import ConfigError

    ident = r"[A-Za-z_]\w*"
    if not isinstance(ref, str) or not re.fullmatch(rf"{ident}(\.{ident})*[.:]{ident}", ref):
        raise ConfigError(key, ref, TARGET_ALLOWED)
    module, _, cls = ref.rpartition(":") if ":" in ref else ref.rpartition(".")
    return module, cls


def controller_class(key: str, ref):
    """The Controller subclass ``ref`` names (``module.Class`` or ``module:Class``), imported.

    A missing module, a missing class, a module that fails to import or a class that is not a
    :class:`~boostnet.controllers.base.Controller` is one ConfigError naming ``key`` and ``ref``."""
    import importlib

    from boostnet.controllers.base import Controller
    from boostnet.errors import ConfigError

    module, cls = split_target(key, ref)
    try:
        mod = importlib.import_module(module)
    except ModuleNotFoundError as exc:
        if exc.name is not None and (module == exc.name or module.startswith(exc.name + ".")):
            raise ConfigError(key, ref, f"{TARGET_ALLOWED}; there is no module '{exc.name}'") from None
        raise ConfigError(
            key, ref, f"a module that imports ({module}: {type(exc).__name__}: {exc})"
        ) from None
    except Exception as exc:  # noqa: BLE001 - the user's module failed while importing: one line
        raise ConfigError(
            key, ref, f"a module that imports ({module}: {type(exc).__name__}: {exc})"
        ) from None
    obj = getattr(mod, cls, None)
    if obj is None:
        public = sorted(
            n
            for n, v in vars(mod).items()
            if isinstance(v, type) and issubclass(v, Controller) and v is not Controller
        )
        raise ConfigError(
            key, ref, f"a class of module {module} (it has no '{cls}'; its controllers: {public})"
        )
    if not (isinstance(obj, type) and issubclass(obj, Controller)):
        raise ConfigError(
            key,
            ref,
            "a subclass of boostnet.controllers.base.Controller (with decide(vc_v, il_a, vref_v, ctx))",
        )
    return obj


def build_controller(key: str, ref, params: dict, target_key: str | None = None):
    """``ref``'s class constructed with ``params`` (keyword arguments): a parameter it does not take,
    a required one not given, or a value its constructor refuses is one ConfigError under ``key``
    (the class itself is looked up under ``target_key``, default ``key``)."""
    import inspect

    from boostnet.errors import ConfigError

    cls = controller_class(target_key or key, ref)
    try:
        sig = inspect.signature(cls)
    except (TypeError, ValueError):
        sig = None
    if sig is not None:
        ps = sig.parameters
        takes_any = any(p.kind is p.VAR_KEYWORD for p in ps.values())
        accepted = [n for n, p in ps.items() if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)]
        for k in params:
            if not takes_any and k not in accepted:
                raise ConfigError(f"{key}.{k}", params[k], f"a parameter of {ref}: one of {accepted}")
        for n, p in ps.items():
            if (
                p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)
                and p.default is p.empty
                and n not in params
            ):
                raise ConfigError(f"{key}.{n}", "<missing>", f"a value (a required parameter of {ref})")
    try:
        return cls(**params)
    except ConfigError as exc:
        raise exc.within(key) from None
    except (TypeError, ValueError) as exc:
        raise ConfigError(
            key, dict(params), f"parameters that {ref} accepts ({type(exc).__name__}: {exc})"
        ) from None


def user_source(entry) -> dict:
    """What a ``controllers.<name>`` entry ran: its target and parameters, and the file and sha256
    of the module that holds its class (recorded in evaluate's meta.json: the pipeline does not
    track a module outside the project, so the record says which code made the rows)."""
    import inspect
    import sys

    from boostnet import artifact_io

    module, _ = split_target("_target_", entry.target)
    out = {"target": entry.target, "params": dict(entry.params)}
    try:
        path = inspect.getsourcefile(sys.modules[module])
    except (KeyError, TypeError):
        path = None
    if path:
        out.update(module_file=str(path), module_sha256=artifact_io.file_sha256(path))
    return out
