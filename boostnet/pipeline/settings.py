"""Typed settings: the schema of every config section, checked once before any stage works.

The defaults live in ``conf/`` only; this module declares what each key is (its type and the
values allowed) as dataclasses, one per section. :func:`load` checks the whole composed config
against them: an unknown key (in a config file, an override or a ``+key=``) or a bad value ends
in one :class:`~boostnet.errors.ConfigError` naming the key, the value and what is allowed (for
an unknown key: the known keys). It returns the typed :class:`Settings` that the stage bodies
read. Cross-field and model checks (scenario files, controller gains, the MPC) are the runner's.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass, field, fields, is_dataclass
from typing import get_args, get_type_hints

from boostnet.constraints import Boolean, Constraint, Integer, Options, Real, Text
from boostnet.errors import ConfigError, within
from boostnet.learning.params import BR, MLP
from boostnet.network import C_ACTIVATIONS
from boostnet.plant import MAX_RL_OHM

# --- Value kinds: field(metadata=...) says what a value may be ------------------------------------
# The constraints of boostnet.constraints (Real, Integer, Options, Text, Boolean): each checks a
# value and lists the values it must refuse, from which tests/test_constraints.py makes its cases.


def _list(item, allowed, nonempty=True, unique=False):
    """A list whose every item passes ``item``; any problem names the whole list and ``allowed``."""

    def check(key, v):
        if (
            not isinstance(v, (list, tuple))
            or (nonempty and not v)
            or (unique and len(set(map(str, v))) != len(v))
        ):
            raise ConfigError(key, v, allowed)
        try:
            return [item(key, x) for x in v]
        except ConfigError:
            raise ConfigError(key, v, allowed) from None

    return check


def _n_jobs(key, v):
    if isinstance(v, bool) or not isinstance(v, numbers.Integral) or not (v == -1 or 1 <= v <= MAX_JOBS):
        raise ConfigError(key, v, f"an integer in 1..{MAX_JOBS}, or -1 (all cores)")
    return int(v)


def kind(check, note: str | None = None):
    """A field whose value ``check(key, value)`` returns (checked) or refuses with a ConfigError;
    ``note`` (markdown) goes beside its name in docs/contract.md's generated keys table (a field
    whose check is an :class:`Options` lists its choices there without one)."""
    return field(metadata={"check": check, **({"note": note} if note else {})})


MAX_DURATION_S = 100.0  # 2 M periods at 20 kHz: what one simulate run may allocate before it starts
# Sizes that allocate, bounded before any work (the runner checks periods x memory on top).
MAX_FS_HZ = 1e6  # 50x the paper's 20 kHz: beyond it a period is shorter than the model's time scales
MAX_HIDDEN = 1000  # neurons: BR's Gauss-Newton matrix grows as weights^2 (~300 MB at 1000)
MAX_HIDDEN_SIZES = 100  # sizes in one search grid (each is fitted search.seeds times per model)
MAX_JOBS = 64  # worker processes: each holds a copy of the data (and leaves a memmap folder if killed)
# The report's largest figure is 12.2 x 9.2 in: at 600 dpi that is 40 Mpx (160 MB as RGBA).
MIN_DPI, MAX_DPI = 10, 600
MAX_DECISION_GRID = 1000  # points per axis: n^2 MPC evaluations per decision map
MIN_HTML_BYTES = 100_000  # smaller than the text of any report: a budget no dpi can meet
POSITIVE = Real(0, None, "neither")  # a finite number > 0
NONNEG = Real(0, None, "left")  # a finite number >= 0
FRACTION = Real(0, 1, "neither", allowed="a fraction in (0, 1)")
NAME = Text()
BOOL = Boolean()


def _duration(key, v):
    """simulate.duration_s: (0, MAX_DURATION_S] seconds (a value meant as milliseconds is named)."""
    from boostnet.scenario import seconds_hint

    fits = lambda x: 0 < x <= MAX_DURATION_S  # noqa: E731
    allowed = f"null or a number in (0, {MAX_DURATION_S:g}] s"
    try:
        return Real(0, MAX_DURATION_S, "right", allowed=allowed)(key, v)
    except ConfigError:
        raise ConfigError(key, v, allowed + seconds_hint(v, fits)) from None


def _scenario_ref(key, v):
    if not isinstance(v, str) or not v.strip():
        raise ConfigError(key, v, "a shipped scenario name (conf/scenario/) or a path to a YAML file")
    return v


def _features(key, v):
    from boostnet.controllers.ann import FEATURES  # what a closed-loop network can measure

    return _list(
        Options(tuple(FEATURES)), f"a non-empty list of distinct names from {sorted(FEATURES)}", unique=True
    )(key, v)


def _models(key, v):
    from .registry import MODELS

    return _list(
        Options(tuple(MODELS)), f"a non-empty list of distinct names from {list(MODELS)}", unique=True
    )(key, v)


def _model(key, v):
    from .registry import MODELS

    return Options(tuple(MODELS))(key, v)


def _hidden_list(key, v):
    allowed = f"a non-empty list of at most {MAX_HIDDEN_SIZES} distinct integers in 1..{MAX_HIDDEN}"
    if isinstance(v, (list, tuple)) and len(v) > MAX_HIDDEN_SIZES:
        raise ConfigError(key, f"<{len(v)} sizes>", allowed)
    return _list(Integer(1, MAX_HIDDEN), allowed, unique=True)(key, v)


def one_or_list(v):
    """A single name or path given where a list is expected (``evaluate.scenarios=x.yaml`` on the
    command line, without brackets) is a one-element list, not a sequence of characters."""
    return [v] if isinstance(v, str) else v


def controllers_allowed(user=()) -> str:
    from .registry import CONTROLLERS

    return (
        f"a non-empty list of distinct names from {[*CONTROLLERS, *user]} "
        "(your own controller: a controllers.<name> entry with _target_)"
    )


def _controllers(key, v):
    """Names only here; :func:`load` checks each against the registry and the controllers section."""
    v = one_or_list(v)
    return _list(Text(), controllers_allowed(), unique=True)(key, v)


def _scenarios(key, v):
    v = one_or_list(v)
    return _list(_scenario_ref, "a non-empty list of distinct scenario names or paths", unique=True)(key, v)


# --- The sections ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class Paths:
    """where the artifacts go: relative paths resolve against the project root, never Hydra's run
    folder; neither folder may lie inside the other"""

    data_dir: str = kind(NAME)
    reports_dir: str = kind(NAME)
    seed_from: str | None = kind(
        Text(none_ok=True),
        "`null` or a data folder: before a stage runs, the upstream stage folders it reads and "
        "`paths.data_dir` lacks are linked (hard links) from there, in a single run or a multirun",
    )


@dataclass(frozen=True)
class Plant:
    """the converter (`plant=paper`: Table II, C = 100 mF; `plant=paper_100uF`)"""

    name: str = kind(NAME)
    vin_v: float = kind(POSITIVE)
    l_h: float = kind(POSITIVE)
    rl_ohm: float = kind(Real(0, MAX_RL_OHM, "both"))
    c_f: float = kind(POSITIVE)
    fs_hz: float = kind(Real(0, MAX_FS_HZ, "right", allowed=f"a number in (0, {MAX_FS_HZ:g}] Hz"))


def _blocking(key, v):
    from boostnet.controllers.mpc_long import MAX_BLOCK_PERIODS

    allowed = f"a non-empty list of integers in 1..{MAX_BLOCK_PERIODS} (periods per move; the last repeats)"
    return _list(Integer(1, MAX_BLOCK_PERIODS), allowed)(key, v)


#: The long-horizon expert's keys (cost ``voltage``, conf/expert/mpc_long.yaml); absent for the others.
LONG_EXPERT_KEYS = ("blocking", "w_v", "w_i", "w_sw", "i_limit_a", "search", "weight_by_length")


@dataclass(frozen=True)
class Expert:
    """the MPC the network imitates (`docs/paper-notes.md` section 6); the keys from `blocking` on
    belong to `expert=mpc_long` (cost `voltage`) only"""

    name: str = kind(NAME)
    horizon: int = kind(Integer(1, 14), "moves: 1..10; 1..14 for cost `voltage`")
    cost: str = kind(Options(("current_reference", "paper_literal", "voltage")))
    k_a_per_v: float = kind(POSITIVE)
    i_bias_a: float = kind(Real())
    i_max_a: float = kind(POSITIVE)
    load_feedforward: bool = kind(BOOL)
    blocking: list | None = kind(_blocking)
    w_v: float | None = kind(NONNEG)
    w_i: float | None = kind(NONNEG)
    w_sw: float | None = kind(NONNEG)
    i_limit_a: float | None = kind(
        Real(0, None, "neither", none_ok=True, allowed="null or a finite number > 0")
    )
    search: str | None = kind(Options(("enumerate", "bnb")))
    weight_by_length: bool | None = kind(BOOL)


@dataclass(frozen=True)
class PIPaperGains:
    """the paper's PI controller (`pi_paper`)"""

    kp: float = kind(Real())
    ki: float = kind(Real())
    d_max: float = kind(Real())


