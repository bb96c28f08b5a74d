"""Reference-signal units: r(t) and its analytic time derivatives up to order 4.

Every reference has no inputs and the outputs ``r, r_d1, r_d2, r_d3, r_d4`` (r and its k-th time
derivative, in units of r per s^k), shape (5,). The output array is preallocated and overwritten on
every :meth:`Reference.output` call; copy it to keep a value.
"""

from __future__ import annotations

import math
from numbers import Real
from typing import Sequence

import numpy as np

from cosim.unit import Unit


def _finite(name: str, value) -> float:
    """``value`` as a float, or ValueError naming ``name`` if it is not a finite real number."""
    if isinstance(value, bool) or not isinstance(value, Real) or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite real number, got {value!r}")
    return float(value)


class Reference(Unit):
    """Base class: subclasses implement :meth:`derivatives`; :meth:`output` writes it into a buffer.

    ``unit`` is the physical unit of r (e.g. "rad"); it sets ``output_units``.
    """

    inputs = ()
    outputs = ("r", "r_d1", "r_d2", "r_d3", "r_d4")
    feedthrough = True

    def __init__(self, name: str, *, unit: str = ""):
        super().__init__(name)
        self.unit = unit
        per = unit or "1"
        self.output_units = (unit, f"{per}/s", f"{per}/s^2", f"{per}/s^3", f"{per}/s^4")
        self.y = np.zeros(5)

    def derivatives(self, t: float) -> tuple[float, float, float, float, float]:
        """(r, dr/dt, ..., d^4r/dt^4) at time ``t`` [s]."""
        raise NotImplementedError

    def output(self, t: float, u: np.ndarray) -> np.ndarray:
        """The derivatives at ``t`` in the reused output buffer, shape (5,); ``u`` is unused."""
        y = self.y
        y[0], y[1], y[2], y[3], y[4] = self.derivatives(t)
        return y

    def describe(self) -> dict:
        return {"type": type(self).__name__, "unit": self.unit}


class Sine(Reference):
    """r(t) = offset + amplitude * sin(omega * t + phase); ``omega`` [rad/s], ``phase`` [rad]."""

    def __init__(self, name: str, amplitude: float = 1.0, omega: float = 1.0, phase: float = 0.0,
                 offset: float = 0.0, *, unit: str = ""):
        super().__init__(name, unit=unit)
        self.amplitude = _finite("amplitude", amplitude)
        self.omega = _finite("omega", omega)
        self.phase = _finite("phase", phase)
        self.offset = _finite("offset", offset)
        a, w = self.amplitude, self.omega
        self._a1, self._a2, self._a3, self._a4 = a * w, a * w**2, a * w**3, a * w**4

    def derivatives(self, t: float) -> tuple[float, float, float, float, float]:
        x = self.omega * t + self.phase
        s, c = math.sin(x), math.cos(x)
        return (self.offset + self.amplitude * s, self._a1 * c, -self._a2 * s, -self._a3 * c,
                self._a4 * s)

    def describe(self) -> dict:
        return {**super().describe(), "amplitude": self.amplitude, "omega": self.omega,
                "phase": self.phase, "offset": self.offset}


class Step(Reference):
    """r(t) = ``initial`` for t < ``time`` [s], else ``final``; derivatives are zero."""

    def __init__(self, name: str, initial: float = 0.0, final: float = 1.0, time: float = 0.0, *,
                 unit: str = ""):
        super().__init__(name, unit=unit)
        self.initial = _finite("initial", initial)
        self.final = _finite("final", final)
        self.time = _finite("time", time)

    def derivatives(self, t: float) -> tuple[float, float, float, float, float]:
        return (self.final if t >= self.time else self.initial, 0.0, 0.0, 0.0, 0.0)

    def describe(self) -> dict:
        return {**super().describe(), "initial": self.initial, "final": self.final,
                "time": self.time}


class Polynomial(Reference):
    """r(t) = sum_i coefficients[i] * t**i (ascending powers of t [s]); at least one coefficient."""

    def __init__(self, name: str, coefficients: Sequence[float] = (0.0,), *, unit: str = ""):
        super().__init__(name, unit=unit)
        if isinstance(coefficients, (str, bytes)) or not hasattr(coefficients, "__len__"):
            raise ValueError(f"coefficients must be a sequence of finite real numbers, "
                             f"got {coefficients!r}")
        if len(coefficients) == 0:
            raise ValueError("coefficients must contain at least one coefficient, got none")
        c = [_finite(f"coefficients[{i}]", v) for i, v in enumerate(coefficients)]
        self.coefficients = tuple(c)
        # Coefficients of the k-th derivative, highest power first (for Horner), k = 0..4.
        self._horner = []
        for _ in range(5):
            self._horner.append(tuple(reversed(c)) or (0.0,))
            c = [i * v for i, v in enumerate(c)][1:]

    def derivatives(self, t: float) -> tuple[float, float, float, float, float]:
        out = []
        for coeffs in self._horner:
            acc = 0.0
            for v in coeffs:
                acc = acc * t + v
            out.append(acc)
        return tuple(out)

    def describe(self) -> dict:
        return {**super().describe(), "coefficients": list(self.coefficients)}


#: Reference classes by name, for building references from configuration.
REFERENCES: dict[str, type[Reference]] = {"sine": Sine, "step": Step, "polynomial": Polynomial}
