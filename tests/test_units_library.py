"""Unit library: references (ramp, piecewise-linear, [hayta_thesis] profile), disturbances, sensors,
actuators, the seed mechanism and the registry."""

import math

import numpy as np
import pytest
from scipy.integrate import quad
from splitmix import normal

from cosim.library.actuators import DeadZone, RateLimit, Saturation
from cosim.library.disturbances import OrnsteinUhlenbeck, Pulse, SineDisturbance
from cosim.library.randomness import derive_seed
from cosim.library.references import CycloidVersineProfile, PiecewiseLinear, Ramp
from cosim.core.registry import unit_type, unit_types
from cosim.library.sensors import Delay, Encoder, GaussianNoise

NO_INPUT = np.zeros(0)


def _check_derivatives(ref, times, h=1e-6, rtol=1e-5, atol=1e-6):
    """Each derivative is the central difference of the one below (away from kinks)."""
    for t in times:
        lo, hi, mid = ref.derivatives(t - h), ref.derivatives(t + h), ref.derivatives(t)
        for k in range(1, 5):
            assert (hi[k - 1] - lo[k - 1]) / (2 * h) == pytest.approx(mid[k], rel=rtol,
                                                                       abs=atol), (t, k)


def test_ramp_and_piecewise_linear():
    ramp = Ramp("r", slope=2.0, initial=1.0, time=0.5)
    assert ramp.derivatives(0.4) == (1.0, 0.0, 0.0, 0.0, 0.0)
    assert ramp.derivatives(0.5) == (1.0, 2.0, 0.0, 0.0, 0.0)  # right derivative at the corner
    assert ramp.derivatives(1.5) == (3.0, 2.0, 0.0, 0.0, 0.0)
    pwl = PiecewiseLinear("p", times=[0.0, 1.0, 3.0], values=[0.0, 2.0, 1.0])
    assert pwl.derivatives(-1.0) == (0.0, 0.0, 0.0, 0.0, 0.0)
    assert pwl.derivatives(0.5) == (1.0, 2.0, 0.0, 0.0, 0.0)
    assert pwl.derivatives(1.0) == (2.0, -0.5, 0.0, 0.0, 0.0)
    assert pwl.derivatives(2.0) == (1.5, -0.5, 0.0, 0.0, 0.0)
    assert pwl.derivatives(3.0) == (1.0, 0.0, 0.0, 0.0, 0.0)
    np.testing.assert_allclose([pwl.derivatives(t)[0] for t in np.linspace(-1, 4, 51)],
                               np.interp(np.linspace(-1, 4, 51), [0, 1, 3], [0, 2, 1]))
    for bad in (dict(times=[0, 0], values=[1, 2]), dict(times=[0, 1], values=[1]),
                dict(times=[], values=[]), dict(times=[0, math.nan], values=[0, 1])):
        with pytest.raises(ValueError):
            PiecewiseLinear("p", **bad)


