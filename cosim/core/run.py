"""``run()``: the Python API of ``flexcosim run`` — a scenario file or a System to an MCAP file."""

from __future__ import annotations

import json
import platform
import subprocess
import sys
from importlib import metadata as _md
from pathlib import Path

from cosim.core import schema
from cosim.core.master import DEFAULT_STEP, RunResult, files_read, run_system
from cosim.core.scenario import Scenario, load_scenario
from cosim.core.system import System
from cosim.recording.layout import layout_path
from cosim.recording.output import Output

_PACKAGES = ("flexcosim", "casadi", "fmpy", "numpy", "scipy", "mcap", "protobuf", "control",
             "pandas", "zstandard", "foxglove-sdk")
_ROOT = Path(__file__).resolve().parents[2]


def versions() -> dict[str, str]:
    """Versions of Python, the packages a run depends on, and the git revision of the sources
    (``git``: commit, with "+dirty" when fmu_src/, cosim/ or controllers/ have local changes)."""
    out = {"python": sys.version.split()[0], "platform": platform.platform()}
    for name in _PACKAGES:
        try:
            out[name] = _md.version(name)
        except _md.PackageNotFoundError:
            out[name] = "not installed"
    out["git"] = _git_revision()
    return out


def _git_revision() -> str:
    try:
        head = subprocess.run(["git", "-C", str(_ROOT), "rev-parse", "HEAD"],
                              capture_output=True, text=True, timeout=5)
        if head.returncode != 0:
            return "unknown"
        dirty = subprocess.run(["git", "-C", str(_ROOT), "status", "--porcelain", "--",
                                "fmu_src", "cosim", "controllers"],
                               capture_output=True, text=True, timeout=5)
        return head.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def plant_parameters(unit) -> dict[str, float] | None:
    """Every numeric or Boolean parameter of an FMU unit with the value the run uses (start
    value, overridden by the unit's parameters; an FMI 3 array as a list); None for other
    units."""
    from cosim.core.fmu_ports import parse_value, start_value
    from cosim.core.port_types import NOT_PORTS
    md = getattr(unit, "md", None)
    if md is None:
        return None
    values = {v.name: ([parse_value(x, v.type) for x in v.start.split()]
                       if v.dimensions else start_value(v))
              for v in md.modelVariables if v.causality == "parameter"
              and v.type not in NOT_PORTS and v.start is not None}
    values.update({k: v if isinstance(v, (bool, int)) else float(v)
                   for k, v in getattr(unit, "parameters", {}).items()})
    return values


def run_metadata(system: System, scenario: Scenario | None, settings: dict) -> dict:
    """MCAP metadata records: run settings, versions, every unit's description (FMUs: path,
    SHA-256 of the file, GUID), every FMU's parameter values, the tracked signals
    (cosim.analysis.tracking) and the scenario text."""
    from cosim.analysis.tracking import signals
    params = {u.name: plant_parameters(u) for u in system.units}
    meta = {"run": {k: json.dumps(v) for k, v in settings.items()},
            "versions": versions(),
            "units": {u.name: json.dumps(u.describe(), default=str) for u in system.units},
            "parameters": {k: json.dumps(v) for k, v in params.items() if v is not None},
            "signals": {k: json.dumps(v) for k, v in signals(system).items()}}
    if scenario is not None:
        meta["scenario"] = {"path": str(scenario.path), "text": scenario.text}
    return meta


