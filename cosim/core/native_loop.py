"""The compiled loop: the master's steps run in C (cosim/core/native_loop.c), a block of steps per
call, when every unit of the system is compiled (cosim.core.fmu_unit.FmuUnit and the symbolic
units, controllers.compiled.SymbolicUnit: FMU instances in this process).

The C loop makes the Python loops' FMI calls (cosim.core.master: order, feedthrough, periods,
gains and offsets, the unconnected inputs' constants, the master "ordered" or "jacobi"), so the
trajectories are bit-identical; the master takes it unless told ``loop = "python"``. Each block
writes its bus rows straight into the sink's block buffer (the MCAP file writer's, see
cosim.recording.writer.Recorder.free_rows) and ends early when the writer asks for its rows
(its 100 ms flush), at a signal (the C handler passes it on to the master's), at an FMU error
(raised here as the unit's own FmuError) and before a step at which a symbolic unit must
restart (its Python side does that, then the loop goes on).
"""

from __future__ import annotations

import ctypes
import math

import numpy as np

from cosim.core import native_library as nl
from cosim.core.system import System
from cosim.recording.sink import Sink, StepCounter
from cosim.recording.writer import Recorder

#: Steps per call at most (the MCAP writer's block is 1000 steps: a chunk per call).
BLOCK_STEPS = 1000
#: What a failed call was doing, as the Python path's messages say it.
_CALLS = {nl.CALL_SET: "setting the inputs", nl.CALL_STEP: "doStep",
          nl.CALL_GET: "getting the outputs"}


def uncompiled_units(system: System) -> list[str]:
    """The units that are no FMU instances, as "name (Type)": those that are not compiled,
    or whose class changes the output or advance of the compiled unit it derives from."""
    return [f"{u.name} ({type(u).__name__})" for u in system.units if not _compiled(type(u))]


def python_units(system: System) -> list[str]:
    """The units a loop in C cannot step: :func:`uncompiled_units`, then, as "name (Type:
    reason)", the compiled units that say why they cannot (``python_loop_reason``: an FMU
    with ports other than float64)."""
    return uncompiled_units(system) + [
        f"{u.name} ({type(u).__name__}: {u.python_loop_reason})" for u in system.units
        if _compiled(type(u)) and getattr(u, "python_loop_reason", None)]


def _compiled(cls) -> bool:
    """Whether ``cls`` steps as the class that defines its ``native`` (nothing in between
    overrides output, advance or bind_outputs)."""
    for base in cls.__mro__:
        if "native" in vars(base):
            return True
        if any(name in vars(base) for name in ("output", "advance", "bind_outputs")):
            return False
    return False


def run_compiled(system: System, sink: Sink, n_steps: int, dt: float, stop: list[int],
                 signals: bool, realtime: float | None, jacobi: bool, bar=None) -> int:
    """Steps k = 0 … n_steps of ``system`` (units reset) in C, each bus row to ``sink``; as
    cosim.core.master's Python loops, it ends after the step at which ``stop[0]`` became
    non-zero (``signals``: the master's SIGINT/SIGTERM handlers are installed, the C handler
    goes in front of them for the run) and raises what a unit's call raised. Returns the steps
    made. LoopError (before any step) if the library is unavailable."""
    lib = nl.library()
    for u in system.units:
        if u.period > 1:  # as the Python loop: a held unit gets its outputs in its own buffer
            w = system.wiring[u.name]
            u.bind_outputs(np.array(system.bus[w.out_begin:w.out_end]))
    plan = _Plan(system)
    rows = _rows(sink, len(system.bus), realtime)
    loop = nl.Loop(dt=dt, k=0, last=n_steps, jacobi=int(jacobi),
                   bus=system.bus.ctypes.data, n_bus=len(system.bus),
                   flush=rows.flush.ctypes.data,
                   pace_period=dt / realtime if realtime else 0.0, pace_t0=math.nan)
    if signals and lib.fcs_loop_signals(1) != 0:
        signals = False  # sigaction refused: the signal ends the run after the block
    if signals and stop[0]:  # received before the loop (units resetting, the library building)
        lib.fcs_loop_pending(stop[0])
    try:
        while True:
            free = rows.free()
            loop.rows = free.ctypes.data if free is not None else None
            loop.room = min(BLOCK_STEPS, len(free)) if free is not None else rows.room
            event = lib.fcs_loop_run(ctypes.byref(loop), plan.units, len(plan.order))
            rows.wrote(loop.rows_written)
            plan.stand()
            if bar is not None:
                bar.update(loop.rows_written)
            if event == nl.EVENT_END or event == nl.EVENT_BLOCK and stop[0]:
                return loop.k
            if event == nl.EVENT_SIGNAL:
                stop[0] = stop[0] or loop.signal
                return loop.k
            if event == nl.EVENT_FAILED:
                unit = plan.order[loop.unit]
                if loop.call == nl.CALL_STEP:
                    raise unit.step_error(loop.call_k * dt, loop.status, bool(loop.terminate))
                raise unit.failed(f"{_CALLS[loop.call]} at t = {loop.call_k * dt:.6g} s")
            if event == nl.EVENT_CLOCK:
                plan.move(loop.unit, loop.k * dt)
    finally:
        if signals:
            lib.fcs_loop_signals(0)


