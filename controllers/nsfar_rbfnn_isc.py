"""``nsfar_rbfnn_isc``: the proposed controller of [ye_vsj] eq. (21)–(63), Table 3 — feedback
linearization with the LESO, a linear outer loop, an RBF network adapting a state-feedback
gain, robust terms and an RBF network compensating the input saturation. Specification and
errata: docs/controllers/nsfar_rbfnn_isc.md.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from controllers.blocks import rbf
from controllers.leso import binomial_gains
from controllers.leso_linearization import FRAME_PARAMS, Channel, LesoLinearizingController
from cosim.core.params import Param
from cosim.core.registry import register


def _chain(n: int):
    A = np.diag(np.ones(n - 1), 1)
    B = np.zeros((n, 1))
    B[-1, 0] = 1.0
    return A, B


def lyapunov_rows(Lambda, l_e, q1: float, q2: float):
    """(Bᵀ P₁, Bᵀ P₂) of one chain of relative degree r = len(Lambda): P₁ from eq. (26),
    (A − BΛᵀ)ᵀ P₁ + P₁ (A − BΛᵀ) = −q1 I; P₂ from the dual observer equation the printed P₂
    solve, (A − L_l C) P₂ + P₂ (A − L_l C)ᵀ = −q2 I with L_l = ``l_e``[:r] (eq. (50) as
    printed has no solution). Shapes (r,), (r,)."""
    from scipy.linalg import solve_continuous_lyapunov
    r = len(Lambda)
    A, B = _chain(r)
    closed = A - B @ np.asarray(Lambda, float)[None, :]
    P1 = solve_continuous_lyapunov(closed.T, -q1 * np.eye(r))
    observer = A - np.asarray(l_e[:r], float)[:, None] @ np.eye(r)[:1]
    P2 = solve_continuous_lyapunov(observer, -q2 * np.eye(r))
    return P1[-1], P2[-1]


@register("nsfar_rbfnn_isc", role="controller", params=(
    Param("Lambda_q", "floats", (10000.0, 5000.0, 800.0, 50.0), "outer-loop gains on (e, e', "
          "e'', e''') of q ([ye_vsj] Table 3)", lower=0.0, lower_open=True, length=4),
    Param("Lambda_K", "floats", (100.0, 20.0), "outer-loop gains on (e_K, e_K')", lower=0.0,
          lower_open=True, length=2),
    *FRAME_PARAMS,
    Param("Q1", "float", 10.0, "weight of Q_1 = Q1 I in eq. (26) (P_1)", lower=0.0,
          lower_open=True),
    Param("Q2", "float", 10.0, "weight of Q_2 = Q2 I (P_2)", lower=0.0, lower_open=True),
    Param("centres_q", "floats", tuple(np.linspace(-5.0, 5.0, 11)), "RBF centres c_j of the angle "
          "channel's networks (every component of node j at c_j)", nonempty=True),
    Param("width_q", "float", 2.0, "RBF width b of the angle channel", lower=0.0,
          lower_open=True),
    Param("centres_K", "floats", tuple(np.linspace(-40.0, 40.0, 9)), "RBF centres of the "
          "stiffness channel", nonempty=True),
    Param("width_K", "float", 20.0, "RBF width of the stiffness channel", lower=0.0,
          lower_open=True),
    Param("gamma_w", "floats", (0.35, 0.35), "adaptation rates (gamma_qw, gamma_kw) of the "
          "state-feedback networks, eq. (51)", lower=0.0, length=2),
    Param("gamma_u", "floats", (0.3, 0.3), "adaptation rates (gamma_qu, gamma_ku) of the "
          "saturation-compensation networks, eq. (59)", lower=0.0, length=2),
    Param("kappa", "floats", (0.5, 0.5), "switching gains (kappa_qs, kappa_ks), eq. (53)",
          lower=0.0, length=2),
    Param("eta", "floats", (0.1, 0.1), "linear robust gains (eta_q, eta_k), eq. (53)",
          lower=0.0, length=2)))
class NsfarRbfnnIsc(LesoLinearizingController):
    """NSFAR with RBF input-saturation compensation, [ye_vsj] eq. (21)–(63), per channel
    (q: r = 4, K: r = 2), with the LESO estimates ẑ and the errors E:

        s    = Bᵀ P₁ E                                  (P₁ of eq. (26))
        v    = y_d^(r) − Λᵀ E − ẑ_{r+1} − φ(ẑ)ᵀ Ŵ ẑ_{1..r} − η s − κ sgn s − Ûᵀ ϕ(ξ)
        Ŵ   ← Ŵ + Ts γ_w (Bᵀ P₂ E_m) φ(ẑ) ẑ_{1..r}ᵀ,   E_m = ε [1, l_1, …, l_{r−1}]  (eq. (48), (51))
        Û   ← Û + Ts γ_u ϕ(ξ) s,   ξ = [y_d, E]                                       (eq. (59))

    φ_j(x) = exp(−‖x − c_j 1‖² / (2 b²)) (one node per centre c_j on the whole vector), Ŵ (n×r),
    Û (n,) start at 0; P₂ solves the dual observer equation with the LESO's first r gains
    (the printed P₂ do; eq. (50) has no solution). Then u = G⁻¹ (v − b), τ = sat(u) and the
    LESO gets sat(v) = b + G τ. With gamma_w = gamma_u = kappa = eta = 0 it is FL + LESO.
    Lambda_*, omega_*, Q1 and Q2 are built in (P₁, P₂ are computed from them by scipy).
    """

    structural = ("Lambda_q", "Lambda_K", "omega_q", "omega_K", "Q1", "Q2")

    def virtual_inputs(self, b, q: Channel, K: Channel):
        v, diagnostics = [], []
        gamma_w, gamma_u = b.param("gamma_w"), b.param("gamma_u")
        kappa, eta = b.param("kappa"), b.param("eta")
        for i, ch in enumerate((q, K)):
            Lambda, omega = b.param(f"Lambda_{ch.name}"), b.param(f"omega_{ch.name}")
            l_e = binomial_gains(ch.r + 1, omega)
            row1, row2 = lyapunov_rows(Lambda, l_e, b.param("Q1"), b.param("Q2"))
            BP1 = ca.vertcat(*[b.parameter(f"BP1_{ch.name}[{j + 1}]", x, doc=f"last row of "
                                           f"P_1 of {ch.name}, entry {j + 1}", tunable=False)
                               for j, x in enumerate(row1)])
            BP2 = ca.vertcat(*[b.parameter(f"BP2_{ch.name}[{j + 1}]", x, doc=f"last row of "
                                           f"P_2 of {ch.name}, entry {j + 1}", tunable=False)
                               for j, x in enumerate(row2)])
            centres, width = b.param(f"centres_{ch.name}"), b.param(f"width_{ch.name}")
            n = centres.numel()
            z = ch.z[:ch.r]
            phi = rbf(z, ca.repmat(centres.T, ch.r, 1), width)
            xi = ca.vertcat(ch.ref[0], ch.E)
            psi = rbf(xi, ca.repmat(centres.T, ch.r + 1, 1), width)
            W = ca.reshape(b.states(f"W_{ch.name}", n * ch.r, doc=f"state-feedback network "
                                    f"weights of {ch.name} (column-major {n} x {ch.r})"),
                           n, ch.r)
            U = b.states(f"U_{ch.name}", n, doc=f"compensation network weights of {ch.name}")
            s = ca.dot(BP1, ch.E)
            E_m = ch.innovation * ca.vertcat(1.0, *l_e[:ch.r - 1])
            network = ca.mtimes(ca.mtimes(phi.T, W), z)
            compensation = ca.dot(U, psi)
            v.append(ch.ref[ch.r] - ca.dot(ca.DM(Lambda), ch.E) - ch.disturbance - network
                     - eta[i] * s - kappa[i] * ca.sign(s) - compensation)
            W_next = W + b.Ts * gamma_w[i] * ca.dot(BP2, E_m) * ca.mtimes(phi, z.T)
            b.update(ca.reshape(W, n * ch.r, 1), ca.reshape(W_next, n * ch.r, 1))
            b.update(U, U + b.Ts * gamma_u[i] * psi * s)
            unit = "rad/s^4" if ch.name == "q" else "N.m/rad/s^2"
            diagnostics += [(f"s_{ch.name}", s, "", f"B^T P_1 E of {ch.name}"),
                            (f"nn_{ch.name}", network, unit,
                             f"state-feedback network term of v_{ch.name}"),
                            (f"isc_{ch.name}", compensation, unit,
                             f"saturation-compensation term of v_{ch.name}"),
                            (f"norm_W_{ch.name}", ca.norm_fro(W), "",
                             f"Frobenius norm of the weights W of {ch.name}")]
        return ca.vertcat(*v), diagnostics
