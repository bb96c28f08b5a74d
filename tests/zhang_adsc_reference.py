"""Independent reference of the [zhang_adsc] ADSC-RBFNN closed loop, written from the document.

Plant [zhang_adsc] eq. (2) with the section-4 values (I = J = 1 kg·m², MgL = 5 N·m, K = 40 N·m/rad),
x = [x1, x2, x3, x4] = [q, q', qm, qm'] (the document's order, not the FMU's [q, qm, q', qm']):

    x1' = x2,   x2' = a1 x3 + f1(x1) + Δ1,   x3' = x4,   x4' = a2 u + f2(x1, x3) + Δ2,
    a1 = K/I, a2 = 1/J, f1 = −(MgL/I) sin x1 − (K/I) x1, f2 = (K/J)(x1 − x3)

(Δ1, Δ2 are torques divided by I, J; with I = J = 1 they are the plant's ``delta1``, ``delta2``).
Controller, eq. (11)–(28): surfaces S1…S4, first-order filters x2d, x3d, x4d (time constant τ),
two RBF networks, nonlinear damping δ²S/(2ε), σ-modified adaptation of Θ̂1 = [W1 (7); 1/a1 est.]
and Θ̂2 = [W2 (7); 1/a2 est.]. Controller state z = [x2d, x3d, x4d, Θ̂1 (8), Θ̂2 (8)] (19,).

Two loops are offered, both plain numpy/scipy, sharing nothing with the product:
* :func:`continuous_loop` — controller and plant integrated together by ``solve_ivp`` (the
  document's continuous-time setting);
* :func:`sampled_loop` — the controller sampled at ``Ts`` with the measured x, x1d, x1d' held over
  the step, its state advanced by ``substeps`` classical RK4 steps, u held (zero-order hold) while
  the plant is integrated by fine RK4 steps: the discrete-time law a compiled 2 ms controller
  implements (see docs/controllers/adsc_rbfnn.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Callable, NamedTuple

import numpy as np
from scipy.integrate import solve_ivp


@dataclass(frozen=True)
class Plant:
    """[zhang_adsc] section 4: I, J [kg·m²], MgL [N·m], K [N·m/rad]."""

    I: float = 1.0
    J: float = 1.0
    MgL: float = 5.0
    K: float = 40.0

    @property
    def a1(self) -> float:
        return self.K / self.I

    @property
    def a2(self) -> float:
        return 1.0 / self.J

    def f1(self, x1: float) -> float:
        return -self.MgL / self.I * math.sin(x1) - self.K / self.I * x1

    def f2(self, x1: float, x3: float) -> float:
        return self.K / self.J * (x1 - x3)

    def rhs(self, x, u: float, d1: float, d2: float) -> list[float]:
        """Eq. (2), x in the document's order [q, q', qm, qm']."""
        x1, x2, x3, x4 = x
        return [x2, self.a1 * x3 + self.f1(x1) + d1, x4, self.a2 * u + self.f2(x1, x3) + d2]


@dataclass(frozen=True)
class Setup:
    """Section 4: x1d = A sin(ω t); Δ1 = 0.1 sin(2t + φ), Δ2 = 0.1 cos(2t + φ) (stated φ = 0);
    x(0)."""

    amplitude: float = 1.0
    omega: float = 1.0
    disturbance: float = 0.1
    disturbance_omega: float = 2.0
    disturbance_phase: float = 0.0
    x0: tuple = (0.1, 0.0, 0.0, 0.0)
    plant: Plant = field(default_factory=Plant)

    def reference(self, t: float) -> tuple[float, float]:
        """x1d [rad], x1d' [rad/s]."""
        w = self.omega
        return self.amplitude * math.sin(w * t), self.amplitude * w * math.cos(w * t)

    def disturbances(self, t: float) -> tuple[float, float]:
        arg = self.disturbance_omega * t + self.disturbance_phase
        return self.disturbance * math.sin(arg), self.disturbance * math.cos(arg)


def _table1_centres_h1() -> tuple:
    """d1 = [−3, −2, −1, 0, 1, 2, 3] on x1 (Table 1), each centre a 1-tuple."""
    return tuple((float(c),) for c in range(-3, 4))


