"""[pena_sfanfis] setup: Table 1's signals, the oscillation at operating points with a change of
direction (OPCDs, eq. 43–45 as derived) and the gated Ornstein–Uhlenbeck disturbance (eq. 10–12),
for both joints of the two-link arm in one symbolic unit (docs/controllers/pena_sfanfis_setup.md).

One unit instead of ten (two set points, two delayed copies, two gates, two oscillators, two OU
processes): each unit of the Python master costs a few µs per step, and the document's 400 s
control stage must run at ≥ 100× real time.
"""

from __future__ import annotations

import math

import casadi as ca

from controllers.compiled import SymbolicUnit
from cosim.core.params import Param
from cosim.core.registry import register
from cosim.library.randomness import SEED

JOINTS = ("1", "2")
G = 9.81  # m/s², the plant's gravity ([pena_sfanfis] eq. 1–2, 45)


def _per(name, kind, default, doc, unit="", **bounds):
    return Param(name, kind, default, f"{doc} (one value, or one per joint)", unit, **bounds)


def equilibrium(m, l, r1, r2, k1, k2, g=G):
    """q* of the derived eq. (45): sin q* = (m g l + 2 k2 R1 R2) / (4 (k1 R1² + k2 R2²))."""
    return ca.asin((m * g * l + 2 * k2 * r1 * r2) / (4 * (k1 * r1**2 + k2 * r2**2)))


def oscillation_rate(q, qd, m, l, r1, r2, k1, k2, b, g=G):
    """q'' of eq. (45) derived from eq. (43)–(44) by Lagrange with a Rayleigh damper ½ b q'²
    (the printed eq. 45 does not follow from them; tests/test_pena_sfanfis_eq45.py)."""
    ml2 = m * l**2
    return (3 * g / (4 * l) * ca.cos(q) - 3 * k1 * r1**2 / ml2 * ca.sin(q) * ca.cos(q)
            + 3 * k2 * r2 / (2 * ml2) * (r1 - 2 * r2 * ca.sin(q)) * ca.cos(q)
            - 3 * b / (4 * ml2) * qd)


@register("opcd_setup", role="disturbance", params=(
    _per("amplitude", "float_or_floats", math.pi / 4, "set-point amplitude A_l", "rad"),
    _per("omega", "float_or_floats", (0.02 * math.pi, 0.03 * math.pi),
         "angular frequency ω_l of Table 1", "rad/s"),
    _per("delayed_amplitude", "float_or_floats", math.pi / 4,
         "amplitude B_l of the delayed signal", "rad"),
    Param("delay_fraction", "float", 0.125, "delay of signals 3–4 as a fraction of the period "
          "(Table 1: 12.5 s, 8.333 s = 1/8)", lower=0.0),
    _per("excitation", "float_or_floats", (0.25, 0.15),
         "amplitude a_l of the identification current a_l sin(ω_l t)", "A"),
    _per("mass", "float_or_floats", (1.578, 0.157), "mass m of eq. (43)", "kg", lower=0.0,
         lower_open=True),
    _per("length", "float_or_floats", 0.202, "length l of eq. (43)", "m", lower=0.0,
         lower_open=True),
    _per("R1", "float_or_floats", 0.020, "spring radius R1 of eq. (44)", "m", lower=0.0,
         lower_open=True),
    _per("R2", "float_or_floats", 0.015, "spring radius R2 of eq. (44)", "m", lower=0.0),
    _per("k1", "float_or_floats", (9345.0, 3944.0), "spring constant k1 of eq. (44)", "N/m",
         lower=0.0, lower_open=True),
    _per("k2", "float_or_floats", (9345.0, 3944.0), "spring constant k2 of eq. (44)", "N/m",
         lower=0.0),
    _per("damping", "float_or_floats", (0.131, 0.0279), "Rayleigh damping b of the "
         "oscillation (ζ = 0.05)", "N.m.s/rad", lower=0.0),
    Param("kick", "float", 0.05, "displacement κ·s_d at each OPCD (a crossing of s and s_d)",
          lower=0.0),
    Param("oscillation", "float", 1.0, "gain of the oscillation on the measured angle (0: off)"),
    Param("ou_theta", "float", 2.0, "reversion rate θ of the gated OU deviation", "1/s",
          lower=0.0),
    Param("ou_sigma", "float", 0.01, "amplitude σ of the gated OU deviation", "rad/s^0.5",
          lower=0.0),
    Param("substeps", "int", 4, "RK4 sub-steps of the oscillation per sample", lower=1),
    SEED))
