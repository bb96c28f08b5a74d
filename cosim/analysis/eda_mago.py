"""EDA-MAGO: the estimation-of-distribution optimizer of [pena_sfanfis] (eq. 25–30, Algorithm 1,
Table 4) after the Multi-dynamics Algorithm for Global Optimisation (MAGO), as an ask/tell core
(:class:`EdaMago`) and as the ``eda_mago`` method of ``cosim.optimize``
(docs/controllers/eda_mago.md).

Population of n individuals uniform in the bounds (the document's second statement); then
steady-state iterations, each applying one operator drawn with probability ½:

* **emergent** (eq. 27–28): ``emergent = "table4"`` (default) the operation that reproduces
  Table 4's new individual, x_new = x_B + r (x_B − x_o), x_B the best, x_o another member drawn
  uniformly, r the Pearson correlation between the two individuals' genes (0 when either is
  constant); ``"mago"`` eq. (27)–(28) literally, x_new = x_B + F (x_B − x_m), x_m the population
  mean, F = S/‖S‖_F the normalised gene covariance matrix;
* **crowd** (eq. 29–30): x_new uniform in x_m ± √diag(S), clipped to the bounds;

and the new individual replaces the worst when it is better (Algorithm 1 step 11: keep the
best, remove the worst). Fitness: the document maximises eq. (26) f = kou / Σe²; here the
optimizer minimises an objective (Σe² itself, or any quantity), which ranks the same.
"""

from __future__ import annotations

import numpy as np

from cosim.analysis.optimize import MethodResult, Problem, register_method
from cosim.core.params import Param

OPERATORS = ("table4", "mago")


def pearson(a: np.ndarray, b: np.ndarray) -> float:
    """Correlation of two individuals over their genes (0 when either has no spread)."""
    da, db = a - a.mean(), b - b.mean()
    den = np.sqrt(np.dot(da, da) * np.dot(db, db))
    return 0.0 if den == 0 else float(np.dot(da, db) / den)


def emergent_table4(best: np.ndarray, other: np.ndarray) -> np.ndarray:
    """x_B + r(x_B, x_o)(x_B − x_o): Table 4's I_{1,2} from I1, I2 (tests)."""
    return best + pearson(best, other) * (best - other)


class EdaMago:
    """Ask/tell EDA-MAGO minimising over box ``bounds`` (d pairs). :meth:`ask` gives the next
    candidate (the initial population first), :meth:`tell` its objective."""

    def __init__(self, bounds, population: int = 10, emergent: str = "table4",
                 seed: int = 0):
        if emergent not in OPERATORS:
            raise ValueError(f"emergent must be one of {list(OPERATORS)}, got {emergent!r}")
        if population < 2:
            raise ValueError(f"population must be at least 2, got {population!r}")
        self.lo, self.hi = (np.array(v, dtype=float) for v in zip(*bounds))
        self.rng = np.random.default_rng(seed)
        self.emergent = emergent
        self.size = population
        self.X = np.empty((0, self.lo.size))
        self.f = np.empty(0)
        self._initial = list(self.rng.uniform(self.lo, self.hi, (population, self.lo.size)))

    @property
    def best(self) -> tuple[np.ndarray, float]:
        i = int(np.argmin(self.f))
        return self.X[i].copy(), float(self.f[i])

    def ask(self) -> np.ndarray:
        """The next individual to evaluate (the initial population first, one each)."""
        if self._initial:
            return self._initial.pop(0)
        mean = self.X.mean(axis=0)
        if self.rng.random() < 0.5:
            best = self.X[int(np.argmin(self.f))]
            if self.emergent == "table4":
                others = [i for i in range(len(self.f)) if i != int(np.argmin(self.f))]
                x = emergent_table4(best, self.X[self.rng.choice(others)])
            else:
                S = np.cov(self.X, rowvar=False)
                norm = np.linalg.norm(S)
                F = S / norm if norm > 0 else np.zeros_like(S)
                x = best + F @ (best - mean)
        else:
            spread = np.sqrt(np.var(self.X, axis=0, ddof=1))
            x = self.rng.uniform(mean - spread, mean + spread)
        return np.clip(x, self.lo, self.hi)

    def tell(self, x, value: float) -> None:
        """Record the objective of ``x``: part of the initial population, or a replacement of
        the worst member when better (steady state)."""
        x, value = np.asarray(x, dtype=float), float(value)
        if len(self.f) < self.size:
            self.X = np.vstack([self.X, x])
            self.f = np.append(self.f, value)
            return
        worst = int(np.argmax(self.f))
        if value < self.f[worst]:
            self.X[worst], self.f[worst] = x, value


@register_method("eda_mago", params=(
    Param("population", "int", 10, "individuals n_i", lower=2),
    Param("iterations", "int", 10, "outer iterations, each of `inner` new individuals",
          lower=1),
    Param("inner", "int", 10, "inner iterations of Algorithm 1 per outer iteration (stated 10)",
          lower=1),
    Param("emergent", "str", "table4", "emergent operator: Table 4's correlation form or "
          "eq. (27)-(28) literally", choices=OPERATORS)))
def eda_mago(problem: Problem, options: dict, seed: int) -> MethodResult:
    """EDA-MAGO of [pena_sfanfis]: the initial population in one parallel batch, then one run per
    inner iteration (a steady-state algorithm)."""
    core = EdaMago(problem.bounds, options["population"], options["emergent"], seed)
    X = np.array([core.ask() for _ in range(core.size)])
    for x, value in zip(X, problem.evaluate(X)):
        core.tell(x, value)
    for _ in range(options["iterations"] * options["inner"]):
        x = core.ask()
        core.tell(x, problem.evaluate_one(x))
    x, f = core.best
    return MethodResult(x, f, f"{options['iterations']} x {options['inner']} iterations",
                        options["iterations"])
