"""The master: steps a System at a fixed communication step and records every output to MCAP.

Per step k (t = k·dt, computed from the integer k, never accumulated):
  1. outputs, in the system's order: non-feedthrough units (FMUs: their state at t), then
     feedthrough units with their inputs gathered from the bus;
  2. the bus row (every output of every unit at t) goes to the recorder;
  3. every unit advances t → t + dt with its inputs at t held (zero-order hold).
A unit with ``period`` p > 1 samples only when k % p == 0 and holds its outputs in between; it
advances by p·dt at its samples (a separate, slower loop handles such systems).

Whatever ends the run (the stop time, an FMU error, an exception in a unit, SIGINT, SIGTERM),
the MCAP file is finalized with every sample produced and a "stop" record saying why.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
import signal
import time as _time
from pathlib import Path

import numpy as np

from cosim.record import ChannelSpec, Recorder, read
from cosim.system import System
from cosim.unit import Unit

DEFAULT_STEP = 0.002  # s


class RunInterrupted(Exception):
    """SIGINT or SIGTERM arrived during a run."""


@dataclass
class RunResult:
    """What a run produced. ``status``: "completed", "error" or "interrupted"."""

    output: Path
    status: str
    reason: str
    steps: int
    stop_time: float
    step: float
    wall_time: float
    error: BaseException | None = field(default=None, repr=False)

    def read(self):
        """{unit: pandas DataFrame indexed by time [s]} of the recorded file."""
        return read(self.output)

    @property
    def us_per_step(self) -> float:
        return 1e6 * self.wall_time / max(self.steps, 1)


def _channels(system: System) -> list[ChannelSpec]:
    specs = []
    for u in system.units:
        w = system.wiring[u.name]
        units = tuple(u.output_units) if len(u.output_units) == len(u.outputs) \
            else ("",) * len(u.outputs)
        specs.append(ChannelSpec(u.name, tuple(u.outputs), units, w.out_begin, u.period))
    return specs


class _Counter:
    """Stands in for the Recorder when a run records nothing (benchmarks): counts steps."""

    def __init__(self):
        self.steps = 0

    def append(self, bus: np.ndarray) -> None:
        self.steps += 1

    def close(self, status: str, reason: str = "", extra: dict | None = None) -> None:
        pass


def run_system(system: System, stop_time: float, output: str | Path | None,
               step: float = DEFAULT_STEP, metadata: dict[str, dict[str, str]] | None = None,
               progress: bool = False) -> RunResult:
    """Run ``system`` from 0 to ``stop_time`` [s] at communication ``step`` [s] into ``output``
    (an MCAP file; None records nothing, for benchmarks).

    Never raises for a failure inside the run: the result's ``status``/``reason``/``error`` say
    what happened, and the file holds every sample up to it.
    """
    if not (step > 0 and math.isfinite(step)):
        raise ValueError(f"step must be a finite number > 0 s, got {step!r}")
    if not (stop_time >= 0 and math.isfinite(stop_time)):
        raise ValueError(f"stop_time must be a finite number >= 0 s, got {stop_time!r}")
    n_steps = int(round(stop_time / step))
    if abs(n_steps * step - stop_time) > 1e-9 * max(1.0, stop_time):
        raise ValueError(f"stop_time {stop_time} s is not a whole number of steps of {step} s")
    if output is None:
        recorder = _Counter()
    else:
        output = Path(output)
        output.parent.mkdir(parents=True, exist_ok=True)
        recorder = Recorder(output, step, _channels(system), metadata or {})
    status, reason, error, k = "completed", f"reached stop time {stop_time} s", None, 0
    previous = signal.getsignal(signal.SIGTERM)
    started = _time.perf_counter()
    try:
        signal.signal(signal.SIGTERM, _raise_interrupted)
        for u in system.units:
            u.reset(0.0, step)
        k = _loop(system, recorder, n_steps, step, progress)
    except (KeyboardInterrupt, RunInterrupted) as exc:
        status, reason, error = "interrupted", "interrupted by " + (
            "SIGTERM" if isinstance(exc, RunInterrupted) else "SIGINT"), exc
        k = recorder.steps
    except Exception as exc:  # an FMU error or a bug in a unit: keep the data, report it
        status, reason, error = "error", str(exc) or type(exc).__name__, exc
        k = recorder.steps
    finally:
        signal.signal(signal.SIGTERM, previous)
        wall = _time.perf_counter() - started
        recorder.close(status, reason, {"steps": str(k), "t_end": repr(max(k - 1, 0) * step),
                                        "wall_time_s": f"{wall:.3f}"})
        for u in system.units:
            u.close()
    return RunResult(output, status, reason, k, stop_time, step, wall, error)


def _raise_interrupted(signum, frame):
    raise RunInterrupted()


def _loop(system: System, recorder: Recorder | _Counter, n_steps: int, dt: float, progress: bool) -> int:
    """Steps k = 0 … n_steps (n_steps + 1 samples: t = 0 … stop_time); returns samples made.

    Inputs of non-feedthrough units are gathered after all outputs at t are on the bus and
    before any unit advances, so a unit that writes its new outputs into the bus while it
    advances (an FMU) cannot leak t + dt values into another unit's step.
    """
    if any(u.period != 1 for u in system.units):
        return _multirate_loop(system, recorder, n_steps, dt, progress)
    bus, gather = system.bus, system.gather
    wirings = [system.wiring[u.name] for u in system.order]
    # (output function, wiring or None when nothing needs gathering, bus slice, bus view)
    direct = [(w.unit.output, w if w.copies else None, w.out_begin, w.out_end,
               bus[w.out_begin:w.out_end]) for w in wirings if w.unit.feedthrough]
    free = [(w.unit.output, w.out_begin, w.out_end, bus[w.out_begin:w.out_end])
            for w in wirings if not w.unit.feedthrough]
    late = [w for w in wirings if not w.unit.feedthrough and w.copies]
    stateful = [(w.unit.advance, w.u) for w in wirings
                if type(w.unit).advance is not Unit.advance]  # Unit.advance does nothing
    bar = _progress(n_steps) if progress else None
    append = recorder.append
    for k in range(n_steps + 1):
        t = k * dt
        for output, a, b, view in free:
            y = output(t, None)
            if y is not view:
                bus[a:b] = y
        for output, w, a, b, view in direct:
            y = output(t, gather(w) if w is not None else None)
            if y is not view:
                bus[a:b] = y
        append(bus)
        if k == n_steps:
            break
        for w in late:
            gather(w)
        for advance, u in stateful:
            advance(t, dt, u)
        if bar is not None and k % 500 == 0:
            bar.update(500)
    if bar is not None:
        bar.close()
    return n_steps + 1


def _multirate_loop(system: System, recorder: Recorder | _Counter, n_steps: int, dt: float,
                    progress: bool) -> int:
    """As :func:`_loop`, for systems with units of period p > 1: such a unit outputs and
    advances (by p·dt) only at k % p == 0 and holds its outputs in between."""
    bus, gather = system.bus, system.gather
    plan = [(w.unit, w, w.unit.period) for w in (system.wiring[u.name] for u in system.order)]
    bar = _progress(n_steps) if progress else None
    for k in range(n_steps + 1):
        t = k * dt
        for unit, w, p in plan:
            if k % p == 0:
                y = unit.output(t, gather(w) if unit.feedthrough else None)
                if y is not unit.y:
                    bus[w.out_begin:w.out_end] = y
        recorder.append(bus)
        if k == n_steps:
            break
        for unit, w, p in plan:
            if k % p == 0 and not unit.feedthrough:
                gather(w)
        for unit, w, p in plan:
            if k % p == 0:
                unit.advance(t, p * dt, w.u)
        if bar is not None and k % 500 == 0:
            bar.update(500)
    if bar is not None:
        bar.close()
    return n_steps + 1


def _progress(n_steps: int):
    from tqdm import tqdm
    return tqdm(total=n_steps, unit="step", mininterval=0.5, leave=False)
