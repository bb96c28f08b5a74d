"""[pena_sfanfis] SF-ANFIS: the stochastic-fuzzy ANFIS identification model (eq. 3–9, 31–34),
its generalized-delta-rule learning (eq. 13–19) and its adaptive stochastic control law (eq. 20–24),
both joints in one symbolic unit at Ts = 2 ms (docs/controllers/sf_anfis.md).

Shared with the MADALINE comparator (controllers.madaline): the C-ARMA(1,1,1,1) regressor
(:func:`regressor`), the OU term (:func:`ou_increment`) and the incremental control step
(:func:`control_step`).
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from controllers.blocks import saturate
from controllers.compiled import SymbolicUnit
from cosim.core.params import Param
from cosim.core.registry import register
from cosim.library.randomness import SEED

JOINTS = ("1", "2")
#: eq. (31): x = [q1, e1, u1, q2, e2, u2, Lou1, Lou2]; kinds "angle" or "control" (Table 2)
INPUTS = ("q1", "e1", "u1", "q2", "e2", "u2", "lou1", "lou2")
KINDS = ("angle", "angle", "control", "angle", "angle", "control", "angle", "angle")
CONTROL_SLOT = {"1": 2, "2": 5}
#: Table 2: centres XC and widths D of the five sets VL, L, M, H, VH
TABLE2 = {"angle": ((-0.31749, -0.14064, -0.02799, 0.13933, 0.36400),
                    (0.31968, 0.14475, 0.13998, 0.19599, 0.32033)),
          "control": ((-0.48928, -0.22295, -0.02691, 0.15265, 0.38341),
                      (0.48852, 0.23118, 0.18779, 0.20516, 0.52367))}
N_RULES = 5
MODES = ("identification", "control")


def table2_sets() -> tuple[np.ndarray, np.ndarray]:
    """(XC, D), each (8 inputs, 5 rules), Table 2 by the input's kind."""
    xc = np.array([TABLE2[k][0] for k in KINDS])
    d = np.array([TABLE2[k][1] for k in KINDS])
    return xc, d


def sugeno(x, c, xc, d):
    """First-order Sugeno model, product Gaussian memberships (eq. 32), normalised exactly
    (ℓ_j = −½ Σ_i z_ji², hn = softmax ℓ). x (n,), c/xc/d (n, rules). Returns y, hn, L, z/d."""
    rules = c.shape[1]
    z = [(x - xc[:, j]) / d[:, j] for j in range(rules)]
    logh = [-0.5 * ca.sumsqr(zj) for zj in z]
    top = logh[0]
    for lj in logh[1:]:
        top = ca.fmax(top, lj)
    w = ca.vertcat(*[ca.exp(lj - top) for lj in logh])
    hn = w / ca.sum1(w)
    L = ca.vertcat(*[ca.dot(c[:, j], x) for j in range(rules)])
    return ca.dot(hn, L), hn, L, z


def ou_increment(qou, sp, theta, sigma, ts, n):
    """eq. (11)'s step θ (SP − qou) Ts + σ √Ts n (the Lou term of eq. 37 is this increment)."""
    return theta * (sp - qou) * ts + sigma * ca.sqrt(ts) * n


def control_step(u_prev, rho, e, jhat, lou, u_max):
    """eq. (21)/(24): u_k = sat(u_{k−1} + ρ e Ĵ + Lou, ±u_max) (saturated before it is stored)."""
    return saturate(u_prev + rho * e * jhat + lou, -u_max, u_max)


def joint_outputs(b, j, mode, u, ktg, y, jhat):
    """Outputs of joint j: ``u<j>`` [A] and ``tau<j>`` = Ktg u [N·m] (control mode only),
    ``yhat<j>`` (the model's prediction of q_k) and ``jhat<j>`` (its sensitivity ∂ŷ/∂u)."""
    if mode == "control":
        b.output(f"u{j}", u, "A", f"control current of joint {j}")
        b.output(f"tau{j}", ktg * u, "N.m", f"joint torque Ktg u, joint {j}")
    b.output(f"yhat{j}", y, "rad", f"model output ŷ of joint {j} (predicts q_k)")
    b.output(f"jhat{j}", jhat, "rad/A", f"sensitivity ∂ŷ/∂u of joint {j}")


