"""Continuous-time dynamics x' = f(x, t) held over one sample, as a discrete update x_k → x_{k+1}.

Three methods, chosen per block of states by the unit that declares them
(controllers.symbolic.Definition.continuous / .zoh) and stated in its generated docs:

``zoh``    exact for linear dynamics with constant matrices, x' = A x + B v with v held over
           the sample: x_{k+1} = e^{A Ts} x_k + ∫_0^Ts e^{A s} ds B v_k (Van Loan's block
           exponential, scipy.linalg.expm, at the build's Ts: the unit is then valid at that Ts
           only). The right choice for linear filters and linear observers.
``rk4``    classical Runge–Kutta of order 4 in n equal sub-steps of Ts/n, for nonlinear
           dynamics (adaptation laws, nonlinear observers); the error is O((Ts/n)^4) per unit
           time; inputs and the states not integrated here are held at their sample values.
``euler``  forward Euler in n sub-steps: x_{k+1} = x_k + (Ts/n) f … — first order, so chosen
           only where the law is *defined* by its Euler form (a paper's discrete
           implementation, or the Euler–Maruyama form of a stochastic process), so that the
           unit reproduces exactly that recursion.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

METHODS = ("zoh", "rk4", "euler")


def _rate(f: ca.SX, x: ca.SX, t: ca.SX):
    """f as a function of (x, t), all other symbols left free."""
    def rate(xv, tv):
        return ca.substitute([f], [x, t], [xv, tv])[0]
    return rate


def rk4(x: ca.SX, f: ca.SX, t: ca.SX, ts, substeps: int) -> ca.SX:
    """x after one sample of ``substeps`` RK4 steps of x' = f(x, t) from time t."""
    rate, h = _rate(f, x, t), ts / substeps
    xn = x
    for i in range(substeps):
        ti = t + i * h
        k1 = rate(xn, ti)
        k2 = rate(xn + h / 2 * k1, ti + h / 2)
        k3 = rate(xn + h / 2 * k2, ti + h / 2)
        k4 = rate(xn + h * k3, ti + h)
        xn = xn + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return xn


def euler(x: ca.SX, f: ca.SX, t: ca.SX, ts, substeps: int) -> ca.SX:
    """x after one sample of ``substeps`` forward-Euler steps of x' = f(x, t)."""
    rate, h = _rate(f, x, t), ts / substeps
    xn = x
    for i in range(substeps):
        xn = xn + h * rate(xn, t + i * h)
    return xn


def zoh_matrices(A, B, ts: float) -> tuple[np.ndarray, np.ndarray]:
    """(Ad, Bd) of x' = A x + B v with v held over ``ts`` [s]: exact, from the exponential of
    the block matrix [[A, B], [0, 0]]·ts (Van Loan)."""
    from scipy.linalg import expm
    A = np.atleast_2d(np.asarray(A, dtype=float))
    B = np.asarray(B, dtype=float).reshape(A.shape[0], -1)
    n, m = B.shape
    if A.shape != (n, n):
        raise ValueError(f"zoh: A must be square {n} x {n} (B has {n} rows), got {A.shape}")
    block = np.zeros((n + m, n + m))
    block[:n, :n], block[:n, n:] = A, B
    e = expm(block * ts)
    return e[:n, :n], e[:n, n:]
