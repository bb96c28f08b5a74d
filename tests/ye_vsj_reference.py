"""An independent reference for the [ye_vsj] controllers: the plant of eq. (1) and its Lie terms
written by hand, the eq. (69)/(75) references, the discrete LESO and the three laws exactly as
docs/controllers/leso.md, nsfar_rbfnn_isc.md and fl_leso_smc_isc.md specify them, in a plain
numpy closed loop (RK4 sub-steps of the plant, zero-order hold of the torques), and the
continuous-time laws with the LESO of eq. (15) integrated by scipy (``continuous_closed_loop``).

It shares no code with the product (fmu_src, cosim, controllers): tests compare the product's
plant, Lie outputs and (later) compiled controllers against it. ``python tests/ye_vsj_reference.py``
prints the closed-loop figures quoted in docs/experiments/ye_vsj.md.

State order here is the document's, x = [q, q', θ_p, θ_p', θ_s, θ_s'] ([ye_vsj] eq. (3)); the
plant FMU orders it [q, θ_p, θ_s, q', θ_p', θ_s'].
"""

from __future__ import annotations

from functools import lru_cache
from math import comb

import numpy as np

# [ye_vsj] Table 1 (SI; the damping coefficients in N.m.s/rad).
TABLE_1 = dict(H=0.09, C=0.2, J_p=0.105, J_s=0.00082, C_p=10.255, C_s=0.158, k_s=1e4,
               Omega=0.015, n=0.006)
# [ye_vsj] Table 2: ΔP = fraction × P ("ΔC_v" read as ΔC_p), and the constant torques [N.m].
TABLE_2_FRACTIONS = dict(H=0.4, C=0.4, J_p=0.5, J_s=0.5, C_p=0.5, C_s=0.5)
TABLE_2_TORQUES = dict(tau_e=5.0, tau_pf=0.3, tau_sf=0.2)
# [ye_vsj] Table 3.
LAMBDA_Q = np.array([10000.0, 5000.0, 800.0, 50.0])   # on (e, e', e'', e''')
LAMBDA_K = np.array([100.0, 20.0])                    # on (e_K, e_K')
OMEGA_LESO = 40.0                                      # rad/s, read from L_e (docs/controllers/leso.md)
U_MAX = np.array([40.0, 10.0])                         # N.m, sat(u_p), sat(u_s)
NSFAR_GAINS = dict(gamma_w=(0.35, 0.35), gamma_u=(0.3, 0.3), kappa=(0.5, 0.5), eta=(0.1, 0.1),
             centres_q=np.linspace(-5.0, 5.0, 11), width_q=2.0,
             centres_k=np.linspace(-40.0, 40.0, 9), width_k=20.0, Q=10.0)
SMC_GAINS = dict(c_q=np.array([2000.0, 500.0, 40.0]), c_k=50.0, r=(5.0, 5.0), mu=(5.0, 5.0),
           gamma=(150.0, 150.0), p=(1 / 15, 1 / 15), rho=(50.0, 30.0))
STEP = 0.002  # s


def stiffness(theta_s, prm=TABLE_1):
    """K(θ_s) = 2 k_s δ² Ω² / (Ω − δ)², δ = n θ_s [N.m/rad], [ye_vsj] eq. (1)."""
    d = prm["n"] * theta_s
    return 2 * prm["k_s"] * d**2 * prm["Omega"] ** 2 / (prm["Omega"] - d) ** 2


def true_parameters(scale: float = 1.0) -> dict:
    """Table 1 plus ``scale`` × Table 2's deviations (H_t = H + ΔH, …)."""
    return {k: v * (1 + scale * TABLE_2_FRACTIONS.get(k, 0.0)) for k, v in TABLE_1.items()}


def eq_1_terms(x, tau, dist, prm) -> list:
    """dx/dt of [ye_vsj] eq. (1) as printed, as a list (numbers or CasADi expressions);
    tau = (τ_p, τ_s), dist = (τ_e, τ_pf, τ_sf)."""
    q, qd, tp, tpd, ts, tsd = (x[i] for i in range(6))
    phi = q - tp
    K = stiffness(ts, prm)
    tau_R = 2 * prm["k_s"] * prm["n"] ** 2 * ts * phi**2 * prm["Omega"] ** 3 / (
        prm["Omega"] - prm["n"] * ts) ** 3
    return [qd, (dist[0] - prm["C"] * qd - K * phi) / prm["H"],
            tpd, (tau[0] - dist[1] - prm["C_p"] * tpd + K * phi) / prm["J_p"],
            tsd, (tau[1] - dist[2] - prm["C_s"] * tsd - tau_R) / prm["J_s"]]


