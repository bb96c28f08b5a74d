"""Code generation: the generated model.c, compiled by gcc with a small C driver, holds the
variable table in the value-reference order of the model and of runtime/fcs_model.h, and its
CasADi functions evaluate the flexible joint's equations as derived by hand."""

import math
import subprocess
import sys

import numpy as np
import pytest

from fmu_src.export import codegen
from fmu_src.export.build import RUNTIME_DIR, exported_model
from fmu_src.plants import load_plant

DRIVER = r"""
#include <stdio.h>
#include <stdlib.h>
#include "fcs_model.h"

static void eval(const FcsFunction *f, const double **arg, double *res) {
    fcs_int n_arg, n_res, n_iw, n_w;
    f->work(&n_arg, &n_res, &n_iw, &n_w);
    const double **args = calloc(n_arg + 1, sizeof *args);
    double **ress = calloc(n_res + 1, sizeof *ress);
    fcs_int *iw = calloc(n_iw + 1, sizeof *iw);
    double *w = calloc(n_w + 1, sizeof *w);
    for (int i = 0; i < 3; i++) args[i] = arg[i];
    ress[0] = res;
    if (f->eval(args, ress, iw, w, 0)) { fprintf(stderr, "eval failed\n"); exit(1); }
    free(args); free(ress); free(iw); free(w);
}

int main(int argc, char **argv) {
    const FcsModel *m = &fcs_model;
    printf("model %s %s %d %d %d %d %d %d %d\n", m->identifier, m->token, m->nx, m->nq, m->np,
           m->nu, m->ny, m->nlim, m->n_vars);
    printf("layout %d %d %d %d %d\n", FCS_P_END(m), FCS_IN_BEGIN(m), FCS_OUT_BEGIN(m),
           FCS_X_BEGIN(m), FCS_DX_BEGIN(m));
    for (int vr = 0; vr < m->n_vars; vr++) {
        const FcsVariable *v = &m->variables[vr];
        printf("var %d %s %d %d %.17g %.17g %.17g %d %d %d %s\n", vr, v->name,
               (int)v->causality, (int)v->variability, v->start, v->lower, v->upper, v->integer,
               v->deviation_of, v->deviation, v->expected);
    }
    for (int i = 0; i < m->nlim; i++)
        printf("limit %d %d %s\n", i, m->limit_info[i].is_error, m->limit_info[i].what);
    /* argv: nx state values, then nu input values; p = the table's start values */
    double x[64], u[64], p[64], xdot[64], y[128];
    for (int i = 0; i < m->nx; i++) x[i] = atof(argv[1 + i]);
    for (int i = 0; i < m->nu; i++) u[i] = atof(argv[1 + m->nx + i]);
    for (int i = 0; i < m->np; i++) p[i] = m->variables[FCS_P_BEGIN + i].start;
    const double *arg[3] = {x, u, p};
    eval(&m->rhs, arg, xdot);
    eval(&m->outputs, arg, y);
    printf("rhs");
    for (int i = 0; i < m->nx; i++) printf(" %.17g", xdot[i]);
    printf("\noutputs");
    for (int i = 0; i < m->ny; i++) printf(" %.17g", y[i]);
    printf("\n");
    return argc < 1;
}
"""

# FcsCausality and FcsVariability in runtime/fcs_model.h
INDEPENDENT, PARAMETER, INPUT, OUTPUT, LOCAL = range(5)
FIXED, TUNABLE, CONTINUOUS = range(3)

X = [0.3, -0.2, 0.5, 1.1]          # q, qm, q', qm' [rad, rad, rad/s, rad/s]
U = [2.0, 0.1, -0.3]               # u, delta1, delta2 [N.m]


@pytest.fixture(scope="module")
def model():
    return exported_model(load_plant("flexible_joint"))


@pytest.fixture(scope="module")
def table(model, tmp_path_factory):
    """The driver's output, parsed: model line, layout line, variables, limits, rhs, outputs."""
    folder = tmp_path_factory.mktemp("codegen")
    sources = codegen.generate(model, folder, token="{test-token}")
    assert [s.name for s in sources] == ["plant_casadi.c", "model.c"]
    (folder / "driver.c").write_text(DRIVER)
    exe = folder / "driver"
    subprocess.run(["gcc", "-std=c99", "-Wall", "-Werror", "-Wno-unused-parameter",
                    f"-I{RUNTIME_DIR}", f"-I{folder}", str(folder / "driver.c"),
                    *map(str, sources), "-o", str(exe), "-lm"], check=True,
                   capture_output=True, text=True)
    out = subprocess.run([str(exe), *map(str, X + U)], check=True, capture_output=True,
                         text=True).stdout
    parsed = {"var": [], "limit": []}
    for line in out.splitlines():
        kind, *fields = (line.split(maxsplit=3) if line.startswith("limit") else
                         line.split(maxsplit=11) if line.startswith("var") else line.split())
        if kind in ("var", "limit"):
            parsed[kind].append(fields)
        else:
            parsed[kind] = fields
    return parsed


