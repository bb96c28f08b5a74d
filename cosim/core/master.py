"""The master: steps a System at a fixed communication step and hands every step to its sinks.

Per step k (t = k·dt, computed from the integer k, never accumulated):
  1. outputs, in the system's order: non-feedthrough units (FMUs: their state at t), then
     feedthrough units with their inputs gathered from the bus;
  2. the bus row (every output of every unit at t) goes to the sink (cosim.recording.sink:
     the MCAP file, the live view, or a step counter);
  3. every unit advances t → t + dt with its inputs at t held (zero-order hold).
A unit with ``period`` p > 1 samples only when k % p == 0 and holds its outputs in between; it
advances by p·dt at its samples (a separate, slower loop handles such systems). With
``realtime``, the master's clock paces step k to k·dt/realtime s of wall time after step 0.
Master "jacobi" (:func:`_jacobi_loop`) exchanges values as the fixed-step masters of fmpy's
``simulate_ssp`` and libcosim do: one step of delay across feedthrough.

When every unit is compiled, these steps run in C, a block of steps per call
(cosim.core.native_loop: the same FMI calls, bit-identical results); ``loop = "python"`` keeps
them here. The result says which loop ran (``RunResult.loop``, the stop record's "loop").

Whatever ends the run (the stop time, an FMU error, any exception a unit raises — SystemExit and
KeyboardInterrupt included —, a write error, SIGINT, SIGTERM), the MCAP file is finalized with
every sample it received and a "stop" record saying why. SIGINT and SIGTERM only set a flag that
the loop reads after each step, so a signal can never cut a step or the file's bookkeeping in two.
"""

from __future__ import annotations

import json
import logging
import sys
import time as _time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cosim.core import schema
from cosim.core.native_library import LoopError, library
from cosim.core.native_loop import python_units, run_compiled
from cosim.core.run_control import SIGNALS, Pacer, Signals
from cosim.core.system import System
from cosim.core.unit import Terminated, Unit
from cosim.recording.channels import channel_specs, unrecordable
from cosim.recording.output import Output
from cosim.recording.sink import Sink, StepCounter, fan_out
from cosim.recording.writer import Recorder, WriteError
from fmu_src.conventions import DEFAULT_STEP

_log = logging.getLogger(__name__)
@dataclass
class RunResult:
    """What a run produced. ``status``: "completed", "terminated" (a unit
    ended it: cosim.core.unit.Terminated), "error" or "interrupted"; ``steps``: the
    samples recorded (t = 0 … (steps − 1)·step); ``signal``: the signal number that
    interrupted the run, if one did."""

    output: Path | None
    status: str
    reason: str
    steps: int
    stop_time: float
    step: float
    wall_time: float
    error: BaseException | None = field(default=None, repr=False)
    signal: int | None = None
    loop: str = "Python"
    loop_reason: str = ""
    #: warnings of the run (a unit with nothing recordable, FMU variables that are no ports)
    warnings: tuple[str, ...] = ()

    def read(self):
        """{unit: pandas DataFrame indexed by time [s]} of the recorded file."""
        from cosim.recording.reader import read
        return read(self.output)

    def metrics(self):
        """Tracking metrics per tracking pair of the recorded run, a pandas DataFrame
        (cosim.analysis.run_metrics.run_metrics; formulas in cosim.analysis.metrics)."""
        from cosim.analysis.run_metrics import run_metrics
        if self.output is None:
            raise ValueError("this run recorded nothing (record=False)")
        return run_metrics(self.output)

    @property
    def us_per_step(self) -> float:
        return 1e6 * self.wall_time / max(self.steps, 1)


def files_read(system: System) -> dict[Path, str]:
    """{file: what it is} of the files a run of ``system`` reads: each FMU and the Python
    module of each unit's class (a run must not write over them)."""
    out = {}
    for u in system.units:
        module = getattr(sys.modules.get(type(u).__module__), "__file__", None)
        if module:
            out[Path(module)] = f"the module of unit {u.name!r}"
        fmu = getattr(u, "path", None)
        if isinstance(fmu, Path):
            out[fmu] = f"the FMU of unit {u.name!r}"
    return out