def eq_1_rhs(x, tau, dist, prm) -> np.ndarray:
    return np.array(eq_1_terms(x, tau, dist, prm))


@lru_cache(maxsize=None)
def lie_function():
    """CasADi x ↦ (ξ_q = [q, L_f q, L_f² q, L_f³ q], ξ_K = [K, L_f K], b = [L_f⁴ q, L_f² K],
    G (2×2)) of eq. (4) with Table 1 (nominal), the Lie derivatives taken by hand here."""
    import casadi as ca
    x = ca.SX.sym("x", 6)
    f = ca.vertcat(*eq_1_terms(x, (0, 0), (0, 0, 0), TABLE_1))
    g_p = ca.DM([0, 0, 0, 1 / TABLE_1["J_p"], 0, 0])
    g_s = ca.DM([0, 0, 0, 0, 0, 1 / TABLE_1["J_s"]])
    h_q, h_k = [x[0]], [stiffness(x[4])]
    for _ in range(4):
        h_q.append(ca.jtimes(h_q[-1], x, f))
    for _ in range(2):
        h_k.append(ca.jtimes(h_k[-1], x, f))
    G = ca.vertcat(ca.horzcat(ca.jtimes(h_q[3], x, g_p), ca.jtimes(h_q[3], x, g_s)),
                   ca.horzcat(ca.jtimes(h_k[1], x, g_p), ca.jtimes(h_k[1], x, g_s)))
    return ca.Function("lie", [x], [ca.vertcat(*h_q[:4]), ca.vertcat(*h_k[:2]),
                                    ca.vertcat(h_q[4], h_k[2]), G])


def lie_terms(x):
    xi_q, xi_k, b, G = (np.array(v) for v in lie_function()(x))
    return xi_q.ravel(), xi_k.ravel(), b.ravel(), G


def reference(t: float, equation: int = 69):
    """(q_d and 4 derivatives, k_d and 2 derivatives) of [ye_vsj] eq. (69) or (75) as read:
    q_d = q0 − 2 sin(6t) e^{−t/2} (q0 = 2 rad for (69), 0 for (75)),
    k_d = 24.5 + |a (1 + e^{−t/2}) sin 6t| (a = 20 N.m/rad for (69), 12 for (75))."""
    lam = complex(-0.5, 6.0)
    q0, a = {69: (2.0, 20.0), 75: (0.0, 12.0)}[equation]
    qd = np.array([-2.0 * (lam**k * np.exp(lam * t)).imag for k in range(5)])
    qd[0] += q0
    s = np.array([a * ((lam**k * np.exp(lam * t)).imag + ((6j) ** k * np.exp(6j * t)).imag)
                  for k in range(3)])
    sign = np.sign(s[0])
    return qd, np.array([24.5 + abs(s[0]), sign * s[1], sign * s[2]])


def binomial_gains(order: int, omega: float) -> np.ndarray:
    """Coefficients l_1…l_N of (s + ω)^N = s^N + l_1 s^{N−1} + … + l_N."""
    return np.array([comb(order, k) * omega**k for k in range(1, order + 1)])


