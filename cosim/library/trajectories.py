"""Reference trajectories of the source papers that are not a sine, step or polynomial.

[ye_vsj] eq. (69) (angle and stiffness of the variable stiffness joint) reads, with the OCR's
misplaced parenthesis restored (docs/plants/variable_stiffness_joint.md):

    q_d(t) = 2 − 2 sin(6t) e^{−0.5t}                                   [rad]
    k_d(t) = 24.5 + |20 sin(6t) e^{−0.5t} + 20 sin(6t)|                [N.m/rad]

both sums of damped sines, the second rectified: :class:`DampedSines`.
"""

from __future__ import annotations

import casadi as ca

from cosim.core.params import Param
from cosim.core.registry import register
from cosim.library.references import UNIT, Reference


@register("damped_sines", role="reference", params=(
    Param("amplitudes", "floats", (1.0,), "amplitude a_i of each term (unit of r)"),
    Param("omegas", "floats", (1.0,), "angular frequency ω_i of each term", "rad/s"),
    Param("decays", "floats", None, "decay rate σ_i of each term (default 0)", "1/s",
          nullable=True),
    Param("phases", "floats", None, "phase φ_i of each term (default 0)", "rad", nullable=True),
    Param("offset", "float", 0.0, "offset (unit of r)"),
    Param("rectified", "bool", False, "r = offset + |s(t)| instead of offset + s(t)"),
    UNIT))
class DampedSines(Reference):
    """r(t) = offset + s(t), s(t) = Σ_i a_i e^{−σ_i t} sin(ω_i t + φ_i); with ``rectified``,
    r(t) = offset + |s(t)|.

    ``amplitudes`` a_i (unit of r), ``omegas`` ω_i [rad/s], ``decays`` σ_i [1/s] and
    ``phases`` φ_i [rad] (default 0) are one entry per term. Derivatives are analytic
    (CasADi's of the expression); those of |s| are sign(s) s^(k): exact wherever s ≠ 0; at a
    zero of s, |s| has a kink and r_d1 jumps (its derivatives there are 0 when s is exactly 0).
    """

    def check(self, values: dict) -> None:
        n = len(values["amplitudes"])
        if n == 0:
            raise ValueError("amplitudes needs at least one term, got none")
        for name in ("omegas", "decays", "phases"):
            if values[name] is not None and len(values[name]) != n:
                raise ValueError(f"{name} needs {n} entries (one per term), got "
                                 f"{len(values[name])}")

    def signal(self, b, t):
        a, w = ca.vertsplit(b.param("amplitudes")), ca.vertsplit(b.param("omegas"))
        decays, phases = b.param("decays"), b.param("phases")
        sigma = [0.0] * len(a) if decays is None else ca.vertsplit(decays)
        phi = [0.0] * len(a) if phases is None else ca.vertsplit(phases)
        s = sum(a[i] * ca.exp(-sigma[i] * t) * ca.sin(w[i] * t + phi[i]) for i in range(len(a)))
        return b.param("offset") + (ca.fabs(s) if b.param("rectified") else s)