def run_system(system: System, stop_time: float, output: str | Path | Output | None,
               step: float = DEFAULT_STEP, metadata: dict[str, dict[str, str]] | None = None,
               progress: bool = False, record: list[str] | None = None,
               realtime: float | None = None, live=None, close_units: bool = True,
               scene_rate: float = schema.SCENE_RATE.default,
               master: str = schema.MASTER.default, loop: str = schema.LOOP.default
               ) -> RunResult:
    """Run ``system`` from 0 to ``stop_time`` [s] at communication ``step`` [s] into ``output``
    (an MCAP file path or a cosim.recording.output.Output; None records nothing, for
    benchmarks). ``record``: selectors of what to record (cosim.recording.channels; None:
    everything). ``realtime``: pace the run at ``realtime`` × wall-clock speed (None: as fast
    as possible). ``live``: a cosim.recording.live.LiveServer that receives every step too.
    ``scene_rate`` [Hz]: the ``/scene`` topic's rate (cosim.recording.scene; 0: none).
    ``master``: "ordered" or "jacobi" (cosim.core.schema.MASTER); ``loop``: "auto" (in C when
    every unit is compiled) or "python".

    Raises before anything runs for bad arguments (ValueError), an output that cannot be
    claimed (cosim.recording.output.OutputError, OutputBusy) or a file that cannot be created
    (WriteError). Never raises for a failure inside the run: the result's ``status``/
    ``reason``/``error`` say what happened, and the file holds every sample up to it. SIGINT
    and SIGTERM end the run after the step in progress (when it runs in the main thread).
    Every unit is closed at the end, whatever happens — unless ``close_units`` is False: a
    completed or failed run then leaves them open for the caller to run again (a sweep's
    worker reuses its loaded FMUs; the next reset re-initializes them).
    """
    try:
        realtime = schema.REALTIME.check(realtime)  # ParamError (a ValueError) naming it
        master, loop = schema.MASTER.check(master), schema.LOOP.check(loop)
        held = [u.name for u in system.units if u.period != 1]
        if master == "jacobi" and held:
            raise schema.ParamError("master", f'"jacobi" steps every unit at every step, but '
                                              f"unit {held[0]!r} has period > 1")
        n_steps = schema.step_count(stop_time, step)
        specs = channel_specs(system, record)
        warnings = _warnings(system, record)
        scene_rate = schema.SCENE_RATE.check(scene_rate)
        scene = None
        if scene_rate and (output is not None or live is not None):
            from cosim.recording.scene import scene_spec
            scene = scene_spec(system, step, scene_rate)
        target = output
        if output is not None and not isinstance(output, Output):
            target = Output(output, files_read(system))
    except BaseException:
        _close_units(system)
        raise
    with Signals() as signals:
        try:
            if target is not None:
                target.claim()
            recorder = None if target is None else Recorder(
                target.file(), step, specs, metadata or {}, name=str(target.path), scene=scene)
            sinks: list[Sink] = [recorder or StepCounter()]
            if live is not None:
                sinks.append(live.sink(specs, step, scene))
        except BaseException:
            if target is not None:
                target.abandon()
            _close_units(system)
            raise
        sink = fan_out(sinks)
        status, reason, error = "completed", f"reached stop time {stop_time} s", None
        path, path_reason = "Python", "the run ended before its loop started"
        started = _time.perf_counter()
        try:
            for u in system.units:
                u.reset(0.0, step)
            path, path_reason = _loop_path(system, loop)
            if path == "C":
                bar = _progress(n_steps) if progress else None
                try:
                    made = run_compiled(system, sink, n_steps, step, signals.received,
                                        signals.installed, realtime, master == "jacobi", bar)
                finally:
                    if bar is not None:
                        bar.close()
            else:
                pace = Pacer(step, realtime).wait if realtime is not None else None
                python_loop = (_jacobi_loop if master == "jacobi" else _multirate_loop
                               if held else _loop)
                made = python_loop(system, sink, n_steps, step, progress, signals.received,
                                   pace)
            if made <= n_steps:
                status = "interrupted"
        except Terminated as exc:  # a unit asked to end the run: not an error
            status, reason = "terminated", f"{exc}, before the stop time {stop_time} s"
        except BaseException as exc:  # a unit's exception, whatever its class, or a write error
            status, reason, error = "error", _describe_error(exc, system), exc
        if status == "interrupted":
            status, reason = "interrupted", f"interrupted by {SIGNALS[signals.received[0]]}"
        wall = _time.perf_counter() - started
        try:
            sink.close(status, reason, {"wall_time_s": f"{wall:.3f}", "loop": path,
                                        "loop_reason": path_reason, **_advisories(system),
                                        **({"warnings": json.dumps(warnings)} if warnings
                                           else {})})
        except BaseException as exc:  # the file writer failed at its end
            if exc is not error:
                status, reason, error = "error", _describe_error(exc, system), exc
        notes = _close_units(system) if close_units else []
        steps = sinks[0].steps
        if recorder is not None:
            steps = recorder.recorded
            if recorder.finalized:
                notes += target.commit()
            else:
                target.release()
                reason += (f"; {target.partial} has the steps written (flexcosim recover "
                           f"{target.partial})")
        if notes:
            reason += "; " + "; ".join(notes)
        interrupted_by = signals.received[0] if status == "interrupted" else None
    where = None if target is None else target.path if recorder.finalized else target.partial
    return RunResult(where, status, reason, steps, stop_time, step, wall, error, interrupted_by,
                     path, path_reason, tuple(warnings))


