"""Generalized forces → actuator forces through the plant's own input matrix; a symbolic unit.

A controller that computes generalized forces Q (n,) on a plant's coordinates (N on lengths,
N·m on angles; controllers.generalized) drives the plant's actuators u (n,) through

    u = B(q)⁻¹ Q,    B(q) = ∂Q_plant/∂u,

B the input matrix of the plant's symbolic model at the unit's nominal parameters ``plant.<P>``
(with ``delta.*`` on the plant FMU, the true B differs: model uncertainty, not an error of the
mapping). On ``continuum_robot`` B is F_coeff of [octarm_mfvsc] eq. (14) (det = l³, never
singular); the plant must be built with its actuator inputs (``inputs = "actuators"``, the
default). Measured q at the sample instant; u is then held over the sample by the plant.
See docs/controllers/actuator_mapping.md.

Ports: inputs ``Q_<c>`` per coordinate c, and the coordinates B depends on (``s2``,
``theta1``, ``theta2`` on the continuum arm; connect ``plant.* -> map.*``); outputs the plant's
inputs (``F11 … F23``).
"""

from __future__ import annotations

import casadi as ca

from controllers.compiled import SymbolicUnit
from controllers.generalized import PLANT, force_unit
from cosim.core.registry import register


@register("actuator_mapping", role="controller", params=(PLANT,))
class ActuatorMapping(SymbolicUnit):
    """u = B(q)⁻¹ Q: the plant inputs that apply the generalized forces ``Q_<c>`` at the
    measured pose, B = ∂Q/∂u of the plant's model at the nominal parameters ``plant.<P>``."""

    def define(self, b) -> None:
        terms = b.plant(b.param("plant"))
        model = terms.model
        if model.u.numel() != model.nq:
            raise ValueError(f"actuator_mapping: plant {model.name!r} has {model.u.numel()} "
                             f"inputs for {model.nq} coordinates; the mapping needs a square "
                             "input matrix")
        Q = ca.vertcat(*[b.input(f"Q_{c.name}", force_unit(c.unit),
                                 f"generalized force on {c.name}") for c in model.coordinates])
        placeholder = ca.SX.sym("q", model.nq)
        B = terms.input_matrix(placeholder)
        q = ca.SX.zeros(model.nq)
        for i, c in enumerate(model.coordinates):
            if ca.depends_on(B, placeholder[i]):
                q[i] = b.input(c.name, c.unit, f"measured {c.name} (B depends on it)")
        u = ca.solve(ca.substitute(B, placeholder, q), Q)
        for i, signal in enumerate(model.inputs):
            b.output(signal.name, u[i], signal.unit, f"{signal.description} (B⁻¹ Q)")