class _Plan:
    """The units as the C loop steps them, in the system's order (``units``, a LoopUnit
    array), with the arrays their pointers point into."""

    def __init__(self, system: System):
        self.system = system
        self.order = list(system.order)
        self.units = (nl.LoopUnit * len(self.order))()
        self.clocks = [None] * len(self.order)
        self._keep: list = []
        for i in range(len(self.order)):
            self._fill(i)

    def _fill(self, i: int) -> None:
        unit = self.order[i]
        w = self.system.wiring[unit.name]
        n = unit.native()
        if n.n_inputs and w.u.ctypes.data != ctypes.addressof(n.inputs):
            raise ValueError(f"unit {unit.name!r}: the system gathers its inputs into a buffer "
                             "that is not its FMU's")
        copies = np.array(w.copies, dtype=np.int64).reshape(-1, 2)
        copy_to, copy_from = (np.ascontiguousarray(copies[:, j]) for j in (0, 1))
        self._keep += [copy_to, copy_from, n]
        s = self.units[i]
        s.fmi, s.feedthrough, s.period = n.fmi_version, int(n.feedthrough), n.period
        s.instance = n.instance
        s.set, s.step, s.get = n.functions
        s.in_vr = ctypes.cast(n.input_vrs, ctypes.POINTER(ctypes.c_uint))
        s.n_in, s.inputs = n.n_inputs, ctypes.addressof(n.inputs)
        s.out_vr = ctypes.cast(n.output_vrs, ctypes.POINTER(ctypes.c_uint))
        s.n_out, s.out = n.n_outputs, n.outputs
        s.bus_out = self.system.bus[w.out_begin:].ctypes.data
        s.n_copies, s.copy_to, s.copy_from = len(copies), copy_to.ctypes.data, \
            copy_from.ctypes.data
        s.gain = w.in_gain.ctypes.data if w.in_gain is not None else None
        s.offset = w.in_offset.ctypes.data if w.in_offset is not None else None
        clock = self.clocks[i] = n.clock
        s.clock = nl.CLOCK_NONE if clock is None else (
            nl.CLOCK_STATELESS if clock.stateless else nl.CLOCK_STATE)
        if clock is not None:
            s.t0, s.ts, s.samples = clock.t0, clock.ts, clock.samples

    def stand(self) -> None:
        """Tells every unit with a clock the sample the C loop left it at."""
        for i, clock in enumerate(self.clocks):
            if clock is not None:
                clock.stand_at(self.units[i].samples)

    def move(self, i: int, t: float) -> None:
        """Unit i is asked at t, not at its own time: its Python side moves it (restarts it
        or raises, as its output(t) would), then its entry is made anew."""
        self.clocks[i].move_to(t)
        self._fill(i)


class _RecorderRows:
    """The MCAP file writer's block buffer, written by the C loop."""

    def __init__(self, recorder: Recorder, width: int):
        self.recorder, self.width = recorder, width
        self.flush = recorder.flush_request

    def free(self) -> np.ndarray:
        return self.recorder.free_rows(self.width)

    def wrote(self, n: int) -> None:
        self.recorder.wrote_rows(n)


class _CountedRows:
    """A sink that only counts (no recording): rows are not kept."""

    room = BLOCK_STEPS

    def __init__(self, counter: StepCounter):
        self.counter, self.flush = counter, np.zeros(1, np.intc)

    def free(self) -> None:
        return None

    def wrote(self, n: int) -> None:
        self.counter.steps += n


class _AppendedRows:
    """Any other sink (the live view, several sinks): rows into a scratch block, then appended
    one by one; one step per block when paced, so a live view sees each step as it comes."""

    def __init__(self, sink: Sink, width: int, paced: bool):
        self.sink, self.flush = sink, np.zeros(1, np.intc)
        self.rows = np.empty((1 if paced else BLOCK_STEPS, width))

    def free(self) -> np.ndarray:
        return self.rows

    def wrote(self, n: int) -> None:
        for row in self.rows[:n]:
            self.sink.append(row)


def _rows(sink: Sink, width: int, realtime: float | None):
    if isinstance(sink, Recorder):
        return _RecorderRows(sink, width)
    if isinstance(sink, StepCounter):
        return _CountedRows(sink)
    return _AppendedRows(sink, width, realtime is not None)