def _table1_centres_h2() -> tuple:
    """d2: the two printed rows are equal, so the 7 centres are (c, c) on (x1, x3) (Table 1)."""
    return tuple((c, c) for c in np.linspace(-1.5, 1.5, 7).tolist())


@dataclass(frozen=True)
class Adsc:
    """Table 1 values (``eta`` is missing in the document: 1e-3 is ours) and the initial estimates.

    ``inv_a0`` = initial estimates of (1/a1, 1/a2), the last entries of Θ̂1, Θ̂2; the document
    starts every weight at 0 (section 4), the 7 network weights of each always start at 0 here.
    """

    c: tuple = (5.0, 6.0, 25.0, 5.0)
    tau: tuple = (0.01, 0.01, 0.01)
    eps: float = 0.01
    delta: tuple = (0.1, 0.1)
    width: float = 10.0
    centres1: tuple = field(default_factory=_table1_centres_h1)
    centres2: tuple = field(default_factory=_table1_centres_h2)
    gamma1: tuple = (3.0,) * 7 + (0.001,)
    gamma2: tuple = (10.0,) * 7 + (0.4,)
    eta: tuple = (1e-3, 1e-3)
    inv_a0: tuple = (0.0, 0.0)


STATED = Adsc()
#: The document's own stability condition (56) with a1M = a1 = 40 and r = 0.5: c2 ≥ 60.5 + r.
CONDITION_56 = replace(STATED, c=(5.0, 61.0, 25.0, 5.0))
#: The 1/a estimates started at the true values the document states (1/40, 1) instead of 0.
TRUE_INV_A0 = replace(STATED, inv_a0=(1.0 / 40.0, 1.0))

N_STATE = 19


def rbf(point: tuple, centres: tuple, width: float) -> list[float]:
    """Eq. (4): h_i = exp(−‖point − d_i‖² / (2 b²)); ``point`` and each centre of equal length."""
    k = -0.5 / (width * width)
    return [math.exp(k * sum((p - c) ** 2 for p, c in zip(point, d))) for d in centres]


class Law(NamedTuple):
    """The ADSC law at one instant."""

    u: float              # control torque [N·m], eq. (27) with Θ̂2
    dz: list              # controller-state derivative (19,)
    S: tuple              # surfaces S1…S4
    xbar: tuple           # virtual controls x̄2, x̄3, x̄4
    phi: tuple            # regressors φ1 (8,), φ2 (8,)


def make_law(p: Adsc) -> Callable:
    """law(x, z, x1d, x1d') -> Law, for plant state x = [x1..x4] and controller state
    z = [x2d, x3d, x4d, Θ̂1 (8), Θ̂2 (8)]; eq. (11)–(28), every constant bound once."""
    c1, c2, c3, c4 = p.c
    tau2, tau3, tau4 = p.tau
    k_damp1 = p.delta[0] ** 2 / (2 * p.eps)
    k_damp2 = p.delta[1] ** 2 / (2 * p.eps)
    k_rbf = -0.5 / (p.width * p.width)
    d1 = [c[0] for c in p.centres1]
    d2 = list(p.centres2)
    g1, g2 = list(p.gamma1), list(p.gamma2)
    eta1, eta2 = p.eta
    exp = math.exp

    def law(x, z, x1d: float, dx1d: float) -> Law:
        x1, x2, x3, x4 = x
        x2d, x3d, x4d = z[0], z[1], z[2]
        th1, th2 = z[3:11], z[11:19]
        S1 = x1 - x1d                                                  # (11)
        xbar2 = -c1 * S1 + dx1d                                        # (13)
        dx2d = (xbar2 - x2d) / tau2                                    # (14)
        S2 = x2 - x2d                                                  # (15)
        phi1 = [exp(k_rbf * (x1 - d) ** 2) for d in d1]                # (4)
        phi1.append(k_damp1 * S2 - dx2d + c2 * S2)                     # (18)
        xbar3 = -sum(a * b for a, b in zip(th1, phi1))                 # (19)
        dth1 = [g * (f * S2 - eta1 * w) for g, f, w in zip(g1, phi1, th1)]   # (20)
        dx3d = (xbar3 - x3d) / tau3                                    # (21)
        S3 = x3 - x3d                                                  # (22)
        xbar4 = -c3 * S3 + dx3d                                        # (24)
        dx4d = (xbar4 - x4d) / tau4                                    # (25)
        S4 = x4 - x4d                                                  # S4, lost before (26)
        phi2 = [exp(k_rbf * ((x1 - a) ** 2 + (x3 - b) ** 2)) for a, b in d2]
        phi2.append(k_damp2 * S4 - dx4d + c4 * S4)                     # (26)
        u = -sum(a * b for a, b in zip(th2, phi2))                     # (27), with Θ̂2
        dth2 = [g * (f * S4 - eta2 * w) for g, f, w in zip(g2, phi2, th2)]   # (28)
        return Law(u, [dx2d, dx3d, dx4d, *dth1, *dth2], (S1, S2, S3, S4),
                   (xbar2, xbar3, xbar4), (tuple(phi1), tuple(phi2)))

    return law


