"""Sensor models between a plant output and a controller: Gaussian noise, encoder quantization,
a delay of k samples; symbolic units (controllers.symbolic).

Each acts element-wise on its ``ports`` (inputs and outputs share the names; their FMUs name
the inputs ``in.<port>``); parameters are one number for all ports or one per port.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from controllers.compiled import SymbolicUnit
from cosim.core.params import Param
from cosim.core.registry import register
from cosim.library.portwise import PORTS, check_ports, per_port
from cosim.library.randomness import SEED


@register("gaussian_noise", role="sensor", params=(
    PORTS,
    Param("std", "float_or_floats", 0.0, "standard deviation per sample (one or one per port)",
          lower=0.0),
    Param("bias", "float_or_floats", 0.0, "constant bias (one or one per port)"),
    SEED))
class GaussianNoise(SymbolicUnit):
    """y_i(t_k) = u_i(t_k) + bias_i + std_i·n_ik, n_ik ~ N(0, 1) independent per port and
    sample (white noise of variance std² at the sample rate). Seeded (cosim.library.randomness): the
    noise of sample k is drawn when the unit steps to k, so it does not depend on how often
    ``output`` is called."""

    def check(self, values: dict) -> None:
        check_ports(values["ports"])

    def define(self, b) -> None:
        ports = b.param("ports")
        std, bias = b.param("std", per=ports), b.param("bias", per=ports)
        for i, port in enumerate(ports):
            u = b.input(port, doc=f"measured {port}")
            n = b.normal(port, f"noise of {port}")
            b.output(port, u + bias[i] + std[i] * n, doc=f"{port} with noise")


@register("encoder", role="sensor", params=(
    PORTS,
    Param("counts", "float_or_floats", 4096, "counts per revolution (one or one per port)",
          lower=1.0),
    Param("offset", "float_or_floats", 0.0, "offset in counts: 0 truncates, 0.5 rounds")))
class Encoder(SymbolicUnit):
    """Incremental encoder of ``counts`` N counts per revolution on angles [rad]: resolution
    q = 2π/N and y_i = q·floor(u_i/q + offset_i) — the count is the number of whole increments
    passed, so the error u − y lies in [0, q) (mean q/2) for offset 0; offset 0.5 rounds to the
    nearest count instead (error in [−q/2, q/2)). ``counts`` per port or one for all."""

    def check(self, values: dict) -> None:
        counts = per_port("counts", values["counts"], len(check_ports(values["ports"])))
        if np.any(counts != np.round(counts)):
            raise ValueError(f"counts must be whole numbers per revolution, got "
                             f"{values['counts']!r}")

    @property
    def resolution(self) -> np.ndarray:
        """q = 2π/N per port [rad per count]."""
        return 2.0 * math.pi / per_port("counts", self.values["counts"],
                                         len(self.values["ports"]))

    def define(self, b) -> None:
        ports = b.param("ports")
        counts, offset = b.param("counts", per=ports), b.param("offset", per=ports)
        for i, port in enumerate(ports):
            q = 2.0 * math.pi / counts[i]
            u = b.input(port, "rad", f"angle {port}")
            b.output(port, q * ca.floor(u / q + offset[i]), "rad", f"{port} quantized")


@register("delay", role="sensor", params=(
    PORTS,
    Param("steps", "int", 1, "delay in samples", lower=0),
    Param("initial", "float_or_floats", 0.0, "output during the first samples")))
class Delay(SymbolicUnit):
    """Transport delay of ``steps`` k samples: y(t_j) = u(t_{j−k}), and ``initial`` (one number
    or one per port) for the first k samples. A sample is the unit's period (communication
    step × period). k = 0 passes the input through (feedthrough); k ≥ 1 has no direct
    feedthrough, so a delay breaks an algebraic loop. The state is a shift register of the
    last k inputs per port."""

    def check(self, values: dict) -> None:
        check_ports(values["ports"])

    def define(self, b) -> None:
        ports, k = b.param("ports"), b.param("steps")
        initial = b.param("initial", per=ports)
        for i, port in enumerate(ports):
            u = b.input(port, doc=f"{port} now")
            if k == 0:
                b.output(port, u, doc=f"{port} (no delay)")
                continue
            line = b.states(f"{port}.line", k, [initial[i]] * k,
                            doc=f"{port} of the last {k} samples, oldest first")
            b.output(port, line[0], doc=f"{port} {k} samples ago")
            b.update(line, ca.vertcat(*ca.vertsplit(line)[1:], u))
