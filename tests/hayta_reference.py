"""Independent references for [hayta_thesis]: the thesis' own models and laws, transcribed.

Plain numpy/scipy, written from the thesis (eq. numbers, Table 6.1, Appendix A/B), not from the
project's code, so the project's controllers and plant can be tested against them. Units: the
thesis' own (q is the modal coordinate of Appendix A's mass-normalised shape, not metres; u is
hub torque in N·m for chapters 4, 5 and 7, voltage in V for chapter 6). See
docs/controllers/hayta_thesis.md for the readings behind each function.
"""

from __future__ import annotations

import math

import numpy as np

# Appendix A's beam, as its code sets it (Table 6.2 repeats l, w, h, E, m).
L, RHO_A, E_MOD, WIDTH, HEIGHT = 0.7, 0.1382, 71e9, 0.002, 0.0255
EI = E_MOD * HEIGHT * WIDTH**3 / 12            # 1.207 N·m², the code's I = h w³ / 12
BETA_CODE, A_CODE = 2.67, 0.4251               # Appendix A: "beta=2.67", "A=0.4251 %%% wrt mode"
OMEGA_CODE = (BETA_CODE * L) ** 2 * math.sqrt(EI / (RHO_A * L**4))   # 21.068 rad/s
J_BEAM = RHO_A * L**3 / 3                      # the beam's inertia about the hub, kg·m²

# Eq. (7.10) as printed: the tip mode driven by hub torque, in thesis units.
A_7_10 = np.array([[0.0, 1.0], [-441.0, -0.84]])
B_7_10 = np.array([[0.0], [-7.6]])
# Eq. (7.11) as printed.
NUM_7_11, DEN_7_11 = np.array([0.0, -3.8e-6, -3.78e-6]), np.array([1.0, -2.0, 1.0])


def appendix_a_shape(sign: float = -1.0):
    """φ(x) of Appendix A's code, x in m: A[(sin βl − sinh βl)(sin βx − sinh βx)
    + (cos βl + sign·cosh βl)(cos βx − cosh βx)]; sign −1 is the code as printed, +1 eq. (3.26)."""
    b, a = BETA_CODE, A_CODE

    def phi(x):
        return a * ((math.sin(b * L) - math.sinh(b * L)) * (np.sin(b * x) - np.sinh(b * x))
                    + (math.cos(b * L) + sign * math.cosh(b * L)) * (np.cos(b * x) - np.cosh(b * x)))
    return phi


def modal_constants(sign: float = -1.0, nodes: int = 64) -> dict[str, float]:
    """M1 = m∫φ² (eq. 3.37), Γ1 = −m∫xφ (eq. 3.36), Γ1/M1 and φ(l) of Appendix A's shape
    (Gauss–Legendre on [0, l], exact to round-off for this smooth integrand)."""
    xg, wg = np.polynomial.legendre.leggauss(nodes)
    x, w = 0.5 * L * (xg + 1.0), 0.5 * L * wg
    phi = appendix_a_shape(sign)(x)
    m1, g1 = RHO_A * w @ phi**2, -RHO_A * w @ (x * phi)
    return {"M1": m1, "Gamma1": g1, "Gamma_over_M": g1 / m1, "phi_l": float(appendix_a_shape(sign)(L))}


def torque_model(J: float, gamma_over_m: float, omega: float, delta: float):
    """Eq. (3.39): x = [θ, θ', q, q'], input hub torque τ [N·m]; returns A (4, 4), B (4, 1)."""
    A = np.array([[0, 1, 0, 0], [0, 0, 0, 0], [0, 0, 0, 1],
                  [0, 0, -omega**2, -2 * delta * omega]], float)
    B = np.array([[0.0], [1.0 / J], [0.0], [gamma_over_m / J]])
    return A, B


