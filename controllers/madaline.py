"""The MADALINE comparator of [pena_sfanfis] (designed here, docs/controllers/madaline.md): one
ADALINE per joint on SF-ANFIS's C-ARMA(1,1,1,1) regressor plus a bias, learning by the
normalised α-LMS rule [widrow_lehr_1990], controlling by the document's eq. (21) with the
linear model's sensitivity (the u-weight) and no OU term.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from controllers.compiled import SymbolicUnit
from controllers.sf_anfis import (CONTROL_SLOT, INPUTS, JOINTS, MODES, control_step,
                                  joint_outputs, regressor, setup_inputs)
from cosim.core.params import Param
from cosim.core.registry import register


@register("madaline", role="controller", params=(
    Param("mode", "str", "control", "identification (model only) or control (eq. 21)",
          choices=MODES),
    Param("error_input", "str", "tracking", "the e inputs of the regressor: SP − q or the "
          "residual q − ŷ", choices=("tracking", "residual")),
    Param("init_seed", "int", 18, "seed of the weights' U[−1, 1] draw", lower=0),
    Param("alpha", "float", 0.1, "α-LMS rate (stable for 0 < α < 2)", lower=0.0, upper=2.0),
    Param("delta", "float", 1e-6, "guard δ of the normalisation", lower=0.0, lower_open=True),
    Param("rho", "float_or_floats", (0.009, 0.09), "control step ρ_l (per joint)", "A^2/rad"),
    Param("Ktg", "float_or_floats", (8.925, 0.87), "torque per ampere at the joint",
          "N.m/A", lower=0.0, lower_open=True),
    Param("u_max", "float", 1.2, "current limit", "A", lower=0.0, lower_open=True)))
class Madaline(SymbolicUnit):
    """MADALINE identifier/controller: one ADALINE per joint, α-LMS, eq. (21) on its u-weight.

    Per joint l, ŷ_l = w_lᵀ [x; 1] with x = [q1, e1, u1, q2, e2, u2, 0, 0] of step k−1
    (the regressor of eq. 31, no stochastic inputs); at sample k, ε = q_l − ŷ_l and
    w_l ← w_l + α ε [x; 1] / (δ + ‖[x; 1]‖²); in control
    u_l = sat(u_{l,k−1} + ρ_l (SP_l − q_l) w_{l,u_l}, ±u_max). Outputs ``u<l>`` [A],
    ``tau<l>`` = Ktg_l u_l [N·m], ``yhat<l>``, ``jhat<l>`` = w_{l,u_l}.
    """

    def define(self, b) -> None:
        mode = b.param("mode")
        alpha, delta, u_max = b.param("alpha"), b.param("delta"), b.param("u_max")
        rho, ktg = b.param("rho", per=JOINTS), b.param("Ktg", per=JOINTS)
        q, sp, _, u_in = setup_inputs(b, mode)
        x = regressor(b)
        phi = ca.vertcat(x, 1.0)
        rng = np.random.default_rng(b.param("init_seed"))
        new_x = {"lou1": 0.0, "lou2": 0.0}
        for i, j in enumerate(JOINTS):
            w = b.states(f"w{j}", phi.numel(), list(rng.uniform(-1.0, 1.0, phi.numel())),
                         doc=f"ADALINE weights of joint {j}")
            y = ca.dot(w, phi)
            eps = q[i] - y
            b.update(w, w + alpha * eps * phi / (delta + ca.sumsqr(phi)))
            slot = CONTROL_SLOT[j]
            jhat = w[slot]
            e = sp[i] - q[i] if b.param("error_input") == "tracking" else eps
            u = (u_in[i] if mode == "identification"
                 else control_step(x[slot], rho[i], sp[i] - q[i], jhat, 0.0, u_max))
            new_x.update({f"q{j}": q[i], f"e{j}": e, f"u{j}": u})
            joint_outputs(b, j, mode, u, ktg[i], y, jhat)
        b.update(x, ca.vertcat(*[new_x[name] for name in INPUTS]))