@pytest.mark.parametrize("zeta", [0.0, 0.02])
def test_cycloid_versine_profile(zeta):
    d, tr, w, t0, r0 = 0.7, 1.25 * 2 * math.pi / 21.0, 21.0, 0.3, -0.1
    ref = CycloidVersineProfile("p", distance=d, travel_time=tr, omega=w, zeta=zeta,
                                start=t0, initial=r0)
    tau = tr / 4
    assert ref.A == pytest.approx(8 * d / tr**2)
    assert ref.A1 + ref.A2 + ref.A3 == pytest.approx(ref.A)
    inner = t0 + tau * np.array([0.13, 0.5, 0.91, 1.2, 1.77, 2.4, 2.9, 3.3, 3.95])
    _check_derivatives(ref, inner, atol=1e-5 * ref.A * ref.R**2)
    # rest before, arrival after, and the velocity peak A·τ at mid-travel
    assert ref.derivatives(t0 - 1e-9) == (r0, 0.0, 0.0, 0.0, 0.0)
    assert ref.derivatives(t0 + tr) == (r0 + d, 0.0, 0.0, 0.0, 0.0)
    end = ref.derivatives(t0 + tr - 1e-9)
    assert end[0] == pytest.approx(r0 + d, abs=1e-9) and abs(end[1]) < 1e-7
    assert ref.derivatives(t0 + tr / 2)[1] == pytest.approx(ref.A * tau)
    # acceleration continuous at the junctions; r is the double integral of the acceleration
    for j in range(1, 4):
        a_left = ref.derivatives(t0 + j * tau - 1e-9)[2]
        a_right = ref.derivatives(t0 + j * tau)[2]
        assert a_left == pytest.approx(a_right, abs=1e-5 * ref.A)
    t = t0 + 2.6 * tau
    v = quad(lambda s: ref.derivatives(s)[2], t0, t, points=[t0 + tau, t0 + 2 * tau])[0]
    assert v == pytest.approx(ref.derivatives(t)[1], rel=1e-9)
    # ζ = 0: the thesis' MATLAB code, input = Y1/(2π)(wp t − sin wp t) + Y2 t wp/(2π) in sector 1
    if zeta == 0.0:
        wp = 2 * math.pi / tau
        y1, y2 = ref.A * (1 - (wp / w) ** 2), ref.A * (wp / w) ** 2
        for s in (0.1 * tau, 0.6 * tau):
            matlab = y1 / (2 * math.pi) * (wp * s - math.sin(wp * s)) + y2 * s * wp / (2 * math.pi)
            assert ref.derivatives(t0 + s)[2] == pytest.approx(matlab, rel=1e-12)


def test_deterministic_disturbances():
    sine = SineDisturbance("d", amplitude=0.1, omega=2.0, phase=math.pi / 2)
    assert sine.output(0.7, None)[0] == pytest.approx(0.1 * math.cos(1.4))
    assert sine.outputs == ("d",) and not sine.feedthrough
    once = Pulse("p", amplitude=3.0, start=1.0, width=0.5, base=-1.0)
    assert [once.output(t, None)[0] for t in (0.9, 1.0, 1.49, 1.5, 9.0)] == [-1, 2, 2, -1, -1]
    train = Pulse("p", amplitude=1.0, start=0.0, width=0.2, repeat=1.0)
    assert [train.output(t, None)[0] for t in (0.1, 0.3, 1.1, 5.19, 5.21)] == [1, 0, 1, 1, 0]
    with pytest.raises(ValueError):
        Pulse("p", width=2.0, repeat=1.0)


def _run_unit(unit, inputs, dt=0.002):
    """Outputs (n, n_out) of ``unit`` stepped through ``inputs`` (n, n_in) as the master does
    (sample k at t = k·period·dt)."""
    unit.reset(0.0, dt)
    out, h = [], dt * unit.period
    for k, u in enumerate(inputs):
        out.append(unit.output(k * h, u).copy())
        unit.advance(k * h, h, u)
    return np.array(out)