class DiscreteESO:
    """The LESO of docs/controllers/leso.md for one channel of relative degree r: the extended
    chain (N = r + 1 states, the input entering state r) discretized exactly for a held input,
    gains L_d placing every pole of Φ − L_d C at e^{−ωT}, current-estimator form."""

    def __init__(self, r: int, omega: float, T: float = STEP):
        from scipy.linalg import expm
        N = r + 1
        A = np.diag(np.ones(N - 1), 1)
        B = np.zeros(N)
        B[r - 1] = 1.0
        big = np.zeros((N + 1, N + 1))
        big[:N, :N], big[:N, N] = A * T, B * T
        E = expm(big)
        self.Phi, self.Gamma = E[:N, :N], E[:N, N]
        C = np.eye(N)[0]
        obs = np.array([C @ np.linalg.matrix_power(self.Phi, k) for k in range(N)])
        poly = np.poly([np.exp(-omega * T)] * N)
        p_phi = sum(c * np.linalg.matrix_power(self.Phi, N - i) for i, c in enumerate(poly))
        self.L_d = p_phi @ np.linalg.solve(obs, np.eye(N)[:, -1])   # Ackermann, dual
        self.M = np.linalg.solve(self.Phi, self.L_d)

    def correct(self, z_prior, y):
        """ẑ_{k|k} and the innovation y − ẑ_1 of the prior."""
        innovation = y - z_prior[0]
        return z_prior + self.M * innovation, innovation

    def predict(self, z_post, sat_v):
        return self.Phi @ z_post + self.Gamma * sat_v


def lyapunov_last_row(A_cl: np.ndarray, weight: float, dual: bool = False) -> np.ndarray:
    """Bᵀ P (last row of P) for A_clᵀ P + P A_cl = −weight I (dual: A_cl P + P A_clᵀ = −weight I)."""
    from scipy.linalg import solve_continuous_lyapunov
    n = A_cl.shape[0]
    P = solve_continuous_lyapunov(A_cl if dual else A_cl.T, -weight * np.eye(n))
    return P[-1]


def chain(n: int):
    A = np.diag(np.ones(n - 1), 1)
    B = np.zeros((n, 1))
    B[-1] = 1.0
    return A, B


def gaussians(x, centres, width):
    """φ_j(x) = exp(−‖x − c_j 1‖² / (2 b²)) for each centre c_j (one node on the whole vector x)."""
    return np.exp(-((np.asarray(x)[None, :] - centres[:, None]) ** 2).sum(1) / (2 * width**2))


class Controller:
    """Common part: measurements, Lie terms, u = G⁻¹(v − b), saturation, sat(v) = b + G sat(u)."""

    def __init__(self, T: float = STEP, omega: float = OMEGA_LESO, equation: int = 69):
        self.T, self.omega, self.equation = T, omega, equation
        self.eso = (DiscreteESO(4, omega, T), DiscreteESO(2, omega, T))
        self.z = None

    def __call__(self, t, x):
        qd, kd = reference(t, self.equation)
        xi_q, xi_k, b, G = lie_terms(x)
        y = np.array([x[0], stiffness(x[4])])
        if self.z is None:                          # eq. (15): ẑ_1(0) = y(0), the rest 0
            self.z = [np.r_[y[0], np.zeros(4)], np.r_[y[1], np.zeros(2)]]
        (zq, iq), (zk, ik) = (e.correct(z, yy) for e, z, yy in zip(self.eso, self.z, y))
        E_q = np.r_[y[0] - qd[0], zq[1:4] - qd[1:4]]
        E_k = np.r_[y[1] - kd[0], zk[1] - kd[1]]
        v = self.virtual_inputs(qd, kd, xi_q, xi_k, zq, zk, E_q, E_k, (iq, ik))
        u = np.linalg.solve(G, v - b)
        tau = np.clip(u, -U_MAX, U_MAX)
        sat_v = b + G @ tau
        self.z = [e.predict(z, s) for e, z, s in zip(self.eso, (zq, zk), sat_v)]
        return tau, dict(u=u, v=v, z_q=zq, z_k=zk)


class PlainFL(Controller):
    """Today's feedback linearization: v = y_d^(r) − Λ (ξ − y_d^(0…r−1)) from the full state."""

    def virtual_inputs(self, qd, kd, xi_q, xi_k, *_):
        return np.array([qd[4] - LAMBDA_Q @ (xi_q - qd[:4]), kd[2] - LAMBDA_K @ (xi_k - kd[:2])])


