"""Every verdict of the report's reproduction table, on the synthetic report fixture, and each
verdict rule flipped by data in its own test (issue #21: 10 of the 15 verdicts were untested).

The expected verdicts follow from the fixture's numbers and the stated tolerances (claims.PAPER,
claims.TOLERANCES); each flip test changes the data just across one rule's boundary and back.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from boostnet.report.artifacts import load_artifacts
from boostnet.report.claims import TOLERANCES, Context, evaluate_claims
from boostnet.report.view import EvalView

from .report_fixture import EXPERT, PLANT, write_fixtures

ANN = "ann_br"

#: The fixture's verdicts, one per claim (all claims of the table).
FIXTURE_VERDICTS = {
    "dataset_rows": "setup",  # 2 001 rows, the paper has 30 001: the 0.1 s episode's (CONFIG_FIXED)
    "class_balance": "differs",  # minority 3.4 %, the paper's 23.9 % (tolerance 1 pt)
    "split": "setup",  # 60 / 20 / 20: a configuration fact
    "hidden": "setup",  # 5 selected, the paper 15: not in the searched grid 2, 5, 8 (CONFIG_FIXED)
    "search_resolves": "reproduced",  # the fixture's search curve (see test_search_resolves_rule)
    "accuracy": "reproduced",  # 97.3 % within Fig. 6's 97.3 +- 0.5 pt
    "literal": "not reproduced",  # boosted: false
    "settle": "not reproduced",  # 78 ms vs 20 +- 10 ms
    "disconnect": "reproduced",  # transient 0.01 % <= 1 %, settles to its final value, no limit cycle
    "reconnect": "reproduced",  # load current 4.75 A within 5 % of 4.9 A
    "reconnect_transient": "reproduced",  # transient 0.01 % <= 1 %
    "double": "reproduced",  # transient 0.02 % <= 1 %
    "offset": "reproduced",  # worst |steady-state error| 0.07 V <= 0.5 % of Vref
    "pi_overshoot_pi_paper": "differs",  # overshoots by far, but never settles
    "better_than_pi": "reproduced",  # ANN IAE far below the PI's on every scenario
    "like_mpc": "reproduced",  # every closed-loop metric within imitation's margins of the MPC's
    "fsw": "not reproduced",  # 200-300 Hz: spread 33 % > 10 % (first half fails)
    "computation": "not measured",  # no bench.json
}


@pytest.fixture(scope="module")
def arts(tmp_path_factory):
    return write_fixtures(tmp_path_factory.mktemp("artifacts"))


@pytest.fixture
def art(arts, tmp_path):
    """Freshly loaded artifacts (each test edits its own copy)."""
    return load_artifacts(arts, tmp_path / "reports", ("br", "mlp"))


def claims(art) -> dict:
    cx = Context(
        art=art, ev=EvalView(art.metrics, art.evaluate_meta), expert=EXPERT, plant=PLANT, tol=TOLERANCES
    )
    out = {c.key: c for c in evaluate_claims(cx)}
    assert len(out) == len(FIXTURE_VERDICTS)
    return out


def verdict(art, key) -> str:
    return claims(art)[key].verdict


def long_claims(art, **expert) -> dict:
    """The claims as the long-horizon pipeline (expert cost voltage) makes them."""
    ex = dict(EXPERT, cost="voltage", horizon=10, blocking=[1, 20], w_v=1.0, w_i=0.0, w_sw=0.0, **expert)
    cx = Context(art=art, ev=EvalView(art.metrics, art.evaluate_meta), expert=ex, plant=PLANT, tol=TOLERANCES)
    return {c.key: c for c in evaluate_claims(cx)}


def set_metric(art, controller, scenario, metric, value, segment=None):
    m = art.metrics
    sel = (m.controller == controller) & (m.scenario == scenario) & (m.metric == metric)
    if segment is not None:
        sel &= m.segment == segment
    assert sel.any(), (controller, scenario, metric, segment)
    m.loc[sel, "value"] = value


def get_metric(art, controller, scenario, metric, segment):
    m = art.metrics
    sel = (
        (m.controller == controller)
        & (m.scenario == scenario)
        & (m.metric == metric)
        & (m.segment == segment)
    )
    assert sel.sum() == 1
    return float(m.loc[sel, "value"].iloc[0])


def test_every_verdict_of_the_fixture(art):
    got = {k: c.verdict for k, c in claims(art).items()}
    assert got == FIXTURE_VERDICTS


# ---------------------------------------------------------------------------------------------
# one test per rule: the data moves across the rule's boundary
# ---------------------------------------------------------------------------------------------
def test_dataset_rows_rule(art):
    """A setting at every scale (the episode's periods + 1), the paper's count or not; a count the
    configured episode does not give is no setting: the data set is not the configured one."""
    c = claims(art)["dataset_rows"]
    assert c.verdict == "setup" and "0.100 s training episode at 20 kHz" in c.reason
    assert "not the paper's 30 001" in c.reason
    art.simulate_meta["rows"] = 30001
    art.simulate_meta["scenario"]["duration_s"] = 1.5
    c = claims(art)["dataset_rows"]
    assert c.verdict == "setup" and "30 001 samples, the paper's" in c.reason
    art.simulate_meta["rows"] = 30002
    c = claims(art)["dataset_rows"]
    assert c.verdict == "not measured" and "gives 30 001" in c.reason


@pytest.mark.parametrize(
    "n0,n1,expected",
    [
        (1520, 481, "reproduced"),  # ON is the minority at 24.0 %, paper 23.9 %
        (481, 1520, "reproduced"),  # OFF is the minority at 24.0 %: the paper's classes are unnamed
        (1480, 521, "differs"),  # minority 26.0 %: 2.1 pt off (the default data set's 2.5 pt is a real gap)
        (1520 + 24, 481 - 24, "differs"),  # minority 22.8 %: 1.1 pt off the other way
        (1510, 491, "reproduced"),  # minority 24.5 %: 0.6 pt off, within the 1 pt tolerance
    ],
)
def test_class_balance_rule(art, n0, n1, expected):
    art.simulate_meta["rows_per_class"] = {"0": n0, "1": n1}
    c = claims(art)["class_balance"]
    assert c.verdict == expected
    assert c.numbers["measured"] == pytest.approx(100.0 * n1 / (n0 + n1))


def test_split_rule(art):
    val, test = art.splits["val"], art.splits["test"]
    assert (len(art.splits["train"]), len(val), len(test)) == (1200, 400, 401)
    art.split_meta["fractions"] = {"train": 0.6, "val": 0.2, "test": 0.2}  # as the split stage records
    assert verdict(art, "split") == "setup"
    # 12 of 2001 rows moved from test to val: both shares 0.6 pt off the configured fractions
    art.splits["val"], art.splits["test"] = val.iloc[list(range(400)) + [0] * 12], test.iloc[12:]
    c = claims(art)["split"]
    assert c.verdict == "not measured" and "not the configured split" in c.reason
    # 8 rows (0.4 pt): within
    art.splits["val"], art.splits["test"] = val.iloc[list(range(400)) + [0] * 8], test.iloc[8:]
    assert verdict(art, "split") == "setup"
    # fractions configured unlike the paper's, and the data follows them: still a setting
    art.split_meta["fractions"] = {"train": 0.6, "val": 0.206, "test": 0.194}
    art.splits["val"], art.splits["test"] = val.iloc[list(range(400)) + [0] * 12], test.iloc[12:]
    c = claims(art)["split"]
    assert c.verdict == "setup" and "not the paper's fractions" in c.reason


def test_hidden_rule(art):
    art.selected["hidden"] = 15
    assert verdict(art, "hidden") == "reproduced"
    art.selected["hidden"] = 16  # the grid 2, 5, 8 lacks 15: the configuration decides (CONFIG_FIXED)
    c = claims(art)["hidden"]
    assert c.verdict == "setup" and "does not hold 15" in c.reason
    extra = art.search[art.search["hidden"] == 8].assign(hidden=15)  # a grid that holds 15: behaviour
    art.search = pd.concat([art.search, extra], ignore_index=True)
    assert verdict(art, "hidden") == "differs"


def test_accuracy_rule(art):
    """Two-sided around Fig. 6's 97.3 % (+- 0.5 pt): 100 % is not the paper's 97.3 %."""
    art.train["br"]["test_accuracy"] = 0.969  # 96.9 % >= 96.8 %
    assert verdict(art, "accuracy") == "reproduced"
    art.train["br"]["test_accuracy"] = 0.9775
    assert verdict(art, "accuracy") == "reproduced"
    art.train["br"]["test_accuracy"] = 0.967
    assert verdict(art, "accuracy") == "not reproduced"
    art.train["br"]["test_accuracy"], art.train["br"]["train_accuracy"] = 1.0, 0.9995
    c = claims(art)["accuracy"]
    assert c.verdict == "differs" and "99.95 % of its training split" in c.reason


def test_literal_rule(art):
    art.literal["boosted"] = True
    assert verdict(art, "literal") == "reproduced"
    art.literal = None
    assert verdict(art, "literal") == "not measured"


@pytest.mark.parametrize(
    "t_s,expected",
    [
        (0.025, "reproduced"),
        (0.0105, "reproduced"),
        (0.031, "not reproduced"),
        (0.009, "not reproduced"),
        (float("nan"), "not reproduced"),
    ],
)
def test_settle_rule(art, t_s, expected):
    set_metric(art, ANN, "paper_normal", "settling_time_s", t_s, segment=0)
    assert verdict(art, "settle") == expected


def _transient_rule(art, key, sc, g):
    """The "no transient" rule (issue 28, item 5) moved across each of its boundaries at segment g."""
    tol = TOLERANCES["transient_pct"]
    assert verdict(art, key) == "reproduced"
    # the deviation from the reference (a permanent droop) no longer counts: only the transient
    set_metric(art, ANN, sc, "undershoot_pct", 5.0, segment=g)
    set_metric(art, ANN, sc, "overshoot_pct", 5.0, segment=g)
    assert verdict(art, key) == "reproduced"
    set_metric(art, ANN, sc, "transient_pct", tol + 0.01, segment=g)
    c = claims(art)[key]
    assert c.verdict == "not reproduced" and "leaves the span to its final value" in c.reason
    set_metric(art, ANN, sc, "transient_pct", tol - 0.01, segment=g)
    c = claims(art)[key]
    assert c.verdict == "reproduced" and "from flipping" in c.reason  # 0.01 pt from the boundary
    set_metric(art, ANN, sc, "transient_pct", tol / 2, segment=g)
    assert "from flipping" not in claims(art)[key].reason
    # never settling to its final value, or a limit cycle, fails it too
    set_metric(art, ANN, sc, "settling_final_s", float("nan"), segment=g)
    assert "does not settle" in claims(art)[key].reason and verdict(art, key) == "not reproduced"
    set_metric(art, ANN, sc, "settling_final_s", 0.02, segment=g)
    set_metric(art, ANN, sc, "limit_cycle", 1.0, segment=g)
    assert "limit-cycles" in claims(art)[key].reason and verdict(art, key) == "not reproduced"
    set_metric(art, ANN, sc, "limit_cycle", 0.0, segment=g)
    assert verdict(art, key) == "reproduced"
    # another segment's transient is not the event's
    set_metric(art, ANN, sc, "transient_pct", 5.0, segment=0)
    assert verdict(art, key) == "reproduced"


def test_disconnect_rule(art):
    # segment 1 of paper_load_disconnect is the disconnection (0.4 s)
    _transient_rule(art, "disconnect", "paper_load_disconnect", 1)
    c = claims(art)["disconnect"]
    # the reason is read from the trace: the climb to the no-load resting point, not an energy spike
    assert "no-load resting point" in c.reason and "inductor's energy at the disconnection" not in c.reason


def test_reconnect_transient_rule(art):
    # segment 2 of paper_load_disconnect is the reconnection (0.5 s); the MPC's recovery beside it
    _transient_rule(art, "reconnect_transient", "paper_load_disconnect", 2)
    c = claims(art)["reconnect_transient"]
    assert "MPC" in c.measured and "dip below Vref" in c.reason


def test_offset_rule(art):
    """The steady-state offset after the load changes is its own row, for the ANN and the MPC."""
    tol = TOLERANCES["offset_pct"]
    sc, g = "paper_load_double", 1
    assert verdict(art, "offset") == "reproduced"
    over = tol / 100 * 95.0 * 1.02
    set_metric(art, ANN, sc, "steady_state_error_v", -over, segment=g)
    c = claims(art)["offset"]
    assert c.verdict == "not reproduced" and "where the MPC is not: double 20 Ω→10 Ω" in c.reason
    # ... the MPC's own droop as well: the ANN imitates it (no integral action)
    set_metric(art, "mpc", sc, "steady_state_error_v", -over, segment=g)
    c = claims(art)["offset"]
    assert c.verdict == "differs" and "no integral action" in c.reason and "mpc" in c.measured
    set_metric(art, ANN, sc, "steady_state_error_v", -tol / 100 * 95.0 * 0.98, segment=g)
    assert verdict(art, "offset") == "reproduced"
    # the disconnection's offset counts too
    set_metric(art, ANN, "paper_load_disconnect", "steady_state_error_v", over, segment=1)
    assert verdict(art, "offset") == "not reproduced"


def _reconnect_window(art):
    tr = art.traces
    return (
        (tr.controller == ANN)
        & (tr.scenario == "paper_load_disconnect")
        & (tr.t_s >= 0.59 - 1e-12)
        & (tr.t_s < 0.6 - 1e-12)
    )


def test_reconnect_rule(art):
    tr, w = art.traces, _reconnect_window(art)
    assert w.sum() == 10  # the last 10 ms of the reconnected segment (0.5-0.6 s), 1 ms samples
    # load current vc/R = 4.75 A; scale the output voltage so that it is 4.9 * 1.06 A: outside
    v = tr.loc[w, "vc_v"].to_numpy()
    tr.loc[w, "vc_v"] = v * (4.9 * 1.06 / np.mean(v / 20.0))
    tr.loc[w, "il_a"] = 8.0
    c = claims(art)["reconnect"]
    assert c.verdict == "differs" and "load current does not match" in c.reason
    # the inductor current within 5 % does not count: only the load current is the paper's figure
    tr.loc[w, "il_a"] = 4.9 * 0.96
    assert claims(art)["reconnect"].verdict == "differs"
    # the load current within 5 %: reproduced, and said to follow from regulation (Vref/R)
    tr.loc[w, "il_a"] = 8.0
    tr.loc[w, "vc_v"] = 20.0 * 4.9 * 1.04
    c = claims(art)["reconnect"]
    assert c.verdict == "reproduced" and "implied by regulation" in c.reason and "4.75 A" in c.reason
    assert c.numbers["measured"] == pytest.approx(4.9 * 1.04)
    # ... unless the inductor current cannot be what carries it (power balance: Vref i_out / (Vin i_L))
    tr.loc[w, "il_a"] = 95.0 * 4.9 * 1.04 / (70.0 * 0.49)  # efficiency 49 % < 50 %
    c = claims(art)["reconnect"]
    assert c.verdict == "not reproduced" and "power balance" in c.reason
    tr.loc[w, "il_a"] = 95.0 * 4.9 * 1.04 / (70.0 * 0.51)
    assert claims(art)["reconnect"].verdict == "reproduced"


def test_double_rule(art):
    # segment 1 of paper_load_double is the load step 20 -> 10 ohm at 0.5 s
    _transient_rule(art, "double", "paper_load_double", 1)


def test_pi_overshoot_rule(art):
    key, sc = "pi_overshoot_pi_paper", "paper_load_double"
    last = 1
    assert np.isnan(get_metric(art, "pi_paper", sc, "settling_time_s", last))
    set_metric(art, "pi_paper", sc, "settling_time_s", 0.05, segment=last)  # now it regulates
    assert verdict(art, key) == "reproduced"
    # overshoot not at least 1 pt above the ANN's: not reproduced
    os_ann = max(get_metric(art, ANN, sc, "overshoot_pct", g) for g in (0, 1))
    set_metric(art, "pi_paper", sc, "overshoot_pct", os_ann + 0.9)
    assert verdict(art, key) == "not reproduced"
    set_metric(art, "pi_paper", sc, "overshoot_pct", os_ann + 1.1)
    c = claims(art)[key]
    assert c.verdict == "reproduced" and "half the ±2 % band" in c.reason  # the margin's origin
    assert "from flipping" not in c.reason
    # 0.07 pt above the margin (the landed pi_tuned case): it says so
    set_metric(art, "pi_paper", sc, "overshoot_pct", os_ann + 1.07)
    c = claims(art)[key]
    assert c.verdict == "reproduced" and "0.07 pt from flipping" in c.reason
    set_metric(art, "pi_paper", sc, "overshoot_pct", os_ann + 0.95)
    c = claims(art)[key]
    assert c.verdict == "not reproduced" and "0.05 pt from flipping" in c.reason


def test_better_than_pi_rule(art):
    sc = "paper_load_disconnect"
    pi_iae = sum(get_metric(art, "pi_paper", sc, "iae_vs", g) for g in range(4))
    # the ANN's IAE above the PI's on one scenario (spread over its segments): the PI is better there
    set_metric(art, ANN, sc, "iae_vs", pi_iae / 4 + 1.0)
    c = claims(art)["better_than_pi"]
    assert c.verdict == "not reproduced" and c.reason == f"PI better: pi_paper on {sc}"
    # just below the PI's: the ANN is better everywhere again
    set_metric(art, ANN, sc, "iae_vs", pi_iae / 4 - 1.0)
    assert verdict(art, "better_than_pi") == "reproduced"
    # a PI without a finite IAE (diverged) loses; an ANN without one never wins
    set_metric(art, "pi_paper", sc, "iae_vs", float("nan"))
    assert verdict(art, "better_than_pi") == "reproduced"
    set_metric(art, ANN, sc, "iae_vs", float("nan"))
    assert verdict(art, "better_than_pi") == "not reproduced"


def test_better_than_pi_needs_a_pi(art):
    art.metrics = art.metrics[art.metrics.controller != "pi_paper"].reset_index(drop=True)
    assert verdict(art, "better_than_pi") == "not measured"


def test_like_mpc_agreement_is_a_diagnostic_not_the_verdict(art):
    """A chattering expert reaches the same average through many switch sequences: low agreement with
    every closed-loop metric inside the margins is still "performs like"."""
    for s in ("paper_normal", "paper_load_disconnect", "paper_load_double"):
        set_metric(art, ANN, s, "mpc_agreement", 0.56)
    c = claims(art)["like_mpc"]
    assert c.verdict == "reproduced" and c.numbers["agreement_pct"] == pytest.approx(56.0)
    assert "a diagnostic" in c.measured


def test_like_mpc_agreement_is_weighted_by_segment_duration(art):
    # paper_normal is one 0.8 s segment; paper_load_double has 0.5 s + 0.3 s.
    for s in ("paper_normal", "paper_load_disconnect", "paper_load_double"):
        set_metric(art, ANN, s, "mpc_agreement", 1.0)
    set_metric(art, ANN, "paper_load_double", "mpc_agreement", 0.80, segment=1)
    c = claims(art)["like_mpc"]
    assert c.numbers["agreement_pct"] == pytest.approx(100 * (2.4 - 0.3 * 0.2) / 2.4)


@pytest.mark.parametrize(
    "metric,delta_ok,delta_bad",
    [
        ("steady_state_error_v", 0.09, 0.11),  # |difference| <= 0.1 V
        ("steady_state_error_v", -0.09, -0.11),
        ("overshoot_pct", 0.45, 0.55),  # the MPC's + 0.5 pt
        ("undershoot_pct", 0.45, 0.55),
        ("peak_il_a", 1.5, 1.8),  # min(MPC x 1.05, max(40 A, MPC)) + 1 A: 12.9 A -> +1.645 A
    ],
)
def test_like_mpc_rule_metric_margins(art, metric, delta_ok, delta_bad):
    sc, g = "paper_load_double", 1
    y = get_metric(art, "mpc", sc, metric, g)
    set_metric(art, ANN, sc, metric, y + delta_ok, segment=g)
    assert verdict(art, "like_mpc") == "reproduced"
    set_metric(art, ANN, sc, metric, y + delta_bad, segment=g)
    c = claims(art)["like_mpc"]
    assert c.verdict == "not reproduced" and f"{metric} on {sc} seg {g}" in c.reason


def test_like_mpc_rule_settling_and_divergence(art):
    sc = "paper_normal"
    y = get_metric(art, "mpc", sc, "settling_time_s", 0)
    set_metric(art, ANN, sc, "settling_time_s", y * 1.05 + 0.001 - 1e-6)
    assert verdict(art, "like_mpc") == "reproduced"
    set_metric(art, ANN, sc, "settling_time_s", y * 1.05 + 0.001 + 1e-4)
    assert verdict(art, "like_mpc") == "not reproduced"
    set_metric(art, ANN, sc, "settling_time_s", y)
    set_metric(art, ANN, sc, "diverged", 1.0)
    assert verdict(art, "like_mpc") == "not reproduced"


def test_fsw_rule(art):
    set_metric(art, ANN, "paper_normal", "switching_freq_hz", 250.0)
    set_metric(art, ANN, "paper_load_disconnect", "switching_freq_hz", 250.0)
    set_metric(art, ANN, "paper_load_double", "switching_freq_hz", 240.0)  # spread 4 %
    assert verdict(art, "fsw") == "reproduced"
    set_metric(art, ANN, "paper_load_double", "switching_freq_hz", 220.0, segment=1)  # 12 %
    assert verdict(art, "fsw") == "not reproduced"
    # a segment where the ANN does not regulate is left out of the spread
    set_metric(art, ANN, "paper_load_double", "steady_state_error_v", 5.0, segment=1)
    c = claims(art)["fsw"]
    assert c.verdict == "reproduced" and "1 segment left out" in c.reason
    # the open-circuit segment (disconnection) does not count either
    set_metric(art, ANN, "paper_load_disconnect", "switching_freq_hz", 1000.0, segment=1)
    assert verdict(art, "fsw") == "reproduced"


def test_fsw_rule_judges_both_halves(art):
    """ "constant (unlike the MPC)": the ANN's spread within 10 % AND the MPC's above it."""
    for c in (ANN, "mpc"):
        for sc in ("paper_normal", "paper_load_disconnect", "paper_load_double"):
            set_metric(art, c, sc, "switching_freq_hz", 250.0)
    set_metric(art, "mpc", "paper_load_double", "switching_freq_hz", 224.0, segment=1)  # MPC 10.4 %
    c = claims(art)["fsw"]
    assert c.verdict == "reproduced" and "second half (unlike the MPC): holds" in c.reason
    # the MPC's frequencies as constant as the ANN's: the second half fails, and with it the claim
    set_metric(art, "mpc", "paper_load_double", "switching_freq_hz", 226.0, segment=1)  # 9.6 %
    c = claims(art)["fsw"]
    assert c.verdict == "not reproduced" and "first half (ANN constant): holds" in c.reason
    assert "second half (unlike the MPC): fails" in c.reason and c.numbers["mpc"] == pytest.approx(9.6)


def _bench(ops_ann, c_ann_us):
    return {
        "decision_cost": {
            "hidden": 5,
            "ann_flops": ops_ann,
            "mpc_flops": {"1": 29},
            "mpc_c_us": {"1": 0.012},
            "ann_by_hidden": {"5": {"c": c_ann_us}},
        }
    }


@pytest.mark.parametrize(
    "ops_ann,c_ann_us,expected",
    [
        (20, 0.010, "reproduced"),  # cheaper in both
        (20, 0.020, "differs"),  # cheaper in operations only
        (40, 0.010, "differs"),  # cheaper in compiled time only
        (40, 0.020, "not reproduced"),  # cheaper in neither
    ],
)
def test_computation_rule(art, ops_ann, c_ann_us, expected):
    art.bench = _bench(ops_ann, c_ann_us)
    assert verdict(art, "computation") == expected


def test_search_resolves_rule(art):
    """Range of the per-size mean validation accuracy against 2 x the median seed spread."""
    df = art.search
    sizes = sorted(df["hidden"].unique())
    base = {h: 0.80 + 0.02 * k for k, h in enumerate(sizes)}
    seeds = sorted(df["seed"].unique())
    assert len(seeds) >= 2 and len(sizes) >= 2
    for j, sd in enumerate(seeds):
        sel = df["seed"] == sd
        df.loc[sel, "val_accuracy"] = df.loc[sel, "hidden"].map(base) + (0.001 if j % 2 else -0.001)
    assert verdict(art, "search_resolves") == "reproduced"  # range 2 pt per size step >> 0.14 pt spread
    for j, sd in enumerate(seeds):  # a flat curve inside a large seed spread
        sel = df["seed"] == sd
        df.loc[sel, "val_accuracy"] = (
            0.80 + 0.001 * df.loc[sel, "hidden"] / max(sizes) + (0.05 if j % 2 else -0.05)
        )
    c = claims(art)["search_resolves"]
    assert c.verdict == "not reproduced" and "flat" in c.reason
    df["seed"] = seeds[0]  # one seed per size: no spread to compare with
    assert verdict(art, "search_resolves") == "not measured"


def test_literal_by_horizon_and_over_the_long_span(art):
    """One row per horizon of paper_literal.json; for the long expert a row on its own span,
    whose rule is |steady-state error| <= long_sse_v on paper_normal."""
    run10 = dict(art.literal, horizon=10, span_ms=0.5, boosted=False)
    art.literal = dict(art.literal, by_horizon=[dict(art.literal), run10])
    c = long_claims(art)
    assert c["literal"].verdict == "not reproduced" and c["literal_N10"].verdict == "not reproduced"
    assert "0.50 ms" in c["literal_N10"].claim
    assert long_claims(art)["literal_long"].verdict == "not measured"  # no long-span run recorded
    long = {
        "span_ms": 8.8,
        "horizon": 8,
        "blocking": [1, 25],
        "weight_by_length": True,
        "steady_state_error_v": 0.099,
        "settling_time_s": 0.091,
        "peak_il_a": 40.0,
    }
    art.literal["long"] = long
    c = long_claims(art)["literal_long"]
    assert c.verdict == "reproduced" and "8.80 ms" in c.claim
    art.literal["long"] = dict(long, steady_state_error_v=-0.101)
    assert long_claims(art)["literal_long"].verdict == "not reproduced"
    art.literal["long"] = dict(long, steady_state_error_v=None)  # never settled / diverged
    assert long_claims(art)["literal_long"].verdict == "not reproduced"
    assert "literal_long" not in {
        c.key
        for c in evaluate_claims(
            Context(
                art=art,
                ev=EvalView(art.metrics, art.evaluate_meta),
                expert=EXPERT,
                plant=PLANT,
                tol=TOLERANCES,
            )
        )
    }  # only for the long expert


def _decision_cost(art, ann_ns, expert_ns, ops_ann=400.0, nodes=400.0, sha=None):
    have = art.inputs.read_hashes["train/br/weights.npz"]
    return {
        "expert_long": {
            "span_ms": 9.05,
            "sequences": 1024,
            "c_bnb_ns": expert_ns,
            "c_enumerate_ns": 4 * expert_ns,
            "numpy_batched_ns": 30 * expert_ns,
            "nodes_bnb": nodes,
            "ops_bnb": 31 * nodes,
        },
        "expert_n1": {"c_ns": 8.0, "ops": 29},
        "networks": {"br": {"hidden": 10, "weights_sha256": sha or have, "c_ns": ann_ns, "ops": ops_ann}},
    }


@pytest.mark.parametrize(
    "ann_ns,expert_ns,expected",
    [
        (100.0, 5000.0, "reproduced"),  # cheaper in C and in operations
        (6000.0, 5000.0, "differs"),  # cheaper in operations only
    ],
)
def test_computation_against_both_experts(art, ann_ns, expert_ns, expected):
    art.decision_cost = _decision_cost(art, ann_ns, expert_ns)
    c = long_claims(art)
    assert c["computation"].verdict == expected
    assert c["computation_n1"].verdict == "not reproduced"  # 8 ns and 29 ops: nothing to lighten
    ratio = expert_ns / ann_ns
    assert ("goal ≥ 50×: met" in c["computation"].reason) == (ratio >= 50)


def test_computation_long_refuses_a_stale_or_missing_measurement(art):
    art.decision_cost = _decision_cost(art, 100.0, 5000.0, sha="0" * 64)
    c = long_claims(art)
    assert c["computation"].verdict == "not measured" and "another train/br" in c["computation"].reason
    art.decision_cost = None
    assert long_claims(art)["computation_n1"].verdict == "not measured"


def test_the_disconnect_claim_is_not_reproduced_when_the_ann_diverges_on_its_scenario(tmp_path):
    art = load_artifacts(write_fixtures(tmp_path / "d"), tmp_path / "r", ("br", "mlp"))
    assert verdict(art, "disconnect") == "reproduced"
    set_metric(art, ANN, "paper_load_disconnect", "diverged", 1.0, segment=2)  # a later segment
    assert verdict(art, "disconnect") == "not reproduced"
