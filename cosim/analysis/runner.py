"""One run of a sweep or an experiment, as data (:class:`RunSpec`) executed anywhere
(:func:`execute`): in this process or on a Dask worker.

A RunSpec holds the scenario as parsed TOML data whose plant units the driver has already
resolved to FMU files (cosim.analysis.engine.resolve_fmus), the parameter overrides
``{"unit.param": value}``, the run seed, the quantities to compute and the MCAP file (or none).
:func:`execute` never raises for a failed run: the row says what happened.

Each worker process keeps the FMU units it has loaded (:class:`UnitCache`) and reuses them in
the next run of the same FMU — only the parameters change and ``reset`` re-initializes the
instance — so a run costs no model-description parsing and no System rebuild of its plants.
The quantities are computed from a per-step tap of the bus (:class:`BusTap`), so a run that
writes no MCAP file reads no file either.
"""

from __future__ import annotations

import atexit
import copy
from dataclasses import dataclass, field
import hashlib
import math
import os
from pathlib import Path
import threading
import time

import numpy as np

from cosim.core import schema

#: The phrase of the FMU runtime's errors for a state, derivative or input that is not finite
#: (fmu_src/runtime): such a run diverged, like one whose recorded signals are not finite.
DIVERGENCE = "not finite"

#: Row columns every run has, besides its labels, parameters and quantities.
STATUS_COLUMNS = ("status", "reason", "seed", "wall_time", "mcap", "worker")


@dataclass
class RunSpec:
    """Everything one run needs, picklable. ``data``: the scenario's TOML data (plants resolved
    to ``fmu`` files); ``path``: the scenario (or experiment) file it came from (errors, relative
    paths); ``text``: its text for the MCAP metadata; ``overrides``: {"unit.param": value};
    ``quantities``: {column: expression}; ``output``: MCAP file or None; ``labels``: extra
    columns of the row (the variant of an experiment); ``fmus``: {fmu path: sha256}."""

    index: int
    path: str
    data: dict
    text: str = ""
    overrides: dict = field(default_factory=dict)
    seed: int | None = None
    quantities: dict[str, str] = field(default_factory=dict)
    output: str | None = None
    labels: dict = field(default_factory=dict)
    fmus: dict[str, str] = field(default_factory=dict)
    stop_time: float | None = None


def apply_overrides(data: dict, overrides: dict, where: str = "") -> dict:
    """A copy of scenario ``data`` with ``{"unit.param": value}`` set in the units' parameter
    tables (FMU parameters may contain dots: ``plant.delta.K``). KeyError for an unknown unit."""
    out = copy.deepcopy(data)
    units = out.setdefault("units", {})
    for key, value in overrides.items():
        unit, param = unit_param(key, units, where)
        units[unit].setdefault("parameters", {})[param] = _plain(value)
    return out


def unit_param(key: str, units: dict, where: str = "") -> tuple[str, str]:
    """"UNIT.PARAM" → (unit, param) for a unit of ``units``; KeyError saying what is wrong."""
    unit, dot, param = key.partition(".")
    if not dot or not param:
        raise KeyError(f"{where}{key!r}: expected UNIT.PARAM")
    if unit not in units:
        raise KeyError(f"{where}{key!r}: the scenario has no unit {unit!r}; its units are "
                       f"{sorted(units)}")
    return unit, param


def _plain(value):
    """numpy scalars as Python numbers (TOML data and Param checks expect those)."""
    return value.item() if isinstance(value, np.generic) else value