def test_table_is_in_the_value_reference_order_of_the_model(model, table):
    names = [v[1] for v in table["var"]]
    assert [int(v[0]) for v in table["var"]] == list(range(len(names)))
    expected = (["time"] + [p.name for p in model.parameters]
                + ["solver.step", "solver.method", "strict", "solver.tolerance"]
                + ["u", "delta1", "delta2"] + [o.signal.name for o in model.outputs]
                + [f"state.{s}" for s in ("q", "qm", "q_dot", "qm_dot")]
                + [f"der(state.{s})" for s in ("q", "qm", "q_dot", "qm_dot")])
    assert names == expected
    identifier, token, nx, nq, np_, nu, ny, nlim, n_vars = table["model"]
    assert (identifier, token) == ("flexible_joint", "{test-token}")
    assert (int(nx), int(nq), int(np_), int(nu), int(ny), int(nlim), int(n_vars)) == (
        4, 2, len(model.parameters), 3, len(model.outputs), len(model.limits), len(names))
    # fcs_model.h's macros point at the first parameter after p, input, output, state, derivative
    p_end, in_begin, out_begin, x_begin, dx_begin = map(int, table["layout"])
    assert names[p_end] == "solver.step" and names[in_begin] == "u"
    assert names[out_begin] == "q" and names[x_begin] == "state.q"
    assert names[dx_begin] == "der(state.q)" and dx_begin + 4 == len(names)


def test_causality_variability_starts_and_bounds(model, table):
    """Bounds are inclusive, as FMI's min/max: "> 0" is the smallest positive normal double."""
    vr = {v[1]: int(v[0]) for v in table["var"]}
    rows = {v[1]: (int(v[2]), int(v[3]), float(v[4]), float(v[5]), float(v[6]), int(v[7]),
                   int(v[8]), int(v[9]), v[10]) for v in table["var"]}
    tiny = sys.float_info.min
    assert rows["time"][:2] == (INDEPENDENT, CONTINUOUS)
    # flexible_joint: I = J = 1 kg.m2 (> 0), MgL = 5 N.m (>= 0), K = 40 N.m/rad (> 0); a
    # deviation delta.P points at P and P at it
    assert rows["I"] == (PARAMETER, TUNABLE, 1.0, tiny, math.inf, 0, 0, vr["delta.I"],
                         "I > 0 [kg.m2]")
    assert rows["MgL"] == (PARAMETER, TUNABLE, 5.0, 0.0, math.inf, 0, 0, vr["delta.MgL"],
                           "MgL >= 0 [N.m]")
    assert rows["K"] == (PARAMETER, TUNABLE, 40.0, tiny, math.inf, 0, 0, vr["delta.K"],
                         "K > 0 [N.m/rad]")
    assert rows["delta.K"] == (PARAMETER, TUNABLE, 0.0, -math.inf, math.inf, 0, vr["K"], 0,
                               "delta.K finite [N.m/rad]")
    assert rows["q_0"][:3] == (PARAMETER, FIXED, 0.1)  # x(0) = [0.1, 0, 0, 0]
    # the solver of the plant module: rk4 (code 0) with sub-steps of at most 1 ms
    assert rows["solver.step"] == (PARAMETER, FIXED, 1e-3, tiny, math.inf, 0, 0, 0,
                                   "solver.step > 0 [s]")
    assert rows["solver.method"] == (PARAMETER, FIXED, 0.0, 0.0, 1.0, 1, 0, 0,
                                     "solver.method one of 0 (rk4), 1 (radau_iia)")
    assert rows["strict"] == (PARAMETER, FIXED, 0.0, 0.0, 1.0, 1, 0, 0,
                              "strict one of 0 (off), 1 (on)")
    # a plant that declares no tolerance keeps fixed sub-steps
    assert rows["solver.tolerance"] == (PARAMETER, FIXED, 0.0, 0.0, math.inf, 0, 0, 0,
                                        "solver.tolerance >= 0")
    for name in ("u", "delta1", "delta2"):
        assert rows[name][:2] == (INPUT, CONTINUOUS)
    for name in ("q", "lie.b_q", "lie.det_A"):
        assert rows[name][:2] == (OUTPUT, CONTINUOUS)
    for name in ("state.qm", "der(state.qm_dot)"):
        assert rows[name][:2] == (LOCAL, CONTINUOUS)
    assert table["limit"] == [["0", "0", "+det A (decoupling matrix)"]]  # a warning


def test_generated_functions_are_the_equations_of_motion(table):
    """x' and y of the compiled code against [zhang_adsc] eq. (1) by hand at the start
    values I = J = 1, MgL = 5, K = 40:
    I q'' = −MgL sin q − K (q − qm) + Δ1,  J qm'' = K (q − qm) + u + Δ2."""
    q, qm, qd, qmd = X
    u, d1, d2 = U
    xdot = [qd, qmd, -5 * np.sin(q) - 40 * (q - qm) + d1, 40 * (q - qm) + u + d2]
    np.testing.assert_allclose(np.array(table["rhs"], dtype=float), xdot, rtol=1e-14)
    y = np.array(table["outputs"], dtype=float)
    np.testing.assert_allclose(y[:4], [q, qd, qm, qmd], rtol=0)
    assert y[-2] == y[-1] == 40.0  # lie.A_q_u = lie.det_A = K / (I J)