class NSFAR(Controller):
    """docs/controllers/nsfar_rbfnn_isc.md; with ``extras=False`` it is FL + LESO, with
    ``neural_feedback=False`` the state-feedback network is off (Ŵ stays 0, γ_w = 0)."""

    def __init__(self, extras: bool = True, neural_feedback: bool = True, **kw):
        super().__init__(**kw)
        self.extras, self.neural_feedback = extras, neural_feedback
        A_q, B_q = chain(4)
        A_k, B_k = chain(2)
        self.BP1 = (lyapunov_last_row(A_q - B_q @ LAMBDA_Q[None], NSFAR_GAINS["Q"]),
                    lyapunov_last_row(A_k - B_k @ LAMBDA_K[None], NSFAR_GAINS["Q"]))
        l_q, l_k = binomial_gains(5, self.omega), binomial_gains(3, self.omega)  # L_e of ω
        self.l = (l_q, l_k)
        C_q, C_k = np.eye(4)[:1], np.eye(2)[:1]
        self.BP2 = (lyapunov_last_row(A_q - l_q[:4, None] @ C_q, NSFAR_GAINS["Q"], dual=True),
                    lyapunov_last_row(A_k - l_k[:2, None] @ C_k, NSFAR_GAINS["Q"], dual=True))
        self.W = [np.zeros((11, 4)), np.zeros((9, 2))]
        self.U = [np.zeros(11), np.zeros(9)]

    def virtual_inputs(self, qd, kd, xi_q, xi_k, zq, zk, E_q, E_k, innovations):
        v = np.array([qd[4] - LAMBDA_Q @ E_q - zq[4], kd[2] - LAMBDA_K @ E_k - zk[2]])
        if not self.extras:
            return v
        nets = (("centres_q", "width_q"), ("centres_k", "width_k"))
        for i, (z, E, ref, inn) in enumerate(((zq[:4], E_q, qd[0], innovations[0]),
                                              (zk[:2], E_k, kd[0], innovations[1]))):
            c, w = NSFAR_GAINS[nets[i][0]], NSFAR_GAINS[nets[i][1]]
            s = self.BP1[i] @ E                                     # Bᵀ P_1 E
            phi, psi = gaussians(z, c, w), gaussians(np.r_[ref, E], c, w)
            E_m = inn * np.r_[1.0, self.l[i][:len(z) - 1]]          # eq. (48)
            v[i] += (-phi @ self.W[i] @ z - NSFAR_GAINS["eta"][i] * s
                     - NSFAR_GAINS["kappa"][i] * np.sign(s) - self.U[i] @ psi)
            if self.neural_feedback:                                # eq. (51), forward Euler
                self.W[i] = self.W[i] + self.T * NSFAR_GAINS["gamma_w"][i] * np.outer(phi, z) * (
                    self.BP2[i] @ E_m)
            self.U[i] = self.U[i] + self.T * NSFAR_GAINS["gamma_u"][i] * psi * s   # eq. (59)
        return v


class SMC(Controller):
    """docs/controllers/fl_leso_smc_isc.md: the reconstruction B (``variant="A"``: the
    documented alternative A); ``isc=False`` drops the compensation term."""

    def __init__(self, variant: str = "B", isc: bool = True, **kw):
        super().__init__(**kw)
        self.variant, self.isc = variant, isc
        self.v_s = np.zeros(2)

    def virtual_inputs(self, qd, kd, xi_q, xi_k, zq, zk, E_q, E_k, _):
        c_q, c_k = SMC_GAINS["c_q"], SMC_GAINS["c_k"]
        s = np.array([E_q[3] + c_q @ E_q[:3], E_k[1] + c_k * E_k[0]])
        v_eq = np.array([qd[4] - c_q @ E_q[1:4] - zq[4], kd[2] - c_k * E_k[1] - zk[2]])
        r, mu, rho, g, p = (np.array(SMC_GAINS[k]) for k in ("r", "mu", "rho", "gamma", "p"))
        if self.variant == "B":
            v = v_eq - r * s - rho * np.clip(s / mu, -1.0, 1.0) - self.v_s
            decay = np.exp(-g * p * self.T)                 # exact for s held over the step
            update = decay * self.v_s + (1 - decay) / p * s
        else:
            v = v_eq - r * s - rho * np.abs(s) ** p * np.sign(s) - self.v_s
            decay = np.exp(-mu * self.T)
            update = decay * self.v_s + (1 - decay) * g / mu * s
        if self.isc:
            self.v_s = update
        return v