def run(scenario_or_system: str | Path | Scenario | System, stop_time: float | None = None,
        output: str | Path | None = None, step: float | None = None,
        progress: bool = False, record: bool | list[str] = True, seed: int | None = None,
        realtime: float | None = None, live=None, layout: bool = True,
        system: System | None = None, metadata: dict | None = None,
        close_units: bool = True, scene_rate: float | None = None,
        master: str | None = None, loop: str | None = None) -> RunResult:
    """Run a scenario (file or parsed) or a System; arguments override the scenario's settings.

    ``record``: True (the scenario's ``[run] record``, default everything), a list of
    selectors (cosim.recording.channels), or False to write no file (benchmarks). ``seed`` overrides
    ``[run] seed``. ``realtime``: pace at that multiple of wall-clock speed. ``live``: a
    cosim.recording.live.LiveServer to stream to, or any object with its ``sink(channels, step)``
    (a per-step tap). ``layout``: write the Foxglove layout next to the MCAP. ``system``: the
    System of the scenario already built (a sweep reuses its loaded units). ``metadata``: extra
    MCAP metadata records {name: {key: value}} (a sweep's run index and parameters).
    ``close_units``: False leaves the System's units open (cosim.core.master.run_system).
    ``scene_rate`` [Hz] overrides ``[run] scene_rate`` (the ``/scene`` topic; 0: none).
    ``master`` ("ordered", "jacobi") and ``loop`` ("auto", "python") override ``[run] master``
    and ``[run] loop`` (cosim.core.schema).
    Returns a RunResult (``.status``, ``.reason``, ``.read()``, ``.metrics()``); the MCAP file
    is complete whatever the status. The file is written as ``OUT.partial`` and renamed to
    ``OUT`` when the run ends (cosim.recording.output), so an earlier ``OUT`` is replaced only
    by a finalized file. Raises before running for bad input (ValueError: the scenario, an
    output that is a file the run reads) or OutputBusy (another run writes the same output).
    """
    scenario = None
    if isinstance(scenario_or_system, System):
        system = scenario_or_system
        if stop_time is None or (output is None and record is not False):
            raise ValueError("running a System needs stop_time and output")
    else:
        scenario = (scenario_or_system if isinstance(scenario_or_system, Scenario)
                    else load_scenario(scenario_or_system))
        system = system if system is not None else scenario.build_system(seed)
    try:
        stop = stop_time if stop_time is not None else scenario.stop_time
        dt = step if step is not None else (scenario.step if scenario else DEFAULT_STEP)
        schema.step_count(stop, dt)  # bad settings fail before any file is claimed
        master = schema.MASTER.check(master if master is not None else
                                     scenario.master if scenario else schema.MASTER.default)
        loop = schema.LOOP.check(loop if loop is not None else
                                 scenario.loop if scenario else schema.LOOP.default)
        selectors = record if isinstance(record, list) else scenario.record if scenario else None
        if scene_rate is None:
            scene_rate = scenario.scene_rate if scenario else schema.SCENE_RATE.default
        scene_rate = schema.SCENE_RATE.check(scene_rate)
        out = None if record is False else Path(output) if output is not None else scenario.output
        if out is None:
            return run_system(system, stop, None, dt, None, progress, selectors, realtime, live,
                              close_units, scene_rate, master, loop)
        settings = {"stop_time": stop, "step": dt, "output": str(out), "record": selectors,
                    "seed": seed if seed is not None else scenario.seed if scenario else None,
                    "realtime": realtime, "scene_rate": scene_rate, "master": master,
                    "loop": loop}
        reads = files_read(system)
        if scenario is not None:
            reads[Path(scenario.path)] = "the scenario"
        companions = ({layout_path(out): _layout(system, selectors, scene_rate)} if layout
                      else {})
        target = Output(out, reads, companions)
    except BaseException:
        for u in system.units:
            u.close()
        raise
    meta = {**run_metadata(system, scenario, settings), **(metadata or {})}
    return run_system(system, stop, target, dt, meta, progress, selectors, realtime, live,
                      close_units, scene_rate, master, loop)


def _layout(system: System, selectors: list[str] | None, scene_rate: float) -> str:
    """The Foxglove layout JSON of a run of ``system`` recording ``selectors`` (with a 3D
    panel of the scene when ``scene_rate`` draws one)."""
    from cosim.analysis.tracking import signals
    from cosim.recording.channels import channel_specs
    from cosim.recording.layout import build_layout
    from cosim.recording.scene import scene_units
    return build_layout(channel_specs(system, selectors), signals(system),
                        {u.name for u in system.units if u.role == "reference"},
                        scene_units(system) if scene_rate else None).to_json()
