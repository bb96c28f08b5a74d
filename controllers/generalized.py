"""Pieces shared by controllers that compute generalized forces Q on a plant's coordinates
(the [octarm_mfvsc] family: pd, pd_flc, mfvsc; their forces reach the actuators through the
actuator_mapping unit).

Port conventions, per coordinate c of the plant (names as the plant FMU's outputs, so that
``"plant.* -> ctl.*"`` wires every measurement): inputs ``c`` (q_c) and ``c_dot`` (q_c'),
``ref_c.r``, ``ref_c.r_d1``, ``ref_c.r_d2`` (the desired q_d, q_d', q_d'' from a reference
unit); output ``Q_c`` (N on a length, N·m on an angle). Errors follow [octarm_mfvsc] eq. (19):
e = q − q_d, ė = q' − q_d'.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from cosim.core.params import Param

#: The plant whose coordinates a unit of this family works on (a build option: structural).
PLANT = Param("plant", "str", "continuum_robot", "plant id whose coordinates (and, for "
              "model-based laws, whose nominal model) the unit uses")


@dataclass(frozen=True)
class Coordinates:
    """Measured and desired coordinates as SX vectors (n,): q, qd (q'), r (q_d), r_d1, r_d2
    (q_d', q_d''; zeros when not declared); ``names`` (n,) and ``units`` of q."""

    names: tuple[str, ...]
    units: tuple[str, ...]
    q: ca.SX
    qd: ca.SX
    r: ca.SX
    r_d1: ca.SX
    r_d2: ca.SX

    @property
    def e(self) -> ca.SX:
        """e = q − q_d (eq. 19)."""
        return self.q - self.r

    @property
    def e_dot(self) -> ca.SX:
        """ė = q' − q_d'."""
        return self.qd - self.r_d1


def per_coordinate(name: str, default, doc: str, unit: str = "", **bounds) -> Param:
    """A parameter with one value per coordinate (or one value for all)."""
    return Param(name, "float_or_floats", default, f"{doc} (one value: every coordinate)", unit,
                 **bounds)


def model_inputs(b, derivatives: int = 2):
    """(PlantTerms of the unit's ``plant`` at its nominal parameters, Coordinates): the
    model-based laws' model and inputs."""
    terms = b.plant(b.param("plant"))
    coords = terms.model.coordinates
    return terms, coordinate_inputs(b, tuple(c.name for c in coords),
                                    tuple(c.unit for c in coords), derivatives)


def plant_coordinates(plant_id: str) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """(names, units) of the generalized coordinates of plant ``plant_id``."""
    from fmu_src.plants import load_plant
    coords = load_plant(plant_id).coordinates
    return tuple(c.name for c in coords), tuple(c.unit for c in coords)


def coordinate_inputs(b, names, units, derivatives: int = 2) -> Coordinates:
    """Declare the inputs of the module docstring on definition ``b``: q, q', and the
    reference's r, r_d1 … r_d<derivatives>."""
    q = [b.input(c, u, f"measured {c}") for c, u in zip(names, units)]
    qd = [b.input(f"{c}_dot", f"{u}/s", f"measured rate of {c}") for c, u in zip(names, units)]
    refs = [[b.input(f"ref_{c}.{port}", u if k == 0 else f"{u}/s^{k}",
                     f"desired {c}" + ("" if k == 0 else f", its derivative {k}"))
             for c, u in zip(names, units)]
            for k, port in enumerate(("r", "r_d1", "r_d2")[:derivatives + 1])]
    zeros = [ca.SX.zeros(len(names))] * (3 - len(refs))
    vectors = [ca.vertcat(*v) for v in refs] + zeros
    return Coordinates(tuple(names), tuple(units), ca.vertcat(*q), ca.vertcat(*qd), *vectors)


def force_unit(unit: str) -> str:
    """The generalized force's unit on a coordinate of unit ``unit``: N on m, N.m on rad."""
    return "N.m" if unit == "rad" else "N"


def force_outputs(b, x: Coordinates, Q: ca.SX) -> None:
    """Outputs ``Q_<c>`` (n,) of the generalized forces ``Q``."""
    for i, (c, u) in enumerate(zip(x.names, x.units)):
        b.output(f"Q_{c}", Q[i], force_unit(u), f"generalized force on {c}")


def per_coordinate_outputs(b, x: Coordinates, prefix: str, values: ca.SX, unit_of,
                           doc: str) -> None:
    """Diagnostic outputs ``<prefix>_<c>`` = values[i], unit ``unit_of(unit of c)``."""
    for i, (c, u) in enumerate(zip(x.names, x.units)):
        b.output(f"{prefix}_{c}", values[i], unit_of(u), f"{doc} of {c}")


def model_force(terms, q, qd, acceleration) -> ca.SX:
    """Q = M̂(q) v + ĉ(q, q') + D̂_f(q') + Ĝ(q): the generalized forces that give the
    acceleration v (n,) on the nominal model ``terms`` (controllers.plant_terms.PlantTerms)."""
    return (ca.mtimes(terms.M(q), acceleration) + terms.c(q, qd) + terms.D(q, qd)
            + terms.G(q))
