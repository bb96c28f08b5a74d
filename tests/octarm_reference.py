"""Independent closed-loop references for the controllers of [octarm_mfvsc] on the continuum arm.

The laws of docs/controllers/{pd,pd_flc,mfvsc,actuator_mapping}.md written in numpy, on the
sympy model of tests/octarm_model.py (not the plant module), integrated by scipy:

* :func:`continuous_loop` — the continuous-time law (controller evaluated at every right-hand
  side call, its internal states integrated with the plant): the law as derived.
* :func:`sampled_loop` — the 2 ms sampled-data loop as the co-simulation runs it: at t_k the
  controller reads q, q' and the reference, computes the generalized forces Q_k, the actuator
  mapping gives τ_k = F_coeff(q_k)⁻¹ Q_k, τ_k is held over [t_k, t_k + h) while scipy integrates
  the plant (DOP853, rtol 1e-11); the controller's internal states advance by the exact integral
  of their held rate, z_{k+1} = z_k + h ż_k (the rate depends on the held inputs only). This is
  what a compiled 2 ms controller must reproduce.

Controllers are objects with ``nz`` internal states, ``z0`` (nz,) and
``law(t, q, qd, ref, z, qdd_meas) -> (Q (6,), zdot (nz,))``; ``ref`` is (q_d, q_d', q_d'') (each
(6,)). Signs: e = q − q_d, ė = q' − q_d' ([octarm_mfvsc] eq. (19)).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp

from octarm_model import ArmModel

H = 0.002  # s, the controller's sample period


@dataclass
class StepReference:
    """q_d(t) = q0 for t < time, q0 + delta after (per coordinate); q_d' = q_d'' = 0."""

    q0: np.ndarray
    delta: np.ndarray
    time: float = 0.5

    def __call__(self, t: float):
        qd = self.q0 + (self.delta if t >= self.time else 0.0)
        return qd, np.zeros(6), np.zeros(6)


# --- the laws ---------------------------------------------------------------------------

@dataclass
class PD:
    """Q = −Kp e − Kv ė per coordinate (no model, no gravity compensation)."""

    kp: np.ndarray
    kv: np.ndarray
    nz: int = 0

    @property
    def z0(self):
        return np.zeros(0)

    def law(self, t, q, qd, ref, z, qdd_meas=None):
        e, ed = q - ref[0], qd - ref[1]
        return -self.kp * e - self.kv * ed, np.zeros(0)


def gaussian_basis(x, centres, widths) -> np.ndarray:
    """Normalized product-membership basis of [octarm_mfvsc] eq. (52)/(53), one input:
    ζ_l(x) = μ_l(x) / Σ_m μ_m(x), μ_l(x) = exp(−((x − α_l)/δ_l)²); shape (L,)."""
    d2 = ((x - centres) / widths) ** 2
    mu = np.exp(-(d2 - d2.min()))        # the same ratio, without underflow far out
    return mu / mu.sum()


def grid_basis(x1, x2, c1, w1, c2, w2) -> np.ndarray:
    """Eq. (52) for two inputs on the full grid of rules (l1, l2), l = l1·len(c2) + l2:
    ε_l = μ_l1(x1) μ_l2(x2) / Σ μ μ; shape (len(c1)·len(c2),)."""
    d2 = np.add.outer(((x1 - c1) / w1) ** 2, ((x2 - c2) / w2) ** 2).ravel()
    mu = np.exp(-(d2 - d2.min()))
    return mu / mu.sum()


