"""PD with fuzzy estimators of the unknown dynamics, [octarm_mfvsc] eq. (52), (59)–(62), as read
in docs/controllers/pd_flc.md; a symbolic unit on a plant's nominal model.

Per coordinate j (e = q − q_d, eq. 19; S and q_r'' as eq. (63), (70) with the dot (70) lost):

    S = ė + λ ∘ e,   q_r'' = q_d'' − λ ∘ ė
    Q = M̂(q) q_r'' + ĉ(q, q') + D̂_f(q') + Ĝ(q) + F¹ + F² + F³ − Kp ∘ e − Kv ∘ ė      (eq. 62)
    F^k_j = Θ^k_jᵀ ε(q_j, x^k_j),   x¹ = q', x² = q_r'', x³ = q''                    (eq. 59–61)
    Θ^k_j' = − γ_j S_j ε(q_j, x^k_j)                                                 (chosen)

ε the normalized product basis of eq. (52) on a 3 × 3 grid of Gaussians exp(−((x − α)/δ)²) of
coordinate j's own pair (q_j, x^k_j) (the document's 12-input ε would need 3¹² rules): q_j at
q_centre_j + (−1, 0, 1) scale_j, widths scale_j; velocities at (−1, 0, 1) λ_j scale_j;
accelerations at (−1, 0, 1) λ_j² scale_j (same widths as spacing). q'' is not measured: the
backward difference (q'_k − q'_{k−1}) / Ts, 0 at the first sample. Θ(0) = 0. The weights' rate
depends only on held inputs, so Θ_{k+1} = Θ_k − Ts γ S_k ε_k is its exact integral.

Defaults (docs/controllers/pd_flc.md, continuum_robot): Kp, Kv the PD's; λ = ln 9 / 0.9 s (the
MFVSC's); γ_j = λ² M_jj(q0) / (3 |ε(centre)|²); universes from the experiment's step
(START + STEP/2, |STEP|).
"""

from __future__ import annotations

import casadi as ca

from controllers.blocks import gaussian_basis, grid_product
from controllers.compiled import SymbolicUnit
from controllers.generalized import (PLANT, force_outputs, force_unit, model_force,
                                     model_inputs, per_coordinate, per_coordinate_outputs)
from controllers.mfvsc import LAMBDA
from controllers.pd import KP, KV
from cosim.core.registry import register

GRID = (-1.0, 0.0, 1.0)
#: docs/controllers/pd_flc.md on continuum_robot (s1, s2, s3, θ1, θ2, θ3).
GAMMA = (13.961892214492, 7.2601839515358, 2.7923784428984, 1.1719053849156, 0.19256241742227,
         0.0014520367903072)
Q_CENTRE = (0.31, 0.29, 0.27, 0.15, -0.1, 0.05)
SCALE = (0.02, 0.02, 0.02, 0.3, 0.2, 0.1)
#: The estimators: name, input x^k (by the key of the law's signals), power of λ in its scale.
ESTIMATORS = (("F1", "qd", 1), ("F2", "qdd_r", 2), ("F3", "qdd", 2))



@register("pd_flc", role="controller", params=(
    PLANT,
    per_coordinate("kp", KP, "proportional gains Kp [N/m | N.m/rad]", lower=0.0),
    per_coordinate("kv", KV, "rate gains Kv [N.s/m | N.m.s/rad]", lower=0.0),
    per_coordinate("lam", LAMBDA, "slope lambda of S and of q_r'' [1/s]", lower=0.0),
    per_coordinate("gamma", GAMMA, "adaptation rate gamma of the estimators' weights", lower=0.0),
    per_coordinate("q_centre", Q_CENTRE, "centre of the universe of q [m | rad]"),
    per_coordinate("scale", SCALE, "half-width of the universe of q [m | rad]", lower=0.0,
                   lower_open=True)))
class PDFLC(SymbolicUnit):
    """Q = M̂ q_r'' + ĉ + D̂_f + Ĝ + F¹(q, q') + F²(q, q_r'') + F³(q, q'') − Kp e − Kv ė,
    F^k_j = Θ^k_jᵀ ε(q_j, x^k_j) adapted by Θ' = −γ S ε. Inputs ``c``, ``c_dot``,
    ``ref_c.r``, ``ref_c.r_d1``, ``ref_c.r_d2``; outputs ``Q_c``, ``S_c`` and ``F1_c`` …
    ``F3_c``."""

    def define(self, b) -> None:
        terms, x = model_inputs(b)
        names, units = x.names, x.units
        lam, gamma = b.param("lam", per=names), b.param("gamma", per=names)
        centre, scale = b.param("q_centre", per=names), b.param("scale", per=names)
        e, e_dot = x.e, x.e_dot
        S = e_dot + lam * e
        qdd_r = x.r_d2 - lam * e_dot
        qd_prev = b.states("qd_prev", len(names), doc="q' of the previous sample")
        started = b.state("started", doc="0 at the first sample, then 1")
        signals = {"qd": x.qd, "qdd_r": qdd_r,
                   "qdd": ca.if_else(started, (x.qd - qd_prev) / b.Ts, 0.0)}
        # ε(q_j, x_j) = ζ(q_j) ⊗ ζ(x_j) (eq. 52 factorizes); ζ(q_j) is shared by the three
        zeta_q = [gaussian_basis(x.q[j], [centre[j] + a * scale[j] for a in GRID],
                                 [scale[j]] * len(GRID)) for j in range(len(names))]
        estimates = []
        for name, key, power in ESTIMATORS:
            F = []
            for j, c in enumerate(names):
                weights = b.states(f"{name}_{c}", len(GRID) ** 2, 0.0, force_unit(units[j]),
                                   f"weights of the estimator {name} of {c}")
                r = lam[j] ** power * scale[j]
                eps = grid_product(zeta_q[j], gaussian_basis(signals[key][j],
                                                             [a * r for a in GRID],
                                                             [r] * len(GRID)))
                b.update(weights, weights - b.Ts * gamma[j] * S[j] * eps)
                F.append(ca.dot(weights, eps))
            estimates.append(ca.vertcat(*F))
        b.update(qd_prev, x.qd)
        b.update(started, 1.0)
        kp, kv = b.param("kp", per=names), b.param("kv", per=names)
        Q = (model_force(terms, x.q, x.qd, qdd_r) + estimates[0] + estimates[1] + estimates[2]
             - kp * e - kv * e_dot)
        force_outputs(b, x, Q)
        per_coordinate_outputs(b, x, "S", S, lambda u: f"{u}/s", "sliding variable")
        for (name, _, _), F in zip(ESTIMATORS, estimates):
            per_coordinate_outputs(b, x, name, F, force_unit, f"estimate {name}")
