"""[pena_sfanfis] EDA-MAGO online (Algorithm 1 in the loop): a Python unit that runs the ask/tell
core :class:`cosim.analysis.eda_mago.EdaMago` while the loop runs and writes eq. (25)'s genes
x_I = [ρ1, ρ2, θ1, σ1, θ2, σ2] into the compiled SF-ANFIS (``gene_inputs = true``).
docs/controllers/eda_mago.md ("Online").

Each candidate is applied for one window of ``window`` samples (nd); its objective is the
window's Σ_k (e1,k² + e2,k²), e_l = SP_l − q_l, which ranks as eq. (26)'s fitness
f = kou / Σe² does; at the window's end it is told to the core and the next candidate is asked
(the initial population first, then one steady-state iteration per window). An optimizer
cannot be an expression of state and inputs, hence a Python unit; per step it only adds two
squares.
"""

from __future__ import annotations

import numpy as np

from cosim.analysis.eda_mago import OPERATORS, EdaMago
from cosim.core.params import Param
from cosim.core.registry import register
from cosim.core.unit import Unit
from cosim.library.randomness import SEED, fresh_seed

#: eq. (25)'s genes, in its order; output ports of the same names
GENES = ("rho1", "rho2", "theta1", "sigma1", "theta2", "sigma2")
GENE_UNITS = ("A^2/rad", "A^2/rad", "1/s", "rad/s^0.5", "1/s", "rad/s^0.5")


@register("eda_mago_online", role="other", params=(
    Param("lower", "floats", (0.0045, 0.045, 0.0, 0.0, 0.0, 0.0),
          "lower bounds of [rho1, rho2, theta1, sigma1, theta2, sigma2] (eq. 25 order)"),
    Param("upper", "floats", (0.018, 0.18, 1.0, 0.1, 1.0, 0.1),
          "upper bounds of the six genes"),
    Param("window", "int", 500, "samples nd per candidate (eq. 26's window)", lower=1),
    Param("population", "int", 10, "individuals n_i", lower=2),
    Param("emergent", "str", "table4", "emergent operator (cosim.analysis.eda_mago)",
          choices=OPERATORS),
    SEED))
class EdaMagoOnline(Unit):
    """Online EDA-MAGO over eq. (25)'s genes. Inputs ``sp1, q1, sp2, q2`` [rad]; outputs the
    six genes (held for a window) and ``window_sse`` [rad²], the last finished window's Σe²."""

    inputs = ("sp1", "q1", "sp2", "q2")
    outputs = GENES + ("window_sse",)
    output_units = GENE_UNITS + ("rad2",)
    feedthrough = False

    def __init__(self, name: str, **values):
        super().__init__(name)
        self.values = values
        if len(values["lower"]) != len(GENES) or len(values["upper"]) != len(GENES):
            raise ValueError(f"lower and upper need {len(GENES)} values each ({list(GENES)})")
        if any(lo > hi for lo, hi in zip(values["lower"], values["upper"])):
            raise ValueError("lower must not exceed upper, gene by gene")
        self.seed = values["seed"] if values["seed"] is not None else fresh_seed()
        self.y = np.zeros(len(self.outputs))
        self.reset(0.0, 0.0)

    def reset(self, t0: float, dt: float) -> None:
        v = self.values
        self.core = EdaMago(list(zip(v["lower"], v["upper"])), v["population"], v["emergent"],
                            self.seed)
        self.candidate = self.core.ask()
        self.y[:len(GENES)] = self.candidate
        self.y[-1] = 0.0
        self.sse, self.count = 0.0, 0
        self.window = int(v["window"])  # read once, not per step

    def output(self, t: float, u: np.ndarray) -> np.ndarray:
        return self.y

    def advance(self, t: float, dt: float, u: np.ndarray) -> None:
        e1, e2 = u[0] - u[1], u[2] - u[3]
        self.sse += e1 * e1 + e2 * e2
        self.count += 1
        if self.count == self.window:
            self.core.tell(self.candidate, self.sse)
            self.candidate = self.core.ask()
            self.y[:len(GENES)] = self.candidate
            self.y[-1] = self.sse
            self.sse, self.count = 0.0, 0

    def describe(self) -> dict:
        return {**self.values, "seed": self.seed}