@dataclass
class MFVSC:
    """Model-based fuzzy variable structure control, as implemented (docs/controllers/mfvsc.md):

        S = ė + λ e,   v = q_d'' − λ ė − k_s S − K(S),   Q = M̂(q) v + N̂(q, q'),

    N̂ = Ĉ q' + D̂_f + Ĝ from the controller's ``model``. Switching term K(S) per coordinate:
    ``switching`` = "sign": K_j sgn(S_j) (eq. 39); "sat": K_j sat(S_j/φ_j) (boundary layer);
    "fuzzy": θ_jᵀζ(S_j) with θ'_j = γ_j S_j ζ(S_j) (eq. 73–78), θ kept within ±theta_max
    (projection: the rate is zeroed outwards at the bound; the sampled loop clips each update).
    Units per coordinate: S [m/s | rad/s], K, θ [m/s² | rad/s²], γ [1/s²]."""

    model: ArmModel
    lam: np.ndarray
    ks: np.ndarray
    switching: str = "fuzzy"
    K: np.ndarray = field(default_factory=lambda: np.zeros(6))
    phi: np.ndarray = field(default_factory=lambda: np.ones(6))
    s_range: np.ndarray = field(default_factory=lambda: np.ones(6))
    gamma: np.ndarray = field(default_factory=lambda: np.zeros(6))
    theta0: np.ndarray | None = None       # (6, 5); default 0
    theta_max: np.ndarray = field(default_factory=lambda: np.full(6, np.inf))
    rules: tuple = (-1.0, -0.5, 0.0, 0.5, 1.0)

    def __post_init__(self):
        self.unit_centres = np.array(self.rules)
        self.nz = 6 * len(self.rules) if self.switching == "fuzzy" else 0

    @property
    def z0(self):
        if self.nz == 0:
            return np.zeros(0)
        th = np.zeros((6, len(self.rules))) if self.theta0 is None else self.theta0
        return np.asarray(th, float).ravel().copy()

    def basis(self, j: int, S: float) -> np.ndarray:
        """ζ(S_j) of coordinate j: centres s_range_j·rules, widths s_range_j/2."""
        return gaussian_basis(S, self.s_range[j] * self.unit_centres,
                              np.full(len(self.rules), 0.5 * self.s_range[j]))

    def switching_term(self, S, z):
        """K(S) (6,) and the adaptation rate θ' (nz,)."""
        if self.switching == "sign":
            return self.K * np.sign(S), np.zeros(0)
        if self.switching == "sat":
            return self.K * np.clip(S / self.phi, -1.0, 1.0), np.zeros(0)
        bound = self.theta_max[:, None]
        theta = np.clip(z.reshape(6, -1), -bound, bound)
        zetas = np.array([self.basis(j, S[j]) for j in range(6)])
        K = np.einsum("jl,jl->j", theta, zetas)
        rate = self.gamma[:, None] * S[:, None] * zetas
        # projection: no adaptation outwards at the bound (the sampled loop clips instead)
        rate[((theta >= bound) & (rate > 0)) | ((theta <= -bound) & (rate < 0))] = 0.0
        return K, rate.ravel()

    def law(self, t, q, qd, ref, z, qdd_meas=None):
        e, ed = q - ref[0], qd - ref[1]
        S = ed + self.lam * e
        K, zdot = self.switching_term(S, z)
        v = ref[2] - self.lam * ed - self.ks * S - K
        return self.model.M(q) @ v + self.model.N(q, qd), zdot

    def project(self, z):
        """θ clipped to ±theta_max per coordinate (applied after each sampled update)."""
        if self.nz == 0:
            return z
        return np.clip(z.reshape(6, -1), -self.theta_max[:, None],
                       self.theta_max[:, None]).ravel()


@dataclass
class PDFLC:
    """PD with fuzzy estimators, eq. (59)–(62) as implemented (docs/controllers/pd_flc.md):

        q_r'' = q_d'' − λ ė,   S = ė + λ e,
        Q = M̂ q_r'' + N̂ + F¹(q, q') + F²(q, q_r'') + F³(q, q'') − Kp e − Kv ė,
        F^k_j = Θ^k_jᵀ ε(q_j, x^k_j),   Θ^k_j' = −γ_j S_j ε(q_j, x^k_j),

    ε the 3 × 3 grid basis of eq. (52) per coordinate (inputs q_j and x^k_j = q_j', q_r,j'',
    q_j''; q'' measured by the backward difference of q' in the sampled loop). ``q_centre``,
    ``scale`` (6,) set the universes: q_j centres q_centre_j + (−1, 0, 1) scale_j, widths
    scale_j; velocities (−1, 0, 1) λ_j scale_j; accelerations (−1, 0, 1) λ_j² scale_j."""

    model: ArmModel
    kp: np.ndarray
    kv: np.ndarray
    lam: np.ndarray
    gamma: np.ndarray
    q_centre: np.ndarray
    scale: np.ndarray
    nz: int = 3 * 6 * 9

    @property
    def z0(self):
        return np.zeros(self.nz)

    def bases(self, q, x):
        """ε (3, 6, 9): estimator k, coordinate j, rule l; x = (q', q_r'', q'') each (6,)."""
        unit = np.array([-1.0, 0.0, 1.0])
        out = np.empty((3, 6, 9))
        for j in range(6):
            cq, wq = self.q_centre[j] + unit * self.scale[j], np.full(3, self.scale[j])
            for k, power in enumerate((1, 2, 2)):
                r = self.lam[j] ** power * self.scale[j]
                out[k, j] = grid_basis(q[j], x[k][j], cq, wq, unit * r, np.full(3, r))
        return out

    def law(self, t, q, qd, ref, z, qdd_meas):
        e, ed = q - ref[0], qd - ref[1]
        S = ed + self.lam * e
        qdd_r = ref[2] - self.lam * ed
        eps = self.bases(q, (qd, qdd_r, qdd_meas))
        theta = z.reshape(3, 6, 9)
        F = np.einsum("kjl,kjl->j", theta, eps)
        Q = (self.model.M(q) @ qdd_r + self.model.N(q, qd) + F - self.kp * e - self.kv * ed)
        return Q, (-self.gamma[None, :, None] * S[None, :, None] * eps).ravel()


