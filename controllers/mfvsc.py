"""Model-based fuzzy variable structure control, [octarm_mfvsc] eq. (28)–(40), (63)–(83), as
read in docs/controllers/mfvsc.md; a symbolic unit on a plant's nominal model.

Per coordinate j (e = q − q_d, eq. 19):

    S = ė + λ ∘ e                                               (eq. 28, 63)
    v = q_d'' − λ ∘ ė − k_s ∘ S − K(S)                          (acceleration command)
    Q = M̂(q) v + ĉ(q, q') + D̂_f(q') + Ĝ(q)         (equivalent control, eq. 37–38 as read)

Q goes to the actuators through actuator_mapping. The switching term K(S), by ``switching``:

* ``"sign"``: K_j sgn(S_j) (eq. 39 with the minus of eq. 32);
* ``"sat"``: K_j sat(S_j / φ_j) (boundary layer, the classical comparison);
* ``"fuzzy"`` (the document's chattering-free gain, eq. 73–78): K_j(S_j) = θ_jᵀ ζ(S_j),
  ζ the normalized basis of five Gaussians μ_l(S) = exp(−((S − α_l)/δ)²), α =
  s_range_j (−1, −½, 0, ½, 1), δ = s_range_j / 2; θ_j(0) = K_j (−1, −1, 0, 1, 1); adapted by
  θ_j' = γ_j S_j ζ(S_j), whose rate depends only on the held S_k, so
  θ_{k+1} = clip(θ_k + Ts γ S_k ζ(S_k), ±θ_max) is its exact integral over the sample (the
  clip is the projection onto |θ| ≤ θ_max, not in the document).

Errata of the printed law (docs/controllers/mfvsc.md): eq. (38) imposes Ṡ instead of
q_d'' − λė; eq. (39)/(40) print + K sgn S (unstable with S = ė + λe); eq. (70) drops a dot of
q̈_r = q̈ − Ṡ; eq. (78) misses S_j on its second term.

Defaults: the rules of docs/controllers/mfvsc.md for ``continuum_robot`` (λ = ln 9 / 0.9 s
from the published rise time, k_s = λ, K 1.5 × the largest acceleration error of five sources,
φ = 2 K Ts, s_range = 4 Ts·1.82583·K, θ_max = 2 K, γ placing the adaptation's pole at −λ).
"""

from __future__ import annotations

import math

import casadi as ca

from controllers.blocks import gaussian_basis, sat, saturate
from controllers.compiled import SymbolicUnit
from controllers.generalized import (PLANT, force_outputs, model_force, model_inputs,
                                     per_coordinate, per_coordinate_outputs)
from cosim.core.params import Param
from cosim.core.registry import register

SWITCHING = ("sign", "sat", "fuzzy")
#: Rule centres / s_range, and θ(0) / K: five Gaussians making a smooth K sgn(S).
RULES = (-1.0, -0.5, 0.0, 0.5, 1.0)
THETA_SHAPE = (-1.0, -1.0, 0.0, 1.0, 1.0)

#: docs/controllers/mfvsc.md on continuum_robot (s1, s2, s3, θ1, θ2, θ3); Ts = 2 ms.
LAMBDA = math.log(9.0) / 0.9
K_DEFAULT = (2.4525, 0.70799458603056, 5.8566011486831, 0.44701813363429, 2.0503243036316,
             3.9490056119014)
PHI = (0.00981, 0.0028319783441222, 0.023426404594732, 0.0017880725345372, 0.0082012972145263,
       0.015796022447606)
S_RANGE = (0.035822813664282, 0.010341430430456, 0.085545334008273, 0.0065294382490259,
           0.029948373284543, 0.057681750130212)
GAMMA = 768.77416103743



@register("mfvsc", role="controller", params=(
    PLANT,
    Param("switching", "str", "fuzzy", "switching term: 'sign' K sgn S (eq. 39), 'sat' "
          "K sat(S/phi), 'fuzzy' the adapted fuzzy gain (eq. 73-78)", choices=SWITCHING),
    per_coordinate("lam", LAMBDA, "sliding-surface slope lambda per coordinate", "1/s",
                   lower=0.0, lower_open=True),
    per_coordinate("ks", LAMBDA, "damping k_s of S (the -lambda S of eq. 68)", "1/s",
                   lower=0.0),
    per_coordinate("K", K_DEFAULT, "switching gain K [m/s2 on lengths, rad/s2 on angles]; "
                   "scale of theta(0) for 'fuzzy'", lower=0.0),
    per_coordinate("phi", PHI, "boundary layer phi of 'sat' [m/s | rad/s]", lower=0.0,
                   lower_open=True),
    per_coordinate("s_range", S_RANGE, "universe of S of 'fuzzy': rule centres s_range (-1, "
                   "-1/2, 0, 1/2, 1), widths s_range/2 [m/s | rad/s]", lower=0.0,
                   lower_open=True),
    per_coordinate("theta_max", tuple(2 * k for k in K_DEFAULT), "bound |theta| <= theta_max "
                   "of 'fuzzy' (projection) [m/s2 | rad/s2]", lower=0.0, lower_open=True),
    per_coordinate("gamma", GAMMA, "adaptation rate gamma of 'fuzzy' (theta' = gamma S "
                   "zeta(S))", "1/s2", lower=0.0)))
class MFVSC(SymbolicUnit):
    """Q = M̂(q)(q_d'' − λė − k_s S − K(S)) + ĉ + D̂_f + Ĝ, S = ė + λe per coordinate; K(S) by
    ``switching``: K sgn S, K sat(S/φ), or the fuzzy gain θᵀζ(S) with θ' = γ S ζ(S) (clipped
    to ±θ_max). Inputs ``c``, ``c_dot``, ``ref_c.r``, ``ref_c.r_d1``, ``ref_c.r_d2``; outputs
    ``Q_c``, the sliding variables ``S_c`` and the switching terms ``K_c``."""

    def define(self, b) -> None:
        terms, x = model_inputs(b)
        names = x.names
        lam, ks = b.param("lam", per=names), b.param("ks", per=names)
        e_dot = x.e_dot
        S = e_dot + lam * x.e
        K = self._switching_term(b, names, S)
        v = x.r_d2 - lam * e_dot - ks * S - K
        force_outputs(b, x, model_force(terms, x.q, x.qd, v))
        per_coordinate_outputs(b, x, "S", S, lambda u: f"{u}/s", "sliding variable")
        per_coordinate_outputs(b, x, "K", K, lambda u: f"{u}/s^2", "switching term")

    def _switching_term(self, b, names, S) -> ca.SX:
        switching, K = b.param("switching"), b.param("K", per=names)
        if switching == "sign":
            return K * ca.sign(S)
        if switching == "sat":
            return K * sat(S / b.param("phi", per=names))
        s_range, theta_max = b.param("s_range", per=names), b.param("theta_max", per=names)
        gamma = b.param("gamma", per=names)
        terms = []
        for j, c in enumerate(names):
            theta = b.states(f"theta_{c}", len(RULES), [K[j] * a for a in THETA_SHAPE],
                             doc=f"fuzzy gain weights of {c}")
            zeta = gaussian_basis(S[j], [s_range[j] * a for a in RULES],
                                  [0.5 * s_range[j]] * len(RULES))
            b.update(theta, saturate(theta + b.Ts * gamma[j] * S[j] * zeta, -theta_max[j],
                                     theta_max[j]))
            terms.append(ca.dot(theta, zeta))
        return ca.vertcat(*terms)
