"""What controls a run from outside its units: SIGINT/SIGTERM, which end it after the step in
progress (:class:`Signals`), and the wall clock of a paced run (:class:`Pacer`)."""

from __future__ import annotations

import signal
import threading
import time as _time

#: The signals that end a run, by number.
SIGNALS = {signal.SIGINT: "SIGINT", signal.SIGTERM: "SIGTERM"}


class Signals:
    """While active (in the main thread), SIGINT and SIGTERM only store their number in
    ``received[0]``; the previous handlers come back at exit."""

    def __init__(self):
        self.received = [0]
        self._previous = {}

    @property
    def installed(self) -> bool:
        """The handlers are installed (the main thread runs)."""
        return bool(self._previous)

    def _handler(self, signum, frame):
        if not self.received[0]:
            self.received[0] = signum

    def __enter__(self) -> Signals:
        if threading.current_thread() is threading.main_thread():
            for signum in SIGNALS:
                self._previous[signum] = signal.signal(signum, self._handler)
        return self

    def __exit__(self, *exc) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)


class Pacer:
    """The master's wall clock for ``realtime``: the first call of :meth:`wait` (right after
    step 0) fixes step 0's wall time t0; ``wait(k)`` returns no earlier than t0 + k·dt/factor.
    ``clock`` and ``sleep`` are time's."""

    def __init__(self, dt: float, factor: float, clock=_time.perf_counter, sleep=_time.sleep):
        self.period, self.clock, self.sleep = dt / factor, clock, sleep
        self.t0: float | None = None

    def wait(self, k: int) -> None:
        now = self.clock()
        if self.t0 is None:
            self.t0 = now
        ahead = self.t0 + k * self.period - now
        if ahead > 1e-3:
            self.sleep(ahead)
