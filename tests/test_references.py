"""Reference units against closed forms, finite differences and numpy.polynomial."""

import math

import numpy as np
import pytest
from numpy.polynomial import Polynomial as NpPolynomial

from cosim.core.registry import unit_type, unit_types
from cosim.library.references import (CycloidVersineProfile, PiecewiseLinear, Polynomial, Ramp,
                                      Reference, Sine, Step)

NO_INPUT = np.zeros(0)
TIMES = np.linspace(-1.3, 4.7, 25)


def test_ports_and_registry():
    classes = {"sine": Sine, "step": Step, "ramp": Ramp, "polynomial": Polynomial,
               "piecewise_linear": PiecewiseLinear, "cycloid_versine": CycloidVersineProfile}
    assert {name: unit_type(name).factory for name in classes} == classes
    assert {n for n, t in unit_types().items() if t.role == "reference"} >= set(classes)
    for name in classes:
        ref = unit_type(name).build("r", {"unit": "rad"})
        assert isinstance(ref, Reference)
        # no inputs: the FMU's ModelStructure declares no output-input dependency
        assert ref.inputs == () and not ref.feedthrough
        assert ref.outputs == ("r", "r_d1", "r_d2", "r_d3", "r_d4")
        assert ref.output_units == ("rad", "rad/s", "rad/s^2", "rad/s^3", "rad/s^4")
        y = ref.output(0.5, NO_INPUT)
        assert y.shape == (5,) and y.dtype == np.float64
    assert unit_type("sine").build("r", {"amplitude": 2.0, "omega": 3.0}).output(
        0.0, NO_INPUT)[1] == 6.0


def test_sine_closed_form():
    a, w, phi, off = 1.7, -2.3, 0.4, 0.25
    ref = Sine("s", amplitude=a, omega=w, phase=phi, offset=off)
    for t in TIMES:
        # d^k/dt^k sin(w t + phi) = w^k sin(w t + phi + k pi / 2)
        expected = [off + a * math.sin(w * t + phi)]
        expected += [a * w**k * math.sin(w * t + phi + k * math.pi / 2) for k in range(1, 5)]
        np.testing.assert_allclose(ref.output(t, NO_INPUT), expected, rtol=1e-12, atol=1e-12)


def test_sine_finite_differences():
    ref = Sine("s", amplitude=0.8, omega=3.1, phase=-1.0, offset=2.0)
    h = 1e-5
    for t in TIMES:
        lo, hi = ref.derivatives(t - h), ref.derivatives(t + h)
        mid = ref.derivatives(t)
        for k in range(1, 5):  # each derivative is the central difference of the one below
            assert (hi[k - 1] - lo[k - 1]) / (2 * h) == pytest.approx(mid[k], rel=1e-6, abs=1e-6)
        # first and second derivative directly from the value
        assert (hi[0] - lo[0]) / (2 * h) == pytest.approx(mid[1], rel=1e-6, abs=1e-6)
        h2 = 1e-3
        second = (ref.derivatives(t + h2)[0] - 2 * mid[0] + ref.derivatives(t - h2)[0]) / h2**2
        assert second == pytest.approx(mid[2], rel=1e-4, abs=1e-4)


@pytest.mark.parametrize("coefficients",
                         [(3.0,), (1.0, -2.0), (0.5, -1.0, 2.0, 0.3, -0.7, 0.11, 1.5)])
def test_polynomial_against_numpy(coefficients):
    ref = Polynomial("p", coefficients=coefficients)
    p = NpPolynomial(coefficients)
    for t in TIMES:
        expected = [p.deriv(k)(t) for k in range(5)]
        np.testing.assert_allclose(ref.output(t, NO_INPUT), expected, rtol=1e-12, atol=1e-12)


def test_step_timing():
    ref = Step("st", initial=-1.0, final=2.5, time=0.3)
    for t, value in [(-1.0, -1.0), (0.3 - 1e-12, -1.0), (0.3, 2.5), (0.3 + 1e-12, 2.5), (9.0, 2.5)]:
        assert ref.output(t, NO_INPUT).tolist() == [value, 0.0, 0.0, 0.0, 0.0]
    # default: unit step at t = 0
    assert Step("u").output(0.0, NO_INPUT)[0] == 1.0
    assert Step("u").output(-1e-9, NO_INPUT)[0] == 0.0


def test_output_reuses_buffer():
    ref = Sine("s")
    assert ref.output(0.0, NO_INPUT) is ref.output(1.0, NO_INPUT)


@pytest.mark.parametrize("make, argument", [
    (lambda: Sine("s", amplitude=math.nan), "amplitude"),
    (lambda: Sine("s", omega=math.inf), "omega"),
    (lambda: Sine("s", phase="0"), "phase"),
    (lambda: Sine("s", offset=None), "offset"),
    (lambda: Step("s", initial=math.inf), "initial"),
    (lambda: Step("s", final=math.nan), "final"),
    (lambda: Step("s", time=-math.inf), "time"),
    (lambda: Polynomial("p", coefficients=()), "at least one coefficient"),
    (lambda: Polynomial("p", coefficients=1.0), "coefficients"),
    (lambda: Polynomial("p", coefficients=(1.0, math.nan)), r"coefficients\[1\]"),
])
def test_validation(make, argument):
    with pytest.raises(ValueError, match=argument):
        make()


def test_negative_omega_allowed():
    assert Sine("s", omega=-2.0).output(0.0, NO_INPUT)[1] == -2.0