def closed_loop(controller, scale: float = 1.0, stop_time: float = 10.0, substeps: int = 8,
                equation: int = 69, x0=None, strike=None, observe=None):
    """Run ``controller`` against eq. (1) with ``scale`` × Table 2 (constant torques too, except
    with ``strike`` = (t0, duration, τ_e) which replaces the constant τ_e by that pulse).
    ``observe(t, x, info)`` is called every step. Returns (t, log dict of arrays, status) —
    status 'ok' or the reason the run stopped."""
    prm = true_parameters(scale)
    T = controller.T
    if x0 is None:
        q0 = reference(0.0, equation)[0][0]
        x0 = [q0, 0.0, q0, 0.0, 1.75, 0.0]        # at rest on q_d(0), K = 24.5 N.m/rad
    x = np.array(x0, float)
    n = int(round(stop_time / T))
    rows, h, status = [], T / substeps, "ok"
    for k in range(n):
        t = k * T
        tau, info = controller(t, x)
        if observe is not None:
            observe(t, x, info)
        qd, kd = reference(t, equation)
        rows.append([t, x[0] - qd[0], stiffness(x[4]) - kd[0], *tau, x[0] - x[2], x[4],
                     *info["u"]])
        d = scale * np.array([TABLE_2_TORQUES["tau_e"], TABLE_2_TORQUES["tau_pf"],
                              TABLE_2_TORQUES["tau_sf"]])
        if strike is not None:
            t0, width, torque = strike
            d[0] = torque if t0 <= t < t0 + width else 0.0
        for _ in range(substeps):
            k1 = eq_1_rhs(x, tau, d, prm)
            k2 = eq_1_rhs(x + h / 2 * k1, tau, d, prm)
            k3 = eq_1_rhs(x + h / 2 * k2, tau, d, prm)
            k4 = eq_1_rhs(x + h * k3, tau, d, prm)
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        if not (np.all(np.isfinite(x)) and 0.0 < x[4] < TABLE_1["Omega"] / TABLE_1["n"]):
            status = f"theta_s left the chute at t = {t + T:.3f} s"
            break
    names = ["t", "e_q", "e_K", "tau_p", "tau_s", "phi", "theta_s", "u_p", "u_s"]
    log = dict(zip(names, np.array(rows).T))
    return log["t"], log, status


def metrics(log, after: float = 3.0) -> dict:
    """RMS and max |e_q| [rad], |e_K| [N.m/rad] for t ≥ ``after``; saturation and range."""
    m = log["t"] >= after
    sat = np.abs(log["tau_p"]) >= U_MAX[0]
    return dict(rms_q=np.sqrt(np.mean(log["e_q"][m] ** 2)) if m.any() else np.nan,
                max_q=np.abs(log["e_q"][m]).max() if m.any() else np.nan,
                rms_K=np.sqrt(np.mean(log["e_K"][m] ** 2)) if m.any() else np.nan,
                max_K=np.abs(log["e_K"][m]).max() if m.any() else np.nan,
                sat_p=sat.mean(), last_sat_p=log["t"][sat].max() if sat.any() else np.nan,
                max_phi=np.abs(log["phi"]).max(),
                theta_s=(log["theta_s"].min(), log["theta_s"].max()))