def voltage_model(gamma_over_m: float, omega: float = 21.0, delta: float = 0.02, J=3.2284e-6,
                  B=3.5077e-6, K=0.0274, R=4.0, L_ind=2.75e-6):
    """Eq. (6.4) from its x' lines (the printed matrix' rows 1 and 5 are errata): x = [i, θ, θ',
    q, q'], input V [V], Table 6.2 values; returns A (5, 5), B (5, 1)."""
    A = np.zeros((5, 5))
    A[0, 0], A[0, 2] = -R / L_ind, -K / L_ind
    A[1, 2] = 1.0
    A[2, 0], A[2, 2] = K / J, -B / J
    A[3, 4] = 1.0
    A[4, 0], A[4, 2], A[4, 3], A[4, 4] = (gamma_over_m * K / J, -gamma_over_m * B / J,
                                          -omega**2, -2 * delta * omega)
    return A, np.array([[1.0 / L_ind], [0], [0], [0], [0]])


def zoh_oscillator(b: float, omega2: float, two_zeta_omega: float, ts: float):
    """Closed-form ZOH discretisation of b/(s² + 2ζω s + ω²): (num, den), each (3,), in z⁻¹-free
    descending powers of z (num[0] = 0)."""
    sigma = two_zeta_omega / 2
    wd = math.sqrt(omega2 - sigma**2)
    ex, c, s = math.exp(-sigma * ts), math.cos(wd * ts), math.sin(wd * ts)
    g = b / omega2
    n1 = g * (1 - ex * (c + sigma / wd * s))
    n2 = g * (ex**2 - ex * (c - sigma / wd * s))
    return np.array([0.0, n1, n2]), np.array([1.0, -2 * ex * c, ex**2])


def hebbian_thesis(num, den, steps: int = 5000, eta=(9.0, 0.0, 1.0), w0=(100.0, 7.0, 1.0),
                   K: float = 1000.0, u_max: float = 150.0, y_init=(1.0, 0.0)):
    """Appendix B, M = 3 ("supervised Hebb"), transcribed line by line; ts is implicit in num/den.

    Returns y, u (steps,) and w (steps, 3) = (wkp, wki, wkd) before normalisation."""
    x = np.zeros(3)
    w_prev = np.array(w0, float)
    e1 = e2 = 0.0
    u1 = u2 = 0.0
    y1, y2 = y_init
    ys, us, ws = np.empty(steps), np.empty(steps), np.empty((steps, 3))
    for k in range(steps):
        y = -den[1] * y1 - den[2] * y2 + num[1] * u1 + num[2] * u2
        e = 0.0 - y                                   # rin = 0
        w = w_prev + np.asarray(eta) * e * u1 * x     # x still holds the previous step's inputs
        x = np.array([e - e1, e, e - 2 * e1 + e2])    # P, I, D
        u = u1 + K * (w / np.abs(w).sum()) @ x
        u = min(u_max, max(-u_max, u))
        e2, e1, u2, u1, y2, y1, w_prev = e1, e, u1, u, y1, y, w
        ys[k], us[k], ws[k] = y, u, w
    return ys, us, ws


# Chapter 6: zero-order Sugeno FLC, Table 6.1 (rows ė = N, Z, P; columns e = N, Z, P).
TABLE_6_1 = np.array([[-1.0, -0.8, 0.0],
                      [-0.8, 0.0, 0.8],
                      [0.0, 0.8, 1.0]])
MATLAB_HALF_WIDTH = 0.8   # FIS Editor default trimfs [-0.4 0 0.4] [0.1 0.5 0.9] [0.6 1 1.4] on [0, 1], scaled


def memberships(x: float, half_width: float = MATLAB_HALF_WIDTH) -> np.ndarray:
    """μ_N, μ_Z, μ_P of triangles centred on −1, 0, 1 with the given half width, x clipped to [−1, 1]."""
    x = min(1.0, max(-1.0, x))
    return np.maximum(0.0, 1.0 - np.abs(x - np.array([-1.0, 0.0, 1.0])) / half_width)


