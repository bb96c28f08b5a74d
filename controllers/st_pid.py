"""The self-tuning PID comparator of [pena_sfanfis] (designed here, docs/controllers/st_pid.md):
per joint an indirect self-tuning regulator [astrom_wittenmark_1995] — recursive least squares
with forgetting on y_k = −a1 y_{k−1} − a2 y_{k−2} + b u_{k−1}, then the incremental PID
u_k = u_{k−1} + q0 e_k + q1 e_{k−1} + q2 e_{k−2} placing the closed-loop poles at a triple
e^{−ω_c Ts} [bobal_2005]. Runs at its own sample period (20 ms: scenario ``period = 10``).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from controllers.blocks import saturate
from controllers.compiled import SymbolicUnit
from cosim.core.params import Param
from cosim.core.registry import register

JOINTS = ("1", "2")
#: the rigid joints linearised at rest (docs/controllers/pena_sfanfis_setup.md): J, B, k_g, Ktg
NOMINAL = {"1": (0.234, 4.0, 3.75, 8.925), "2": (0.00946, 1.586, 0.311, 0.87)}


def nominal_arx(inertia, damping, k_grav, ktg, ts):
    """(a1, a2, b) of J q'' + B q' + k_g q = Ktg u, zero-order hold at ts, b = b1 + b2."""
    from scipy.signal import cont2discrete
    a = np.array([[0.0, 1.0], [-k_grav / inertia, -damping / inertia]])
    bb = np.array([[0.0], [ktg / inertia]])
    ad, bd, _, _, _ = cont2discrete((a, bb, np.array([[1.0, 0.0]]), np.zeros((1, 1))), ts)
    den = np.poly(np.linalg.eigvals(ad)).real
    b1, b2 = bd[0, 0], (ad @ bd[:, 0])[0] + den[1] * bd[0, 0]
    return float(den[1]), float(den[2]), float(b1 + b2)


def pole_placement(a1, a2, b, p):
    """q0, q1, q2 with A(z⁻¹)(1 − z⁻¹) + b z⁻¹ Q(z⁻¹) = (1 − p z⁻¹)³."""
    d1, d2, d3 = -3 * p, 3 * p**2, -p**3
    return (d1 + 1 - a1) / b, (d2 - a2 + a1) / b, (d3 + a2) / b


@register("st_pid", role="controller", params=(
    Param("ts", "float", 0.02, "design sample period (the unit's Ts: step × period)", "s",
          lower=0.0, lower_open=True),
    Param("omega_c", "float", 5.0, "closed-loop pole ω_c (triple pole e^{−ω_c Ts})", "rad/s",
          lower=0.0, lower_open=True),
    Param("forgetting", "float", 0.995, "RLS forgetting factor λ", lower=0.0, lower_open=True,
          upper=1.0),
    Param("p0", "float", 1e-2, "initial covariance P_0 = p0 I", lower=0.0),
    Param("b_min_fraction", "float", 0.1, "b kept ≥ this × its nominal value", lower=0.0,
          lower_open=True),
    Param("trace_max", "float", 10.0, "cap on trace(P)", lower=0.0, lower_open=True),
    Param("Ktg", "float_or_floats", (8.925, 0.87), "torque per ampere at the joint",
          "N.m/A", lower=0.0, lower_open=True),
    Param("u_max", "float", 1.2, "current limit", "A", lower=0.0, lower_open=True)))
class StPid(SymbolicUnit):
    """Self-tuning PID of both joints: RLS estimate, pole-placement PID (incremental).

    Per joint l (inputs ``q<l>``, ``sp<l>``; e = SP − q): RLS with forgetting λ,
    K = Pφ/(λ + φᵀPφ), θ ← θ + K(y − φᵀθ), P ← (P − KφᵀP)/λ (trace capped), φ = [−y_{k−1},
    −y_{k−2}, u_{k−1}], θ_0 the nominal rigid joint's ZOH model at ``ts``, b ≥ b_min; then
    u_k = sat(u_{k−1} + q0 e_k + q1 e_{k−1} + q2 e_{k−2}, ±u_max) with q0..q2 by pole
    placement on the current θ. Outputs ``u<l>`` [A], ``tau<l>`` = Ktg_l u_l [N·m],
    ``kp<l>``, ``ki<l>``, ``kd<l>`` (per sample: Kp = −(q1 + 2q2), Ki = q0 + q1 + q2, Kd = q2).
    """

    structural = ("ts",)

    def define(self, b) -> None:
        ts = b.param("ts")
        lam, p0, trace_max = b.param("forgetting"), b.param("p0"), b.param("trace_max")
        pole = ca.exp(-b.param("omega_c") * b.Ts)
        ktg, u_max = b.param("Ktg", per=JOINTS), b.param("u_max")
        b_min = b.param("b_min_fraction")
        for i, j in enumerate(JOINTS):
            q = b.input(f"q{j}", "rad", f"measured angle of joint {j}")
            sp = b.input(f"sp{j}", "rad", f"set point of joint {j}")
            theta0 = nominal_arx(*NOMINAL[j], ts)
            theta = b.states(f"theta{j}", 3, list(theta0), doc=f"[a1, a2, b] of joint {j}")
            P = ca.reshape(b.states(f"P{j}", 9, [p0 if r == c else 0.0 for r in range(3)
                                                  for c in range(3)],
                                    doc=f"RLS covariance of joint {j}"), 3, 3)
            y1, y2 = b.state(f"y1_{j}", 0.0, "rad"), b.state(f"y2_{j}", 0.0, "rad")
            u1 = b.state(f"u1_{j}", 0.0, "A")
            e1, e2 = b.state(f"e1_{j}", 0.0, "rad"), b.state(f"e2_{j}", 0.0, "rad")
            phi = ca.vertcat(-y1, -y2, u1)
            gain = ca.mtimes(P, phi) / (lam + ca.mtimes([phi.T, P, phi]))
            est = theta + gain * (q - ca.dot(phi, theta))
            est = ca.vertcat(est[0], est[1], ca.fmax(est[2], b_min * theta0[2]))
            p_new = (P - ca.mtimes(gain, ca.mtimes(phi.T, P))) / lam
            p_new = p_new * ca.fmin(1.0, trace_max / ca.trace(p_new))
            q0, q1, q2 = pole_placement(est[0], est[1], est[2], pole)
            e = sp - q
            u = saturate(u1 + q0 * e + q1 * e1 + q2 * e2, -u_max, u_max)
            b.update(theta, est)
            b.update(P, p_new)
            for state, value in ((y1, q), (y2, y1), (u1, u), (e1, e), (e2, e1)):
                b.update(state, value)
            b.output(f"u{j}", u, "A", f"control current of joint {j}")
            b.output(f"tau{j}", ktg[i] * u, "N.m", f"joint torque Ktg u, joint {j}")
            b.output(f"kp{j}", -(q1 + 2 * q2), "A/rad", f"equivalent Kp of joint {j}")
            b.output(f"ki{j}", q0 + q1 + q2, "A/rad", f"equivalent Ki per sample, joint {j}")
            b.output(f"kd{j}", q2, "A/rad", f"equivalent Kd per sample, joint {j}")