@dataclass(frozen=True)
class PITunedGains:
    """the cascaded PI (`pi_tuned`; `python -m boostnet.pipeline.tune` re-derives the gains)"""

    kp_v: float = kind(Real())
    ki_v: float = kind(Real())
    kp_i: float = kind(Real())
    ki_i: float = kind(Real())
    i_max_a: float = kind(Real())
    d_max: float = kind(Real())


@dataclass(frozen=True)
class FixedDutySetting:
    """the open-loop duty (`fixed_duty`)"""

    duty: float = kind(Real())


@dataclass(frozen=True)
class UserEntry:
    """``controllers.<name>: {_target_: module.Class, <parameter>: <value>, ...}``: your own
    controller (a Controller subclass), constructed with the other keys as keyword arguments."""

    target: str
    params: dict


@dataclass(frozen=True)
class Controllers:
    pi_paper: PIPaperGains
    pi_tuned: PITunedGains
    fixed_duty: FixedDutySetting
    #: name -> UserEntry: every entry of the section that has a ``_target_`` (not a key of its own)
    user: dict = field(default_factory=dict, metadata={"entries": True})


TARGET = "_target_"


def _user_entries(raw: dict, prefix: str) -> tuple[dict, dict]:
    """The ``controllers`` section split into (the shipped gains, {name: UserEntry}): an entry with
    ``_target_`` is your own controller; its name must not be a registry name, its ``_target_``
    must read module.Class and its other keys are keyword arguments (the runner imports and builds
    it: a parameter the class does not take is refused there)."""
    from .registry import CONTROLLERS, NAME_ALLOWED, check_name, split_target

    rest, user = {}, {}
    for name, v in raw.items():
        if not (isinstance(v, dict) and TARGET in v):
            rest[name] = v
            continue
        key = f"{prefix}{name}"
        if name in CONTROLLERS:
            raise ConfigError(
                f"{key}.{TARGET}",
                v[TARGET],
                f"your controller under a name other than the shipped ones {list(CONTROLLERS)} ({NAME_ALLOWED})",
            )
        check_name(key, name)
        split_target(f"{key}.{TARGET}", v[TARGET])
        params = {k: x for k, x in v.items() if k != TARGET}
        for k, x in params.items():
            if not isinstance(k, str) or not k.isidentifier():
                raise ConfigError(f"{key}.{k}", x, f"a keyword parameter name of {v[TARGET]} (an identifier)")
        user[name] = UserEntry(target=v[TARGET], params=params)
    return rest, user