def continuous_closed_loop(law: str, scale: float = 0.0, stop_time: float = 2.0,
                           equation: int = 69, rtol: float = 1e-8):
    """The continuous-time laws with the continuous LESO of eq. (15) (no sampling), integrated
    by scipy's LSODA: ``law`` "fl_leso" or "smc" (variant B). Returns (t, x) on a 1 ms grid;
    x = [plant (6), ẑ_q (5), ẑ_k (3), v̂_s (2)]."""
    from scipy.integrate import solve_ivp
    prm = true_parameters(scale)
    d = scale * np.array([TABLE_2_TORQUES[k] for k in ("tau_e", "tau_pf", "tau_sf")])
    l_q, l_k = binomial_gains(5, OMEGA_LESO), binomial_gains(3, OMEGA_LESO)
    r, mu, rho, g, p = (np.array(SMC_GAINS[k]) for k in ("r", "mu", "rho", "gamma", "p"))

    def rhs(t, X):
        x, zq, zk, v_s = X[:6], X[6:11], X[11:14], X[14:16]
        qd, kd = reference(t, equation)
        _, _, b, G = lie_terms(x)
        y = np.array([x[0], stiffness(x[4])])
        E_q = np.r_[y[0] - qd[0], zq[1:4] - qd[1:4]]
        E_k = np.r_[y[1] - kd[0], zk[1] - kd[1]]
        ds = np.zeros(2)
        if law == "fl_leso":
            v = np.array([qd[4] - LAMBDA_Q @ E_q - zq[4], kd[2] - LAMBDA_K @ E_k - zk[2]])
        else:
            c_q, c_k = SMC_GAINS["c_q"], SMC_GAINS["c_k"]
            s = np.array([E_q[3] + c_q @ E_q[:3], E_k[1] + c_k * E_k[0]])
            v = (np.array([qd[4] - c_q @ E_q[1:4] - zq[4], kd[2] - c_k * E_k[1] - zk[2]])
                 - r * s - rho * np.clip(s / mu, -1.0, 1.0) - v_s)
            ds = g * (s - p * v_s)
        tau = np.clip(np.linalg.solve(G, v - b), -U_MAX, U_MAX)
        sat_v = b + G @ tau
        eq, ek = y[0] - zq[0], y[1] - zk[0]
        dzq = np.r_[zq[1:], 0.0] + l_q * eq
        dzq[3] += sat_v[0]
        dzk = np.r_[zk[1:], 0.0] + l_k * ek
        dzk[1] += sat_v[1]
        return np.r_[eq_1_rhs(x, tau, d, prm), dzq, dzk, ds]

    q0 = reference(0.0, equation)[0][0]
    X0 = np.r_[q0, 0, q0, 0, 1.75, 0, q0, 0, 0, 0, 0, stiffness(1.75), 0, 0, 0, 0]
    grid = np.arange(0.0, stop_time + 1e-12, 1e-3)
    sol = solve_ivp(rhs, (0.0, stop_time), X0, method="LSODA", t_eval=grid, rtol=rtol,
                    atol=1e-9, max_step=2e-4)
    return sol.t, sol.y.T


VARIANTS = {"plain FL": PlainFL, "FL+LESO": lambda **kw: NSFAR(extras=False, **kw),
            "NSFAR": NSFAR, "SMC": SMC}


def _row(label, status, m, log):
    return (f"{label:24s} {status:34s} q rms {m['rms_q']:.3g} max {m['max_q']:.3g} | "
            f"K rms {m['rms_K']:.3g} max {m['max_K']:.3g} | sat_p {m['sat_p']:.3f} "
            f"(last {m['last_sat_p']:.2f} s) | max|tau_s| {np.abs(log['tau_s']).max():.2f} | "
            f"max|phi| {m['max_phi']:.3f} | theta_s {m['theta_s'][0]:.3f}..{m['theta_s'][1]:.3f}")


if __name__ == "__main__":
    print("eq. (69), 10 s at 2 ms, Table 2 scaled; errors for t >= 3 s")
    for scale in (0.0, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5):
        for name, make in VARIANTS.items():
            t, log, status = closed_loop(make(), scale)
            print(_row(f"{scale:4.2f} {name}", status, metrics(log), log), flush=True)
    print("documented changes, Table 2 (scale 1)")
    for label, make in (("NSFAR gamma_w=0", lambda: NSFAR(neural_feedback=False)),
                        ("NSFAR gamma_w=0 omega=200",
                         lambda: NSFAR(neural_feedback=False, omega=200.0)),
                        *((f"{n} omega={w:g}", lambda n=n, w=w: VARIANTS[n](omega=w))
                          for w in (80.0, 200.0) for n in ("FL+LESO", "NSFAR", "SMC"))):
        t, log, status = closed_loop(make(), 1.0)
        print(_row(label, status, metrics(log), log), flush=True)
    print("eq. (75), Table 2 parameters and friction, strike tau_e pulse at 3 s for 10 ms")
    for torque in (5.0, 37.8):
        for name, make in VARIANTS.items():
            t, log, status = closed_loop(make(equation=75), 1.0, equation=75,
                                         strike=(3.0, 0.01, torque))
            print(_row(f"{torque:g} N.m {name}", status, metrics(log), log), flush=True)
