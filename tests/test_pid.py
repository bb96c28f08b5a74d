"""Discrete PID against hand computations, a plain PID without anti-windup and python-control."""

import math

import control as ct
import numpy as np
import pytest

from controllers.pid import PID

R = [1.0, 1.0, 2.0, 2.0]  # setpoint sequence
Y = [0.0, 0.5, 0.5, 1.0]  # measurement sequence


def run(pid, setpoints, measurements, dt):
    """Drive ``pid`` through the sequences (output then advance at each t_k); its outputs u_k."""
    pid.reset(0.0, dt)
    out = []
    for k, (r, y) in enumerate(zip(setpoints, measurements)):
        u = np.array([r, y])
        out.append(float(pid.output(k * dt, u)[0]))
        pid.advance(k * dt, dt, u)
    return out


def plain_pid(setpoints, measurements, dt, kp, ki, u_min, u_max):
    """Textbook discrete PI, forward-Euler integral, output clipped, no anti-windup."""
    integral, out = 0.0, []
    for r, y in zip(setpoints, measurements):
        out.append(min(max(kp * (r - y) + ki * integral, u_min), u_max))
        integral += (r - y) * dt
    return out


# Hand computations with dt = 0.1 s, e = R - Y = [1, 0.5, 1.5, 1], dY = [-, 0.5, 0, 0.5]:
#   P,  kp=2:           2 * e                           = [2, 1, 3, 2]
#   P,  kp=2, b=0.5:    2 * (0.5 R - Y)                 = [1, 0, 1, 0]
#   I,  ki=3:           3 * 0.1 * cumsum(e) before k    = [0, 0.3, 0.45, 0.9]
#   D,  kd=0.5:         -0.5 * dY / 0.1                 = [0, -2.5, 0, -2.5]
#   D,  kd=0.5, Tf=0.1: d_k = (0.1 d_{k-1} - dY) / 0.2  = [0, -2.5, -1.25, -3.125], times 0.5
@pytest.mark.parametrize("params, expected", [
    (dict(kp=2.0), [2.0, 1.0, 3.0, 2.0]),
    (dict(kp=2.0, setpoint_weight_b=0.5), [1.0, 0.0, 1.0, 0.0]),
    (dict(kp=0.0, ki=3.0), [0.0, 0.3, 0.45, 0.9]),
    (dict(kp=0.0, kd=0.5), [0.0, -2.5, 0.0, -2.5]),
    (dict(kp=0.0, kd=0.5, derivative_filter=0.1), [0.0, -1.25, -0.625, -1.5625]),
    (dict(kp=2.0, ki=3.0, kd=0.5, derivative_filter=0.1, setpoint_weight_b=0.5),
     [1.0, -0.95, 0.825, -0.6625]),
])
def test_hand_computation(params, expected):
    assert run(PID("c", **params), R, Y, 0.1) == pytest.approx(expected, abs=1e-12)


def test_conditional_integration_by_hand():
    # ki=1, u_max=0.25, dt=0.1. e=+1: I = 0, 0.1, 0.2, 0.3 (integrated at 0.2 < 0.25), then
    # frozen at 0.3 while saturated; e=-1 drives it out of saturation, so it integrates at once.
    pid = PID("c", kp=0.0, ki=1.0, u_max=0.25)
    u = run(pid, [1.0] * 6 + [-1.0] * 2, [0.0] * 8, 0.1)
    assert u == pytest.approx([0.0, 0.1, 0.2, 0.25, 0.25, 0.25, 0.25, 0.2], abs=1e-12)


def test_no_derivative_kick_on_setpoint_step():
    r = [0.0] * 5 + [1.0] * 5
    y = [0.2] * 10
    assert run(PID("c", kp=0.0, kd=10.0), r, y, 0.01) == [0.0] * 10
    u = run(PID("c", kp=3.0, kd=10.0, derivative_filter=0.05, setpoint_weight_b=0.5), r, y, 0.01)
    assert u[5] - u[4] == pytest.approx(3.0 * 0.5 * 1.0, abs=1e-12)  # only the weighted P jump


