"""ngspice as the plant's referee (issue #19): boostnet's open-loop fixed-duty runs against a SPICE
netlist of the same converter built from real devices (boostnet/ngspice.py).

The two differ by design: ngspice's diode drops Vd ~ 0.03-0.04 V (N Vt ln(1 + I/IS)) and its
switch has RON = 1 mOhm, where boostnet's are ideal. Every tolerance below is tied to that:

* the predicted deviation is boostnet's own exact flows with a constant drop Vd (the OFF mode
  sees Vin - Vd) and rL + RON while ON (``drop_model_waveform``), Vd the drop ngspice's diode has
  at the run's operating current (measured by an ngspice .op);
* in steady state the averaged model gives it in closed form: CCM v and i shift by
  -(1-D) Vd / Vin - D RON / ((1-D)^2 R + rL) (about -0.04 %), DCM v by -Vd / (2 V - Vin) (v (v - Vin)
  = Vin^2 D^2 T R / 2L with V - Vin -> V + Vd - Vin; about -0.02 %).

Skipped without ngspice, unless BOOSTNET_REQUIRE_NGSPICE=1 (CI), where a missing ngspice fails.
"""

from __future__ import annotations

import math
import os

import numpy as np
import pytest

from boostnet import ngspice as ns
from boostnet.plant import averaged_steady_state_v

PLANT_100UF = dict(vin_v=70.0, l_h=10e-3, rl_ohm=0.08, c_f=100e-6, fs_hz=20000.0)  # conf/plant/paper_100uF
T_S = 1.0 / PLANT_100UF["fs_hz"]

# CCM: D = 0.3, 20 ohm, 100 uF from (0 A, 70 V): the capacitor first discharges to ~51 V while the
# 10 mH current builds up, rings up to ~114 V (LC at 159 Hz, damping time ~4 ms), and has settled
# (to ripple level) well before 600 periods = 30 ms.
# ngspice's maximum step T / steps: its Gear-2 error is second order in it. At the sampling instants
# T / 100 differs from T / 1000 by 8e-6 V in CCM; in DCM T / 200 differs from T / 2000 by 7e-5 V
# (T / 100: 2.6e-4 V): far below the tolerances, so ngspice's step control does not limit the test.
CCM = dict(plant=PLANT_100UF, duty=0.3, load_ohm=20.0, n=600, vc0_v=70.0, il0_a=0.0, steps=100)
# DCM: the boost is in DCM when 2L / (R T) < D (1-D)^2, i.e. R > 2.7 kOhm at D = 0.3 with L = 10 mH.
# At 5 kOhm the DCM output is ~117 V. With C = 100 uF the DCM pole (~RC/2 = 0.25 s) would need
# ~10^4 periods to settle; C = 2 uF (w0 T = 0.35 < pi/4, boostnet's resolvability limit) settles in a
# few hundred periods, after a start-up of 12 CCM periods from (0 A, 70 V).
DCM = dict(
    plant=dict(PLANT_100UF, c_f=2e-6), duty=0.3, load_ohm=5000.0, n=400, vc0_v=70.0, il0_a=0.0, steps=200
)

STEADY = 50  # periods averaged for the steady state (both runs have settled well before)
# The steady-state shift's closed forms are first order in Vd and RON on the averaged model; they leave
# out the ripple (second order, ~(di/i)^2) and Vd's variation across the ripple: 10 % of the shift.
TOL_STEADY = 0.10
# The constant-drop model uses one Vd; the junction's drop is N Vt ln(1 + I/IS), 0.033 V at 0.1 A and
# 0.038 V at 7 A, so over the currents of these runs (0.1-9.3 A CCM start-up, 0-0.4 A DCM) it is off by
# up to ~15 % of Vd: the residual ngspice - drop model stays within 15 % of the predicted deviation.
TOL_RESIDUAL = 0.15
# Ripple: the drop enters the OFF slope (Vin - v - Vd) / L; 15 % of Vd (6 mV) against |Vin - v| >= ~20 V
# is 3e-4, the 1 ns gate edges 1e-9 / 15e-6 = 7e-5 of an interval: 1e-3 per period.
TOL_RIPPLE = 1e-3
# ngspice's leakage at i_L = 0 (diode blocked): Vin / ROFF = 70 nA through the open switch (+ IS).
I_ZERO_A = 2 * PLANT_100UF["vin_v"] / ns.MODELS.switch_roff_ohm


@pytest.fixture(scope="module")
def ngspice():
    if not ns.available():
        msg = "ngspice not installed (apt-get install ngspice)"
        if os.environ.get("BOOSTNET_REQUIRE_NGSPICE") == "1":
            pytest.fail(msg + " and BOOSTNET_REQUIRE_NGSPICE=1")
        pytest.skip(msg)
    return ns.version()


