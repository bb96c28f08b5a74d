"""Cost of one evaluation of [hayta_thesis]'s Sugeno FLC (Table 6.1), library against compiled.

The system: inputs e, ė in [−1, 1], three triangles N, Z, P centred on −1, 0, 1 with half width
0.8 (MATLAB's FIS Editor default shapes scaled to [−1, 1]), nine rules of Table 6.1, product
AND, constant consequents NB −1, NS −0.8, Z 0, PS 0.8, PB 1, weighted average (wtaver). Each
way of evaluating it gets the same ``--points`` random input pairs; every result is checked
against a plain-Python transcription (max |difference| printed, must be ≤ 1e-12), then timed
per evaluation (best of ``--repeat`` passes over the points). Ratios are against simpful,
measured in the same run. Ways:

* simpful 2.12 (``FuzzySystem(operators=["AND_PRODUCT"])``, ``Sugeno_inference``): the library
  that evaluates a zero-order Sugeno system as defined.
* scikit-fuzzy 0.5: its ``trimf`` for the memberships + numpy weighted average (skfuzzy's
  ``control`` API is Mamdani only: centroid of max-aggregated output sets; timed as well, with
  singleton-like output triangles, and its disagreement with wtaver printed).
* plain Python (``math``), numpy (scalar arrays).
* CasADi: the SX expression as a ``casadi.Function`` called from Python (its virtual machine),
  and as generated C (``Function.generate``, gcc -O2) called through ctypes from Python, and
  called in a C loop timed in C (the cost inside a compiled controller or FMU).

    .venv/bin/python tools/bench/fuzzy_eval.py [--points 2000] [--repeat 5] [--skip-skfuzzy-control]

simpful and scikit-fuzzy are not project dependencies: ``pip install simpful scikit-fuzzy
networkx`` into the environment that runs this.
"""

from __future__ import annotations

import argparse
import contextlib
import ctypes
import io
import math
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

CENTRES = (-1.0, 0.0, 1.0)
HALF_WIDTH = 0.8
TERMS = ("N", "Z", "P")
# Table 6.1: RULES[i][j] for ė = TERMS[i], e = TERMS[j]
RULES = (("NB", "NS", "Z"), ("NS", "Z", "PS"), ("Z", "PS", "PB"))
OUTPUT = {"NB": -1.0, "NS": -0.8, "Z": 0.0, "PS": 0.8, "PB": 1.0}


def triangle(c: float) -> tuple[float, float, float]:
    return (c - HALF_WIDTH, c, c + HALF_WIDTH)


def plain_python(e: float, de: float) -> float:
    """The transcription every other way is checked against."""
    e, de = min(1.0, max(-1.0, e)), min(1.0, max(-1.0, de))
    mu_e = [max(0.0, 1.0 - abs(e - c) / HALF_WIDTH) for c in CENTRES]
    mu_de = [max(0.0, 1.0 - abs(de - c) / HALF_WIDTH) for c in CENTRES]
    num = den = 0.0
    for i in range(3):
        for j in range(3):
            w = mu_de[i] * mu_e[j]
            num += w * OUTPUT[RULES[i][j]]
            den += w
    return num / den


def numpy_way():
    centres, table = np.array(CENTRES), np.array([[OUTPUT[r] for r in row] for row in RULES])

    def f(e: float, de: float) -> float:
        x = np.clip(np.array([de, e]), -1.0, 1.0)
        mu = np.maximum(0.0, 1.0 - np.abs(x[:, None] - centres) / HALF_WIDTH)
        w = np.outer(mu[0], mu[1])
        return float((w * table).sum() / w.sum())
    return f


def simpful_way():
    import simpful as sf
    fs = sf.FuzzySystem(operators=["AND_PRODUCT"], show_banner=False, verbose=False)
    for var in ("e", "de"):
        sets = [sf.TriangleFuzzySet(*triangle(c), term=t) for c, t in zip(CENTRES, TERMS)]
        fs.add_linguistic_variable(var, sf.LinguisticVariable(sets, universe_of_discourse=[-1, 1]))
    with contextlib.redirect_stdout(io.StringIO()):   # prints "Detected Sugeno model type"
        for name, value in OUTPUT.items():
            fs.set_crisp_output_value(name, value, verbose=False)
    fs.add_rules([f"IF (e IS {TERMS[j]}) AND (de IS {TERMS[i]}) THEN (u IS {RULES[i][j]})"
                  for i in range(3) for j in range(3)], verbose=False)

    def f(e: float, de: float) -> float:
        fs.set_variable("e", min(1.0, max(-1.0, e)), verbose=False)
        fs.set_variable("de", min(1.0, max(-1.0, de)), verbose=False)
        return fs.Sugeno_inference(["u"], ignore_warnings=True)["u"]
    return f