@dataclass(frozen=True)
class Simulate:
    """the training episode(s)"""

    scenario: str = kind(_scenario_ref, "a shipped name or a YAML path")
    duration_s: float | None = kind(
        lambda k, v: None if v is None else _duration(k, v), "of each episode; `null`: the scenario's"
    )
    episodes: int = kind(Integer(1, 1000), "1: the paper's one episode")
    stride: int = kind(Integer(1, 1000), "every stride-th period's sample kept; 1: every period")
    progress: bool = kind(BOOL)


@dataclass(frozen=True)
class Split:
    """the split"""

    train: float = kind(FRACTION)
    val: float = kind(FRACTION)
    test: float = kind(FRACTION, "`train` + `val` + `test` = 1")
    stratify: bool = kind(BOOL)
    method: str = kind(Options(("random", "blocked")))


@dataclass(frozen=True)
class BRParams:
    """trainbr settings (the estimator's own declarations, `boostnet.learning.params`)"""

    epochs: int = kind(BR["epochs"])
    mu: float = kind(BR["mu"])
    mu_dec: float = kind(BR["mu_dec"])
    mu_inc: float = kind(BR["mu_inc"])
    mu_max: float = kind(BR["mu_max"])
    min_grad: float = kind(BR["min_grad"])
    remove_constant: bool = kind(BR["remove_constant"])
    min_grad_on: str = kind(BR["min_grad_on"])


