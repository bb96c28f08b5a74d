"""Independent reference of our NN-ABSC design for [zhang_adsc] eq. (61)–(64) (sympy + scipy).

The document gives only the last step, eq. (64); the design (docs/controllers/nn_absc.md) is the
standard four-step backstepping on eq. (2) with the link side taken from the nominal model and the
rotor channel (f2, a2 unknown) handled by a 2-5-1 RBF network on (x2, x3) and an estimate φ̂3 of
the input gain a2:

    e1 = x1 − x1d,  α1 = x1d' − λ1 e1,
    e2 = x2 − α1,   α2 = [−f1n(x1) + α1' − λ2 e2 − e1] / a1n,
    e3 = x3 − α2,   α3 = α2' − λ3 e3 − a1n e2,            (x4d of eq. 64)
    e4 = x4 − α3,
    u = [−Ŵᵀh(x2, x3) − (η + δ2) sat(e4/ϕ) + α3' − k3 e4 − e3] / φ̂3          (64)
    Ŵ' = κ1 Γw (h e4 − σ Ŵ),   φ̂3' = κ1 γφ u e4  (held at φmin from below)

α1', α2', α3' are the exact time derivatives along the nominal model (x2' = a1n x3 + f1n(x1),
Δ1 unknown and left out), derived here by sympy — independently of the CasADi a compiled
controller would use. Controller state: [Ŵ (5), φ̂3].
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import sympy as sp
from scipy.integrate import solve_ivp

from zhang_adsc_reference import Run, Setup, plant_step, rbf


@dataclass(frozen=True)
class Absc:
    """Table 1 (NN-ABSC): κ1, k3, η, centres ξ, Γ; the rest is ours
    (docs/controllers/nn_absc.md)."""

    lambdas: tuple = (5.0, 6.0, 25.0)       # λ1..λ3 — ours: ADSC's c1..c3
    k3: float = 0.2                         # stated, gain on e4
    eta: float = 0.1                        # stated, switching gain
    delta2: float = 0.1                     # bound of Δ2, replaces the true Δ2 of eq. (64)
    boundary: float = 0.01                  # ϕ [rad/s] of sat(e4/ϕ) — ours
    kappa1: float = 1.0                     # stated
    centres: tuple = tuple((c, c) for c in (-1.0, -0.5, 0.0, 0.5, 1.0))   # ξ_ABSC, stated
    width: float = 10.0                     # "RBF parameters of the two methods are the same"
    gamma_w: float = 3.0                    # Γ_ABSC weights (stated)
    gamma_phi: float = 0.001                # Γ_ABSC last entry, read as φ̂3's gain (stated)
    sigma: float = 1e-3                     # σ-modification — ours, = ADSC's η1, η2
    phi0: float = 1.0                       # φ̂3(0) — ours (the stated a2 = 1/J)
    phi_min: float = 0.1                    # projection floor of φ̂3 — ours
    a1n: float = 40.0                       # nominal K/I — ours (plant defaults)
    mgl_n: float = 5.0                      # nominal MgL/I — ours


@lru_cache(maxsize=None)
def _backstepping(lambdas: tuple, a1n: float, mgl_n: float):
    """Numeric functions (x1, x2, x3, x4, r0..r4) -> (e1, e2, e3, α3, α3') by sympy."""
    x1, x2, x3, x4 = sp.symbols("x1:5")
    r = sp.symbols("r0:5")
    l1, l2, l3 = lambdas
    f1n = -mgl_n * sp.sin(x1) - a1n * x1
    xdot = {x1: x2, x2: a1n * x3 + f1n, x3: x4}           # nominal model, Δ1 left out

    def ddt(expr):
        return (sum(sp.diff(expr, s) * v for s, v in xdot.items())
                + sum(sp.diff(expr, r[k]) * r[k + 1] for k in range(4)))

    e1 = x1 - r[0]
    alpha1 = r[1] - l1 * e1
    e2 = x2 - alpha1
    alpha2 = (-f1n + ddt(alpha1) - l2 * e2 - e1) / a1n
    e3 = x3 - alpha2
    alpha3 = ddt(alpha2) - l3 * e3 - a1n * e2
    out = [e1, e2, e3, alpha3, ddt(alpha3)]
    assert all(sp.diff(o, x4) == 0 for o in out[:4])       # α3 is free of x4: the chain is right
    return sp.lambdify((x1, x2, x3, x4, *r), out, "math")


def reference_derivatives(setup: Setup, t: float) -> tuple:
    """x1d and its first four derivatives for x1d = A sin(ω t)."""
    A, w = setup.amplitude, setup.omega
    s, c = math.sin(w * t), math.cos(w * t)
    return A * s, A * w * c, -A * w**2 * s, -A * w**3 * c, A * w**4 * s


def make_law(p: Absc):
    """law(x, z, r) -> (u, dz (6,), e (4,)) for z = [Ŵ (5), φ̂3], r = x1d..x1d''''."""
    chain = _backstepping(p.lambdas, p.a1n, p.mgl_n)
    k = p.kappa1

    def law(x, z, r):
        e1, e2, e3, alpha3, dalpha3 = chain(*x, *r)
        e4 = x[3] - alpha3
        h = rbf((x[1], x[2]), p.centres, p.width)
        w, phi = z[:5], max(z[5], p.phi_min)
        f_hat = sum(a * b for a, b in zip(w, h))
        switch = (p.eta + p.delta2) * max(-1.0, min(1.0, e4 / p.boundary))
        u = (-f_hat - switch + dalpha3 - p.k3 * e4 - e3) / phi
        dw = [k * p.gamma_w * (hi * e4 - p.sigma * wi) for hi, wi in zip(h, w)]
        dphi = k * p.gamma_phi * u * e4
        if z[5] <= p.phi_min and dphi < 0:
            dphi = 0.0
        return u, [*dw, dphi], (e1, e2, e3, e4)

    return law


def _series(law, setup, t, X, Z, status) -> Run:
    """Run with z = [Ŵ (5), φ̂3] and S = (e1, e2, e3, e4)."""
    U, E, R = [], [], []
    for tk, xk, zk in zip(t, X, Z):
        r = reference_derivatives(setup, tk)
        u, _, e = law(xk, zk, r)
        U.append(u)
        E.append(e)
        R.append(r[0])
    return Run(np.asarray(t, dtype=float), np.asarray(X), np.asarray(Z), np.array(U),
               np.array(E), np.array(R), status)


def initial_state(p: Absc) -> np.ndarray:
    z = np.zeros(6)
    z[5] = p.phi0
    return z


def continuous_loop(p: Absc = Absc(), setup: Setup = Setup(), t_end: float = 20.0,
                    dt_out: float = 0.002, rtol: float = 1e-9, atol: float = 1e-11) -> Run:
    """Plant and NN-ABSC integrated together by DOP853 (4 + 6 states)."""
    law, plant = make_law(p), setup.plant

    def rhs(t, y):
        u, dz, _ = law(y[:4], y[4:], reference_derivatives(setup, t))
        return [*plant.rhs(y[:4], u, *setup.disturbances(t)), *dz]

    y0 = np.concatenate([setup.x0, initial_state(p)])
    t_eval = np.arange(0.0, t_end + 0.5 * dt_out, dt_out)
    t_eval = t_eval[t_eval <= t_end]
    sol = solve_ivp(rhs, (0.0, t_end), y0, method="DOP853", rtol=rtol, atol=atol, t_eval=t_eval)
    status = "ok" if sol.status == 0 else f"solver stopped at t = {sol.t[-1]:.4f} s"
    return _series(law, setup, sol.t, sol.y[:4].T, sol.y[4:].T, status)


def sampled_loop(p: Absc = Absc(), setup: Setup = Setup(), t_end: float = 20.0,
                 Ts: float = 0.002, substeps: int = 1, plant_substeps: int = 16,
                 hold_disturbances: bool = False) -> Run:
    """Sampled at Ts: u_k from (x_k, z_k, r_k); z by ``substeps`` RK4 steps with the inputs held;
    the plant as in zhang_adsc_reference.sampled_loop."""
    law = make_law(p)
    x, z = list(setup.x0), initial_state(p)
    T, X, Z = [0.0], [x], [z]
    h = Ts / substeps
    for k in range(int(round(t_end / Ts))):
        tk = k * Ts
        r = reference_derivatives(setup, tk)
        u = law(x, z, r)[0]
        zn = np.array(z)
        for _ in range(substeps):
            k1 = np.array(law(x, zn, r)[1])
            k2 = np.array(law(x, zn + 0.5 * h * k1, r)[1])
            k3 = np.array(law(x, zn + 0.5 * h * k2, r)[1])
            k4 = np.array(law(x, zn + h * k3, r)[1])
            zn = zn + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        zn[5] = max(zn[5], p.phi_min)
        x, z = plant_step(setup, x, u, tk, Ts, plant_substeps, hold_disturbances), zn
        T.append((k + 1) * Ts)
        X.append(x)
        Z.append(z)
    return _series(law, setup, T, X, Z, "ok")


if __name__ == "__main__":  # the NN-ABSC rows of docs/controllers/nn_absc.md
    print("| run | RMS e, t ≥ 2 s [rad] | max abs e, t ≥ 2 s | peak abs u [N·m] | "
          "peak abs u, t ≥ 2 s "
          "| max abs e4, t ≥ 2 s | φ̂3 at end | max ‖Ŵ‖ |")
    print("|---" * 8 + "|")
    for label, run in (("continuous", continuous_loop()), ("2 ms, RK4 × 1", sampled_loop()),
                       ("2 ms, RK4 × 2", sampled_loop(substeps=2))):
        m = run.after(2.0)
        print(f"| {label} | {np.sqrt(np.mean(run.e[m] ** 2)):.5f} | {np.abs(run.e[m]).max():.5f} | "
              f"{np.abs(run.u).max():.4g} | {np.abs(run.u[m]).max():.3g} | "
              f"{np.abs(run.S[m, 3]).max():.3g} | {run.z[-1, 5]:.4f} | "
              f"{np.linalg.norm(run.z[:, :5], axis=1).max():.3f} |", flush=True)