def test_ornstein_uhlenbeck_is_eq_11_and_reproducible():
    theta, mean, sigma, x0, dt = 2.0, 0.5, 0.3, -1.0, 0.002
    ou = OrnsteinUhlenbeck("ou", theta=theta, mean=mean, sigma=sigma, x0=x0, seed=7)
    d = _run_unit(ou, np.zeros((2000, 0)), dt)[:, 0]
    n = [normal(7, k, 1, 0) for k in range(2000)]  # the documented stream, by hand
    x = [x0]
    for k in range(1999):
        x.append(x[-1] + theta * (mean - x[-1]) * dt + sigma * math.sqrt(dt) * n[k])
    np.testing.assert_allclose(d, x, rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(_run_unit(ou, np.zeros((2000, 0)), dt)[:, 0], d)  # reset
    other = OrnsteinUhlenbeck("ou", theta=theta, mean=mean, sigma=sigma, x0=x0, seed=8)
    assert not np.allclose(_run_unit(other, np.zeros((2000, 0)), dt)[:, 0], d)
    # statistics of a long run: stationary mean and variance sigma²/(2 theta)
    long = _run_unit(OrnsteinUhlenbeck("ou", theta=theta, mean=mean, sigma=sigma, x0=mean,
                                       seed=1), np.zeros((200_000, 0)), dt)[:, 0]
    assert long.mean() == pytest.approx(mean, abs=0.03)
    assert long.var() == pytest.approx(sigma**2 / (2 * theta), rel=0.1)
    gated = OrnsteinUhlenbeck("g", sigma=1.0, x0=1.0, gate_threshold=0.5, seed=7)
    assert gated.inputs == ("gate",) and gated.feedthrough
    y = _run_unit(gated, np.array([[0.0], [0.6], [-0.7], [0.1]]))[:, 0]
    assert y[0] == 0.0 and y[3] == 0.0 and y[1] != 0.0 and y[2] != 0.0


def test_seed_mechanism():
    assert derive_seed(1, "noise") == derive_seed(1, "noise")
    assert len({derive_seed(1, "a"), derive_seed(1, "b"), derive_seed(2, "a")}) == 3
    assert 0 <= derive_seed(2**62, "x") < 2**53  # a seed an FMU parameter holds exactly
    unseeded = GaussianNoise("n", ["y"], std=1.0)
    assert 0 <= unseeded.seed <= 2**53  # an FMU parameter: a whole number a double holds
    assert unseeded.describe()["seed"] == unseeded.seed  # recorded: the run can be repeated
    first = _run_unit(unseeded, np.zeros((50, 1)))
    np.testing.assert_array_equal(_run_unit(unseeded, np.zeros((50, 1))), first)
    with pytest.raises(ValueError, match="seed"):
        GaussianNoise("n", ["y"], std=1.0, seed=-1)
    assert unit_type("gaussian_noise").random and unit_type("ornstein_uhlenbeck").random
    assert not unit_type("delay").random


def test_gaussian_noise():
    noise = GaussianNoise("n", ["a", "b"], std=[0.1, 2.0], bias=[0.0, 1.0], seed=3)
    u = np.tile([1.0, -1.0], (20_000, 1))
    y = _run_unit(noise, u)
    assert y.mean(axis=0) == pytest.approx([1.0, 0.0], abs=0.05)
    assert y.std(axis=0) == pytest.approx([0.1, 2.0], rel=0.03)
    noise.reset(0.0, 0.002)  # output twice at one t: the same sample
    assert noise.output(0.0, u[0]).tolist() == noise.output(0.0, u[0]).tolist()


def test_encoder_quantization():
    enc = Encoder("e", ["q"], counts=4096)
    q = 2 * math.pi / 4096
    angles = np.linspace(-3, 3, 10_001)
    y = np.array([enc.output(0.0, np.array([a]))[0] for a in angles])
    err = angles - y
    assert err.min() >= -1e-12 and err.max() < q
    np.testing.assert_allclose(y / q, np.round(y / q), atol=1e-9)  # whole counts
    assert enc.output(0.0, np.array([2.5 * q]))[0] == pytest.approx(2 * q)
    assert enc.output(0.0, np.array([-0.5 * q]))[0] == pytest.approx(-q)
    rounding = Encoder("e", ["q"], counts=4096, offset=0.5)
    assert rounding.output(0.0, np.array([2.6 * q]))[0] == pytest.approx(3 * q)
    with pytest.raises(ValueError, match="counts"):
        Encoder("e", ["q"], counts=10.5)


def test_delay():
    u = np.arange(1.0, 11.0)[:, None] * [1.0, -1.0]
    y = _run_unit(Delay("d", ["a", "b"], steps=3, initial=[7.0, 8.0]), u)
    np.testing.assert_array_equal(y[:3], [[7.0, 8.0]] * 3)
    np.testing.assert_array_equal(y[3:], u[:-3])
    assert not Delay("d", ["a"], steps=1).feedthrough and Delay("d", ["a"], steps=0).feedthrough
    np.testing.assert_array_equal(_run_unit(Delay("d", ["a"], steps=0), u[:, :1]), u[:, :1])


def test_actuators():
    sat = Saturation("s", ["u"], lower=-1.0, upper=2.0)
    assert [sat.output(0, np.array([v]))[0] for v in (-5, 0.5, 5)] == [-1.0, 0.5, 2.0]
    dz = DeadZone("z", ["u", "v"], lower=[-1.0, 0.0], upper=[1.0, 0.0])
    assert dz.output(0, np.array([0.5, 0.5])).tolist() == [0.0, 0.5]
    assert dz.output(0, np.array([-3.0, -0.5])).tolist() == [-2.0, -0.5]
    assert DeadZone("z", ["u"], width=2.0).output(0, np.array([1.5]))[0] == 0.5
    rl = RateLimit("r", ["u"], rising=10.0, falling=5.0)  # per 2 ms: +0.02, -0.01
    steps = np.array([[0.0], [1.0], [1.0], [1.0], [-1.0], [-1.0], [0.035]])
    y = _run_unit(rl, steps)[:, 0]
    np.testing.assert_allclose(y, [0.0, 0.02, 0.04, 0.06, 0.05, 0.04, 0.035])
    started = RateLimit("r", ["u"], rising=10.0, initial=1.0)
    assert _run_unit(started, np.array([[0.0]]))[0, 0] == pytest.approx(0.98)
    slow = RateLimit("r", ["u"], rising=10.0)
    slow.period = 5  # samples every 10 ms: +0.1 a sample
    np.testing.assert_allclose(_run_unit(slow, np.array([[0.0], [1.0]]))[:, 0], [0.0, 0.1])
    for make in (lambda: Saturation("s", ["u"], 1.0, 1.0), lambda: DeadZone("z", ["u"], 1, -1),
                 lambda: RateLimit("r", ["u"], rising=0.0), lambda: Saturation("s", [], 0, 1),
                 lambda: Saturation("s", ["u", "u"], 0, 1),
                 lambda: Saturation("s", ["u", "v"], [0, 1, 2], 3)):
        with pytest.raises(ValueError):
            make()


def test_registry_builds_every_type_from_its_declaration():
    """Every registered unit type builds from its declared defaults (examples for required
    parameters), steps once, and has the ports its role implies."""
    types = unit_types()
    assert {"step", "ramp", "sine", "polynomial", "piecewise_linear", "cycloid_versine",
            "damped_sines", "sine_disturbance", "pulse", "ornstein_uhlenbeck", "gaussian_noise",
            "encoder", "delay", "saturation", "rate_limit", "dead_zone", "pid",
            "feedback_linearization"} <= set(types)
    for name, entry in types.items():
        missing = [p.name for p in entry.params if p.required and p.example is None]
        assert not missing, f"{name}: required parameters without an example: {missing}"
        unit = entry.build("x", {p.name: p.example for p in entry.params if p.required})
        assert unit.name == "x" and unit.role == entry.role and unit.type_name == name
        unit.reset(0.0, 0.002)
        y = unit.output(0.0, np.ones(len(unit.inputs)))  # ones: a non-singular FL input
        assert y.shape == (len(unit.outputs),) and np.isfinite(y).all(), name
        if entry.role == "reference":
            assert unit.outputs == ("r", "r_d1", "r_d2", "r_d3", "r_d4"), name
        if entry.role in ("sensor", "actuator"):
            assert unit.inputs == unit.outputs == ("u",), name


def test_declared_parameters_are_enforced_on_every_construction():
    """The declaration is the one source of the rules: direct construction and the registry
    reject the same values with the parameter named."""
    from cosim.core.params import ParamError
    for build in (lambda: unit_type("pulse").build("p", {"width": 0.0}),
                  lambda: Pulse("p", width=0.0)):
        with pytest.raises(ParamError, match="width: expected a real number > 0"):
            build()
    with pytest.raises(ParamError, match="unknown parameter"):
        unit_type("sine").build("s", {"amplitud": 1.0})
    with pytest.raises(ParamError, match="needs this parameter"):
        unit_type("saturation").build("s", {"ports": ["u"], "lower": 0.0})
    assert Pulse("p", 2.0).values["amplitude"] == 2.0  # positional: in declaration order