# --- the loops --------------------------------------------------------------------------

@dataclass
class Run:
    """Samples of a closed-loop run: t (n,), q, qd (n, 6), tau (n, 6) [N], Q (n, 6), z (n, nz)."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    tau: np.ndarray
    Q: np.ndarray
    z: np.ndarray


def _forces(controller, plant_F, q, Q):
    return np.linalg.solve(controller_input_matrix(controller, plant_F, q), Q)


def controller_input_matrix(controller, plant_F, q):
    """The actuator mapping's F_coeff(q): the controller's model where it has one (nominal l),
    else the plant's."""
    model = getattr(controller, "model", None)
    return (model.F_coeff(q) if model is not None else plant_F(q))


def sampled_loop(plant: ArmModel, controller, ref, x0, t_end: float, h: float = H,
                 disturbance=None, rtol: float = 1e-11, atol: float = 1e-13) -> Run:
    """The sampled-data loop (module docstring); samples at t_k = k h, k = 0 … t_end/h.
    ``disturbance(t)`` -> generalized forces d (6,) (held per step like every input)."""
    n = int(round(t_end / h))
    x = np.asarray(x0, float).copy()
    z = controller.z0.copy()
    qd_prev = x[6:].copy()
    rows = {k: [] for k in ("t", "q", "qd", "tau", "Q", "z")}
    for k in range(n + 1):
        t = k * h
        q, qd = x[:6], x[6:]
        qdd_meas = (qd - qd_prev) / h
        Q, zdot = controller.law(t, q, qd, ref(t), z, qdd_meas)
        tau = _forces(controller, plant.F_coeff, q, Q)
        for key, val in zip(rows, (t, q.copy(), qd.copy(), tau, Q, z.copy())):
            rows[key].append(val)
        if k == n:
            break
        d = np.zeros(6) if disturbance is None else np.asarray(disturbance(t), float)
        sol = solve_ivp(lambda _, xx: np.r_[xx[6:], plant.acceleration(xx[:6], xx[6:], tau, d)],
                        (t, t + h), x, method="DOP853", rtol=rtol, atol=atol)
        qd_prev = qd.copy()
        x = sol.y[:, -1]
        z = z + h * zdot
        if hasattr(controller, "project"):
            z = controller.project(z)
    return Run(*(np.array(rows[key]) for key in rows))


def continuous_loop(plant: ArmModel, controller, ref, x0, t_end: float, t_eval,
                    disturbance=None, rtol: float = 1e-10, atol: float = 1e-12) -> Run:
    """The continuous-time closed loop, states [q; q'; z], scipy DOP853 (``rtol``, ``atol``),
    output at ``t_eval`` (increasing, within [0, t_end]). Integrated piecewise across the step
    of a StepReference so that no solver step straddles it. Not for laws that need a measured
    q'' (PD-FLC's F³)."""

    def rhs(t, xx, t_ref):
        q, qd, z = xx[:6], xx[6:12], xx[12:]
        Q, zdot = controller.law(t, q, qd, ref(t_ref(t)), z, None)
        tau = _forces(controller, plant.F_coeff, q, Q)
        d = np.zeros(6) if disturbance is None else np.asarray(disturbance(t), float)
        return np.r_[qd, plant.acceleration(q, qd, tau, d), zdot]

    t_eval = np.asarray(t_eval, float)
    step = getattr(ref, "time", None)
    breaks = [0.0] + ([step] if step is not None and 0.0 < step < t_end else []) + [t_end]
    y0 = np.r_[np.asarray(x0, float), controller.z0]
    ys = np.empty((len(t_eval), len(y0)))
    for a, b in zip(breaks, breaks[1:]):
        # inside [a, b) the reference is the one of [a, b), also at the end point b
        t_ref = (lambda t, b=b, a=a: min(t, np.nextafter(b, a))) if b < t_end else (lambda t: t)
        sol = solve_ivp(rhs, (a, b), y0, method="DOP853", rtol=rtol, atol=atol,
                        dense_output=True, args=(t_ref,))
        if not sol.success:
            raise RuntimeError(f"continuous_loop: {sol.message}")
        inside = (t_eval >= a) & ((t_eval < b) | (b == t_end))
        ys[inside] = sol.sol(t_eval[inside]).T
        y0 = sol.y[:, -1]
    tau, Q = [], []
    for tk, yk in zip(t_eval, ys):
        Qk, _ = controller.law(tk, yk[:6], yk[6:12], ref(tk), yk[12:], None)
        Q.append(Qk)
        tau.append(_forces(controller, plant.F_coeff, yk[:6], Qk))
    return Run(t_eval, ys[:, :6], ys[:, 6:12], np.array(tau), np.array(Q), ys[:, 12:])
