"""The linear extended state observer (LESO) of [ye_vsj] eq. (12)–(20), discretized as
docs/controllers/leso.md specifies, and the ``leso`` unit.

One channel of relative degree r: the output y, its r − 1 derivatives and the lumped
disturbance v_d form the extended chain z' = A z + B sat(v) (N = r + 1 states, sat(v) entering
z_r' and z_N' = v_d' unknown). Its discretization for a held input (T the sample period)::

    Φ = e^{A T} (Φ_ij = T^{j−i}/(j−i)!),   Γ = ∫₀ᵀ e^{A s} ds B (Γ_i = T^{r−i+1}/(r−i+1)!, Γ_N = 0)
    L_d: det(zI − Φ + L_d C) = (z − e^{−ωT})^N   (Ackermann, the pole of eq. (17) mapped)
    M = Φ⁻¹ L_d

    ε_k = y_k − ẑ1_{k|k−1},  ẑ_{k|k} = ẑ_{k|k−1} + M ε_k,  ẑ_{k+1|k} = Φ ẑ_{k|k} + Γ sat(v)_k

The observability matrix of (Φ, C) is V·D with V_kj = k^j (a numeric Vandermonde matrix) and
D = diag(T^j/j!), so Ackermann's L_d = (Φ − e^{−ωT} I)^N D⁻¹ V⁻¹ e_N is an expression of T and
ω without a symbolic solve: both stay FMU parameters. The estimates ẑ_{k|k} depend on y_k
(feedthrough), not on the applied torques, which enter the prediction only.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import comb, factorial

import casadi as ca
import numpy as np

from controllers.compiled import SymbolicUnit
from cosim.core.params import Param
from cosim.core.registry import register

#: [ye_vsj] Table 3's L_e are the binomial coefficients of (s + 40)^5 and (s + 40)^3.
OMEGA_TABLE_3 = 40.0  # rad/s
#: [ye_vsj] Table 3: sat(u_p), sat(u_s).
U_MAX_TABLE_3 = (40.0, 10.0)  # N.m


def binomial_gains(order: int, omega):
    """l_1 … l_N of (s + ω)^N = s^N + l_1 s^{N−1} + … + l_N (the continuous L_e of eq. (17))."""
    return [comb(order, k) * omega**k for k in range(1, order + 1)]


def _chain_exponential(n: int, T) -> ca.SX:
    """e^{A T} of the n-state shift chain (T may be negative: its inverse)."""
    E = ca.SX.zeros(n, n)
    for i in range(n):
        for j in range(i, n):
            E[i, j] = T ** (j - i) / factorial(j - i)
    return E


def eso_matrices(r: int, omega, T):
    """(Φ, Γ, M) of the discrete LESO of a channel of relative degree ``r`` at bandwidth ``omega``
    [rad/s] and sample period ``T`` [s] (numbers or SX); shapes (N, N), (N,), (N,)."""
    N = r + 1
    Phi = _chain_exponential(N, T)
    Gamma = ca.vertcat(*[T ** (r - i) / factorial(r - i) for i in range(r)], 0.0)
    vandermonde_inverse = np.linalg.inv(np.array([[float(k**j) for j in range(N)]
                                                  for k in range(N)]))
    o_inv_e_n = ca.vertcat(*[factorial(j) / T**j * vandermonde_inverse[j, N - 1]
                             for j in range(N)])
    shifted = Phi - ca.exp(-omega * T) * ca.SX.eye(N)
    L_d = ca.mtimes(ca.mpower(shifted, N), o_inv_e_n)
    return Phi, Gamma, ca.mtimes(_chain_exponential(N, -T), L_d)


@dataclass(frozen=True)
class EsoChannel:
    """One channel's observer inside a unit: ``z`` = ẑ_{k|k} (N,), ``innovation`` ε_k; call
    :meth:`predict` once with that step's sat(v) to declare the prior's update."""

    b: object
    prior: ca.SX
    z: ca.SX
    innovation: ca.SX
    Phi: ca.SX
    Gamma: ca.SX

    def predict(self, sat_v) -> None:
        self.b.update(self.prior, ca.mtimes(self.Phi, self.z) + self.Gamma * sat_v)


def eso_channel(b, name: str, r: int, y, omega, started, unit: str = "") -> EsoChannel:
    """Declare the prior ẑ_{k|k−1} of one channel (states ``<name>[1]`` … ``<name>[r+1]``) on
    definition ``b`` and correct it with the measurement ``y``. ``started`` is the unit's 0/1
    flag state: at the first sample the prior is [y_0, 0, …, 0] (eq. (15): ẑ_1(0) = y(0))."""
    Phi, Gamma, M = eso_matrices(r, omega, b.Ts)
    prior = b.states(name, r + 1, unit=unit, doc=f"LESO prior of the {name} chain")
    start = ca.vertcat(y, ca.SX.zeros(r))
    used = ca.if_else(started > 0.5, prior, start)
    innovation = y - used[0]
    return EsoChannel(b, prior, used + M * innovation, innovation, Phi, Gamma)


def eso_outputs(b, z_q: ca.SX, z_K: ca.SX) -> None:
    """The estimates of both [ye_vsj] channels as outputs (names of docs/controllers/leso.md)."""
    for i, unit in enumerate(("rad", "rad/s", "rad/s^2", "rad/s^3")):
        b.output(f"z_q_{i + 1}", z_q[i], unit, f"LESO estimate of d^{i}q/dt^{i}")
    b.output("v_dq", z_q[4], "rad/s^4", "LESO estimate of the lumped disturbance of q''''")
    b.output("z_K_1", z_K[0], "N.m/rad", "LESO estimate of K")
    b.output("z_K_2", z_K[1], "N.m/rad/s", "LESO estimate of K'")
    b.output("v_dK", z_K[2], "N.m/rad/s^2", "LESO estimate of the lumped disturbance of K''")


def vsj_lie_terms(b):
    """The drift b = [L_f⁴ q, L_f² K] (2,) and decoupling matrix G (2×2) of the
    variable_stiffness_joint plant as inputs ``lie.b_q``, ``lie.b_K``, ``lie.A_<y>_<u>``."""
    drift = ca.vertcat(b.lie_term("b_q", "rad/s^4"), b.lie_term("b_K", "N.m/rad/s^2"))
    G = ca.vertcat(*[ca.horzcat(*[b.lie_term(f"A_{y}_{u}") for u in ("tau_p", "tau_s")])
                     for y in ("q", "K")])
    return drift, G


@register("leso", role="controller", params=(
    Param("omega_q", "float", OMEGA_TABLE_3, "observer bandwidth of the angle chain: every pole "
          "at -omega_q", "rad/s", lower=0.0, lower_open=True),
    Param("omega_K", "float", OMEGA_TABLE_3, "observer bandwidth of the stiffness chain",
          "rad/s", lower=0.0, lower_open=True)))
class LESO(SymbolicUnit):
    """The LESO of [ye_vsj] eq. (15) for the variable stiffness joint: a 5-state chain
    [q, q', q'', q''', v_dq] and a 3-state chain [K, K', v_dK], driven by the virtual inputs
    that the applied torques give, sat(v) = b + G τ (eq. (10)), every pole at −omega
    ([ye_vsj] Table 3: ω = 40 rad/s, the L_e printed there are the gains of (s + 40)^5 and
    (s + 40)^3). Discretized exactly for held inputs with the poles mapped to e^{−ωT}
    (current-estimator form, docs/controllers/leso.md).

    Inputs ``q`` [rad], ``K`` [N.m/rad] (measured; feedthrough), ``tau_p``, ``tau_s`` [N.m]
    (the applied, saturated torques) and the plant's ``lie.b_*``, ``lie.A_*_*`` (state update
    only). Outputs ẑ_{k|k}: ``z_q_1`` … ``z_q_4``, ``v_dq``, ``z_K_1``, ``z_K_2``, ``v_dK``.
    """

    def define(self, b) -> None:
        q, K = b.input("q", "rad", "measured joint angle"), b.input("K", "N.m/rad",
                                                                     "measured stiffness")
        tau = ca.vertcat(b.input("tau_p", "N.m", "applied angle-motor torque"),
                         b.input("tau_s", "N.m", "applied stiffness-motor torque"))
        drift, G = vsj_lie_terms(b)
        started = b.state("started", doc="0 at the first sample, then 1")
        channels = (eso_channel(b, "z_q", 4, q, b.param("omega_q"), started),
                    eso_channel(b, "z_K", 2, K, b.param("omega_K"), started))
        sat_v = drift + ca.mtimes(G, tau)
        for i, channel in enumerate(channels):
            channel.predict(sat_v[i])
        b.update(started, 1.0)
        eso_outputs(b, channels[0].z, channels[1].z)
