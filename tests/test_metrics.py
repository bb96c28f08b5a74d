"""cosim.analysis.metrics against hand computations, closed-form integrals and python-control."""

import math

import control
import numpy as np
import pytest

from cosim.analysis import metrics


def test_tracking_metrics_by_hand():
    t = np.array([0.0, 1.0, 2.0, 4.0])
    r = np.array([1.0, 1.0, 1.0, 1.0])
    y = np.array([0.0, 2.0, 1.0, 0.5])  # e = [1, -1, 0, 0.5]
    m = metrics.tracking(t, y, r)
    assert m["rms"] == pytest.approx(math.sqrt((1 + 1 + 0 + 0.25) / 4))
    # trapezoids: |e| = 1, 1, 0, 0.5 → (1+1)/2·1 + (1+0)/2·1 + (0+0.5)/2·2
    assert m["iae"] == pytest.approx(1.0 + 0.5 + 0.5)
    assert m["ise"] == pytest.approx(1.0 + 0.5 + 0.25)
    # t·|e| = 0, 1, 0, 2 → 0.5 + 0.5 + 2
    assert m["itae"] == pytest.approx(3.0)
    assert m["max_error"] == 1.0 and m["final_error"] == 0.5


def test_tracking_metrics_converge_to_integrals():
    t = np.linspace(0.0, 2.0, 20_001)
    e = np.sin(3 * t)
    assert metrics.iae(t, e) == pytest.approx(quad_abs_sin(3, 2.0), rel=1e-6)
    assert metrics.ise(t, e) == pytest.approx(1.0 - math.sin(12) / 12, rel=1e-6)
    # ∫ t sin(3t) dt on [0, 2] where sin(3t) ≥ 0 ... use e = t: ∫ t·t = 8/3
    assert metrics.itae(t, t) == pytest.approx(8 / 3, rel=1e-6)
    assert metrics.itae(t + 5.0, t) == pytest.approx(8 / 3, rel=1e-6)  # t − t_0
    assert metrics.rms(e) == pytest.approx(math.sqrt(metrics.ise(t, e) / 2.0), rel=1e-3)


def quad_abs_sin(w, T):
    from scipy.integrate import quad
    return quad(lambda s: abs(math.sin(w * s)), 0, T, limit=200)[0]


def test_step_response_against_python_control():
    sys = control.tf([4.0], [1.0, 1.2, 4.0])  # ζ = 0.3, ωn = 2
    t = np.linspace(0.0, 15.0, 15_001)
    _, y = control.step_response(sys, t)
    ours = metrics.step_response(t, y, y_final=1.0, y_initial=0.0)
    theirs = control.step_info(y, T=t, yfinal=1.0)
    assert ours["overshoot"] == pytest.approx(theirs["Overshoot"], rel=1e-9)
    assert ours["rise_time"] == pytest.approx(theirs["RiseTime"], abs=1e-12)
    assert ours["settling_time"] == pytest.approx(theirs["SettlingTime"], abs=1e-12)
    assert ours["peak_time"] == pytest.approx(theirs["PeakTime"], abs=1e-12)
    # closed form: overshoot 100 exp(−ζπ/√(1−ζ²))
    assert ours["overshoot"] == pytest.approx(100 * math.exp(-0.3 * math.pi / math.sqrt(0.91)),
                                              rel=1e-4)
    # shifted and scaled (a step of −2 from 3 at t = 10 s): same times, same overshoot
    moved = metrics.step_response(t + 10.0, 3.0 - 2.0 * y, y_final=1.0, y_initial=3.0)
    for key in ("overshoot", "rise_time", "settling_time", "peak_time"):
        assert moved[key] == pytest.approx(ours[key], rel=1e-9, abs=1e-12)


def test_step_response_edge_cases():
    t = np.linspace(0, 1, 11)
    never = metrics.step_response(t, 0.05 * t, y_final=1.0)
    assert math.isnan(never["rise_time"]) and math.isnan(never["settling_time"])
    assert never["overshoot"] == 0.0
    exact = metrics.step_response(t, np.ones(11), y_final=1.0, y_initial=0.0)
    assert exact["settling_time"] == 0.0 and exact["rise_time"] == 0.0
    with pytest.raises(ValueError):
        metrics.step_response(t, t, y_final=0.0, y_initial=0.0)
    with pytest.raises(ValueError):
        metrics.tracking(t, t[:5], t)


def test_statistical_indices_by_hand():
    o = np.array([1.0, 2.0, 4.0, 1.0])
    p = np.array([2.0, 2.0, 1.0, 1.0])
    mo, mp = 2.0, 1.5
    assert metrics.fractional_bias(o, p) == pytest.approx((mo - mp) / (0.5 * (mo + mp)))
    assert metrics.nmse(o, p) == pytest.approx(np.mean([1, 0, 9, 0]) / (mo * mp))
    ln = np.log(o) - np.log(p)  # [-ln2, 0, ln4, 0]
    assert metrics.geometric_mean_bias(o, p) == pytest.approx(math.exp(np.mean(ln)))
    assert metrics.geometric_mean_bias(o, p) == pytest.approx(math.sqrt(2) ** 0.5)
    assert metrics.geometric_variance(o, p) == pytest.approx(
        math.exp((math.log(2) ** 2 + math.log(4) ** 2) / 4))
    assert metrics.fac2(o, p) == 0.75  # P/O = 2, 1, 0.25, 1
    den = sum((abs(pi - mo) + abs(oi - mo)) ** 2 for oi, pi in zip(o, p))
    assert metrics.index_of_agreement(o, p) == pytest.approx(1 - 10 / den)
    perfect = metrics.indices(o, o)
    assert perfect == {"FB": 0.0, "NMSE": 0.0, "MG": 1.0, "VG": 1.0, "FAC2": 1.0, "IOA": 1.0,
                       "UAPC2": 0.0, "MRE": 0.0}
    assert metrics.index_of_agreement(np.ones(3), np.ones(3)) == 1.0


def test_indices_on_signals_that_cross_zero():
    o = np.array([-1.0, 1.0, 2.0])
    p = np.array([-1.0, 0.5, 0.0])
    with pytest.raises(ValueError, match="positive"):
        metrics.geometric_mean_bias(o, p)
    with pytest.raises(ValueError, match="positive"):
        metrics.geometric_variance(o, p)
    assert metrics.fac2(o, p) == pytest.approx(2 / 3)  # 1, 0.5 within; 0/2 not
    assert metrics.fac2(np.array([0.0, 0.0]), np.array([0.0, 1.0])) == 0.5
    values = metrics.indices(o, p)
    assert math.isnan(values["MG"]) and math.isnan(values["VG"])
    assert not math.isnan(values["IOA"])
    with pytest.raises(ValueError):
        metrics.fractional_bias(np.array([1.0, -1.0]), np.array([1.0, -1.0]))
