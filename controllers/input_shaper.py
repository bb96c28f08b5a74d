"""Input shapers: the command convolved with a few impulses that cancel a flexible mode's
residual vibration (ZV, ZVD [singer_seering_1990]; EI [singhose_1994]), a symbolic unit.

For a mode of undamped frequency ω [rad/s] and damping ratio ζ, K = exp(−ζπ/√(1 − ζ²)),
T_d = 2π/(ω√(1 − ζ²)), the impulses (amplitudes normalised to sum 1) are at 0, T_d/2, T_d::

    ZV   1, K                                   ZVD  1, 2K, K²
    EI   (1 + V)/4, (1 − V)/2 · K, (1 + V)/4 · K²     (V = vtol, the tolerated vibration)

y(t) = Σ_i A_i u(t − t_i). The delays t_i are generally off the sample grid: u between two
samples is the straight line through them (linear interpolation of the sampled command), so
the impulse at t_i acts as two on the neighbouring samples — exact for piecewise linear
commands. The state is a shift register of the last ⌈t_N/Ts⌉ + 1 samples; the mode and Ts are
built in (structural), so the unit runs at its ``ts`` only and a new ω is a new (cached) build.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from controllers.compiled import SymbolicUnit
from cosim.core.params import Param
from cosim.core.registry import register
from cosim.library.portwise import PORTS, check_ports

KINDS = ("ZV", "ZVD", "EI")


def impulses(kind: str, omega: float, zeta: float, vtol: float):
    """(amplitudes, times [s]) of the shaper; amplitudes sum to 1."""
    root = math.sqrt(1.0 - zeta**2)
    K = math.exp(-zeta * math.pi / root)
    half = math.pi / (omega * root)
    raw = {"ZV": [1.0, K], "ZVD": [1.0, 2.0 * K, K**2],
           "EI": [(1.0 + vtol) / 4.0, (1.0 - vtol) / 2.0 * K, (1.0 + vtol) / 4.0 * K**2]}[kind]
    total = sum(raw)
    return [a / total for a in raw], [i * half for i in range(len(raw))]


@register("input_shaper", role="controller", params=(
    PORTS,
    Param("kind", "str", "ZVD", "shaper: ZV, ZVD or EI"),
    Param("omega", "float", 21.206, "undamped frequency ω of the mode shaped for", "rad/s",
          lower=0.0, lower_open=True),
    Param("zeta", "float", 0.02, "damping ratio ζ of that mode", lower=0.0, upper=0.99),
    Param("vtol", "float", 0.05, "EI: tolerated residual vibration V (fraction of a step's)",
          lower=0.0, upper=1.0),
    Param("ts", "float", 0.002, "sample period the delay line is built for", "s", lower=0.0,
          lower_open=True),
    Param("initial", "float", 0.0, "command before the first sample")))
class InputShaper(SymbolicUnit):
    """y_i(t) = Σ_j A_j u_i(t − t_j) for every port (e.g. a reference's r, r_d1, r_d2 shaped
    alike), with the ZV, ZVD or EI impulses (A_j, t_j) of ``kind`` for the mode ``omega``,
    ``zeta``; u between samples linearly interpolated. Feedthrough (A_0 u at t_0 = 0); the
    shaped command lags by t_N (T_d/2 for ZV, T_d for ZVD and EI). Runs at Ts = ``ts`` only."""

    structural = ("omega", "zeta", "vtol", "ts")

    def check(self, values: dict) -> None:
        check_ports(values["ports"])
        if values["kind"] not in KINDS:
            raise ValueError(f"kind must be one of {list(KINDS)}, got {values['kind']!r}")

    @property
    def impulses(self) -> tuple[list[float], list[float]]:
        """(amplitudes, times [s]) for the unit's parameter values."""
        v = self.values
        return impulses(v["kind"], v["omega"], v["zeta"], v["vtol"])

    def define(self, b) -> None:
        amplitudes, times = impulses(b.param("kind"), b.param("omega"), b.param("zeta"),
                                     b.param("vtol"))
        lags = np.asarray(times) / b.fixed_sample_period()
        weights = np.zeros(int(math.floor(lags[-1])) + 2)  # on u_k, u_{k−1}, …
        for a, lag in zip(amplitudes, lags):
            j = int(math.floor(lag))
            weights[j] += a * (1.0 - (lag - j))
            weights[j + 1] += a * (lag - j)
        used = [j for j in range(weights.size) if weights[j] != 0.0]
        for port in b.param("ports"):
            u = b.input(port, doc=f"{port}, the command")
            line = b.states(f"{port}.history", used[-1], b.param("initial"),
                            doc=f"{port} of the last {used[-1]} samples, most recent first")
            history = [u] + ca.vertsplit(line)
            b.output(port, sum(weights[j] * history[j] for j in used), doc=f"{port} shaped")
            b.update(line, ca.vertcat(*history[:-1]))
        b.law(f"impulses A = {[round(a, 6) for a in amplitudes]}, t = "
              f"{[round(t, 6) for t in times]} s, on the samples {used} (Ts = "
              f"{b.fixed_sample_period():g} s)")
