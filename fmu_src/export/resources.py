"""The files of an FMU's ``resources/`` folder: the plant's geometry, so that a recording can
draw the plant from its recorded outputs with nothing but the FMU (cosim.recording.scene).

``resources/geometry.json`` describes the parts (fmu_src.model.geometry.description) and
``resources/geometry.casadi`` is the serialized CasADi Function ``geometry(x, p)`` → every
point's (x, y, z) [m], on the exported model's x and p (its ``delta.*`` deviations included).
"""

from __future__ import annotations

import json

from fmu_src.model import geometry
from fmu_src.model.lagrange import PlantModel

GEOMETRY_JSON = "resources/geometry.json"
GEOMETRY_FUNCTION = "resources/geometry.casadi"


def resource_files(model: PlantModel) -> dict[str, bytes]:
    """{path in the FMU: content} of the exported ``model`` (none without geometry)."""
    parts = model.geometry_parts
    if not parts:
        return {}
    function = model.function("geometry")
    geometry_outputs = any(o.signal.name.startswith(geometry.OUTPUT_PREFIX)
                           for o in model.outputs)
    states = geometry.state_outputs(parts, model.x, model.state_names, model.outputs)
    text = json.dumps(geometry.description(parts, function, model, states, geometry_outputs),
                      indent=1)
    return {GEOMETRY_JSON: text.encode(), GEOMETRY_FUNCTION: function.serialize().encode()}
