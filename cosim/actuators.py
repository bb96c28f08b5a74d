"""Actuator models: memoryless maps from a commanded to an applied signal."""

from __future__ import annotations

import math

import numpy as np

from cosim.unit import Unit


class Saturation(Unit):
    """y_i = clip(u_i, lower_i, upper_i) for the ``ports`` (names); inputs and outputs share
    the names. ``lower``/``upper`` are one number for all ports or one per port."""

    feedthrough = True

    def __init__(self, name: str, ports: list[str], lower, upper):
        super().__init__(name)
        if not ports:
            raise ValueError("ports must name at least one signal")
        self.inputs = self.outputs = tuple(ports)
        n = len(ports)
        lo = np.broadcast_to(np.asarray(lower, float), (n,)).copy() if np.ndim(lower) == 0 \
            else np.asarray(lower, float)
        hi = np.broadcast_to(np.asarray(upper, float), (n,)).copy() if np.ndim(upper) == 0 \
            else np.asarray(upper, float)
        if lo.shape != (n,) or hi.shape != (n,):
            raise ValueError(f"lower and upper need one value or {n} values, got {lower!r}, "
                             f"{upper!r}")
        if np.any(np.isnan(lo)) or np.any(np.isnan(hi)) or not np.all(lo < hi):
            raise ValueError(f"need lower < upper for every port, got {lower!r}, {upper!r}")
        self.lower, self.upper = lo, hi
        self.y = np.zeros(n)

    def output(self, t: float, u: np.ndarray) -> np.ndarray:
        np.clip(u, self.lower, self.upper, out=self.y)
        return self.y

    def describe(self) -> dict:
        def finite(v):
            return [x if math.isfinite(x) else None for x in v.tolist()]
        return {"type": "Saturation", "ports": list(self.inputs), "lower": finite(self.lower),
                "upper": finite(self.upper)}