def regressor(b, initial=0.0):
    """The stored C-ARMA(1,1,1,1) regressor x_k of eq. (31), 8 states (values of step k−1)."""
    return ca.vertcat(*[b.state(f"x_{name}", initial, doc=f"regressor entry {name}, step k-1")
                        for name in INPUTS])


def genes(b):
    """(ρ, θ, σ), each per joint: the parameters rho, ou_theta, ou_sigma, or with
    ``gene_inputs`` the input ports rho<l>, theta<l>, sigma<l> (eq. 25's genes, set online)."""
    if not b.param("gene_inputs"):
        return (b.param("rho", per=JOINTS), b.param("ou_theta", per=JOINTS),
                b.param("ou_sigma", per=JOINTS))
    specs = (("rho", "A^2/rad", "control step"), ("theta", "1/s", "OU reversion rate"),
             ("sigma", "rad/s^0.5", "OU amplitude"))
    return tuple(ca.vertcat(*[b.input(f"{name}{j}", unit, f"{doc} of joint {j} (online gene)")
                              for j in JOINTS]) for name, unit, doc in specs)


def setup_inputs(b, mode):
    """Inputs q_l, SP_l, f_l and (identification) the applied current u_l, per joint."""
    q = [b.input(f"q{j}", "rad", f"measured angle of joint {j}") for j in JOINTS]
    sp = [b.input(f"sp{j}", "rad", f"set point SP of joint {j} (identification: "
                  "Table 1's signal, the OU mean)") for j in JOINTS]
    f = [b.input(f"f{j}", "", f"gate f(qs) of joint {j}, 0 or 1") for j in JOINTS]
    u_in = ([b.input(f"u{j}", "A", f"applied current of joint {j}") for j in JOINTS]
            if mode == "identification" else None)
    return q, sp, f, u_in


@register("sf_anfis", role="controller", params=(
    Param("mode", "str", "control", "identification (model only, the plant driven by the "
          "inputs u1, u2) or control (eq. 21/24)", choices=MODES),
    Param("learning", "str", "document", "premise updates: eq. (18)–(19) as printed, or the "
          "true gradient of eq. (16) (the control Jacobian follows)",
          choices=("document", "gradient")),
    Param("error_input", "str", "tracking", "the e inputs of the regressor: SP − q "
          "(tracking) or the model's residual q − ŷ", choices=("tracking", "residual")),
    Param("init_seed", "int", 18, "seed of the consequents' U[−1, 1] draw", lower=0),
    Param("alpha", "float_or_floats", 0.01, "learning rate α_l (one, or per joint)",
          lower=0.0),
    Param("rho", "float_or_floats", (0.009, 0.09), "control step ρ_l (per joint)", "A^2/rad"),
    Param("ou_theta", "float_or_floats", 0.0955, "θ_l of the Lou term (eq. 37)", "1/s",
          lower=0.0),
    Param("ou_sigma", "float_or_floats", 0.0100, "σ_l of the Lou term (eq. 37)",
          "rad/s^0.5", lower=0.0),
    Param("Ktg", "float_or_floats", (8.925, 0.87), "torque per ampere at the joint",
          "N.m/A", lower=0.0, lower_open=True),
    Param("u_max", "float", 1.2, "current limit", "A", lower=0.0, lower_open=True),
    Param("gene_inputs", "bool", False, "take rho_l, theta_l, sigma_l (eq. 25's genes) from the "
          "inputs rho<l>, theta<l>, sigma<l> (an online tuner: eda_mago_online) instead of "
          "the parameters rho, ou_theta, ou_sigma"),
    Param("d_min", "float", 0.01, "lower bound of the widths D after each update", lower=0.0,
          lower_open=True),
    SEED))
