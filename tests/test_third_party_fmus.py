"""The hand-written test FMUs (tests/fmus) checked through fmpy alone, against closed forms:
fmpy's validation, fmpy's simulate_fmu in co-simulation and model exchange (CVODE and Euler),
and every type's getters and setters at its extremes."""

from __future__ import annotations

import math

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

from fmi_helpers import Instance
from fmus.declarations import BOUNCING_BALL, DAHLQUIST_INPUT, MODELS

VERSIONS = (2, 3)
G, E, H0 = 9.81, 0.7, 1.0          # bouncing_ball's start values
CS_STEP = BOUNCING_BALL.solver_step  # its internal forward-Euler step, s
RTOL = 1e-10                        # CVODE's relative tolerance in these tests


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("model", sorted(MODELS))
def test_fmpy_validates(built_test_fmu, model, version):
    assert validate_fmu(str(built_test_fmu(model, version))) == []


def bounce_times(n: int) -> np.ndarray:
    """Closed form: a ball dropped from H0 lands at t1 = sqrt(2 H0/g) with speed v1 = g t1;
    flight k after it lasts 2 e^k v1 / g."""
    t1 = math.sqrt(2 * H0 / G)
    return t1 + np.concatenate([[0.0], np.cumsum(2 * E ** np.arange(1, n) * G * t1 / G)])


def euler_bounce_shift(n: int, s: float) -> np.ndarray:
    """How late forward Euler with step s (events located on the Euler segment) bounces.

    For v' = -g, Euler's heights at the grid are the exact parabola of initial velocity
    w + g s/2: each flight lasts s longer than 2w/g and lands g s faster than it left, so the
    drop lands s/2 late and the speed after bounce k carries dw_{k+1} = e (dw_k + g s)."""
    shift, late, dw = [], s / 2, E * G * s / 2
    for _ in range(n):
        shift.append(late)
        late += 2 * dw / G + s
        dw = E * (dw + G * s)
    return np.array(shift)


def detected_bounces(result) -> np.ndarray:
    """The first recorded time after each bounce (v turns from falling to rising)."""
    t, v = result["time"], result["v"]
    return t[1:][(v[:-1] < 0) & (v[1:] > 0)]


@pytest.mark.parametrize("version", VERSIONS)
def test_bouncing_ball_cvode_bounces_at_closed_form_times(built_test_fmu, version):
    """CVODE locates each bounce; at rtol 1e-10 the event times and heights agree with the
    closed form to 100 × rtol (the tolerance bounds CVODE's local error, not the global one,
    so a factor is needed; measured ~4e-10)."""
    result = simulate_fmu(str(built_test_fmu("bouncing_ball", version)), fmi_type="ModelExchange",
                          solver="CVode", relative_tolerance=RTOL, stop_time=2.0,
                          output_interval=1e-3)
    bounces = detected_bounces(result)
    assert len(bounces) == 4  # t = 0.45, 1.08, 1.53, 1.84 s; the fifth is at 2.05 s
    np.testing.assert_allclose(bounces, bounce_times(4), rtol=0, atol=100 * RTOL)
    np.testing.assert_allclose(result["h"], _height(result["time"]), rtol=0, atol=100 * RTOL)


def _height(t: np.ndarray) -> np.ndarray:
    """The closed-form height (m) at times t (s) before the ball comes to rest."""
    tb = bounce_times(30)
    k = np.searchsorted(tb, t, side="right")
    start = np.where(k == 0, 0.0, tb[np.maximum(k - 1, 0)])
    speed = np.where(k == 0, 0.0, E ** k * G * tb[0])
    tau = t - start
    return np.where(k == 0, H0, 0.0) + speed * tau - G * tau ** 2 / 2


@pytest.mark.parametrize("version", VERSIONS)
def test_bouncing_ball_cosimulation_is_forward_euler(built_test_fmu, version):
    """Co-simulation's internal forward Euler (step CS_STEP) bounces exactly as late as the
    Euler analysis says; each bounce shows at the first output sample after it."""
    dt = 1e-3
    result = simulate_fmu(str(built_test_fmu("bouncing_ball", version)), fmi_type="CoSimulation",
                          stop_time=2.0, output_interval=dt)
    bounces = detected_bounces(result)
    late = bounce_times(4) + euler_bounce_shift(4, CS_STEP)
    assert len(bounces) == 4
    assert np.all(bounces >= late - 1e-6) and np.all(bounces <= late + dt + 1e-6), \
        (bounces, late)