def initial_state(p: Adsc, setup: Setup) -> np.ndarray:
    """z(0): weights 0, 1/a estimates ``inv_a0``, and x_id(0) = x̄_i(0) (eq. 14, 21, 25).

    Each filter starts at its input, so ẋ_id(0) = 0; x̄_i(0) is computed in order i = 2, 3, 4.
    """
    law = make_law(p)
    z = np.zeros(N_STATE)
    z[10], z[18] = p.inv_a0
    x1d, dx1d = setup.reference(0.0)
    for i in range(3):  # x2d, then x3d (needs x2d), then x4d (needs x3d)
        z[i] = law(setup.x0, z, x1d, dx1d).xbar[i]
    return z


@dataclass
class Run:
    """Time series of a closed loop; x in the document's order; z the controller state; S the
    controller's error coordinates (S1…S4 here, e1…e4 for the NN-ABSC)."""

    t: np.ndarray
    x: np.ndarray       # (n, 4)
    z: np.ndarray       # (n, 19)
    u: np.ndarray       # (n,)
    S: np.ndarray       # (n, 4)
    x1d: np.ndarray     # (n,)
    status: str         # "ok" or why the run stopped early

    @property
    def e(self) -> np.ndarray:
        """Position error x1 − x1d [rad]."""
        return self.x[:, 0] - self.x1d

    def after(self, t0: float) -> np.ndarray:
        """Mask of the samples at t ≥ t0."""
        return self.t >= t0 - 1e-12


def weight_norms(run: Run) -> np.ndarray:
    """(n, 2): ‖W1‖, ‖W2‖ of the 7 network weights in Θ̂1 and in Θ̂2."""
    return np.column_stack([np.linalg.norm(run.z[:, 3:10], axis=1),
                            np.linalg.norm(run.z[:, 11:18], axis=1)])


def inv_a_estimates(run: Run) -> np.ndarray:
    """(n, 2): the estimates of 1/a1 and 1/a2 (last entries of Θ̂1, Θ̂2)."""
    return run.z[:, [10, 18]]


def _series(law: Callable, setup: Setup, t, X, Z, status: str) -> Run:
    U, S, R = [], [], []
    for tk, xk, zk in zip(t, X, Z):
        r = setup.reference(tk)
        out = law(xk, zk, *r)
        U.append(out.u)
        S.append(out.S)
        R.append(r[0])
    return Run(np.asarray(t, dtype=float), np.asarray(X), np.asarray(Z), np.array(U),
               np.array(S), np.array(R), status)


def closed_loop_rhs(p: Adsc, setup: Setup) -> Callable:
    """rhs(t, y) of plant + continuous-time controller, y = [x (4), z (19)]."""
    law, plant = make_law(p), setup.plant

    def rhs(t, y):
        x, z = y[:4], y[4:]
        out = law(x, z, *setup.reference(t))
        return [*plant.rhs(x, out.u, *setup.disturbances(t)), *out.dz]

    return rhs