def skfuzzy_membership_way():
    import skfuzzy as fuzz
    params = [np.array(triangle(c)) for c in CENTRES]
    table = np.array([[OUTPUT[r] for r in row] for row in RULES])

    def f(e: float, de: float) -> float:
        xe = np.array([min(1.0, max(-1.0, e))])
        xd = np.array([min(1.0, max(-1.0, de))])
        mu_e = np.array([fuzz.trimf(xe, p)[0] for p in params])
        mu_de = np.array([fuzz.trimf(xd, p)[0] for p in params])
        w = np.outer(mu_de, mu_e)
        return float((w * table).sum() / w.sum())
    return f


def skfuzzy_control_way():
    """The same rules in skfuzzy.control (Mamdani: min AND, max aggregation, centroid)."""
    import skfuzzy as fuzz
    from skfuzzy import control as ctrl
    grid = np.linspace(-1.8, 1.8, 361)
    e, de = ctrl.Antecedent(grid, "e"), ctrl.Antecedent(grid, "de")
    u = ctrl.Consequent(np.linspace(-1.02, 1.02, 103), "u")
    for var in (e, de):
        for c, t in zip(CENTRES, TERMS):
            var[t] = fuzz.trimf(var.universe, triangle(c))
    for name, value in OUTPUT.items():              # narrow triangles stand in for singletons
        u[name] = fuzz.trimf(u.universe, [value - 0.02, value, value + 0.02])
    rules = [ctrl.Rule(e[TERMS[j]] & de[TERMS[i]], u[RULES[i][j]])
             for i in range(3) for j in range(3)]
    sim = ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules))

    def f(x: float, y: float) -> float:
        sim.input["e"], sim.input["de"] = x, y
        sim.compute()
        return float(sim.output["u"])
    return f


def casadi_expression():
    import casadi as ca
    e, de = ca.SX.sym("e"), ca.SX.sym("de")

    def mu(x):
        xc = ca.fmin(1.0, ca.fmax(-1.0, x))
        return [ca.fmax(0.0, 1.0 - ca.fabs(xc - c) / HALF_WIDTH) for c in CENTRES]
    mu_e, mu_de = mu(e), mu(de)
    num = den = 0
    for i in range(3):
        for j in range(3):
            w = mu_de[i] * mu_e[j]
            num, den = num + w * OUTPUT[RULES[i][j]], den + w
    return ca.Function("flc", [e, de], [num / den])


def casadi_vm_way(fn):
    def f(e: float, de: float) -> float:
        return float(fn(e, de))
    return f


HARNESS = r"""
#include <time.h>
#include "flc.h"
double flc_loop(const double *e, const double *de, double *out, int n, int reps) {
    const double *arg[2]; double *res[1]; casadi_int iw[1]; double w[64];
    struct timespec t0, t1; double best = 1e300;
    for (int r = 0; r < reps; r++) {
        clock_gettime(CLOCK_MONOTONIC, &t0);
        for (int k = 0; k < n; k++) {
            arg[0] = e + k; arg[1] = de + k; res[0] = out + k;
            flc(arg, res, iw, w, 0);
        }
        clock_gettime(CLOCK_MONOTONIC, &t1);
        double s = (t1.tv_sec - t0.tv_sec) + 1e-9 * (t1.tv_nsec - t0.tv_nsec);
        if (s < best) best = s;
    }
    return best;
}
"""


