"""Where a run's steps go: the sink interface and the sinks that need no encoding.

A sink receives every communication step's bus row, in order from k = 0, and is closed once
with how the run ended. The sinks of flexcosim: the MCAP file writer
(cosim.recording.writer.Recorder), the live Foxglove view (cosim.recording.live.LiveSink) —
both encode through cosim.recording.encoder — and :class:`StepCounter` (a run that records
nothing). The master hands each step to one sink; :func:`fan_out` makes several look like one.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import numpy as np


class Sink(Protocol):
    """``append(bus)``: step k's bus row (n_bus,) float64 (the sink copies what it keeps);
    ``steps``: the steps the sink holds; ``close(status, reason, metadata)``: the run ended
    ("completed", "terminated", "error" or "interrupted", why, and {key: text} facts such as the last
    step), called once."""

    steps: int

    def append(self, bus: np.ndarray) -> None: ...

    def close(self, status: str, reason: str, metadata: dict[str, str]) -> None: ...


class StepCounter:
    """The sink of a run that records nothing (benchmarks): counts the steps."""

    def __init__(self):
        self.steps = 0

    def append(self, bus: np.ndarray) -> None:
        self.steps += 1

    def close(self, status: str, reason: str, metadata: dict[str, str]) -> None:
        pass


class FanOut:
    """Several sinks as one: each step goes to each, in order; ``steps`` is the first's (the
    one the run reports). Every sink is closed, even when one's close raises (re-raised after)."""

    def __init__(self, sinks: Sequence[Sink]):
        self.sinks = tuple(sinks)

    @property
    def steps(self) -> int:
        return self.sinks[0].steps

    def append(self, bus: np.ndarray) -> None:
        for sink in self.sinks:
            sink.append(bus)

    def close(self, status: str, reason: str, metadata: dict[str, str]) -> None:
        error = None
        for sink in self.sinks:
            try:
                sink.close(status, reason, metadata)
            except BaseException as exc:  # close the others, then report the first failure
                error = error or exc
        if error is not None:
            raise error


def fan_out(sinks: Sequence[Sink]) -> Sink:
    """The one sink the master appends to: ``sinks[0]`` itself when alone (no extra call per
    step), else a :class:`FanOut`."""
    if not sinks:
        raise ValueError("a run needs at least one sink")
    return sinks[0] if len(sinks) == 1 else FanOut(sinks)
