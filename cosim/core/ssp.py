"""A scenario as an SSP 1.0 archive (System Structure and Parameterization, Modelica Association):
``SystemStructure.ssd`` plus every unit's FMU under ``resources/``, for any SSP importer (fmpy's
``simulate_ssp``, libcosim's ``CosimExecution.from_ssp_file``).

The SSD holds one Component per unit (source ``resources/<unit>.fmu``) with its connectors (every
output; the connected inputs), the parameter values the unit sets before initialization (its
scenario parameters; a symbolic unit's bound values and its sample period) and the constants of
its unconnected inputs as one inline ParameterSet each, the connections (a gain or offset as a
LinearTransformation), the stop time as the DefaultExperiment and the step as libcosim's
fixed-step annotation. Every unit must be an FMU: a plant FMU or a symbolic unit (its compiled
FMU), each stepping at the communication step (period 1). An SSP master steps every FMU once per
step and exchanges values after the step: our ``master = "jacobi"`` (docs/architecture.md).
"""

from __future__ import annotations

from pathlib import Path
import zipfile
from xml.sax.saxutils import quoteattr

from cosim.core.fmu_unit import FmuUnit
from cosim.core.native_loop import uncompiled_units
from cosim.core.system import System

SSD_NAME = "SystemStructure.ssd"
NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
      "osp": "https://opensimulationplatform.com/xsd/OspModelDescription"}
#: FMI variable types → the SSP type element of a parameter value.
_SSV_TYPES = {"Real": "Real", "Float64": "Real", "Float32": "Real", "Integer": "Integer",
              "Int32": "Integer", "Int64": "Integer", "UInt32": "Integer", "UInt64": "Integer",
              "Int16": "Integer", "UInt16": "Integer", "Int8": "Integer", "UInt8": "Integer",
              "Boolean": "Boolean"}


class SspError(ValueError):
    """The system cannot be written as an SSP archive (a unit that is no FMU, a held unit)."""


def export_ssp(system: System, step: float, stop_time: float, output: str | Path,
               name: str = "system") -> Path:
    """Writes ``system`` (units reset or not) as the SSP archive ``output``; ``step`` [s]: the
    communication step, ``stop_time`` [s]: the DefaultExperiment's. Returns the path. SspError
    naming the units that cannot be FMUs, or that do not step at every step."""
    others = uncompiled_units(system)
    if others:
        raise SspError("units that cannot be FMUs (only plant FMUs and symbolic units can): "
                       + ", ".join(others))
    held = [f"{u.name} (period {u.period})" for u in system.units if u.period != 1]
    if held:
        raise SspError("an SSP master steps every FMU at the one communication step; units "
                       "with period > 1: " + ", ".join(held))
    output = Path(output)
    ssd = _ssd(system, step, stop_time, name)
    tmp = output.with_name(output.name + ".partial")
    try:
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
            zf.writestr(SSD_NAME, ssd)
            for unit in system.units:
                zf.write(unit.path, _source(unit))
        tmp.replace(output)
    finally:
        tmp.unlink(missing_ok=True)
    return output


def export_scenario(path: str | Path, output: str | Path) -> Path:
    """Writes scenario file ``path`` as the SSP archive ``output`` (its step and stop time; its
    units reset at its step, as a run starts them). SspError "<path>: ..." as export_ssp."""
    from cosim.core.scenario import load_scenario
    scenario = load_scenario(path)
    system = scenario.build_system()
    try:
        for unit in system.units:
            if isinstance(unit, FmuUnit):  # a symbolic unit's Ts comes from the step
                unit.reset(0.0, scenario.step)
        return export_ssp(system, scenario.step, scenario.stop_time, output,
                          Path(path).stem)
    except SspError as exc:
        raise SspError(f"{path}: {exc}") from None
    finally:
        for unit in system.units:
            unit.close()


def _source(unit: FmuUnit) -> str:
    return f"resources/{unit.name}.fmu"