class OpcdSetup(SymbolicUnit):
    """[pena_sfanfis] setup of both joints: Table 1's signals, the OPCD oscillation and the gated
    OU deviation added to the plant's angles.

    Per joint l (ports suffixed 1, 2), at t_k, from the plant's angle input ``q<l>``:

    * ``sp<l>`` = A_l sin(ω_l t), ``sd<l>`` = B_l sin(ω_l (t − T_l·delay_fraction)) (Table 1's
      signals 1–4; T_l = 2π/ω_l), ``u<l>`` = a_l sin(ω_l t) [A] (the identification current);
    * the gate ``f<l>`` = 1 while |sd_l| ≥ |sp_l| (eq. 12 read with magnitudes), else 0;
    * the oscillation q_o of eq. (45) as derived (RK4, ``substeps`` per sample), started at its
      equilibrium q*, kicked q_o ← q_o + κ sd_l at each sign change of sp_l − sd_l (an OPCD);
      ``d<l>`` = oscillation·(q_o − q*) [rad];
    * the gated OU deviation x_{k+1} = x_k − θ x_k Ts + σ √Ts n_k (eq. 11 with mean 0: the
      deviation from the set point), ``ou<l>`` = f_l x_k;
    * the measured angle ``y<l>`` = q_l + d_l + ou_l (a sensor-side sum).
    """

    def define(self, b) -> None:
        per = JOINTS
        p = {k: b.param(k, per=per) for k in (
            "amplitude", "omega", "delayed_amplitude", "excitation", "mass", "length", "R1",
            "R2", "k1", "k2", "damping")}
        frac, kappa, gain = b.param("delay_fraction"), b.param("kick"), b.param("oscillation")
        theta, sigma, n_sub = b.param("ou_theta"), b.param("ou_sigma"), b.param("substeps")
        qs = [b.input(f"q{j}", "rad", f"joint {j} angle of the plant") for j in per]
        outputs: dict[str, list] = {k: [] for k in ("sp", "sd", "u", "f", "d", "ou", "y")}
        for i, j in enumerate(per):
            w = p["omega"][i]
            delay = frac * 2 * math.pi / w
            sp = p["amplitude"][i] * ca.sin(w * b.t)
            sd = p["delayed_amplitude"][i] * ca.sin(w * (b.t - delay))
            gate = ca.if_else(ca.fabs(sd) >= ca.fabs(sp), 1.0, 0.0)
            args = [p[k][i] for k in ("mass", "length", "R1", "R2", "k1", "k2")]
            q_star = equilibrium(*args)
            qo = b.state(f"qo{j}", q_star, "rad", f"oscillation angle of joint {j}")
            qo_dot = b.state(f"qo{j}_dot", 0.0, "rad/s", f"its rate, joint {j}")
            side = b.state(f"side{j}", 0.0, "rad", f"sp - sd of joint {j} at the last sample")
            x_ou = b.state(f"ou{j}", 0.0, "rad", f"OU deviation of joint {j}")
            crossing = side * (sp - sd) < 0
            b.continuous(ca.vertcat(qo, qo_dot),
                         ca.vertcat(qo_dot, oscillation_rate(qo, qo_dot, *args,
                                                             p["damping"][i])),
                         "rk4", n_sub, "eq. (45) is nonlinear in q; ωTs/n ≤ 0.017",
                         jump=ca.vertcat(ca.if_else(crossing, kappa * sd, 0.0), 0.0))
            b.update(side, sp - sd)
            n = b.normal(f"n{j}", f"n_k of eq. (11), joint {j}")
            b.update(x_ou, x_ou - theta * x_ou * b.Ts + sigma * ca.sqrt(b.Ts) * n)
            d = gain * (qo - q_star)
            ou = gate * x_ou
            for key, value in (("sp", sp), ("sd", sd), ("u", p["excitation"][i] * ca.sin(w * b.t)),
                               ("f", gate), ("d", d), ("ou", ou), ("y", qs[i] + d + ou)):
                outputs[key].append(value)
        docs = {"sp": ("rad", "set point SP"), "sd": ("rad", "delayed signal"),
                "u": ("A", "identification current"), "f": ("", "gate f(qs), 0 or 1"),
                "d": ("rad", "OPCD oscillation"), "ou": ("rad", "gated OU deviation"),
                "y": ("rad", "measured angle q + d + ou")}
        for key, values in outputs.items():
            for j, value in zip(per, values):
                unit, doc = docs[key]
                b.output(f"{key}{j}", value, unit, f"{doc}, joint {j}")