class BusTap:
    """A per-step tap of the master, as a live view is one (``sink(channels, step)``): keeps
    every step's bus row in a preallocated (n, bus size) array and gives the signals
    ``names`` back as a SignalTable. Its ``append`` is one row copy per step."""

    def __init__(self, system, names: list[str], n_samples: int):
        from cosim.analysis.quantities import QuantityError
        from cosim.core.system import split_port
        self.columns = {}
        for name in names:
            unit, port = split_port(name, "signal")
            u = system.by_name.get(unit)
            if u is None or port not in u.outputs:
                known = sorted(f"{v.name}.{p}" for v in system.units for p in v.outputs)
                raise QuantityError(f"signal {name!r} is not an output of the system; "
                                    f"outputs are {known}")
            self.columns[name] = system.wiring[unit].out_begin + u.outputs.index(port)
        self.rows = np.full((n_samples, len(system.bus) if names else 0), np.nan)
        self.step, self.steps = 0.0, 0

    def sink(self, channels, step: float, scene=None) -> "BusTap":
        """The sink of one run (cosim.recording.sink): this tap, emptied; it keeps bus rows
        only, so the run's ``scene`` is not drawn for it."""
        self.step, self.steps, self._rows = step, 0, iter(self.rows)
        return self

    def append(self, bus: np.ndarray) -> None:
        next(self._rows)[:] = bus
        self.steps += 1

    def close(self, status: str, reason: str, metadata: dict) -> None:
        pass

    def table(self):
        """The signals of the steps appended."""
        from cosim.analysis.quantities import SignalTable
        n = self.steps
        return SignalTable(np.arange(n) * self.step,
                           {name: self.rows[:n, c] for name, c in self.columns.items()})


class UnitCache:
    """Loaded FMU units of this process by (unit name, (FMU sha256, interface and solver
    keys)), checked out for one run at a time (a worker with several threads gets one
    instance per concurrent run)."""

    def __init__(self):
        self._free: dict[tuple[str, tuple], list] = {}
        self._lock = threading.Lock()

    def checkout(self, name: str, path: str, key: tuple, spec: dict):
        """A unit ``name`` on the FMU ``path`` for the checked unit ``spec`` (its parameters,
        interface and solver keys); ``key``: the FMU's sha256 and the interface and solver
        keys (units differing in them are not shared)."""
        from cosim.core.scenario import fmu_unit_of
        parameters = spec.get("parameters", {})
        with self._lock:
            free = self._free.get((name, key))
            unit = free.pop() if free else None
        if unit is None:
            unit = fmu_unit_of(name, path, parameters, spec)
        unit.parameters = dict(parameters)  # applied by reset (before initialization)
        return unit

    def checkin(self, unit, key: tuple) -> None:
        with self._lock:
            self._free.setdefault((unit.name, key), []).append(unit)

    def close(self) -> None:
        """Closes every cached unit (at the process's exit)."""
        with self._lock:
            units = [u for free in self._free.values() for u in free]
            self._free.clear()
        for unit in units:
            unit.close()


_CACHE = UnitCache()
atexit.register(_CACHE.close)
_SHIPPED: dict[str, str] = {}  # sha256 -> local FMU path, per process


def local_fmu(path: str, sha: str, blob: bytes | None) -> str:
    """A local copy of the FMU with ``sha``: ``path`` if it holds those bytes, else ``blob``
    written once into the FMU cache (a worker on another machine)."""
    if sha in _SHIPPED:
        return _SHIPPED[sha]
    p = Path(path)
    if p.is_file() and hashlib.sha256(p.read_bytes()).hexdigest() == sha:
        _SHIPPED[sha] = path
        return path
    if blob is None:
        raise FileNotFoundError(f"FMU {path!r} (sha256 {sha[:12]}…) is not on this machine "
                                "and was not shipped")
    from fmu_src.cache import cache_dir
    target = cache_dir() / "shipped" / sha / p.name
    if not target.is_file():
        target.parent.mkdir(parents=True, exist_ok=True)
        tmp = target.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_bytes(blob)
        tmp.replace(target)
    _SHIPPED[sha] = str(target)
    return str(target)


def execute(spec: RunSpec, blobs: dict[str, bytes] | None = None) -> dict:
    """Runs ``spec``; returns its row: labels, overrides, quantities, status ("completed",
    "error", "diverged", "interrupted"), reason, seed, wall_time [s] (build, reset, run and
    quantities on the worker), mcap, worker. ``blobs``: {sha256: FMU bytes} shipped by the
    driver for workers that lack the files."""
    started = time.perf_counter()
    row = {"run": spec.index, **spec.labels, **{k: _plain(v) for k, v in spec.overrides.items()}}
    values = {name: math.nan for name in spec.quantities}
    status, reason, checked_out = "error", "", []
    try:
        status, reason, values = _run(spec, blobs or {}, checked_out)
    except Exception as exc:  # a bad parameter value, a unit that fails to build
        reason = f"{type(exc).__name__}: {exc}"
    finally:
        for unit, key in checked_out:
            _CACHE.checkin(unit, key)
    row.update(values)
    row.update(status=status, reason=reason, seed=spec.seed,
               wall_time=time.perf_counter() - started, mcap=spec.output, worker=_worker_name())
    return row