def _loop_path(system: System, loop: str) -> tuple[str, str]:
    """("C" or "Python", why): the loop in C when every unit is compiled, unless ``loop`` is
    "python" or the C loop cannot be built."""
    if loop == "python":
        return "Python", 'loop = "python"'
    others = python_units(system)
    if others:
        return "Python", "units the loop in C cannot step: " + ", ".join(others)
    try:
        library()
    except LoopError as exc:
        return "Python", str(exc)
    return "C", "every unit is compiled"


def _warnings(system: System, record: list[str] | None) -> list[str]:
    """The run's warnings, logged (logger ``cosim.core.master``): FMU variables that are no
    ports (``FmuUnit.warnings``), units with nothing recordable."""
    found = [w for u in system.units for w in getattr(u, "warnings", ())]
    found += unrecordable(system, record)
    for text in found:
        _log.warning(text)
    return found


def _advisories(system: System) -> dict[str, str]:
    """{"advisories": JSON {unit: [message, ...]}} of the units that logged advisories (FMU
    range warnings, solver-resolution warnings: cosim.core.fmu_unit.FmuUnit.advisories)."""
    notes = {u.name: u.advisories for u in system.units if getattr(u, "advisories", None)}
    return {"advisories": json.dumps(notes)} if notes else {}


def _close_units(system: System) -> list[str]:
    """Closes every unit (FMU instances, extracted folders), even when one fails; returns
    what failed."""
    failed = []
    for u in system.units:
        try:
            u.close()
        except BaseException as exc:
            failed.append(f"closing unit {u.name!r} failed: {type(exc).__name__}: {exc}")
    return failed


def _describe_error(exc: BaseException, system: System) -> str:
    """"<Type>: <message>", prefixed with the unit whose method raised it where the traceback
    shows one (its innermost frame with ``self`` one of the system's units). A write error is
    its own message (it names the file)."""
    if isinstance(exc, WriteError):
        return str(exc)
    units = {id(u): u for u in system.units}
    where, tb = None, exc.__traceback__
    while tb is not None:
        owner = tb.tb_frame.f_locals.get("self")
        if id(owner) in units:
            where = units[id(owner)]
        tb = tb.tb_next
    text = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
    if isinstance(exc, KeyboardInterrupt):
        text += " (raised by code in the run, not by a signal)"
    if where is None or str(exc).startswith(f"unit {where.name!r}"):
        return text  # the message already names its unit
    return f"unit {where.name!r} ({type(where).__name__}): {text}"


def _loop(system: System, sink: Sink, n_steps: int, dt: float, progress: bool,
          stop: list[int], pace) -> int:
    """Steps k = 0 … n_steps (n_steps + 1 samples: t = 0 … stop_time), each handed to
    ``sink``; ends early after the step at which ``stop[0]`` became non-zero. ``pace``: None
    or a function of k that waits for step k's wall time. Returns the steps made.

    Inputs of non-feedthrough units are gathered after all outputs at t are on the bus and
    before any unit advances, so a unit that writes its new outputs into the bus while it
    advances (an FMU) cannot leak t + dt values into another unit's step.
    """
    bus, gather = system.bus, system.gather
    wirings = [system.wiring[u.name] for u in system.order]
    # (output function, wiring or None when nothing needs gathering, the inputs then (their
    # defaults, set once), bus slice, bus view)
    direct = [(w.unit.output, w if w.copies else None, w.u, w.out_begin, w.out_end,
               bus[w.out_begin:w.out_end]) for w in wirings if w.unit.feedthrough]
    free = [(w.unit.output, w.out_begin, w.out_end, bus[w.out_begin:w.out_end])
            for w in wirings if not w.unit.feedthrough]
    late = [w for w in wirings if not w.unit.feedthrough and w.copies]
    stateful = [(w.unit.advance, w.u) for w in wirings
                if type(w.unit).advance is not Unit.advance]  # Unit.advance does nothing
    bar = _progress(n_steps) if progress else None
    append = sink.append
    for k in range(n_steps + 1):
        t = k * dt
        for output, a, b, view in free:
            y = output(t, None)
            if y is not view:
                bus[a:b] = y
        for output, w, u, a, b, view in direct:
            y = output(t, gather(w) if w is not None else u)
            if y is not view:
                bus[a:b] = y
        append(bus)
        if k == n_steps or stop[0]:
            break
        if pace is not None:
            pace(k + 1)
        for w in late:
            gather(w)
        for advance, u in stateful:
            advance(t, dt, u)
        if bar is not None and k % 500 == 499:
            bar.update(500)
    if bar is not None:
        bar.close()
    return k + 1