def _runs(case: dict, vd_current_a: float):
    kw = dict(vc0_v=case["vc0_v"], il0_a=case["il0_a"])
    args = (case["plant"], case["duty"], case["load_ohm"], case["n"])
    ng = ns.simulate_ngspice(*args, **kw, steps_per_period=case["steps"])
    bn = ns.boostnet_waveform(*args, **kw)
    vd = float(ns.measure_diode_drop([vd_current_a])[0])
    dm = ns.drop_model_waveform(*args, **kw, vd_v=vd, ron_ohm=ns.MODELS.switch_ron_ohm)
    return dict(ng=ng, bn=bn, dm=dm, vd_v=vd, vs_bn=ns.compare(ng, bn), vs_dm=ns.compare(ng, dm),
                dm_bn=ns.compare(ns.as_points(dm), bn))  # fmt: skip


@pytest.fixture(scope="module")
def ccm(ngspice):
    p, d, r = CCM["plant"], CCM["duty"], CCM["load_ohm"]
    # Vd at the steady inductor (= diode, while OFF) current Vout / (R (1-D)) of the averaged model.
    i_op = averaged_steady_state_v(p["vin_v"], d, p["rl_ohm"], r) / (r * (1 - d))
    return _runs(CCM, i_op)


@pytest.fixture(scope="module")
def dcm(ngspice):
    p, d = DCM["plant"], DCM["duty"]
    i_pk = p["vin_v"] * d * T_S / p["l_h"]  # the DCM current triangle's peak (0.105 A)
    return _runs(DCM, i_pk / 2)  # Vd at the triangle's mean current


def _check_samples_and_ripple(res):
    """Sampling instants and per-period ripple: ngspice = the constant-drop model within tolerance."""
    pred, resid = res["dm_bn"], res["vs_dm"]
    # Predicted deviation at the sampling instants (every period boundary, start-up included) and
    # the residual ngspice - drop model: within TOL_RESIDUAL of the prediction (Vd's variation).
    assert resid["max_abs_dv_v"] <= TOL_RESIDUAL * pred["max_abs_dv_v"], (resid, pred)
    assert resid["max_abs_di_a"] <= TOL_RESIDUAL * pred["max_abs_di_a"], (resid, pred)
    # Peak-to-peak ripple of v and i inside every period (start-up included): TOL_RIPPLE.
    assert resid["max_rel_dripple_v"] <= TOL_RIPPLE, resid
    assert resid["max_rel_dripple_i"] <= TOL_RIPPLE, resid


def test_ccm_steady_state_shift_is_the_diode_drop(ccm):
    c, p, d, r = ccm["vs_bn"], CCM["plant"], CCM["duty"], CCM["load_ohm"]
    shift = -(1 - d) * ccm["vd_v"] / p["vin_v"] - d * ns.MODELS.switch_ron_ohm / (
        (1 - d) ** 2 * r + p["rl_ohm"]
    )
    assert -6e-4 < shift < -3e-4  # the issue's ~0.05 % (a sanity check of the formula's inputs)
    assert c["steady_rel_dv"] == pytest.approx(shift, rel=TOL_STEADY), c
    assert c["steady_rel_di"] == pytest.approx(shift, rel=TOL_STEADY), c


def test_ccm_samples_and_ripple(ccm):
    c = ccm["vs_bn"]
    # Really CCM at the end: the current never reaches zero in the steady periods.
    assert np.min(ccm["bn"].grid_il_a[-STEADY:]) > 6.0
    assert np.min(ccm["ng"].at(ccm["bn"].grid_t_s[-STEADY:])[1]) > 6.0
    # The run covers a real transient (v swings ~50-114 V) before settling.
    assert np.ptp(ccm["bn"].vc_v) > 50.0 and c["ripple_v_v"] < 1.0
    _check_samples_and_ripple(ccm)


def _dcm_periods(il_boundary_a, grid_il_a, zero_a):
    """Per period: does i_L end at zero and stay there for at least 10 % of the period?"""
    ends = np.abs(il_boundary_a[1:]) <= zero_a
    held = np.mean(np.abs(grid_il_a) <= zero_a, axis=1) >= 0.10
    return ends & held