def test_anti_windup_leaves_saturation_quickly():
    dt, kp, ki, u_lim = 0.01, 0.1, 10.0, 1.0
    n_pos, n_neg = 500, 2000
    r = [1.0] * n_pos + [-1.0] * n_neg  # error +1 for 5 s, then -1
    y = [0.0] * (n_pos + n_neg)

    def steps_to_leave(u):
        return next(k for k in range(n_pos, len(u)) if u[k] < u_lim) - n_pos

    aw = run(PID("c", kp=kp, ki=ki, u_min=-u_lim, u_max=u_lim), r, y, dt)
    plain = plain_pid(r, y, dt, kp, ki, -u_lim, u_lim)
    assert max(aw[:n_pos]) == max(plain[:n_pos]) == u_lim  # both saturated before the sign change
    assert steps_to_leave(aw) <= 1
    # plain PID: integral ~ 5 s of windup must unwind at ki * |e| = 10/s: ~ 490 steps
    assert steps_to_leave(plain) > 400


def double_integrator(dt, J=1.0):
    """ZOH discretisation of J theta'' = u, state (theta [rad], omega [rad/s])."""
    return np.array([[1.0, dt], [0.0, 1.0]]), np.array([[dt**2 / 2], [dt]]) / J


def test_closed_loop_double_integrator():
    dt, kp, ki, kd, t_end = 0.002, 100.0, 10.0, 20.0, 4.0
    n = round(t_end / dt)
    a, b = double_integrator(dt)
    pid = PID("c", kp=kp, ki=ki, kd=kd)
    pid.reset(0.0, dt)
    x, theta = np.zeros(2), np.empty(n + 1)
    for k in range(n + 1):
        t, theta[k] = k * dt, x[0]
        u = np.array([1.0, x[0]])
        v = pid.output(t, u)[0]
        pid.advance(t, dt, u)
        x = a @ x + b[:, 0] * v

    # The same controller equations as an LTI system, states (I, y_prev), inputs (r, y):
    #   I+ = I + ki dt (r - y),  y_prev+ = y,  u = I + kp (r - y) - kd (y - y_prev) / dt.
    # (y_prev = 0 = y_0 reproduces the zero derivative at the first sample.)
    controller = ct.ss([[1.0, 0.0], [0.0, 0.0]], [[ki * dt, -ki * dt], [0.0, 1.0]],
                       [[1.0, kd / dt]], [[kp, -kp - kd / dt]], dt, inputs=["r", "y"],
                       outputs="u")
    plant = ct.ss(a, b, [[1.0, 0.0]], [[0.0]], dt, inputs="u", outputs="y")
    loop = ct.interconnect([plant, controller], inputs="r", outputs="y")
    time = np.arange(n + 1) * dt
    expected = ct.forced_response(loop, time, np.ones(n + 1)).outputs
    np.testing.assert_allclose(theta, expected, rtol=0, atol=1e-9)

    outside = np.nonzero(np.abs(theta - 1.0) > 0.02)[0]
    assert time[outside[-1] + 1] <= 2.0  # settled to within 2 % by 2 s


def test_reset_restores_initial_state():
    pid = PID("c", kp=2.0, ki=3.0, kd=0.5, u_min=-1.0, u_max=1.0, derivative_filter=0.1)
    first = run(pid, R, Y, 0.1)
    assert run(pid, R, Y, 0.1) == first  # run() resets before driving


def test_ports_and_describe():
    pid = PID("c", kp=1.0, u_max=2.0)
    assert (pid.inputs, pid.outputs, pid.feedthrough) == (("setpoint", "measurement"), ("u",), True)
    assert pid.describe()["u_min"] is None and pid.describe()["u_max"] == 2.0


@pytest.mark.parametrize("params, argument", [
    (dict(kp=math.nan), "kp"),
    (dict(kp=1.0, ki=math.inf), "ki"),
    (dict(kp=1.0, kd="1"), "kd"),
    (dict(kp=1.0, u_min=1.0, u_max=1.0), "u_min must be less than u_max"),
    (dict(kp=1.0, u_min=math.nan), "u_min"),
    (dict(kp=1.0, u_max=math.nan), "u_max"),
    (dict(kp=1.0, derivative_filter=-0.1), "derivative_filter"),
    (dict(kp=1.0, setpoint_weight_b=math.inf), "setpoint_weight_b"),
])
def test_validation(params, argument):
    with pytest.raises(ValueError, match=argument):
        PID("c", **params)
