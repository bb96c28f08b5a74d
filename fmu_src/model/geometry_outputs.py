"""The geometry as FMU outputs (an export option, off by default): ``geometry.<part>.x<i>``,
``.y<i>``, ``.z<i>`` [m] for every point i of every part, after the plant's own outputs."""

from __future__ import annotations

from dataclasses import replace

import casadi as ca

from fmu_src.model.geometry import output_names
from fmu_src.model.lagrange import Output, PlantModel, Signal


def with_geometry_outputs(model: PlantModel) -> PlantModel:
    """A copy of ``model`` whose outputs end with its geometry's coordinates."""
    extra = []
    for part in model.geometry_parts:
        values = ca.vec(part.points)
        for k, name in enumerate(output_names(part)):
            point, axis = divmod(k, 3)
            extra.append(Output(Signal(name, "m", f"{'xyz'[axis]} of point {point} of "
                                       f"{part.name}: {part.description}"), values[k]))
    outputs = list(model.outputs) + extra
    return replace(model, outputs=outputs, h=ca.vertcat(*[o.expr for o in outputs]))