@pytest.mark.parametrize("version", VERSIONS)
def test_bouncing_ball_fmpy_euler_converges_first_order(built_test_fmu, version):
    """fmpy's own Euler (one step per output interval, events detected at its grid): the
    bounce times converge to the closed form at first order (halving the step halves the
    error of the last bounce)."""
    errors = []
    for step in (2e-3, 1e-3):
        result = simulate_fmu(str(built_test_fmu("bouncing_ball", version)),
                              fmi_type="ModelExchange", solver="Euler", stop_time=2.0,
                              output_interval=step)
        bounces = detected_bounces(result)
        assert len(bounces) == 4
        errors.append(abs(bounces[-1] - bounce_times(4)[-1]))
    assert 1.5 < errors[0] / errors[1] < 2.5, errors
    assert errors[1] < 20 * 1e-3


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("interface, solver", [("CoSimulation", None), ("ModelExchange", "CVode"),
                                               ("ModelExchange", "Euler")])
def test_stair_counts_whole_seconds(built_test_fmu, version, interface, solver):
    """counter = floor(t) after the time events; model exchange records the value before
    each event too (a second row at the same time, floor(t) - 1)."""
    kwargs = {"solver": solver} if solver else {}
    result = simulate_fmu(str(built_test_fmu("stair", version)), fmi_type=interface,
                          stop_time=5.0, output_interval=0.1, **kwargs)
    t, counter = result["time"], result["counter"]
    last_at_time = np.append(t[1:] != t[:-1], True)
    np.testing.assert_array_equal(counter[last_at_time], np.floor(t[last_at_time] + 1e-9))
    assert counter[-1] == 5
    if interface == "ModelExchange":
        first_of_pair = ~last_at_time
        np.testing.assert_array_equal(counter[first_of_pair], np.round(t[first_of_pair]) - 1)
        np.testing.assert_allclose(t[first_of_pair], [1, 2, 3, 4, 5], atol=1e-12)


def _dahlquist(t: np.ndarray, k: float = 1.0, x0: float = 1.0, t_on: float = 2.0) -> np.ndarray:
    """x' = -k x + u, u = 0 before t_on, 1 from t_on: x = x0 e^{-kt}, then relaxes to 1/k."""
    before = x0 * np.exp(-k * np.minimum(t, t_on))
    after = 1 / k + (before - 1 / k) * np.exp(-k * np.maximum(t - t_on, 0))
    return np.where(t < t_on, before, after)


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("interface, solver, interval, tol", [
    # CVODE: 100 x rtol as above. Forward Euler at step s on this decay (rate k = 1, |x''| <= 1):
    # global error <= s/2 max|x''| / k = s/2; fmpy's Euler steps once per output interval
    # (1e-3 s), co-simulation's internal Euler at DAHLQUIST_INPUT.solver_step (1e-4 s).
    ("ModelExchange", "CVode", 0.05, 100 * RTOL), ("ModelExchange", "Euler", 1e-3, 0.5e-3),
    ("CoSimulation", None, 0.05, 0.5 * DAHLQUIST_INPUT.solver_step)])
def test_dahlquist_input_follows_exponential_across_input_step(built_test_fmu, version,
                                                               interface, solver, interval, tol):
    """An ME FMU with an input: u steps 0 → 1 at t = 2 s (fmpy's input table with a repeated
    time is a discontinuity: the solver restarts there)."""
    u = np.array([(0.0, 0.0), (2.0, 0.0), (2.0, 1.0), (6.0, 1.0)],
                 dtype=[("time", float), ("u", float)])
    kwargs = ({"solver": solver, "relative_tolerance": RTOL, "step_size": interval} if solver
              else {})
    result = simulate_fmu(str(built_test_fmu("dahlquist_input", version)), fmi_type=interface,
                          stop_time=6.0, output_interval=interval, input=u, **kwargs)
    t, x = result["time"], result["x"]
    after_step = t > 2.0 + 1e-9  # at t = 2 the row before and after the input step
    np.testing.assert_allclose(x[after_step], _dahlquist(t[after_step]), rtol=0, atol=tol)
    np.testing.assert_allclose(x[t < 2.0], _dahlquist(t[t < 2.0]), rtol=0, atol=tol)


