"""The eda_mago method as built (cosim.analysis.eda_mago): its emergent operator reproduces
[pena_sfanfis] Table 4's new individual, and the ask/tell core and the registered method minimise
a known function (closed-form minimum) deterministically for a seed."""

import numpy as np
import pytest

from cosim.analysis.eda_mago import EdaMago, eda_mago, emergent_table4, pearson
from cosim.analysis.optimize import Problem, methods
from test_pena_sfanfis_eda import F_PRINTED, HALF_DIGIT, I1, I2, I12


def test_emergent_operator_gives_table4_with_the_printed_correlation():
    assert pearson(I2, I1) == pytest.approx(F_PRINTED, abs=1e-4)
    err = np.abs(emergent_table4(I2, I1) - I12)
    assert np.all(np.delete(err, 1) <= 2 * HALF_DIGIT + 2e-5)  # ρ2: the misprint, 1e-3


def _sphere(x):
    return float(np.sum((np.asarray(x) - 0.3) ** 2))


@pytest.mark.parametrize("emergent", ["table4", "mago"])
def test_ask_tell_core_approaches_the_minimum(emergent):
    core = EdaMago([(-1.0, 1.0)] * 3, population=10, emergent=emergent, seed=2)
    start = None
    for _ in range(400):
        x = core.ask()
        core.tell(x, _sphere(x))
        if start is None and len(core.f) == core.size:
            start = core.best[1]
    assert core.best[1] < 0.25 * start


def test_registered_method_is_deterministic_and_finds_the_minimum():
    assert "eda_mago" in methods()

    def run_batch(sets):
        return [{"status": "completed", "f": _sphere(list(s.values()))} for s in sets]

    results = []
    for _ in range(2):
        problem = Problem(list("abcd"), [(-1.0, 1.0)] * 4, run_batch, "f")
        results.append(eda_mago(problem, {"population": 10, "iterations": 10, "inner": 10,
                                          "emergent": "table4"}, seed=7))
    assert results[0].fun == results[1].fun and np.array_equal(results[0].x, results[1].x)
    assert results[0].fun < 0.05  # a uniform draw: E f = 4 (1/3 + 0.09) = 1.69
