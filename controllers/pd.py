"""Classical PD per generalized coordinate ([octarm_mfvsc] sec. 4), a symbolic unit.

    e = q − q_d,   ė = q' − q_d',   Q = − Kp ∘ e − Kv ∘ ė       (generalized forces, n,)

no model, no gravity compensation, no integral action; ė from the measured rate q' and the
reference's r_d1 (no derivative kick at a step). Q goes to the actuators through the
actuator_mapping unit. The document gives no gains; the defaults are the rule of
docs/controllers/pd.md for ``continuum_robot`` at its start pose: each coordinate alone, the
diagonal M_ii s² + D_ii s + K_ii of the linearization with the holding forces, closed to a pole
pair ρ = 3 times its passive mode with ζ = 1: Kp = (ρ² − 1) K_ii, Kv = 2ζρ√(K_ii M_ii) − D_ii.
"""

from __future__ import annotations

from controllers.compiled import SymbolicUnit
from controllers.generalized import (PLANT, coordinate_inputs, force_outputs,
                                     per_coordinate_outputs, plant_coordinates)
from cosim.core.params import Param
from cosim.core.registry import register

#: docs/controllers/pd.md, rule ρ = 3, ζ = 1 on continuum_robot (s1, s2, s3, θ1, θ2, θ3).
KP = (12800.0, 9600.0, 6400.0, 39.86456, 20.4612, 10.24)
KV = (252.32815729997, 155.57088052523, 76.852813742386, 4.3127929465183, 1.2407126541154,
      0.064597674383666)


@register("pd", role="controller", params=(
    PLANT,
    Param("kp", "float_or_floats", KP, "proportional gains Kp per coordinate (one value: all) "
          "[N/m on lengths, N.m/rad on angles]", lower=0.0),
    Param("kv", "float_or_floats", KV, "rate gains Kv per coordinate (one value: all) "
          "[N.s/m on lengths, N.m.s/rad on angles]", lower=0.0)))
class PD(SymbolicUnit):
    """Q_c = −Kp_c (q_c − q_d,c) − Kv_c (q_c' − q_d,c') per coordinate c of the plant; inputs
    ``c``, ``c_dot``, ``ref_c.r``, ``ref_c.r_d1``; outputs ``Q_c`` and the errors ``e_c``."""

    def define(self, b) -> None:
        names, units = plant_coordinates(b.param("plant"))
        x = coordinate_inputs(b, names, units, derivatives=1)
        kp, kv = b.param("kp", per=names), b.param("kv", per=names)
        force_outputs(b, x, -kp * x.e - kv * x.e_dot)
        per_coordinate_outputs(b, x, "e", x.e, lambda u: u, "tracking error q − q_d")