#: Extremes per FMI 3 type: (name, setter/getter suffix, low value, high value).
EXTREMES = [
    ("float64", "Float64", -1.7976931348623157e308, 1.7976931348623157e308),
    ("float32", "Float32", -3.4028234663852886e38, 3.4028234663852886e38),
    ("int8", "Int8", -128, 127), ("uint8", "UInt8", 0, 255),
    ("int16", "Int16", -32768, 32767), ("uint16", "UInt16", 0, 65535),
    ("int32", "Int32", -2**31, 2**31 - 1), ("uint32", "UInt32", 0, 2**32 - 1),
    ("int64", "Int64", -2**63, 2**63 - 1), ("uint64", "UInt64", 0, 2**64 - 1),
    ("boolean", "Boolean", False, True), ("enumeration", "Int64", 1, 3),
]
#: The FMI 2 subset: Real, Integer, Boolean, Enumeration (read and written as Integer).
EXTREMES_2 = [("float64", "Real", -1.7976931348623157e308, 1.7976931348623157e308),
              ("int32", "Integer", -2**31, 2**31 - 1), ("boolean", "Boolean", False, True),
              ("enumeration", "Integer", 1, 3)]


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("interface", ["CS", "ME"])
def test_typed_feedthrough_outputs_equal_inputs_at_extremes(built_test_fmu, version, interface):
    fmu = Instance(built_test_fmu("typed_feedthrough", version), interface)
    try:
        fmu.initialize()
        for pick in (2, 3):  # the low extremes, then the high ones
            for name, kind, *values in EXTREMES if version == 3 else EXTREMES_2:
                getattr(fmu.fmu, f"set{kind}")([fmu.d.vr[f"u_{name}"]], [values[pick - 2]])
            if version == 3:
                fmu.fmu.setBinary([fmu.d.vr["u_binary"]], [bytes([0, 255, pick])])
            if interface == "CS":
                fmu.step(0.0 if pick == 2 else 0.1, 0.1)
            for name, kind, *values in EXTREMES if version == 3 else EXTREMES_2:
                got = getattr(fmu.fmu, f"get{kind}")([fmu.d.vr[f"y_{name}"]])[0]
                assert got == values[pick - 2], (name, got)
            if version == 3:
                assert fmu.fmu.getBinary([fmu.d.vr["y_binary"]]) == [bytes([0, 255, pick])]
    finally:
        fmu.free()


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("interface", ["CoSimulation", "ModelExchange"])
def test_typed_feedthrough_state_integrates_the_real_input(built_test_fmu, version, interface):
    """x' = u_float64 with u = 2: x = 2 t (Euler is exact on a constant derivative)."""
    path = built_test_fmu("typed_feedthrough", version)
    outputs = ["x", "y_float64", "y_int32", "y_boolean"]
    result = simulate_fmu(str(path), fmi_type=interface, stop_time=1.0, output_interval=0.1,
                          output=outputs, start_values={"u_float64": 2.0, "u_int32": -7,
                                                        "u_boolean": True})
    np.testing.assert_allclose(result["x"], 2 * result["time"], rtol=0, atol=1e-9)
    assert np.all(result["y_float64"] == 2.0) and np.all(result["y_int32"] == -7)
    assert np.all(result["y_boolean"])


@pytest.mark.parametrize("version", VERSIONS)
def test_misuse_is_one_clear_error(built_test_fmu, version):
    """Setting an output, or stepping from the wrong time, is an error naming what is wrong."""
    fmu = Instance(built_test_fmu("dahlquist_input", version), "CS")
    try:
        fmu.initialize()
        with pytest.raises(FMICallException):
            fmu.set({"x": 2.0})
        assert "variable x (value reference 1) cannot be set now" in fmu.messages()
    finally:
        fmu.free()
    fmu = Instance(built_test_fmu("dahlquist_input", version), "CS")
    try:
        fmu.initialize()
        with pytest.raises(FMICallException):
            fmu.step(0.5, 0.1)
        assert "communication point 0.5 is not the FMU's time 0" in fmu.messages()
    finally:
        fmu.free()