def execute_all(specs: list[RunSpec], blobs: dict[str, bytes] | None = None) -> list[dict]:
    """The rows of several runs, one after the other (one Dask task for a chunk of runs)."""
    return [execute(spec, blobs) for spec in specs]


def _run(spec: RunSpec, blobs: dict, checked_out: list) -> tuple[str, str, dict]:
    from cosim.analysis.quantities import Quantity, QuantityError
    from cosim.core.run import run
    from cosim.core.scenario import parse_scenario
    from cosim.core.system import System
    data = apply_overrides(spec.data, spec.overrides)
    scenario = parse_scenario(spec.path, data, spec.text)
    python_units = {n: s for n, s in scenario.units.items() if "type" in s}
    built = iter(_python_only(scenario, python_units).build_units(spec.seed))
    units = []
    for name, unit_spec in scenario.units.items():
        if name in python_units:
            units.append(next(built))
            continue
        fmu = str(_fmu_path(scenario.path, unit_spec["fmu"]))
        sha = spec.fmus.get(fmu) or _sha256(fmu)
        key = (sha, *(unit_spec.get(k) for k in schema.FMU_KEYS))  # a solver override: anew
        unit = _CACHE.checkout(name, local_fmu(fmu, sha, blobs.get(sha)), key, unit_spec)
        checked_out.append((unit, key))
        if "period" in unit_spec:
            unit.period = int(unit_spec["period"])
        units.append(unit)
    system = System(units, scenario.connections)
    quantities = {name: Quantity(text) for name, text in spec.quantities.items()}
    needed = sorted(set().union(*(q.signals for q in quantities.values())))
    stop = spec.stop_time if spec.stop_time is not None else scenario.stop_time
    tap = BusTap(system, needed, int(round(stop / scenario.step)) + 1)
    meta = {"sweep": {"run": str(spec.index), "seed": str(spec.seed),
                      "overrides": _json(spec.overrides), "labels": _json(spec.labels)}}
    try:  # the FMU units stay open for the worker's next run
        result = run(scenario, system=system, stop_time=stop, seed=spec.seed, live=tap,
                     output=spec.output, record=True if spec.output else False,
                     layout=spec.output is not None, metadata=meta, close_units=False,
                     scene_rate=None if spec.output else 0)  # no file: no scene to draw
    except BaseException:
        for unit in units:
            unit.close()
        raise
    for unit in units:  # the Python units are built afresh; a failed FMU starts afresh too
        if unit.name in python_units or result.status != "completed":
            unit.close()
    if result.status == "interrupted":
        raise KeyboardInterrupt(result.reason)
    values = {name: math.nan for name in quantities}
    if result.status == "error" and DIVERGENCE in result.reason:
        return "diverged", result.reason, values  # a compiled unit's state or input blew up
    if result.status != "completed":
        return result.status, result.reason, values
    table = tap.table()
    bad = [n for n in needed if not np.all(np.isfinite(table.get(n)))]
    if bad:
        k = int(np.flatnonzero(~np.isfinite(table.get(bad[0])))[0])
        return "diverged", f"signal {bad[0]!r} is not finite from t = {k * scenario.step:g} s", \
            values
    for name, q in quantities.items():
        try:
            values[name] = q.evaluate(table)
        except QuantityError as exc:
            return "error", f"quantity {name!r}: {exc}", values
    return "completed", result.reason, values


def _python_only(scenario, units: dict):
    """The scenario restricted to its Python units (they are built fresh each run)."""
    from dataclasses import replace
    return replace(scenario, units=units)


def _fmu_path(scenario_path: Path, fmu: str) -> Path:
    p = Path(fmu)
    return p if p.is_absolute() else scenario_path.parent / p


def _sha256(path: str) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _json(value) -> str:
    import json
    return json.dumps(value, default=_plain)


def _worker_name() -> str:
    try:
        from distributed import get_worker
        return get_worker().address
    except (ImportError, ValueError):
        return f"local:{os.getpid()}"