def test_dcm_enters_dcm_in_both_tools(dcm):
    bn, ng = dcm["bn"], dcm["ng"]
    in_bn = _dcm_periods(bn.il_a, bn.grid_il_a, 0.0)  # boostnet's DCM current is exactly 0
    v_k, i_k = ng.at(bn.t_s)
    in_ng = _dcm_periods(i_k, ng.at(bn.grid_t_s)[1], I_ZERO_A)
    first_bn, first_ng = int(np.argmax(in_bn)), int(np.argmax(in_ng))
    # The same start-up period (CCM) is followed by DCM in every period after it, in both tools.
    assert first_bn == first_ng and 0 < first_bn < DCM["n"] // 10, (first_bn, first_ng)
    assert in_bn[first_bn:].all() and in_ng[first_ng:].all()
    # ... with a real current pulse in each of those periods (not a dead converter).
    assert np.min(np.max(bn.grid_il_a[first_bn:], axis=1)) > 0.1


def test_dcm_steady_state_shift_is_the_diode_drop(dcm):
    c, p = dcm["vs_bn"], DCM["plant"]
    v = c["steady_vc_v"]
    shift = -dcm["vd_v"] / (2 * v - p["vin_v"])
    assert -4e-4 < shift < -1e-4
    assert c["steady_rel_dv"] == pytest.approx(shift, rel=TOL_STEADY), c


def test_dcm_samples_and_ripple(dcm):
    _check_samples_and_ripple(dcm)


# ---------------------------------------------------------------------------------------------
# Without ngspice: the netlist, the errors, the drop model's machinery
# ---------------------------------------------------------------------------------------------
def test_netlist_cards():
    text = ns.netlist(PLANT_100UF, 0.3, 20.0, 10, vc0_v=71.0, il0_a=0.5, steps_per_period=200)
    for card in ("VIN in 0 DC 70", "RL in na 0.08", "L1 na sw 0.01 IC=0.5", "C1 out 0 0.0001 IC=71",
                 "RLOAD out 0 20", "D1 sw out DM", ".model DM D(", "S1 sw 0 ctl 0 SWM", "UIC",
                 "reltol=1e-06", ".model SWM SW(VT=0.5 VH=0 RON=0.001 ROFF=1000000000.0)"):  # fmt: skip
        assert card in text, card
    tran = next(ln for ln in text.splitlines() if ln.startswith(".tran")).split()
    tstep, tstop, tstart, tmax = map(float, tran[1:5])
    assert (tstep, tstart, tran[5]) == (pytest.approx(T_S / 200), 0.0, "UIC")
    assert tstop == pytest.approx(10 * T_S) and tmax == pytest.approx(T_S / 200)
    assert "RLOAD" not in ns.netlist(PLANT_100UF, 0.3, math.inf, 10, vc0_v=71.0, il0_a=0.5)
    assert ns.gate_source(1.0, T_S, 1e-9) == "DC 1" and ns.gate_source(0.0, T_S, 1e-9) == "DC 0"


def test_gate_edges_centred_on_the_switching_instants():
    parts = ns.gate_source(0.3, T_S, 1e-9).removeprefix("PULSE(").removesuffix(")").split()
    v1, v2, td, tr, tf, pw, per = map(float, parts)
    assert (v1, v2, per) == (1.0, 0.0, T_S)
    assert td + tr / 2 == pytest.approx(0.3 * T_S, abs=1e-18)  # OFF at D T
    assert td + tr + pw + tf / 2 == pytest.approx(T_S, abs=1e-18)  # ON again at T


def test_missing_ngspice_is_one_line_error():
    with pytest.raises(ns.NgspiceError, match="not found on PATH") as err:
        ns.simulate_ngspice(PLANT_100UF, 0.3, 20.0, 2, vc0_v=70.0, il0_a=0.0, binary="no-such-ngspice-xyz")
    assert "\n" not in str(err.value)


def test_bad_inputs_are_one_line_errors():
    for kw, key in (
        (dict(duty=1.5), "duty"),
        (dict(load_ohm=0.0), "load_ohm"),
        (dict(n_periods=0), "n_periods"),
    ):
        args = dict(plant=PLANT_100UF, duty=0.3, load_ohm=20.0, n_periods=3) | kw
        with pytest.raises(ValueError, match=key):
            ns.netlist(**args, vc0_v=70.0, il0_a=0.0)


def test_drop_model_without_drops_is_boostnet():
    """The constant-drop model at Vd = RON = 0 reproduces the simulator (so its prediction is
    boostnet plus the drops, nothing else)."""
    for case in (CCM, DCM):
        args = (case["plant"], case["duty"], case["load_ohm"], 200)
        kw = dict(vc0_v=case["vc0_v"], il0_a=case["il0_a"])
        bn = ns.boostnet_waveform(*args, **kw)
        dm = ns.drop_model_waveform(*args, **kw, vd_v=0.0, ron_ohm=0.0)
        np.testing.assert_allclose(dm.vc_v, bn.vc_v, rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(dm.il_a, bn.il_a, rtol=1e-12, atol=1e-9)