def _multirate_loop(system: System, sink: Sink, n_steps: int, dt: float, progress: bool,
                    stop: list[int], pace) -> int:
    """As :func:`_loop`, for systems with units of period p > 1: such a unit outputs and
    advances (by p·dt) only at k % p == 0 and holds its outputs in between.

    A unit of period p > 1 is bound to a private output buffer for the run, copied into the
    bus at its samples: a unit that writes its next outputs while it advances (an FMU) would
    otherwise show other units, between its samples, its state p steps ahead.
    """
    bus, gather = system.bus, system.gather
    plan = []
    for w in (system.wiring[u.name] for u in system.order):
        unit, p = w.unit, w.unit.period
        if p > 1:
            unit.bind_outputs(np.array(bus[w.out_begin:w.out_end]))
        plan.append((unit, w, p))
    bar = _progress(n_steps) if progress else None
    for k in range(n_steps + 1):
        t = k * dt
        for unit, w, p in plan:
            if k % p == 0:
                y = unit.output(t, gather(w) if unit.feedthrough else None)
                if p > 1 or y is not unit.y:
                    bus[w.out_begin:w.out_end] = y
        sink.append(bus)
        if k == n_steps or stop[0]:
            break
        if pace is not None:
            pace(k + 1)
        for unit, w, p in plan:
            if k % p == 0 and not unit.feedthrough:
                gather(w)
        for unit, w, p in plan:
            if k % p == 0:
                unit.advance(t, p * dt, w.u)
        if bar is not None and k % 500 == 499:
            bar.update(500)
    if bar is not None:
        bar.close()
    return k + 1


def _jacobi_loop(system: System, sink: Sink, n_steps: int, dt: float, progress: bool,
                 stop: list[int], pace) -> int:
    """As :func:`_loop`, with master "jacobi" (every unit at period 1): the outputs of step 0
    as the ordered master makes them; then at each step every unit's inputs are the bus row of
    step k, a feedthrough unit gives its output at t for them (its inputs reach it, as the
    unit contract wants: output, then advance with the same inputs), every unit advances, and
    the next bus row is every unit's output at t + dt with its inputs of step k held. So a
    feedthrough unit passes its inputs on one step later, as in the fixed-step exchange of
    fmpy's ``simulate_ssp`` and libcosim (docs/architecture.md, "Masters").
    """
    bus, gather = system.bus, system.gather
    wirings = [system.wiring[u.name] for u in system.order]
    plan = [(w.unit.output, w, w.unit.feedthrough, w.out_begin, w.out_end,
             bus[w.out_begin:w.out_end]) for w in wirings]
    direct = [entry for entry in plan if entry[2]]
    connected = [w for w in wirings if w.copies]
    stateful = [(w.unit.advance, w.u) for w in wirings
                if type(w.unit).advance is not Unit.advance]
    bar = _progress(n_steps) if progress else None
    for output, w, feedthrough, a, b, view in plan:
        y = output(0.0, gather(w) if feedthrough else None)
        if y is not view:
            bus[a:b] = y
    append = sink.append
    for k in range(n_steps + 1):
        t = k * dt
        append(bus)
        if k == n_steps or stop[0]:
            break
        if pace is not None:
            pace(k + 1)
        for w in connected:
            gather(w)
        for output, w, _, a, b, view in direct:
            y = output(t, w.u)
            if y is not view:
                bus[a:b] = y
        for advance, u in stateful:
            advance(t, dt, u)
        t_next = (k + 1) * dt
        for output, w, feedthrough, a, b, view in plan:
            y = output(t_next, w.u if feedthrough else None)
            if y is not view:
                bus[a:b] = y
        if bar is not None and k % 500 == 499:
            bar.update(500)
    if bar is not None:
        bar.close()
    return k + 1


def _progress(n_steps: int):
    from tqdm import tqdm
    return tqdm(total=n_steps, unit="step", mininterval=0.5, leave=False)
