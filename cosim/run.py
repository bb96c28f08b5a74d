"""``run()``: the Python API of ``flexcosim run`` — a scenario file or a System to an MCAP file."""

from __future__ import annotations

import json
import platform
import sys
from importlib import metadata as _md
from pathlib import Path

from cosim.master import DEFAULT_STEP, RunResult, run_system
from cosim.scenario import Scenario, load_scenario
from cosim.system import System

_PACKAGES = ("flexcosim", "casadi", "fmpy", "numpy", "scipy", "mcap", "protobuf", "control")


def versions() -> dict[str, str]:
    """Versions of Python and the packages a run depends on."""
    out = {"python": sys.version.split()[0], "platform": platform.platform()}
    for name in _PACKAGES:
        try:
            out[name] = _md.version(name)
        except _md.PackageNotFoundError:
            out[name] = "not installed"
    return out


def run_metadata(system: System, scenario: Scenario | None) -> dict[str, dict[str, str]]:
    """MCAP metadata records: scenario text, versions, every unit's description."""
    meta = {"versions": versions(),
            "units": {u.name: json.dumps(u.describe(), default=str) for u in system.units}}
    if scenario is not None:
        meta["scenario"] = {"path": str(scenario.path), "text": scenario.text}
    return meta


def run(scenario_or_system: str | Path | Scenario | System, stop_time: float | None = None,
        output: str | Path | None = None, step: float | None = None,
        progress: bool = False, record: bool = True) -> RunResult:
    """Run a scenario (file or parsed) or a System; arguments override the scenario's settings.

    Returns a RunResult (``.status``, ``.reason``, ``.read()``); the MCAP file is complete
    whatever the status. ``record=False`` writes no file (for benchmarks).
    """
    scenario = None
    if isinstance(scenario_or_system, System):
        system = scenario_or_system
        if stop_time is None or (output is None and record):
            raise ValueError("running a System needs stop_time and output")
    else:
        scenario = (scenario_or_system if isinstance(scenario_or_system, Scenario)
                    else load_scenario(scenario_or_system))
        system = scenario.build_system()
    stop = stop_time if stop_time is not None else scenario.stop_time
    dt = step if step is not None else (scenario.step if scenario else DEFAULT_STEP)
    out = None if not record else Path(output) if output is not None else scenario.output
    return run_system(system, stop, out, dt, run_metadata(system, scenario), progress)