@dataclass(frozen=True)
class MLPParams:
    """the scikit-learn baseline"""

    solver: str = kind(MLP["solver"])
    max_iter: int = kind(MLP["max_iter"])
    alpha: float = kind(MLP["alpha"])
    tol: float = kind(MLP["tol"])


@dataclass(frozen=True)
class Models:
    br: BRParams
    mlp: MLPParams


@dataclass(frozen=True)
class Search:
    """the grid search and the size's selection"""

    models: list = kind(_models)
    hidden: list = kind(_hidden_list)
    seeds: int = kind(Integer(1))
    epochs: int | None = kind(Integer(1, none_ok=True), "`null`: the training's budget")
    select_by: str = kind(_model)
    rule: str = kind(Options(("closed_loop", "one_se", "best")))
    per_model: bool = kind(BOOL, "each model's size by the rule on its own candidates")
    n_jobs: int = kind(_n_jobs)
    progress: bool = kind(BOOL)


@dataclass(frozen=True)
class Train:
    """the final fits"""

    models: list = kind(_models)
    hidden: int | None = kind(Integer(1, MAX_HIDDEN, none_ok=True), "`null`: `search/selected.json`")
    restarts: int = kind(Integer(1, 100))
    select: str = kind(Options(("closed_loop", "val_accuracy", "evidence", "first")))


@dataclass(frozen=True)
class ImitationMargins:
    """how far the network's closed-loop metrics may lie from the expert's"""

    settling_rel: float = kind(NONNEG)
    settling_abs_s: float = kind(POSITIVE)
    sse_v: float = kind(POSITIVE)
    overshoot_pt: float = kind(POSITIVE)
    peak_il_rel: float = kind(NONNEG)
    peak_il_abs_a: float = kind(POSITIVE)
    i_max_a: float = kind(POSITIVE)


@dataclass(frozen=True)
class Imitation:
    """the closed-loop rule of "performs like the expert" (`boostnet.imitation`): the selection's and
    the report's verdict"""

    scenarios: list = kind(_scenarios, "the validation scenarios, `conf/scenario/select/`")
    margins: ImitationMargins


@dataclass(frozen=True)
class Evaluate:
    """the closed-loop comparison"""

    controllers: list = kind(
        _controllers, "registry names and the `controllers.<name>` entries with `_target_`"
    )
    scenarios: list = kind(_scenarios, "shipped names or YAML paths")
    band: float = kind(POSITIVE)
    steady_window_s: float = kind(POSITIVE)
    osc_window_s: float = kind(
        POSITIVE, "the window for ripple, limit cycles and `regulates`, at most half a segment"
    )
    diverge_v: float = kind(POSITIVE)
    literal_check: bool = kind(BOOL)
    literal_horizons: list = kind(
        _list(Integer(1, 10), "a non-empty list of distinct integers in 1..10", unique=True), "N in 1..10"
    )
    progress: bool = kind(BOOL)