class SfAnfis(SymbolicUnit):
    """SF-ANFIS identification model and adaptive stochastic control law of both joints.

    Per joint l a Sugeno model ŷ_l = Σ_j hn_j Σ_i c_lji x_i of x = [q1, e1, u1, q2, e2, u2,
    Lou1, Lou2] of step k−1 (eq. 31), 5 rules, product Gaussian memberships from Table 2.

    At sample k: ŷ_{l,k} (output ``yhat<l>``); learning by eq. (17)–(19) on ε = q_l − ŷ_l
    (``learning = document``) or the true gradient of ½ε² (``gradient``), widths clamped
    ≥ d_min; the Jacobian Ĵ_l = ∂ŷ_l/∂u_l (eq. 23, or the true one) with the parameters of
    step k; the OU process qou ← qou + θ(SP − qou)Ts + σ√Ts n, Lou = f·(its increment);
    in control u_l = sat(u_{l,k−1} + ρ_l e_l Ĵ_l + Lou_l, ±u_max), e_l = SP_l − q_l;
    outputs ``u<l>`` [A], ``tau<l>`` = Ktg_l u_l [N·m], ``yhat<l>``, ``jhat<l>``.
    """

    def define(self, b) -> None:
        mode, learning = b.param("mode"), b.param("learning")
        alpha = b.param("alpha", per=JOINTS)
        rho, theta, sigma = genes(b)
        ktg, u_max, d_min = b.param("Ktg", per=JOINTS), b.param("u_max"), b.param("d_min")
        q, sp, f, u_in = setup_inputs(b, mode)
        x = regressor(b)
        xc0, d0 = table2_sets()
        rng = np.random.default_rng(b.param("init_seed"))
        n_in = len(INPUTS)
        new_x = {}
        for i, j in enumerate(JOINTS):
            c0 = rng.uniform(-1.0, 1.0, (n_in, N_RULES))
            c = ca.reshape(b.states(f"c{j}", n_in * N_RULES, list(c0.T.ravel()),
                                    doc=f"consequents of joint {j}"), n_in, N_RULES)
            xc = ca.reshape(b.states(f"xc{j}", n_in * N_RULES, list(xc0.T.ravel()),
                                     doc=f"centres of joint {j}"), n_in, N_RULES)
            d = ca.reshape(b.states(f"d{j}", n_in * N_RULES, list(d0.T.ravel()),
                                    doc=f"widths of joint {j}"), n_in, N_RULES)
            y, hn, L, z = sugeno(x, c, xc, d)
            eps = q[i] - y
            gain = alpha[i] * eps
            c_new, xc_new, d_new = [], [], []
            for r in range(N_RULES):
                c_new.append(c[:, r] + gain * hn[r] * x)
                dist = x - xc[:, r]
                if learning == "document":
                    w = gain * hn[r] * L[r]
                    xc_new.append(xc[:, r] + w * dist / d[:, r] ** 2)
                    d_new.append(d[:, r] + w * ca.sum1(-dist / d[:, r] ** 2)
                                 * ca.DM.ones(n_in))
                else:
                    w = gain * hn[r] * (L[r] - y)
                    xc_new.append(xc[:, r] + w * dist / d[:, r] ** 2)
                    d_new.append(d[:, r] + w * dist**2 / d[:, r] ** 3)
            b.update(c, ca.horzcat(*c_new))
            b.update(xc, ca.horzcat(*xc_new))
            b.update(d, ca.fmax(ca.horzcat(*d_new), d_min))
            slot = CONTROL_SLOT[j]
            jhat = self.jacobian(learning, hn, L, y, c, xc, d, x, slot)
            e = sp[i] - q[i] if b.param("error_input") == "tracking" else eps
            qou = b.state(f"qou{j}", 0.0, "rad", f"OU process of joint {j}")
            step = ou_increment(qou, sp[i], theta[i], sigma[i], b.Ts, b.normal(f"n{j}"))
            b.update(qou, qou + step)
            lou = f[i] * step
            u_prev = x[slot]
            u = (u_in[i] if mode == "identification"
                 else control_step(u_prev, rho[i], sp[i] - q[i], jhat, lou, u_max))
            new_x.update({f"q{j}": q[i], f"e{j}": e, f"u{j}": u, f"lou{j}": lou})
            joint_outputs(b, j, mode, u, ktg[i], y, jhat)
        b.update(x, ca.vertcat(*[new_x[name] for name in INPUTS]))

    @staticmethod
    def jacobian(learning, hn, L, y, c, xc, d, x, slot):
        """∂ŷ/∂x_slot: Σ hn_j c_j,u + Σ hn_j ((XC − x)/D²)(L_j − y) (true), or eq. (23),
        Σ hn_j c_j,u + Σ hn_j ((x − XC)/D²) L_j."""
        first = ca.dot(hn, c[slot, :].T)
        dist = (x[slot] - xc[slot, :].T) / d[slot, :].T ** 2
        if learning == "document":
            return first + ca.dot(hn, dist * L)
        return first - ca.dot(hn, dist * (L - y))