def continuous_loop(p: Adsc, setup: Setup = Setup(), t_end: float = 20.0, dt_out: float = 0.002,
                    rtol: float = 1e-9, atol: float = 1e-11, method: str = "DOP853",
                    u_limit: float = 1e7) -> Run:
    """Plant and continuous-time controller integrated together (23 states), sampled every
    ``dt_out`` for the output. Stops early, ``status`` saying so, when |u| reaches ``u_limit``
    (divergence) or the solver fails."""
    law, rhs = make_law(p), closed_loop_rhs(p, setup)

    def runaway(t, y):
        return u_limit - abs(law(y[:4], y[4:], *setup.reference(t)).u)
    runaway.terminal = True

    y0 = np.concatenate([setup.x0, initial_state(p, setup)])
    t_eval = np.arange(0.0, t_end + 0.5 * dt_out, dt_out)
    t_eval = t_eval[t_eval <= t_end]
    sol = solve_ivp(rhs, (0.0, t_end), y0, method=method, rtol=rtol, atol=atol, t_eval=t_eval,
                    events=runaway)
    if sol.status == 1:
        status = f"|u| reached {u_limit:g} at t = {sol.t_events[0][0]:.4f} s"
    elif sol.status < 0:
        status = f"solver stopped at t = {sol.t[-1]:.4f} s: {sol.message}"
    else:
        status = "ok"
    return _series(law, setup, sol.t, sol.y[:4].T, sol.y[4:].T, status)


def controller_step(law: Callable, x, z, x1d: float, dx1d: float, Ts: float, substeps: int):
    """One sample of the discrete-time ADSC: u_k from (x_k, z_k); z_{k+1} by ``substeps``
    classical RK4 steps of dz/dt = law(x_k, z, x1d_k, x1d'_k).dz, the inputs held over Ts."""
    h = Ts / substeps
    z = np.asarray(z, dtype=float)
    u = law(x, z, x1d, dx1d).u
    for _ in range(substeps):
        k1 = np.array(law(x, z, x1d, dx1d).dz)
        k2 = np.array(law(x, z + 0.5 * h * k1, x1d, dx1d).dz)
        k3 = np.array(law(x, z + 0.5 * h * k2, x1d, dx1d).dz)
        k4 = np.array(law(x, z + h * k3, x1d, dx1d).dz)
        z = z + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return u, z


def plant_step(setup: Setup, x, u: float, t: float, Ts: float, substeps: int = 16,
               hold_disturbances: bool = False) -> list:
    """x(t + Ts) with u held: classical RK4, ``substeps`` steps (Ts/16 = 0.125 ms at 2 ms: local
    error ~1e-14, eight times finer than the plant FMU's own 1 ms RK4). Disturbances evaluated
    continuously, or held at their value at t (as disturbance units feeding an FMU are)."""
    plant, h = setup.plant, Ts / substeps
    held = setup.disturbances(t)

    def d(ti):
        return held if hold_disturbances else setup.disturbances(ti)

    x = list(x)
    for i in range(substeps):
        ti = t + i * h
        k1 = plant.rhs(x, u, *d(ti))
        k2 = plant.rhs([a + 0.5 * h * b for a, b in zip(x, k1)], u, *d(ti + 0.5 * h))
        k3 = plant.rhs([a + 0.5 * h * b for a, b in zip(x, k2)], u, *d(ti + 0.5 * h))
        k4 = plant.rhs([a + h * b for a, b in zip(x, k3)], u, *d(ti + h))
        x = [a + h / 6.0 * (b1 + 2 * b2 + 2 * b3 + b4)
             for a, b1, b2, b3, b4 in zip(x, k1, k2, k3, k4)]
    return x


def sampled_loop(p: Adsc, setup: Setup = Setup(), t_end: float = 20.0, Ts: float = 0.002,
                 substeps: int = 1, u_limit: float = 1e7, plant_substeps: int = 16,
                 hold_disturbances: bool = False) -> Run:
    """The controller sampled at Ts (:func:`controller_step`, ``substeps`` RK4 steps per sample),
    u held over each step while :func:`plant_step` integrates the plant (``plant_substeps`` = 2
    and ``hold_disturbances`` reproduce a co-simulation with the plant FMU's 1 ms RK4)."""
    law = make_law(p)
    n = int(round(t_end / Ts))
    x = list(setup.x0)
    z = initial_state(p, setup)
    T, X, Z = [0.0], [x], [z]
    status = "ok"
    for k in range(n):
        tk = k * Ts
        u, z_next = controller_step(law, x, z, *setup.reference(tk), Ts, substeps)
        if not abs(u) < u_limit:
            status = f"|u| reached {u_limit:g} at t = {tk:.4f} s"
            break
        x, z = plant_step(setup, x, u, tk, Ts, plant_substeps, hold_disturbances), z_next
        T.append((k + 1) * Ts)
        X.append(x)
        Z.append(z)
    return _series(law, setup, T, X, Z, status)