def _ssd(system: System, step: float, stop_time: float, name: str) -> str:
    connected = {c.target for c in system.expanded}
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             f'<ssd:SystemStructureDescription xmlns:ssd="{NS["ssd"]}" xmlns:ssc="{NS["ssc"]}" '
             f'xmlns:ssv="{NS["ssv"]}" xmlns:osp="{NS["osp"]}" version="1.0" '
             f'name={quoteattr(name)} generationTool="flexcosim">',
             f"  <ssd:System name={quoteattr(name)}>", "    <ssd:Elements>"]
    for unit in system.units:
        lines += _component(system, unit, connected)
    lines.append("    </ssd:Elements>")
    if system.expanded:
        lines.append("    <ssd:Connections>")
        for c in system.expanded:
            if c.convert:
                raise SspError(f"connection {c.source} -> {c.target} has convert = true, "
                               "which an SSP connection cannot carry")
            (a, pa), (b, pb) = (ref.split(".", 1) for ref in (c.source, c.target))
            head = (f"      <ssd:Connection startElement={quoteattr(a)} startConnector="
                    f"{quoteattr(pa)} endElement={quoteattr(b)} endConnector={quoteattr(pb)}")
            if c.gain == 1.0 and c.offset == 0.0:
                lines.append(head + "/>")
            else:
                lines += [head + ">", f'        <ssc:LinearTransformation factor="{c.gain!r}" '
                          f'offset="{c.offset!r}"/>', "      </ssd:Connection>"]
        lines.append("    </ssd:Connections>")
    lines += ["  </ssd:System>",
              f'  <ssd:DefaultExperiment startTime="0.0" stopTime="{float(stop_time)!r}">',
              "    <ssd:Annotations>",
              '      <ssc:Annotation type="com.opensimulationplatform">',
              "        <osp:Algorithm>",
              f'          <osp:FixedStepAlgorithm baseStepSize="{float(step)!r}"/>',
              "        </osp:Algorithm>", "      </ssc:Annotation>", "    </ssd:Annotations>",
              "  </ssd:DefaultExperiment>", "</ssd:SystemStructureDescription>", ""]
    return "\n".join(lines)


def _component(system: System, unit: FmuUnit, connected: set[str]) -> list[str]:
    """The Component element of ``unit``: connectors, then its values as a ParameterSet."""
    lines = [f"      <ssd:Component name={quoteattr(unit.name)} "
             f'type="application/x-fmu-sharedlibrary" source="{_source(unit)}">',
             "        <ssd:Connectors>"]
    types = {v.name: v.type for v in unit.md.modelVariables}
    ports = [(p, "input") for p in unit.inputs if f"{unit.name}.{p}" in connected]
    ports += [(p, "output") for p in unit.outputs]
    for port, kind in ports:
        lines.append(f'          <ssd:Connector name={quoteattr(port)} kind="{kind}">'
                     f"{_connector_type(unit, port, types[port])}</ssd:Connector>")
    lines.append("        </ssd:Connectors>")
    values = _values(system, unit, connected)
    if values:
        lines += ["        <ssd:ParameterBindings>", "          <ssd:ParameterBinding>",
                  "            <ssd:ParameterValues>",
                  f'              <ssv:ParameterSet version="1.0" name={quoteattr(unit.name)}>',
                  "                <ssv:Parameters>"]
        for pname, (kind, text) in values.items():
            lines.append(f"                  <ssv:Parameter name={quoteattr(pname)}>"
                         f'<ssv:{kind} value="{text}"/></ssv:Parameter>')
        lines += ["                </ssv:Parameters>", "              </ssv:ParameterSet>",
                  "            </ssd:ParameterValues>", "          </ssd:ParameterBinding>",
                  "        </ssd:ParameterBindings>"]
    lines.append("      </ssd:Component>")
    return lines


def _values(system: System, unit: FmuUnit, connected: set[str]) -> dict[str, tuple[str, str]]:
    """{variable: (SSP type, value text)}: the parameters the unit sets before initialization,
    then the constants its unconnected inputs hold in the run (exact: repr of the float)."""
    types = {v.name: v.type for v in unit.md.modelVariables}
    out = {}
    for pname, value in unit.parameters.items():
        kind = _SSV_TYPES.get(types[pname])
        if kind is None:
            raise SspError(f"unit {unit.name!r}: parameter {pname!r} is of FMI type "
                           f"{types[pname]}, which an SSP parameter set here cannot carry")
        out[pname] = (kind, _text(kind, value))
    w = system.wiring[unit.name]
    for i, port in enumerate(unit.inputs):
        if f"{unit.name}.{port}" not in connected:
            kind = _SSV_TYPES.get(types[port], "Integer")  # an Enumeration: its integer
            out[port] = (kind, _text(kind, system.bus[w.in_index[i]]))
    return out


def _connector_type(unit: FmuUnit, port: str, fmi_type: str) -> str:
    """The SSP type element of a connector of FMI type ``fmi_type`` (an Enumeration names
    its type)."""
    if fmi_type == "Enumeration":
        enum = unit.output_types[unit.outputs.index(port)] if port in unit.outputs else \
            unit.input_types[unit.inputs.index(port)]
        return f"<ssc:Enumeration name={quoteattr(enum.enum)}/>"
    return f"<ssc:{_SSV_TYPES[fmi_type]}/>"


def _text(kind: str, value) -> str:
    if kind == "Real":
        return repr(float(value))
    if kind == "Boolean":
        return "true" if value else "false"
    return str(int(value))