@dataclass(frozen=True)
class Tolerances:
    """The verdicts' acceptance margins (conf/config.yaml explains each; boostnet.report.claims)."""

    accuracy_pt: float = kind(NONNEG)
    class_share_pt: float = kind(NONNEG)
    split_pt: float = kind(NONNEG)
    settle_ms: float = kind(NONNEG)
    transient_pct: float = kind(NONNEG)
    offset_pct: float = kind(NONNEG)
    fragile_share: float = kind(NONNEG)
    current_rel: float = kind(NONNEG)
    efficiency_min: float = kind(NONNEG)
    overshoot_margin_pt: float = kind(NONNEG)
    fsw_spread_rel: float = kind(NONNEG)
    computation_ratio_goal: float = kind(NONNEG)
    long_sse_v: float = kind(NONNEG)
    search_resolution_k: float = kind(NONNEG)


@dataclass(frozen=True)
class Report:
    """the report (`tolerances`: the verdicts' margins, each explained in `conf/config.yaml`)"""

    clip_v_factor: float = kind(POSITIVE)
    clip_i_factor: float = kind(POSITIVE)
    zoom_pre_s: float = kind(NONNEG)
    zoom_post_s: float = kind(POSITIVE)
    zoom_clip: float = kind(POSITIVE)
    dpi: int = kind(Integer(MIN_DPI, MAX_DPI))
    max_html_bytes: int = kind(Integer(MIN_HTML_BYTES))
    decision_load_ohm: float = kind(POSITIVE)
    decision_grid: int = kind(Integer(2, MAX_DECISION_GRID))
    tolerances: Tolerances = field()


@dataclass(frozen=True)
class Export:
    """the export and its verification; `activation: rational` writes the C files with tanh's [7/6]
    rational (no libm call, error at most 1e-4, added to the verification's bound; the ONNX models
    keep tanh)"""

    cc: str | None = kind(Text(none_ok=True), "`null`: `$CC`, else `cc`")
    max_listed: int = kind(Integer(0))
    closed_loop: list = kind(_list(_scenario_ref, "a list of scenario names or paths", nonempty=False))
    activation: str = kind(Options(C_ACTIVATIONS))


@dataclass(frozen=True)
class Dagger:
    """DAgger against behaviour cloning (`python -m stages.dagger`: `make general`, `make long`)"""

    rounds: int = kind(Integer(0))
    episodes: int = kind(Integer(1))
    eval_episodes: int = kind(Integer(1))
    eval_overrides: dict | None = kind(
        lambda k, v: (
            v if v is None or isinstance(v, dict) else _fail(k, v, "null or a mapping of dataset.* keys")
        )
    )
    hidden: int | None = kind(Integer(1, MAX_HIDDEN, none_ok=True))
    epochs: int = kind(Integer(1))
    restarts: int = kind(Integer(1))
    replicates: int = kind(Integer(1))
    n_jobs: int = kind(_n_jobs)
    ablation: list = kind(_list(_features, "a list of feature lists", nonempty=False))
    heldout: list = kind(_list(_scenario_ref, "a list of scenario names or paths", nonempty=False))
    baseline_network: str | None = kind(Text(none_ok=True))
    progress: bool = kind(BOOL)


@dataclass(frozen=True)
class Scale:
    """the sizes' preset (`scale=full`, `scale=ci`)"""

    name: str = kind(NAME)


@dataclass(frozen=True)
class General:
    """`dataset=general` only: where the evaluated network comes from"""

    controller_source: str = kind(Options(("dagger", "train")))


@dataclass(frozen=True)
class Mismatch:
    """`+sweep=mismatch` only: the plant's L and C scaled"""

    l_scale: float = kind(POSITIVE)
    c_scale: float = kind(POSITIVE)


