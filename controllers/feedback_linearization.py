"""Feedback linearization from a plant FMU's Lie outputs, with a pole-placed outer loop; a
symbolic unit (controllers.symbolic).

For each controlled output y_i of relative degree r_i the plant FMU exports the normal-form
coordinates ξ_i = [y_i, L_f y_i, …, L_f^{r_i−1} y_i], the drift b_i and the decoupling row A_i
(``lie.xi_<y>_<k>``, ``lie.b_<y>``, ``lie.A_<y>_<u>``; see fmu_src.model.lie_outputs). With the
reference y_d and its derivatives (``ref_<y>.r``, ``ref_<y>.r_d1`` … from a reference unit),

    v_i = y_d^{(r_i)} − Σ_k c_ik (ξ_ik − y_d^{(k)}),        u = A^{-1} (v − b),

so the tracking error e_i = y_i − y_d obeys e^{(r)} + c_{r−1} e^{(r−1)} + … + c_0 e = 0 with the
poles placed by python-control's ``acker`` on the chain of r_i integrators (repeated poles are
allowed). The law is applied at the sample and held in between (zero-order hold), as on the
real controller. The gains c_ik are the unit's FMU parameters ``gain.<y>[k+1]``, computed
from the poles when the unit is built.

Ports: inputs ``lie.xi_<y>_<k>``, ``lie.b_<y>``, ``lie.A_<y>_<u>``, ``ref_<y>.r``,
``ref_<y>.r_d<k>`` (k ≤ r_i); outputs the controls ``<u>``, then ``v_<y>`` and ``e_<y>``.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from controllers.compiled import SymbolicUnit
from cosim.core.params import Param
from cosim.core.registry import register


def chain_gains(poles) -> np.ndarray:
    """Gains c (r,) placing the poles of a chain of r integrators: e^(r) = −c · [e, …, e^(r−1)]."""
    import control  # python-control is slow to import: only when a unit is built
    r = len(poles)
    A = np.diag(np.ones(r - 1), 1)
    B = np.zeros((r, 1))
    B[-1, 0] = 1.0
    return np.asarray(control.acker(A, B, list(poles))).ravel()


def _derivative_port(k: int) -> str:
    return "r" if k == 0 else f"r_d{k}"


@register("feedback_linearization", role="controller", params=(
    Param("outputs", "strs", ("q",), "controlled outputs y_i (plant output names)"),
    Param("relative_degree", "ints", (4,), "relative degree r_i of each output", lower=1),
    Param("controls", "strs", ("u",), "control inputs (as many as outputs)"),
    Param("poles", "any", None, "one list of r_i closed-loop poles per output [rad/s] "
          "(none: all at -omega)", nullable=True),
    Param("omega", "float", 5.0, "bandwidth: every pole at -omega", "rad/s", lower=0.0,
          lower_open=True)))
class FeedbackLinearization(SymbolicUnit):
    """u = A^-1 (v − b), v_i = y_d^(r_i) − Σ_k c_ik (ξ_ik − y_d^(k)), for ``outputs`` y_i of
    ``relative_degree`` r_i and the controls ``controls`` (as many as outputs), from the
    plant's Lie outputs and the references' derivatives. Poles: ``poles`` (one list of r_i
    poles [rad/s], negative real parts, per output) or ``omega`` [rad/s]: all r_i poles at
    −omega; the gains c_i place them on the chain of r_i integrators (python-control's acker).
    """

    structural = ("omega",)

    def check(self, values: dict) -> None:
        outputs, degrees, controls = (values["outputs"], values["relative_degree"],
                                      values["controls"])
        if not outputs or len(outputs) != len(degrees):
            raise ValueError("outputs and relative_degree must be non-empty lists of equal "
                             f"length, got {outputs!r} and {degrees!r}")
        if len(controls) != len(outputs):
            raise ValueError(f"feedback linearization needs as many controls as outputs; got "
                             f"controls {controls!r} for outputs {outputs!r}")
        poles = self.poles_of(values)
        if len(poles) != len(outputs) or any(len(p) != r for p, r in zip(poles, degrees)):
            raise ValueError(f"poles must hold one list of r_i poles per output "
                             f"(relative degrees {list(degrees)}), got {values['poles']!r}")
        if any(complex(p).real >= 0 for ps in poles for p in ps):
            raise ValueError(f"poles must have negative real parts, got {poles!r}")

    @staticmethod
    def poles_of(values: dict) -> list[list]:
        if values["poles"] is None:
            return [[-values["omega"]] * r for r in values["relative_degree"]]
        return [list(p) for p in values["poles"]]

    @property
    def gains(self) -> list[np.ndarray]:
        return [chain_gains(p) for p in self.poles_of(self.values)]

    def define(self, b) -> None:
        outputs, degrees = b.param("outputs"), b.param("relative_degree")
        controls = b.param("controls")
        poles = self.poles_of({"poles": b.param("poles"), "omega": b.param("omega"),
                               "relative_degree": degrees})
        v, drift, rows, errors = [], [], [], []
        for y, r, ps in zip(outputs, degrees, poles):
            lie = b.lie(y, r, controls)
            ref = ca.vertcat(*[b.input(f"ref_{y}.{_derivative_port(k)}",
                                       doc=f"d^{k}/dt^{k} of the reference of {y}")
                               for k in range(r + 1)])
            c = ca.vertcat(*[b.parameter(f"gain.{y}[{k + 1}]", g, "",
                                         f"c_{k} of {y}: the error's e^({k}) coefficient")
                             for k, g in enumerate(chain_gains(ps))])
            v.append(ref[r] - ca.dot(c, lie.xi - ref[:r]))
            drift.append(lie.b)
            rows.append(lie.A)
            errors.append(lie.xi[0] - ref[0])
        v, drift, A = ca.vertcat(*v), ca.vertcat(*drift), ca.vertcat(*rows)
        u = (v - drift) / A if A.numel() == 1 else ca.solve(A, v - drift)
        for i, name in enumerate(controls):
            b.output(name, u[i], doc="control u = A^-1 (v - b)")
        for i, y in enumerate(outputs):
            b.output(f"v_{y}", v[i], doc=f"outer-loop command v of {y}")
        for i, y in enumerate(outputs):
            b.output(f"e_{y}", errors[i], doc=f"tracking error of {y}")
