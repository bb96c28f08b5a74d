"""A plant's geometry: named polylines and points in the plant frame, functions of (x, p).

A plant module declares its geometry next to its Lagrangian (:meth:`PlantBuilder.polyline`,
:meth:`PlantBuilder.points`): each part is a list of points, each point a 2- or 3-vector of
CasADi expressions of the state and the parameters, in a length unit of :data:`LENGTH_UNITS`
(stored in metres). A polyline may name the part that is its *undeflected* shape (same number
of points: the shape with the elastic deflection set to zero), so a drawing can exaggerate the
deflection pointwise, undeflected + s · (part − undeflected).

Convention of every drawing (the Foxglove scene, cosim.recording.scene; the animation,
cosim.analysis.animate): the plane of motion is the frame's x–y plane, y up (against gravity
where the plant has gravity), z = x × y towards the viewer; a 2-vector (x, y) is (x, y, 0).

The geometry is drawn from recorded states: every state it depends on must be an output of
the plant (an output whose expression is that state), see :func:`state_outputs`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

#: Length units a geometry may be declared in: factor to metres.
LENGTH_UNITS = {"m": 1.0, "cm": 1e-2, "mm": 1e-3}
#: A polyline is drawn as one line through its points; points as markers.
KINDS = ("polyline", "points")
#: Output name prefix of the geometry outputs (:func:`geometry_outputs`).
OUTPUT_PREFIX = "geometry."


@dataclass(frozen=True)
class GeometryPart:
    """One part: ``points`` (3, n) SX in metres, columns in drawing order."""

    name: str
    kind: str
    description: str
    points: ca.SX = field(compare=False)
    undeflected: str | None = None

    @property
    def count(self) -> int:
        return self.points.shape[1]


def make_part(name: str, kind: str, points, description: str, unit: str = "m",
              undeflected: str | None = None) -> GeometryPart:
    """A part from a sequence of 2- or 3-vectors (SX, numbers) in ``unit``."""
    if kind not in KINDS:
        raise ValueError(f"geometry part {name!r}: kind must be one of {KINDS}, got {kind!r}")
    if unit not in LENGTH_UNITS:
        raise ValueError(f"geometry part {name!r}: unit must be a length unit, one of "
                         f"{sorted(LENGTH_UNITS)}, got {unit!r}")
    if not name.isidentifier():
        raise ValueError(f"geometry part {name!r}: the name must be an identifier")
    columns = []
    for i, point in enumerate(points):
        point = ca.vec(ca.SX(point) if not isinstance(point, (list, tuple))
                       else ca.vertcat(*point))
        if point.numel() not in (2, 3):
            raise ValueError(f"geometry part {name!r}: point {i} has {point.numel()} "
                             "coordinates, expected 2 (x, y) or 3 (x, y, z)")
        columns.append(ca.vertcat(point, 0) if point.numel() == 2 else point)
    if len(columns) < (2 if kind == "polyline" else 1):
        raise ValueError(f"geometry part {name!r}: a {kind} needs at least "
                         f"{2 if kind == 'polyline' else 1} point(s)")
    return GeometryPart(name, kind, description, LENGTH_UNITS[unit] * ca.horzcat(*columns),
                        undeflected)


def rotate(angle, point):
    """The plane point ``point`` (x, y) turned by ``angle`` [rad] about z, as a 2-vector."""
    x, y = point
    c, s = ca.cos(angle), ca.sin(angle)
    return ca.vertcat(c * x - s * y, s * x + c * y)


def check_parts(parts: list[GeometryPart]) -> None:
    """Names unique; an ``undeflected`` part exists, is a polyline, has as many points."""
    by_name: dict[str, GeometryPart] = {}
    for part in parts:
        if part.name in by_name:
            raise ValueError(f"geometry part {part.name!r} is declared twice")
        by_name[part.name] = part
    for part in parts:
        if part.undeflected is None:
            continue
        ref = by_name.get(part.undeflected)
        if ref is None or ref.kind != "polyline" or ref.count != part.count:
            raise ValueError(f"geometry part {part.name!r}: its undeflected shape "
                             f"{part.undeflected!r} must be a declared polyline of "
                             f"{part.count} points")


def stacked(parts: list[GeometryPart]) -> ca.SX:
    """Every point's (x, y, z), part after part: shape (3 · Σ counts,)."""
    return ca.vertcat(*[ca.vec(part.points) for part in parts]) if parts else ca.SX(0, 1)


def state_outputs(parts: list[GeometryPart], x: ca.SX, state_names: list[str],
                  outputs) -> dict[int, str]:
    """{state index: name of the output equal to that state} for every state the geometry
    depends on; ValueError naming a state that no output gives."""
    expr = stacked(parts)
    found = {}
    for i in range(x.numel()):
        if not ca.depends_on(expr, x[i]):
            continue
        names = [o.signal.name for o in outputs if ca.is_equal(o.expr, x[i])]
        if not names:
            raise ValueError(f"the geometry depends on state {state_names[i]!r}, which no "
                             f"output gives: declare an output equal to it (the scene is "
                             "drawn from the recorded outputs)")
        found[i] = names[0]
    return found


def split(parts: list[GeometryPart], values: np.ndarray) -> dict[str, np.ndarray]:
    """Stacked values (…, 3 · Σ counts) → {part: (…, count, 3)}."""
    values = np.asarray(values, float)
    out, start = {}, 0
    for part in parts:
        end = start + 3 * part.count
        out[part.name] = values[..., start:end].reshape(values.shape[:-1] + (part.count, 3))
        start = end
    return out


def output_names(part: GeometryPart) -> list[str]:
    """FMU output names of a part's coordinates: ``geometry.<part>.x<i>``, ``.y<i>``, ``.z<i>``
    for each point i, in stacked order."""
    return [f"{OUTPUT_PREFIX}{part.name}.{axis}{i}" for i in range(part.count) for axis in "xyz"]


def description(parts: list[GeometryPart], function: ca.Function, model,
                state_map: dict[int, str], as_outputs: bool) -> dict:
    """The JSON description an FMU carries (resources/geometry.json): parts, the parameter
    names in the order of the function's p, the outputs giving the states the function needs,
    whether the points are outputs too, and the reach [m]: the largest distance of a point
    from the frame's origin at the initial state with the default parameters (what views,
    markers and line widths scale with)."""
    p0 = model.parameter_values
    x0 = np.array(model.function("x0")(p0)).ravel()
    points = np.array(function(x0, p0)).reshape(-1, 3)
    reach = float(np.max(np.linalg.norm(points, axis=1)))
    return {
        "parts": [{"name": p.name, "kind": p.kind, "points": p.count,
                   "description": p.description, "undeflected": p.undeflected}
                  for p in parts],
        "unit": "m",
        "parameters": [prm.name for prm in model.parameters],
        "states": {str(i): name for i, name in sorted(state_map.items())},
        "nx": model.nx,
        "outputs": as_outputs,
        "reach": reach or 1.0,
    }