def sugeno_table_6_1(e: float, de: float, and_op: str = "prod",
                     half_width: float = MATLAB_HALF_WIDTH) -> float:
    """Weighted-average (wtaver) output of the nine rules for inputs e = K1·error, de = K2·ė."""
    mu_e, mu_de = memberships(e, half_width), memberships(de, half_width)
    w = np.outer(mu_de, mu_e) if and_op == "prod" else np.minimum.outer(mu_de, mu_e)
    return float((w * TABLE_6_1).sum() / w.sum())


# Input shapers (Singer & Seering 1990; Singhose et al. for EI), ω undamped [rad/s], ζ damping.
def shaper(kind: str, omega: float, zeta: float = 0.0, vtol: float = 0.05):
    """(amplitudes, times [s]) of the ZV, ZVD or EI shaper; amplitudes sum to 1."""
    K = math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))
    half = math.pi / (omega * math.sqrt(1 - zeta**2))     # Td / 2
    if kind == "ZV":
        a, n = np.array([1.0, K]), 2
    elif kind == "ZVD":
        a, n = np.array([1.0, 2 * K, K**2]), 3
    elif kind == "EI":
        a, n = np.array([(1 + vtol) / 4, (1 - vtol) / 2 * K, (1 + vtol) / 4 * K**2]), 3
    else:
        raise ValueError(kind)
    return a / a.sum(), half * np.arange(n)


def residual_vibration(amplitudes, times, omega: float, zeta: float = 0.0) -> float:
    """Residual vibration of the shaped step relative to the unshaped one, for a mode ω, ζ."""
    wd = omega * math.sqrt(1 - zeta**2)
    g = np.asarray(amplitudes) * np.exp(zeta * omega * np.asarray(times))
    c, s = g @ np.cos(wd * np.asarray(times)), g @ np.sin(wd * np.asarray(times))
    return math.exp(-zeta * omega * times[-1]) * math.hypot(c, s)


def pid_loop(J: float, gamma_over_m: float, kp: float, kd: float, ki: float = 0.0,
             feedback: str = "theta", derivative: str = "error", N: float = 100.0,
             omega: float = 21.0, delta: float = 0.02):
    """Chapter 4's closed loop, continuous time: eq. (3.39) under Simulink's parallel PID
    kp + ki/s + kd·N s/(s + N) on e = r − y_fb, y_fb = θ ("theta") or L θ + q ("output", the C of
    eq. 3.39); ``derivative`` "measurement" differentiates −y_fb instead of e (no kick).

    Returns (A, B, C) of x = [θ, θ', q, q', ∫e, filter state] with input r and outputs
    [θ, q, L θ + q, τ]; the D term is kd·N·(d_in − x_f), x_f' = N (d_in − x_f)."""
    A, B = torque_model(J, gamma_over_m, omega, delta)
    c_fb = np.array([[1.0, 0, 0, 0]]) if feedback == "theta" else np.array([[L, 0, 1.0, 0]])
    r_in_d = 1.0 if derivative == "error" else 0.0
    # τ = kp (r − c x) + ki x_i + kd N (r_in_d r − c x − x_f)
    k_x, k_r = -(kp + kd * N) * c_fb, kp + kd * N * r_in_d
    Acl = np.zeros((6, 6))
    Acl[:4, :4] = A + B @ k_x
    Acl[:4, 4:5], Acl[:4, 5:6] = B * ki, -B * kd * N
    Acl[4, :4] = -c_fb
    Acl[5, :4], Acl[5, 5] = -N * c_fb, -N
    Bcl = np.zeros((6, 1))
    Bcl[:4, 0], Bcl[4, 0], Bcl[5, 0] = (B * k_r).ravel(), 1.0, N * r_in_d
    Ccl = np.zeros((4, 6))
    Ccl[0, 0], Ccl[1, 2], Ccl[2, :4] = 1.0, 1.0, [L, 0, 1, 0]
    Ccl[3, :4], Ccl[3, 4], Ccl[3, 5] = k_x.ravel(), ki, -kd * N
    return Acl, Bcl, Ccl, np.array([[0.0], [0.0], [0.0], [k_r]])
