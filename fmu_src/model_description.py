"""modelDescription.xml (FMI 2.0 co-simulation) of a plant, from the same variable table as C."""

from __future__ import annotations

import datetime
import math
import xml.etree.ElementTree as ET

from fmu_src import codegen
from fmu_src.lagrange import PlantModel
from fmu_src.units import BASE_UNITS, check_unit

GENERATION_TOOL = "flexcosim"
DEFAULT_STEP = 0.002  # s, the communication step of the real hardware


def _num(value: float) -> str:
    return repr(float(value))


def _unit_definitions(used: set[str]) -> ET.Element:
    defs = ET.Element("UnitDefinitions")
    for name in sorted(u for u in used if u):
        unit = ET.SubElement(defs, "Unit", name=name)
        ET.SubElement(unit, "BaseUnit", {k: str(v) for k, v in BASE_UNITS[name].items()})
    return defs


def _scalar_variable(index: int, var: codegen.Variable) -> ET.Element:
    attrs = {"name": var.name, "valueReference": str(index), "description": var.description,
             "causality": var.causality, "variability": var.variability}
    real = {}
    if var.causality == "parameter":
        attrs["initial"] = "exact"
        real["start"] = _num(var.start)
    elif var.causality == "input":
        real["start"] = _num(var.start)
    elif var.causality == "output":
        attrs["initial"] = "calculated"
    if var.unit:
        real["unit"] = var.unit
    if var.positive:
        real["min"] = "0"
    if not math.isinf(var.lower):
        real["min"] = _num(var.lower)
    if not math.isinf(var.upper):
        real["max"] = _num(var.upper)
    sv = ET.Element("ScalarVariable", attrs)
    ET.SubElement(sv, "Real", real)
    return sv


def model_description_xml(model: PlantModel, token: str, source_files: list[str],
                          generated: datetime.datetime) -> str:
    """The XML text. ``token`` is the GUID compiled into the binary."""
    variables = codegen.variables(model)
    for var in variables:
        check_unit(var.unit, f"plant {model.name!r}, variable {var.name!r}")
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "2.0", "modelName": model.name, "guid": token,
        "description": model.description, "generationTool": GENERATION_TOOL,
        "generationDateAndTime": generated.strftime("%Y-%m-%dT%H:%M:%SZ"),
        "variableNamingConvention": "structured", "numberOfEventIndicators": "0"})
    cs = ET.SubElement(root, "CoSimulation", {
        "modelIdentifier": model.name, "canHandleVariableCommunicationStepSize": "true",
        "canInterpolateInputs": "false", "canBeInstantiatedOnlyOncePerProcess": "false",
        "canNotUseMemoryManagementFunctions": "true", "canGetAndSetFMUstate": "false",
        "canSerializeFMUstate": "false", "providesDirectionalDerivative": "false"})
    files = ET.SubElement(cs, "SourceFiles")
    for name in source_files:
        ET.SubElement(files, "File", name=name)
    root.append(_unit_definitions({v.unit for v in variables}))
    cats = ET.SubElement(root, "LogCategories")
    for name, text in (("logStatusWarning", "warnings: physical range exceeded"),
                       ("logStatusError", "errors: invalid calls, inputs, parameters, states")):
        ET.SubElement(cats, "Category", name=name, description=text)
    ET.SubElement(root, "DefaultExperiment", startTime="0", stopTime="10",
                  stepSize=_num(DEFAULT_STEP))
    mv = ET.SubElement(root, "ModelVariables")
    for vr, var in enumerate(variables):
        mv.append(ET.Comment(f" index {vr + 1} "))
        mv.append(_scalar_variable(vr, var))
    ms = ET.SubElement(root, "ModelStructure")
    outputs = ET.SubElement(ms, "Outputs")
    initial = ET.SubElement(ms, "InitialUnknowns")
    for vr, var in enumerate(variables):
        if var.causality == "output":
            # y = h(x, p): no direct feedthrough from any input in co-simulation
            ET.SubElement(outputs, "Unknown", index=str(vr + 1), dependencies="")
            ET.SubElement(initial, "Unknown", index=str(vr + 1))
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode")
