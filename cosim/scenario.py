"""Scenario files (TOML) → a System and its run settings. Every error names file, key, cause.

Layout (see docs/scenarios.md for every key)::

    connections = ["ref.r -> pid.setpoint", {from = "pid.u", to = "plant.u", gain = 1.0}]

    [run]
    stop_time = 20.0          # s
    step = 0.002              # s, communication step
    output = "run.mcap"       # relative to the current directory

    [units.plant]             # a plant id (built and cached) ...
    plant = "flexible_joint"
    parameters = { K = 40.0 }
    # fmu = "path/to.fmu"     # ... or an FMU file, relative to the scenario file

    [units.pid]               # a Python unit: registered name or "module:Class"
    type = "pid"
    parameters = { kp = 100.0 }
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from pathlib import Path
import tomllib

from cosim.system import Connection, System, WiringError
from cosim.unit import Unit

RUN_KEYS = {"stop_time", "step", "output"}
UNIT_KEYS = {"plant", "fmu", "type", "parameters", "options", "period"}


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

    def build_units(self) -> list[Unit]:
        """Construct every unit (plant FMUs are built or taken from the cache)."""
        return [_make_unit(self.path, name, spec) for name, spec in self.units.items()]

    def build_system(self) -> System:
        units = self.build_units()
        try:
            return System(units, self.connections)
        except WiringError as exc:
            raise ScenarioError(self.path, "connections", str(exc)) from None


def load_scenario(path: str | Path) -> Scenario:
    """Parse and check ``path``; raises ScenarioError."""
    path = Path(path)
    if not path.is_file():
        raise ScenarioError(path, "", "scenario file does not exist")
    text = path.read_text()
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(path, "", f"not valid TOML: {exc}") from None
    unknown = sorted(set(data) - {"run", "units", "connections"})
    if unknown:
        raise ScenarioError(path, unknown[0], "unknown key; expected run, units, connections")
    run = _table(path, data, "run")
    bad = sorted(set(run) - RUN_KEYS)
    if bad:
        raise ScenarioError(path, f"run.{bad[0]}", f"unknown key; expected one of {sorted(RUN_KEYS)}")
    stop_time = _number(path, run, "run.stop_time", required=True, minimum=0.0)
    step = _number(path, run, "run.step", default=0.002, minimum=0.0, strict=True)
    output = run.get("output", f"{path.stem}.mcap")
    if not isinstance(output, str) or not output:
        raise ScenarioError(path, "run.output", f"expected a file name, got {output!r}")
    units = _table(path, data, "units")
    if not units:
        raise ScenarioError(path, "units", "a scenario needs at least one unit")
    for name, spec in units.items():
        _check_unit_spec(path, name, spec)
    conns = data.get("connections", [])
    if not isinstance(conns, list):
        raise ScenarioError(path, "connections", "expected a list of connections")
    connections = [_connection(path, i, c) for i, c in enumerate(conns)]
    return Scenario(path, text, stop_time, step, Path(output), dict(units), connections)


# --- checks --------------------------------------------------------------------------------
def _table(path: Path, data: dict, key: str) -> dict:
    value = data.get(key, {})
    if not isinstance(value, dict):
        raise ScenarioError(path, key, f"expected a table, got {type(value).__name__}")
    return value


def _number(path, table, key, required=False, default=None, minimum=None, strict=False):
    name = key.rsplit(".", 1)[-1]
    if name not in table:
        if required:
            raise ScenarioError(path, key, "missing; expected a number")
        return default
    value = table[name]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ScenarioError(path, key, f"expected a finite number, got {value!r}")
    if minimum is not None and (value <= minimum if strict else value < minimum):
        raise ScenarioError(path, key, f"expected a number {'>' if strict else '>='} "
                                       f"{minimum}, got {value!r}")
    return float(value)


def _check_unit_spec(path: Path, name: str, spec) -> None:
    key = f"units.{name}"
    if not isinstance(spec, dict):
        raise ScenarioError(path, key, "expected a table")
    if "." in name:
        raise ScenarioError(path, key, "unit names must not contain '.'")
    bad = sorted(set(spec) - UNIT_KEYS)
    if bad:
        raise ScenarioError(path, f"{key}.{bad[0]}",
                            f"unknown key; expected one of {sorted(UNIT_KEYS)}")
    kinds = [k for k in ("plant", "fmu", "type") if k in spec]
    if len(kinds) != 1:
        raise ScenarioError(path, key, "expected exactly one of 'plant' (a plant id), "
                                       "'fmu' (an FMU file) or 'type' (a Python unit)")
    if not isinstance(spec[kinds[0]], str):
        raise ScenarioError(path, f"{key}.{kinds[0]}", f"expected a string, got "
                                                      f"{spec[kinds[0]]!r}")
    for sub in ("parameters", "options"):
        if sub in spec and not isinstance(spec[sub], dict):
            raise ScenarioError(path, f"{key}.{sub}", "expected a table")
    if "options" in spec and "plant" not in spec:
        raise ScenarioError(path, f"{key}.options", "build options apply to 'plant' units only")
    if "period" in spec:
        period = spec["period"]
        if isinstance(period, bool) or not isinstance(period, int) or period < 1:
            raise ScenarioError(path, f"{key}.period",
                                f"expected a whole number of steps >= 1, got {period!r}")


def _connection(path: Path, i: int, item) -> Connection:
    key = f"connections[{i}]"
    if isinstance(item, str):
        source, arrow, target = item.partition("->")
        if not arrow:
            raise ScenarioError(path, key, f"expected 'unit.port -> unit.port', got {item!r}")
        return Connection(source.strip(), target.strip())
    if isinstance(item, dict):
        bad = sorted(set(item) - {"from", "to", "gain", "offset"})
        if bad or "from" not in item or "to" not in item:
            raise ScenarioError(path, key, "expected a table with 'from', 'to' and optional "
                                           f"'gain', 'offset', got keys {sorted(item)}")
        gain = _number(path, item, f"{key}.gain", default=1.0)
        offset = _number(path, item, f"{key}.offset", default=0.0)
        return Connection(str(item["from"]), str(item["to"]), gain, offset)
    raise ScenarioError(path, key, f"expected a string or a table, got {item!r}")


def _make_unit(path: Path, name: str, spec: dict) -> Unit:
    from cosim.fmu import FmuUnit
    from cosim.registry import make_unit
    from fmu_src.build import plant_fmu

    key = f"units.{name}"
    params = dict(spec.get("parameters", {}))
    try:
        if "plant" in spec:
            fmu = plant_fmu(spec["plant"], options=spec.get("options"))
            unit = FmuUnit(name, fmu, params)
        elif "fmu" in spec:
            fmu = Path(spec["fmu"])
            unit = FmuUnit(name, fmu if fmu.is_absolute() else path.parent / fmu, params)
        else:
            unit = make_unit(spec["type"], name, params)
    except (KeyError, LookupError, TypeError, ValueError, FileNotFoundError) as exc:
        msg = exc.args[0] if isinstance(exc, KeyError) and exc.args else str(exc)
        raise ScenarioError(path, key, msg) from None
    if "period" in spec:
        unit.period = int(spec["period"])
    return unit