def compiled(fn, workdir: Path):
    """gcc the generated C of ``fn`` plus a timing loop; returns the ctypes library."""
    import casadi as ca
    gen = ca.CodeGenerator("flc.c", {"with_header": True, "casadi_int": "long long"})
    gen.add(fn)
    gen.generate(f"{workdir}/")
    (workdir / "loop.c").write_text(HARNESS)
    lib = workdir / "libflc.so"
    subprocess.run(["gcc", "-O2", "-fPIC", "-shared", "-std=c99", "-D_POSIX_C_SOURCE=199309L",
                    "-o", str(lib), str(workdir / "flc.c"), str(workdir / "loop.c")], check=True,
                   cwd=workdir)
    so = ctypes.CDLL(str(lib))
    so.flc_loop.restype = ctypes.c_double
    assert fn.sz_w() <= 64 and fn.sz_iw() <= 1, "harness buffers too small"
    return so


def ctypes_way(so):
    dbl_p = ctypes.POINTER(ctypes.c_double)
    e_in, de_in, out = ctypes.c_double(), ctypes.c_double(), ctypes.c_double()
    arg = (dbl_p * 2)(ctypes.pointer(e_in), ctypes.pointer(de_in))
    res = (dbl_p * 1)(ctypes.pointer(out))
    iw, w = (ctypes.c_longlong * 1)(), (ctypes.c_double * 64)()
    call = so.flc

    def f(e: float, de: float) -> float:
        e_in.value, de_in.value = e, de
        call(arg, res, iw, w, 0)
        return out.value
    return f


def time_per_eval(f, pts, repeat: int) -> float:
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        for e, de in pts:
            f(e, de)
        best = min(best, time.perf_counter() - t0)
    return best / len(pts)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=2000, help="input pairs per pass")
    ap.add_argument("--repeat", type=int, default=5, help="best of N passes")
    ap.add_argument("--skip-skfuzzy-control", action="store_true",
                    help="leave out skfuzzy.control (slow, and a different inference)")
    args = ap.parse_args()
    rng = np.random.default_rng(2013)
    pts = [tuple(p) for p in rng.uniform(-1.0, 1.0, (args.points, 2))]
    reference = np.array([plain_python(e, de) for e, de in pts])
    fn = casadi_expression()
    with tempfile.TemporaryDirectory() as tmp:
        so = compiled(fn, Path(tmp))
        ways = {"simpful (Sugeno, AND_PRODUCT)": simpful_way(),
                "scikit-fuzzy trimf + numpy wtaver": skfuzzy_membership_way(),
                "plain Python (math)": plain_python,
                "numpy (scalar arrays)": numpy_way(),
                "CasADi Function (VM, from Python)": casadi_vm_way(fn),
                "CasADi generated C via ctypes": ctypes_way(so)}
        rows = []
        for name, f in ways.items():
            got = np.array([f(e, de) for e, de in pts])
            diff = float(np.abs(got - reference).max())
            assert diff <= 1e-12, f"{name} disagrees with the transcription by {diff:.3e}"
            rows.append((name, time_per_eval(f, pts, args.repeat), diff))
        e_arr = np.ascontiguousarray([p[0] for p in pts])
        de_arr = np.ascontiguousarray([p[1] for p in pts])
        out = np.empty(len(pts))
        as_p = (lambda a: a.ctypes.data_as(ctypes.POINTER(ctypes.c_double)))
        reps = max(args.repeat, 50)
        best = so.flc_loop(as_p(e_arr), as_p(de_arr), as_p(out), len(pts), reps)
        diff = float(np.abs(out - reference).max())
        assert diff <= 1e-12
        rows.append(("CasADi generated C, loop in C", best / len(pts), diff))
        if not args.skip_skfuzzy_control:
            f = skfuzzy_control_way()
            sub = pts[: max(50, len(pts) // 20)]
            got = np.array([f(e, de) for e, de in sub])
            diff = float(np.abs(got - reference[: len(sub)]).max())
            rows.append(("scikit-fuzzy control (Mamdani; not wtaver)",
                         time_per_eval(f, sub, 1), diff))
    base = rows[0][1]
    print(f"[hayta_thesis] Table 6.1 FLC, {len(pts)} input pairs, best of {args.repeat}")
    print(f"{'way':46s} {'µs/eval':>10s} {'vs simpful':>11s} {'max |diff|':>11s}")
    for name, sec, diff in rows:
        print(f"{name:46s} {1e6 * sec:10.3f} {base / sec:10.1f}× {diff:11.2e}")
    print("budget at 500 Hz: 2000 µs per step real time; 20 µs per step for ≥ 100× real time "
          "(two FLC evaluations per fuzzy_pi step)")


if __name__ == "__main__":
    main()
