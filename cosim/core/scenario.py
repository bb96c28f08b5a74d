"""Scenario files (TOML) → a System and its run settings. Every error names file, key, cause.

Layout (every key, its type, bounds and default: cosim.core.schema, docs/scenarios.md)::

    connections = ["ref.r -> pid.setpoint", {from = "pid.u", to = "plant.u", gain = 1.0}]

    [run]
    stop_time = 20.0          # s
    step = 0.002              # s, communication step
    output = "run.mcap"       # relative to the current directory
    seed = 1                  # derives the seeds of random units that have none
    record = ["plant", "pid.u"]   # what to record (default: every output of every unit)
    scene_rate = 50.0         # Hz, the /scene topic drawing the plants (0: none)
    master = "ordered"        # or "jacobi" (the exchange of fmpy's simulate_ssp, libcosim)
    loop = "auto"             # in C when every unit is compiled; "python" to compare

    [units.plant]             # a plant (id or module path; built and cached) ...
    plant = "flexible_joint"
    parameters = { K = 40.0 }
    fmi_version = "2.0"       # "2.0" (default) or "3.0"
    # fmu = "path/to.fmu"     # ... or an FMU file, relative to the scenario file

    [units.pid]               # a Python unit: registered name or "module:Class"
    type = "pid"
    parameters = { kp = 100.0 }
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
import tomllib

from cosim.core import schema
from cosim.core.params import ParamError, check_all
from cosim.core.system import Connection, System, WiringError
from cosim.core.unit import Unit


class ScenarioError(ValueError):
    """A scenario problem, reported as ``file: key: message``."""

    def __init__(self, path: Path | str, key: str, message: str):
        self.path, self.key = str(path), key
        super().__init__(f"{path}: {key}: {message}" if key else f"{path}: {message}")


@dataclass
class Scenario:
    """A parsed scenario: run settings plus unit and connection specifications."""

    path: Path
    text: str
    stop_time: float
    step: float
    output: Path
    units: dict[str, dict]
    connections: list[Connection]
    seed: int | None = None
    record: list[str] | None = None  # selectors "unit", "unit.port", "unit.prefix*"; None: all
    scene_rate: float = schema.SCENE_RATE.default  # Hz; 0: no /scene topic
    master: str = schema.MASTER.default
    loop: str = schema.LOOP.default

    def build_units(self, seed: int | None = None) -> list[Unit]:
        """Construct every unit (plant FMUs are built or taken from the cache). ``seed``
        overrides ``[run] seed``: random units without a seed get derive_seed(seed, name)."""
        run_seed = self.seed if seed is None else schema.SEED.check(seed)
        return [_make_unit(self.path, name, spec, run_seed) for name, spec in self.units.items()]

    def build_system(self, seed: int | None = None) -> System:
        units = self.build_units(seed)
        try:
            system = System(units, self.connections)
        except WiringError as exc:
            at = [i for i, c in enumerate(self.connections) if c is exc.connection]
            key = f"connections[{at[0]}]" if at else "connections"
            raise ScenarioError(self.path, key, str(exc)) from None
        if self.record is not None:
            from cosim.recording.channels import select
            try:
                select(system, self.record)
            except ValueError as exc:
                raise ScenarioError(self.path, "run.record", str(exc)) from None
        return system


def read_toml(path: Path, error=ScenarioError, what: str = "scenario") -> tuple[dict, str]:
    """(data, text) of the TOML file ``path``; ``error(path, "", message)`` when it is
    missing, no file, not UTF-8 or not TOML."""
    if not path.is_file():
        raise error(path, "", f"{what} file does not exist" if not path.exists()
                    else f"is not a file; expected a TOML {what} file")
    raw = path.read_bytes()
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(path, "", f"not a TOML {what} file: not UTF-8 text (byte "
                              f"0x{raw[exc.start]:02x} at offset {exc.start})") from None
    try:
        return tomllib.loads(text), text
    except tomllib.TOMLDecodeError as exc:
        raise error(path, "", f"not valid TOML: {exc}") from None


def load_scenario(path: str | Path) -> Scenario:
    """Parse and check ``path``; raises ScenarioError."""
    path = Path(path)
    data, text = read_toml(path)
    return parse_scenario(path, data, text)


def parse_scenario(path: str | Path, data: dict, text: str = "") -> Scenario:
    """Check the parsed TOML ``data`` of a scenario; ``path`` names it in errors and anchors
    its relative paths (an experiment's variant is a scenario made from data)."""
    path = Path(path)
    top = _checked(path, "", schema.TOP_KEYS, data, "a scenario file")
    run = _checked(path, "run", schema.RUN_KEYS, top["run"], "[run]")
    try:
        schema.step_count(run["stop_time"], run["step"])
    except ParamError as exc:
        raise ScenarioError(path, f"run.{exc.name}", exc.reason) from None
    if not top["units"]:
        raise ScenarioError(path, "units", "a scenario needs at least one unit")
    units = {name: _unit_spec(path, name, spec) for name, spec in top["units"].items()}
    connections = [_connection(path, i, c) for i, c in enumerate(top["connections"])]
    output = run["output"] if run["output"] is not None else path.stem + schema.MCAP_SUFFIX
    record = list(run["record"]) if run["record"] is not None else None
    return Scenario(path, text, run["stop_time"], run["step"], Path(output), units,
                    connections, run["seed"], record, run["scene_rate"], run["master"],
                    run["loop"])


# --- checks --------------------------------------------------------------------------------
def _checked(path: Path, prefix: str, params, table, what: str) -> dict:
    """check_all of a table at key ``prefix``, as ScenarioErrors naming the key."""
    if not isinstance(table, dict):
        raise ScenarioError(path, prefix, f"expected a table, got {table!r}")
    try:
        return check_all(params, table, what, noun="key")
    except ParamError as exc:
        raise ScenarioError(path, f"{prefix}.{exc.name}" if prefix else exc.name,
                            exc.reason) from None


def _unit_spec(path: Path, name: str, spec) -> dict:
    """The checked keys of unit ``name`` (those given, plus fmi_version for plants)."""
    key = f"units.{name}"
    try:
        schema.UNIT_NAME.check(name)
    except ParamError:
        raise ScenarioError(path, key, f"unit name {name!r} must match "
                            f"{schema.UNIT_NAME.pattern} (a letter or '_', then letters, "
                            "digits or '_'): it names the MCAP topic and the protobuf "
                            "message of the unit") from None
    checked = _checked(path, key, schema.UNIT_KEYS, spec, f"unit {name!r}")
    kinds = [p.name for p in schema.UNIT_KINDS if p.name in spec]
    if len(kinds) != 1:
        raise ScenarioError(path, key, "expected exactly one of 'plant' (a plant id or module "
                                       "path), 'fmu' (an FMU file) or 'type' (a Python unit), "
                                       f"got {kinds or 'none'}")
    for only, allowed in ((schema.PLANT_ONLY, ("plant",)), (schema.FMU_KEYS, ("plant", "fmu"))):
        for other in only:
            if other in spec and kinds[0] not in allowed:
                raise ScenarioError(path, f"{key}.{other}", f"applies to "
                                    f"{' and '.join(map(repr, allowed))} units only, not to "
                                    f"{kinds[0]!r} units")
    if kinds[0] != "type":
        for pname, value in checked["parameters"].items():
            if isinstance(value, bool):
                continue  # a Boolean parameter's value: checked against the FMU's types
            try:
                schema.FMU_PARAMETER.check(value)
            except ParamError as exc:
                raise ScenarioError(path, f"{key}.parameters.{pname}", exc.reason) from None
    given = {k: v for k, v in checked.items() if k in spec}
    if kinds[0] == "plant":
        given["fmi_version"] = checked["fmi_version"]
    return given


def _connection(path: Path, i: int, item) -> Connection:
    key = f"connections[{i}]"
    if isinstance(item, str):
        source, arrow, target = item.partition("->")
        if not arrow:
            raise ScenarioError(path, key, f"expected 'unit.port -> unit.port', got {item!r}")
        return Connection(source.strip(), target.strip())
    if isinstance(item, dict):
        c = _checked(path, key, schema.CONNECTION_KEYS, item, "a connection")
        return Connection(c["from"], c["to"], c["gain"], c["offset"], c["convert"])
    raise ScenarioError(path, key, f"expected a string 'unit.port -> unit.port' or a table "
                                   f"with 'from' and 'to', got {item!r}")


def _make_unit(path: Path, name: str, spec: dict, run_seed: int | None) -> Unit:
    key = f"units.{name}"
    params = dict(spec.get("parameters", {}))
    if "type" in spec:
        unit = _python_unit(path, key, spec["type"], name, params, run_seed)
    else:
        fmu = plant_fmu_file(path, key, spec) if "plant" in spec else _fmu_file(path, key, spec)
        _check_fmu_parameters(path, key, fmu, params)
        try:
            unit = fmu_unit_of(name, fmu, params, spec)
        except ParamError as exc:  # the interface or a solver key
            raise ScenarioError(path, f"{key}.{exc.name}", exc.reason) from None
        except (KeyError, ValueError) as exc:
            raise ScenarioError(path, key, _message(exc)) from None
    if "period" in spec:
        unit.period = spec["period"]
    return unit


def _python_unit(path: Path, key: str, type_name: str, name: str, params: dict,
                 run_seed: int | None) -> Unit:
    from cosim.core.registry import UnknownUnitType, unit_type
    from cosim.library.randomness import derive_seed
    try:
        entry = unit_type(type_name)
    except UnknownUnitType as exc:
        raise ScenarioError(path, f"{key}.type", str(exc)) from None
    if run_seed is not None and entry.random and params.get("seed") is None:
        params["seed"] = derive_seed(run_seed, name)
    try:
        return entry.build(name, params)
    except ParamError as exc:
        raise ScenarioError(path, f"{key}.parameters.{exc.name}", exc.reason) from None
    except (LookupError, TypeError, ValueError) as exc:
        raise ScenarioError(path, f"{key}.parameters", _message(exc)) from None
    except Exception as exc:  # a bug in the unit's constructor: name the unit and its type
        raise ScenarioError(path, key, f"constructing unit type {type_name!r} failed: "
                                       f"{type(exc).__name__}: {exc}") from None


def fmu_unit_of(name: str, fmu: Path | str, parameters: dict, spec: dict):
    """The FMU unit of the checked unit ``spec`` (its ``interface`` and solver keys) on the
    FMU file ``fmu`` (cosim.core.fmu_me.fmu_unit); the scenario and sweeps build them here."""
    from cosim.core.fmu_me import fmu_unit
    solver = {p.name: spec[p.name] for p in schema.SOLVER_KEYS if p.name in spec}
    return fmu_unit(name, fmu, parameters, spec.get("interface"), **solver)


def plant_fmu_file(path: Path, key: str, spec: dict) -> Path:
    """The FMU of the checked plant unit ``spec`` (at ``key`` of scenario ``path``) in its FMI
    version, built or taken from the cache; a plant module's path is relative to the
    scenario file. ScenarioError names the key of a bad plant or bad options."""
    from fmu_src.export.cached import plant_fmu
    from fmu_src.plants import find_plant
    try:
        source = find_plant(spec["plant"], relative_to=path.parent)
    except KeyError as exc:
        raise ScenarioError(path, f"{key}.plant", _message(exc)) from None
    try:
        return plant_fmu(source, options=spec.get("options"), fmi_version=spec["fmi_version"],
                         geometry_outputs=spec.get("geometry_outputs", False))
    except KeyError as exc:
        raise ScenarioError(path, f"{key}.plant", _message(exc)) from None
    except (TypeError, ValueError) as exc:
        raise ScenarioError(path, f"{key}.options", _message(exc)) from None
    except (RuntimeError, OSError):  # a failed compilation, an unwritable cache: not the input
        raise
    except Exception as exc:  # a plant module that does not import or derive
        raise ScenarioError(path, f"{key}.plant", f"plant {str(source)!r} failed: "
                                                  f"{type(exc).__name__}: {exc}") from None


def _fmu_file(path: Path, key: str, spec: dict) -> Path:
    fmu = Path(spec["fmu"])
    fmu = fmu if fmu.is_absolute() else path.parent / fmu
    if not fmu.is_file():
        raise ScenarioError(path, f"{key}.fmu", f"FMU file {str(fmu)!r} does not exist")
    return fmu


def _check_fmu_parameters(path: Path, key: str, fmu: Path, params: dict) -> None:
    from fmpy import read_model_description
    try:
        md = read_model_description(str(fmu))
    except Exception as exc:  # fmpy raises plain Exception for a bad archive or XML
        raise ScenarioError(path, key, f"cannot read FMU {str(fmu)!r}: {exc}") from None
    from cosim.core import port_types
    declared = {v.name: v for v in md.modelVariables if v.causality == "parameter"}
    for pname, value in params.items():
        if pname not in declared:
            raise ScenarioError(path, f"{key}.parameters.{pname}",
                                f"FMU {fmu.name} has no parameter {pname!r}; "
                                f"expected one of {list(declared)}")
        if declared[pname].dimensions:
            raise ScenarioError(path, f"{key}.parameters.{pname}",
                                f"FMU {fmu.name}: {pname!r} is an FMI 3 array parameter; "
                                "array parameters are not supported (only their start "
                                "values are used)")
        try:
            port_types.check_value(value, port_types.fmi_type(declared[pname], md.fmiVersion,
                                                              key), "value")
        except ValueError as exc:
            raise ScenarioError(path, f"{key}.parameters.{pname}", str(exc)) from None
    from fmu_src.parameter_check import ParameterRangeError, check_parameters
    try:
        check_parameters(params, md)
    except ParameterRangeError as exc:
        raise ScenarioError(path, f"{key}.parameters.{exc.key}", str(exc)) from None


def _message(exc: Exception) -> str:
    return exc.args[0] if isinstance(exc, KeyError) and exc.args else str(exc)
