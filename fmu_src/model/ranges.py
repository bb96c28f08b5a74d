"""The physical range of an FMU parameter: its meaning, its text, its FMI min/max.

A range is an interval of the real line, closed or open at its lower end (``> 0`` for
inertias, lengths, stiffnesses that must not vanish), optionally restricted to whole numbers
with named values (``solver.method``: 0 = rk4, 1 = radau_iia). Plant modules declare it next
to each parameter (``PlantBuilder.parameter(..., positive=True | lower=... | upper=...)``);
the FMU's modelDescription.xml carries it as min/max and the FMU enforces it; the scenario and
CLI checks (:mod:`fmu_src.parameter_check`) use the same objects.

FMI min/max are inclusive. An open lower bound ``> 0`` is written as min = the smallest
positive normal double (2.2250738585072014e-308, ``sys.float_info.min``): the inclusive
bound that admits every positive value except subnormal ones, which no physical parameter
takes. The FMU checks exactly that inclusive bound, so FMU, modelDescription and the Python
checks agree on every double.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
import sys

#: The inclusive FMI min standing for an open lower bound at 0.
SMALLEST_POSITIVE = sys.float_info.min


def _num(value: float) -> str:
    return format(float(value), "g")


@dataclass(frozen=True)
class Range:
    """lower (<= or <) value <= upper; ``integer``: whole numbers only, ``labels`` naming them.

    ``lower_open`` is allowed only at lower = 0 (the ``> 0`` of physics); an infinite bound
    means no bound.
    """

    lower: float = -math.inf
    upper: float = math.inf
    lower_open: bool = False
    integer: bool = False
    labels: dict[int, str] = field(default_factory=dict, compare=False)

    def __post_init__(self):
        if self.lower_open and self.lower != 0.0:
            raise ValueError(f"an open lower bound must be 0, got {self.lower!r}")
        if not self.lower <= self.upper:
            raise ValueError(f"empty range: lower {self.lower!r} > upper {self.upper!r}")

    @classmethod
    def declared(cls, positive: bool = False, lower: float = -math.inf,
                 upper: float = math.inf) -> "Range":
        """The range of a declaration ``positive`` (> 0) and/or ``lower``/``upper``
        (inclusive); a lower bound above 0 makes ``positive`` redundant."""
        if positive and lower <= 0.0:
            return cls(0.0, upper, lower_open=True)
        return cls(lower, upper)

    @property
    def min(self) -> float:
        """The inclusive lower bound, as FMI's min (-inf: none)."""
        return SMALLEST_POSITIVE if self.lower_open else self.lower

    @property
    def max(self) -> float:
        """The inclusive upper bound, as FMI's max (inf: none)."""
        return self.upper

    def contains(self, value: float) -> bool:
        """True for a finite ``value`` inside the range."""
        return (math.isfinite(value) and self.min <= value <= self.max
                and (not self.integer or value == math.floor(value)))

    def expected(self, name: str, unit: str = "") -> str:
        """What ``name`` must be, e.g. "K > 0 [N.m/rad]", "0 <= delta <= 1",
        "solver.method one of 0 (rk4), 1 (radau_iia)"."""
        if self.labels:
            text = f"{name} one of " + ", ".join(f"{k} ({v})" for k, v in
                                                  sorted(self.labels.items()))
        else:
            lo = ("" if math.isinf(self.lower) else
                  f"{_num(self.lower)} {'<' if self.lower_open else '<='} ")
            hi = "" if math.isinf(self.upper) else f" <= {_num(self.upper)}"
            if lo and hi:
                text = f"{lo}{name}{hi}"
            elif lo:
                text = f"{name} {'>' if self.lower_open else '>='} {_num(self.lower)}"
            elif hi:
                text = f"{name}{hi}"
            else:
                text = f"{name} finite"
            if self.integer:
                text += ", a whole number"
        return f"{text} [{unit}]" if unit else text


class ParameterRangeError(ValueError):
    """A parameter value that is not finite or outside its range; ``name`` (of the value,
    e.g. "K" or "K + delta.K"), ``value`` and ``expected`` (the range as text) say which, ``key``
    the parameter to name in a file or on a command line (default ``name``)."""

    def __init__(self, name: str, value: float, expected: str, key: str | None = None):
        self.name, self.value, self.expected = name, value, expected
        self.key = key or name
        shown = repr(value)
        shown = shown[:-2] if isinstance(value, float) and shown.endswith(".0") else shown
        if isinstance(value, float) and not math.isfinite(value):
            text = f"{name} = {shown} is not a finite number (expected {expected})"
        else:
            text = f"{name} = {shown} is out of range: expected {expected}"
        super().__init__(text)


def check(name: str, value: float, rng: Range, unit: str = "") -> None:
    """ParameterRangeError unless ``value`` is a finite number in ``rng``."""
    if not rng.contains(value):
        raise ParameterRangeError(name, value, rng.expected(name, unit))
