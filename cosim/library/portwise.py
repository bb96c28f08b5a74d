"""Helpers of the element-wise units (sensors, actuators): inputs and outputs share the names
``ports``, and a parameter is one number for every port or one per port."""

from __future__ import annotations

import numpy as np

from cosim.core.params import REQUIRED, Param

#: The ports of an element-wise unit, declared by every one.
PORTS = Param("ports", "strs", REQUIRED, "the signals it acts on (inputs and outputs share "
              "the names)", example=("u",))


def check_ports(ports) -> tuple[str, ...]:
    """``ports`` as a tuple of distinct non-empty names; ValueError otherwise."""
    if isinstance(ports, str) or not hasattr(ports, "__iter__"):
        raise ValueError(f"ports must be a list of port names, got {ports!r}")
    ports = tuple(ports)
    if not ports or not all(isinstance(p, str) and p for p in ports):
        raise ValueError(f"ports must name at least one signal, got {list(ports)!r}")
    if len(set(ports)) != len(ports):
        raise ValueError(f"ports must be distinct, got {list(ports)!r}")
    return ports


def per_port(name: str, value, n: int, allow_inf: bool = False) -> np.ndarray:
    """``value`` (a number or n numbers) as a float64 array of shape (n,); ValueError naming
    ``name`` if it has another length or holds NaN (or infinities, unless ``allow_inf``)."""
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number or {n} numbers, got {value!r}") from None
    if a.ndim == 0:
        a = np.full(n, float(a))
    if a.shape != (n,):
        raise ValueError(f"{name} needs one value or {n} values (one per port), got {value!r}")
    if np.isnan(a).any() or (not allow_inf and np.isinf(a).any()):
        kind = "non-NaN" if allow_inf else "finite"
        raise ValueError(f"{name} must be {kind}, got {value!r}")
    return a