def _peak(values) -> float:
    values = np.abs(np.asarray(values))
    return float(values.max()) if values.size else math.nan


def summary_row(label: str, run: Run) -> str:
    """One row of the results tables: errors and |u| after 2 s, surfaces after 5 s, estimates."""
    m, late = run.after(2.0), run.after(5.0)
    rms = float(np.sqrt(np.mean(run.e[m] ** 2))) if m.any() else math.nan
    S_late = " ".join(f"{_peak(run.S[late, i]):.3f}" for i in range(run.S.shape[1]))
    ia1, ia2 = inv_a_estimates(run)[-1]
    w1, w2 = weight_norms(run).max(axis=0)
    return (f"| {label} | {run.status} | {rms:.5f} | {_peak(run.e[m]):.5f} | "
            f"{_peak(run.u):.4g} | {_peak(run.u[m]):.3g} | {S_late} | {ia1:.4f} | {ia2:.3f} | "
            f"{w1:.3f} | {w2:.3f} |")


def _main_table() -> None:
    """The table of docs/controllers/adsc_rbfnn.md (a few minutes)."""
    print("| run | status | RMS e, t ≥ 2 s [rad] | max abs e, t ≥ 2 s | peak abs u [N·m] | "
          "peak abs u, t ≥ 2 s | max abs S1..S4, t ≥ 5 s | 1/a1 est. at end | 1/a2 est. at end "
          "| max ‖W1‖ | max ‖W2‖ |")
    print("|---" * 11 + "|")
    for name, params in (("stated", STATED), ("c2 = 61", CONDITION_56),
                         ("1/a(0) true", TRUE_INV_A0)):
        print(summary_row(f"{name}, continuous", continuous_loop(params)), flush=True)
        for n_sub in (1, 2):
            print(summary_row(f"{name}, 2 ms, RK4 × {n_sub}", sampled_loop(params, substeps=n_sub)),
                  flush=True)


def _main_sampling() -> None:
    """c2 = 61 over 2 s: the 1/a2 estimate of the sampled law against Ts, and continuous time."""
    cont = continuous_loop(CONDITION_56, t_end=2.0)
    print(f"continuous: 1/a2 est. at 0.2 s {inv_a_estimates(cont)[100, 1]:.4f}, "
          f"at 2 s {inv_a_estimates(cont)[-1, 1]:.4f}")
    for Ts in (2e-3, 1e-3, 5e-4, 2e-4, 1e-4, 5e-5, 2e-5):
        run = sampled_loop(CONDITION_56, t_end=2.0, Ts=Ts)
        k = int(round(0.2 / Ts))
        print(f"Ts = {Ts * 1e3:g} ms: {run.status}, 1/a2 est. at 0.2 s "
              f"{inv_a_estimates(run)[k, 1]:.4f}, at 2 s {inv_a_estimates(run)[-1, 1]:.4f}",
              flush=True)


def _main_eta() -> None:
    """c2 = 61, continuous, 20 s: RMS e after 2 s and the end estimates against η1 = η2."""
    for eta in (0.0, 1e-4, 1e-3, 1e-2, 1e-1):
        run = continuous_loop(replace(CONDITION_56, eta=(eta, eta)))
        m = run.after(2.0)
        print(f"eta = {eta:g}: RMS e after 2 s {np.sqrt(np.mean(run.e[m] ** 2)):.6f}, "
              f"1/a estimates at 20 s {inv_a_estimates(run)[-1].round(4).tolist()}", flush=True)


if __name__ == "__main__":  # python tests/zhang_adsc_reference.py [table | sampling | eta]
    import sys
    {"table": _main_table, "sampling": _main_sampling, "eta": _main_eta}[
        sys.argv[1] if len(sys.argv) > 1 else "table"]()
