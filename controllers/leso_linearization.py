"""The frame both [ye_vsj] controllers share: LESO estimates → errors → the law's virtual inputs
v → u = G⁻¹ (v − b) → τ = sat(u) → the LESO fed sat(v) = b + G τ (eq. (10), (62)–(63)).

A subclass of :class:`LesoLinearizingController` writes only ``virtual_inputs(b, q, K)``: the
two channels (:class:`Channel`, angle q of relative degree 4 and stiffness K of relative
degree 2) give it the LESO estimates, the innovation, the references and the error vector
E = [y − y_d, ẑ_2 − y_d', …] of eq. (21)–(22) (the measured output for the first entry, the
LESO's estimates for the unmeasured derivatives); it declares its own states and returns v (2,)
with its diagnostic outputs.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from controllers.blocks import saturate
from controllers.compiled import SymbolicUnit
from controllers.leso import OMEGA_TABLE_3, U_MAX_TABLE_3, eso_channel, eso_outputs, vsj_lie_terms
from cosim.core.params import Param


@dataclass(frozen=True)
class Channel:
    """One controlled output inside the frame: ``name`` "q" or "K", relative degree ``r``,
    ``z`` the LESO estimate ẑ_{k|k} (r + 1,), ``innovation`` ε_k = y − ẑ1 of the prior, ``ref``
    (r + 1,) = [y_d, y_d', …, y_d^(r)], ``E`` (r,) the tracking errors."""

    name: str
    r: int
    z: ca.SX
    innovation: ca.SX
    ref: ca.SX
    E: ca.SX

    @property
    def disturbance(self) -> ca.SX:
        """ẑ_{r+1}: the estimate of the lumped disturbance v_d."""
        return self.z[self.r]


#: Parameters of the frame (both controllers).
FRAME_PARAMS = (
    Param("omega_q", "float", OMEGA_TABLE_3, "LESO bandwidth of the angle chain ([ye_vsj] "
          "Table 3's L_e: 40 rad/s)", "rad/s", lower=0.0, lower_open=True),
    Param("omega_K", "float", OMEGA_TABLE_3, "LESO bandwidth of the stiffness chain", "rad/s",
          lower=0.0, lower_open=True),
    Param("u_max", "floats", U_MAX_TABLE_3, "saturation |tau_p| <= u_max[1], |tau_s| <= "
          "u_max[2] ([ye_vsj] Table 3)", "N.m", lower=0.0, lower_open=True, length=2))

_UNITS = {"q": ("rad", "rad/s^4"), "K": ("N.m/rad", "N.m/rad/s^2")}


def _decoupled(G: ca.SX, rhs: ca.SX) -> ca.SX:
    """u = G⁻¹ rhs for the 2×2 decoupling matrix (Cramer's rule); u = 0 where det G = 0 (only
    at the chute's ends, K = 0 or K' = 0, outside the plant's domain) so that the outputs stay
    finite there."""
    det = G[0, 0] * G[1, 1] - G[0, 1] * G[1, 0]
    adjugate = ca.vertcat(G[1, 1] * rhs[0] - G[0, 1] * rhs[1], G[0, 0] * rhs[1] - G[1, 0] * rhs[0])
    return ca.if_else(det != 0, adjugate / det, ca.SX.zeros(2))


class LesoLinearizingController(SymbolicUnit):
    """Base of the [ye_vsj] controllers (module docstring)."""

    def virtual_inputs(self, b, q: Channel, K: Channel) -> tuple[ca.SX, list]:
        """v = [v_q, v_K] of the law (declaring its states and updates) and its diagnostic
        outputs, a list of (name, expression, unit, doc)."""
        raise NotImplementedError

    def define(self, b) -> None:
        y = (b.input("q", "rad", "measured joint angle"),
             b.input("K", "N.m/rad", "measured joint stiffness"))
        drift, G = vsj_lie_terms(b)
        started = b.state("leso.started", doc="0 at the first sample, then 1")
        channels = []
        for name, r, measured in (("q", 4, y[0]), ("K", 2, y[1])):
            ref = ca.vertcat(*[b.input(f"ref_{name}.{'r' if k == 0 else f'r_d{k}'}",
                                       doc=f"d^{k}/dt^{k} of the reference of {name}")
                               for k in range(r + 1)])
            eso = eso_channel(b, f"leso.z_{name}", r, measured, b.param(f"omega_{name}"),
                              started, _UNITS[name][0])
            E = ca.vertcat(measured - ref[0], eso.z[1:r] - ref[1:r])
            channels.append((eso, Channel(name, r, eso.z, eso.innovation, ref, E)))
        (eso_q, q), (eso_K, K) = channels
        v, diagnostics = self.virtual_inputs(b, q, K)
        u = _decoupled(G, v - drift)
        u_max = b.param("u_max")
        tau = saturate(u, -u_max, u_max)
        sat_v = drift + ca.mtimes(G, tau)
        eso_q.predict(sat_v[0])
        eso_K.predict(sat_v[1])
        b.update(started, 1.0)
        b.output("tau_p", tau[0], "N.m", "applied angle-motor torque sat(u_p)")
        b.output("tau_s", tau[1], "N.m", "applied stiffness-motor torque sat(u_s)")
        b.output("u_p", u[0], "N.m", "u_p = [G^-1 (v - b)]_1 before the saturation")
        b.output("u_s", u[1], "N.m", "u_s before the saturation")
        for channel, vi in ((q, v[0]), (K, v[1])):
            b.output(f"v_{channel.name}", vi, _UNITS[channel.name][1],
                     f"virtual input of {channel.name}")
        for channel in (q, K):
            b.output(f"e_{channel.name}", channel.E[0], _UNITS[channel.name][0],
                     f"tracking error {channel.name} - {channel.name}_d")
        eso_outputs(b, q.z, K.z)
        for name, expr, unit, doc in diagnostics:
            b.output(name, expr, unit, doc)