def _fail(key, v, allowed):
    raise ConfigError(key, v, allowed)


def _dataset(key, v):
    """``dataset=paper`` has only its name; ``dataset=general`` is checked by boostnet.dataset."""
    if not isinstance(v, dict) or v.get("name") not in ("paper", "general"):
        raise ConfigError(
            f"{key}.name", v.get("name") if isinstance(v, dict) else v, "paper or general (conf/dataset/)"
        )
    if v["name"] == "paper":
        extra = sorted(set(v) - {"name"})
        if extra:
            raise ConfigError(
                f"{key}.{extra[0]}", v[extra[0]], "no other key with dataset=paper (known keys: ['name'])"
            )
        return dict(v)
    from boostnet.dataset import check_spec

    with within(key):
        return check_spec(v)


@dataclass(frozen=True)
class Settings:
    """The whole composed config, typed. ``general`` and ``mismatch`` exist only in their variants."""

    paths: Paths
    plant: Plant
    expert: Expert
    controllers: Controllers
    dagger: Dagger
    seed: int = kind(Integer(0, 2**31 - 1))  # seed + restart index must stay a valid 32-bit seed
    simulate: Simulate = field()
    split: Split = field()
    features: list = kind(_features)
    models: Models = field()
    search: Search = field()
    train: Train = field()
    imitation: Imitation = field()
    evaluate: Evaluate = field()
    report: Report = field()
    export: Export = field()
    dataset: dict = kind(_dataset)
    scale: Scale = field()
    general: General | None = field()
    mismatch: Mismatch | None = field()


OPTIONAL_SECTIONS = {"general", "mismatch"}
OPTIONAL_KEYS = {(Paths, "seed_from")} | {(Expert, k) for k in LONG_EXPERT_KEYS}


def _section_type(tp):
    """The dataclass a field holds (``X | None`` -> X), else None."""
    if is_dataclass(tp):
        return tp
    for a in get_args(tp):
        if is_dataclass(a):
            return a
    return None


def field_paths(cls=None, prefix: str = "") -> set[str]:
    """Every dotted settings path: the sections and their fields (``search``, ``search.hidden``,
    ``imitation.margins.sse_v``): what the stage graph's ``keys`` may name (a test holds it to it)."""
    cls = Settings if cls is None else cls
    hints = get_type_hints(cls)
    out = set()
    for f in fields(cls):
        out.add(f"{prefix}{f.name}")
        sub = _section_type(hints[f.name])
        if sub is not None and not f.metadata.get("check"):
            out |= field_paths(sub, f"{prefix}{f.name}.")
    return out


def declared_constraints(cls=None, prefix: str = "") -> list[tuple[str, Constraint]]:
    """(dotted key, constraint) of every field declared with a :mod:`boostnet.constraints`
    constraint, in declaration order: what tests/test_constraints.py makes its bad-value cases of,
    and docs/robustness.md's table of what each setting may be (tools/constraint_table.py). The
    top-level call adds the ``dataset.*`` keys of ``dataset=general`` (boostnet.dataset.SPEC)."""
    if cls is None:
        from boostnet.dataset import SPEC  # pandas: only for the table and the tests

        return declared_constraints(Settings) + [(f"dataset.{k}", c) for k, c in SPEC.items()]
    hints = get_type_hints(cls)
    out = []
    for f in fields(cls):
        check = f.metadata.get("check")
        if isinstance(check, Constraint):
            out.append((f"{prefix}{f.name}", check))
        sub = _section_type(hints[f.name])
        if check is None and sub is not None:
            out += declared_constraints(sub, f"{prefix}{f.name}.")
    return out


def _build(cls, raw, prefix: str):
    if not isinstance(raw, dict):
        raise ConfigError(prefix, raw, f"a mapping with the keys {[f.name for f in fields(cls)]}")
    hints = get_type_hints(cls)
    entries = {}
    if cls is Controllers:
        raw, entries = _user_entries(raw, prefix)
    known = [f.name for f in fields(cls) if not f.metadata.get("entries")]
    unknown = sorted(set(raw) - set(known), key=str)
    if unknown:
        k = unknown[0]
        allowed = f"a known key of {prefix.rstrip('.') or 'the config'}: {known}"
        if cls is Controllers:
            allowed += f", or your own controller: {{{TARGET}: module.Class, <parameter>: <value>, ...}}"
        raise ConfigError(f"{prefix}{k}", raw[k], allowed)
    values = {}
    for f in fields(cls):
        key = f"{prefix}{f.name}"
        if f.metadata.get("entries"):
            values[f.name] = entries
            continue
        if f.name not in raw:
            if (cls, f.name) in OPTIONAL_KEYS or (cls is Settings and f.name in OPTIONAL_SECTIONS):
                values[f.name] = None
                continue
            raise ConfigError(key, "<missing>", "a value (the key is missing from the config)")
        sub = _section_type(hints[f.name])
        if sub is not None and "check" not in f.metadata:
            values[f.name] = _build(sub, raw[f.name], f"{key}.")
        else:
            values[f.name] = f.metadata["check"](key, raw[f.name])
    return cls(**values)


def _check_expert(ex: Expert) -> None:
    """The long keys belong to cost ``voltage`` (the long-horizon MPC), and it needs all of them."""
    given = [k for k in LONG_EXPERT_KEYS if getattr(ex, k) is not None]
    if ex.cost == "voltage":
        for k in LONG_EXPERT_KEYS:
            if getattr(ex, k) is None and k != "i_limit_a":
                raise ConfigError(
                    f"expert.{k}", "<missing>", "a value (cost voltage: see conf/expert/mpc_long.yaml)"
                )
        if len(ex.blocking) > ex.horizon:
            raise ConfigError(
                "expert.blocking", list(ex.blocking), f"at most expert.horizon = {ex.horizon} entries"
            )
        if ex.w_v == 0 and ex.w_i == 0:
            raise ConfigError(
                "expert.w_v", ex.w_v, "a number > 0 (or expert.w_i > 0): the cost needs a tracking term"
            )
    else:
        if given:
            raise ConfigError(
                f"expert.{given[0]}",
                getattr(ex, given[0]),
                "absent unless expert.cost is voltage (expert=mpc_long)",
            )
        if ex.horizon > 10:
            raise ConfigError(
                "expert.horizon",
                ex.horizon,
                "an integer in 1..10 (2^N sequences are enumerated; expert=mpc_long goes further)",
            )


def load(cfg) -> Settings:
    """The composed config (DictConfig or dict), checked against the schema, as :class:`Settings`."""
    from .config import to_dict

    raw = to_dict(cfg)
    s = _build(Settings, raw, "")
    total = s.split.train + s.split.val + s.split.test
    if abs(total - 1.0) > 1e-9:
        raise ConfigError(
            "split.train+split.val+split.test", float(f"{total:.12g}"), "fractions summing to 1 (within 1e-9)"
        )
    _check_expert(s.expert)
    from .registry import CONTROLLERS

    known = [*CONTROLLERS, *s.controllers.user]
    if any(c not in known for c in s.evaluate.controllers):
        raise ConfigError(
            "evaluate.controllers", list(s.evaluate.controllers), controllers_allowed(s.controllers.user)
        )
    if s.search.select_by not in s.search.models:
        raise ConfigError("search.select_by", s.search.select_by, f"one of search.models {s.search.models}")
    if s.dataset.get("name") == "general":  # its own episodes and stride: the keys would do nothing
        for key in ("episodes", "stride"):
            if getattr(s.simulate, key) != 1:
                raise ConfigError(
                    f"simulate.{key}",
                    getattr(s.simulate, key),
                    f"1 with dataset=general (it has dataset.{key})",
                )
    return s
