"""An independent model of the [octarm_mfvsc] arm: sympy from the document's own equations.

Nothing here comes from the plant module. The positions are eq. (1)–(3), the energies eq. (4)–(6)
and the input matrix F_coeff eq. (14), typed from the document with the readings of
docs/controllers/octarm_mfvsc.md:

* ``reading="plant"``: "(1/2)" read as l/2; actuator 2 stretched by s_i − (l/2)θ_i (as G, eq. 17,
  prints it); rod inertias turning with the absolute angles, ½ I_2 (θ1' + θ2')², as the inertia
  matrix eq. (15) shows (D(6,4) = D(6,5) = D(6,6) = I_3).
* ``reading="printed"``: eq. (4)–(6) exactly as printed — ½ I_2 (θ1'² + θ2'²), both actuators
  stretched by s_i + (l/2)θ_i — used only to show what the printed forms would change.

Lagrange's equations by sympy: M = ∂²T/∂q'², the Coriolis matrix C(q, q') from the Christoffel
symbols of M (so Ṁ − 2C is skew-symmetric), G = ∂P/∂q, the damping force ∂D/∂q'; then

    M(q) q'' + C(q, q') q' + D_f(q') + G(q) = F_coeff(q) τ + d,     τ = (F11, F21, F12, F22, F13, F23).

The expressions are lambdified (numpy, common subexpressions shared) for the closed-loop
references of tests/octarm_reference.py. Shapes: q, q' (6,), M, C, F_coeff (6, 6).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import sympy as sp

COORDINATES = ("s1", "s2", "s3", "theta1", "theta2", "theta3")
#: Parameter names as the plant spells them (k12: actuator 1 of section 2).
PARAMETERS = (tuple(f"{k}{i}" for k in ("m", "I", "s0", "k1", "k2", "c1", "c2")
                    for i in (1, 2, 3)) + ("l", "g"))


@lru_cache(maxsize=None)
def derive(reading: str = "plant") -> dict:
    """Symbols q, qd, p (sympy) and expressions M, C, Df, G, F (sympy Matrices) of a reading."""
    if reading not in ("plant", "printed"):
        raise ValueError(f"reading must be 'plant' or 'printed', got {reading!r}")
    q = sp.symbols("s1 s2 s3 theta1 theta2 theta3")
    qd = sp.symbols("s1_d s2_d s3_d theta1_d theta2_d theta3_d")
    p = {name: sp.Symbol(name) for name in PARAMETERS}
    s, th = q[:3], q[3:]
    sd, thd = qd[:3], qd[3:]
    m = [p[f"m{i}"] for i in (1, 2, 3)]
    inertia = [p[f"I{i}"] for i in (1, 2, 3)]
    l, g = p["l"], p["g"]
    # eq. (1)-(3): (n1, n3) = (x, z) of the three lumped masses
    pos = [sp.Matrix([0, s[0]]),
           sp.Matrix([s[1] * sp.sin(th[0]), s[0] + s[1] * sp.cos(th[0])])]
    pos.append(pos[1] + sp.Matrix([s[2] * sp.sin(th[0] + th[1]), s[2] * sp.cos(th[0] + th[1])]))
    qv, qdv = sp.Matrix(q), sp.Matrix(qd)
    vel = [P.jacobian(qv) * qdv for P in pos]
    T = sum(sp.Rational(1, 2) * m[i] * (vel[i].T * vel[i])[0] for i in range(3))
    if reading == "plant":   # absolute rod angles, eq. (15)
        rates = [thd[0], thd[0] + thd[1], thd[0] + thd[1] + thd[2]]
        T += sum(sp.Rational(1, 2) * inertia[i] * rates[i] ** 2 for i in range(3))
    else:                    # eq. (4) as printed
        T += sum(sp.Rational(1, 2) * inertia[i] * sum(w ** 2 for w in thd[:i + 1])
                 for i in range(3))
    sign2 = -1 if reading == "plant" else 1
    h = l / 2
    stretch = [(s[i] + h * th[i] - p[f"s0{i + 1}"], s[i] + sign2 * h * th[i] - p[f"s0{i + 1}"])
               for i in range(3)]
    rate = [(sd[i] + h * thd[i], sd[i] + sign2 * h * thd[i]) for i in range(3)]
    P_energy = (-g * sum(m[i] * pos[i][1] for i in range(3))            # eq. (5)
                + sum(sp.Rational(1, 2) * (p[f"k1{i + 1}"] * stretch[i][0] ** 2
                                           + p[f"k2{i + 1}"] * stretch[i][1] ** 2)
                      for i in range(3)))
    D_energy = sum(sp.Rational(1, 2) * (p[f"c1{i + 1}"] * rate[i][0] ** 2     # eq. (6)
                                        + p[f"c2{i + 1}"] * rate[i][1] ** 2) for i in range(3))
    M = sp.hessian(T, qd).applyfunc(sp.expand)
    n = 6
    C = sp.Matrix(n, n, lambda i, j: sum(
        sp.Rational(1, 2) * (M[i, j].diff(q[k]) + M[i, k].diff(q[j]) - M[j, k].diff(q[i]))
        * qd[k] for k in range(n)))
    G = sp.Matrix([P_energy.diff(x) for x in q])
    Df = sp.Matrix([D_energy.diff(v) for v in qd])
    # eq. (14) as printed, "1/2" read as l/2
    c1, c2, c12 = sp.cos(th[0]), sp.cos(th[1]), sp.cos(th[0] + th[1])
    w = s[1] * sp.sin(th[1])
    F = sp.Matrix([[1, 1, c1, c1, c12, c12],
                   [0, 0, 1, 1, c2, c2],
                   [0, 0, 0, 0, 1, 1],
                   [h, -h, h, -h, h + w, -h + w],
                   [0, 0, h, -h, h, -h],
                   [0, 0, 0, 0, h, -h]])
    return {"q": q, "qd": qd, "p": p, "T": T, "P": P_energy, "M": M, "C": C, "Df": Df, "G": G,
            "F": F}


class ArmModel:
    """The lambdified model at parameter ``values`` (dict by the plant's parameter names; all of
    PARAMETERS needed). Methods take q, qd as arrays (6,)."""

    def __init__(self, values: dict, reading: str = "plant"):
        missing = [name for name in PARAMETERS if name not in values]
        if missing:
            raise KeyError(f"ArmModel needs a value for {missing[0]!r}")
        self.values = {name: float(values[name]) for name in PARAMETERS}
        e = derive(reading)
        subs = {e["p"][name]: v for name, v in self.values.items()}
        q, qd = e["q"], e["qd"]
        self._M = sp.lambdify([q], e["M"].subs(subs), "numpy", cse=True)
        self._C = sp.lambdify([q, qd], e["C"].subs(subs), "numpy", cse=True)
        self._N = sp.lambdify([q, qd], (e["C"] * sp.Matrix(qd) + e["Df"] + e["G"]).subs(subs),
                              "numpy", cse=True)
        self._G = sp.lambdify([q], e["G"].subs(subs), "numpy", cse=True)
        self._F = sp.lambdify([q], e["F"].subs(subs), "numpy", cse=True)

    def M(self, q) -> np.ndarray:
        """Inertia matrix (6, 6)."""
        return np.asarray(self._M(q), float)

    def C(self, q, qd) -> np.ndarray:
        """Coriolis matrix (6, 6) from the Christoffel symbols: c(q, q') = C q'."""
        return np.asarray(self._C(q, qd), float)

    def N(self, q, qd) -> np.ndarray:
        """Everything but inertia and inputs: C q' + D_f(q') + G(q), (6,) [N, N·m]."""
        return np.asarray(self._N(q, qd), float).ravel()

    def G(self, q) -> np.ndarray:
        """Gravity and spring forces ∂P/∂q, (6,)."""
        return np.asarray(self._G(q), float).ravel()

    def F_coeff(self, q) -> np.ndarray:
        """Input matrix eq. (14), (6, 6): generalized forces Q = F_coeff τ."""
        return np.asarray(self._F(q), float)

    def acceleration(self, q, qd, tau, d=None) -> np.ndarray:
        """q'' (6,) for actuator forces tau (6,) [N] and disturbance forces d (6,)."""
        Q = self.F_coeff(q) @ tau + (0.0 if d is None else d)
        return np.linalg.solve(self.M(q), Q - self.N(q, qd))


def plant_values(model=None, overrides: dict | None = None) -> dict:
    """Parameter values of the plant's PlantModel ``model`` (default: the continuum_robot
    defaults), with ``overrides`` (name -> value) applied."""
    if model is None:
        from fmu_src.plants import load_plant
        model = load_plant("continuum_robot")
    values = {prm.name: prm.value for prm in model.parameters if prm.name in PARAMETERS}
    values.update(overrides or {})
    return values


def linearization_at_hold(values: dict, q0) -> dict:
    """The mechanical linearization at rest at pose ``q0`` (6,) with the holding actuator forces
    τ0 = F_coeff(q0)⁻¹ G(q0) (then q0 is an equilibrium): M0 = M(q0), stiffness
    K0 = ∂(G − F_coeff τ0)/∂q, damping D0 = ∂D_f/∂q' (6, 6 each), τ0 (6,); exact derivatives
    by sympy."""
    # cached: the sympy substitutions take seconds
    return _linearization(tuple(float(values[name]) for name in PARAMETERS),
                          tuple(float(v) for v in q0))


@lru_cache(maxsize=16)
def _linearization(values: tuple, q0: tuple) -> dict:
    """linearization_at_hold on hashable arguments (values in PARAMETERS order)."""
    e = derive("plant")
    subs = dict(zip((e["p"][name] for name in PARAMETERS), values))
    at = dict(zip(e["q"], q0))
    at_rest = {**at, **{v: 0.0 for v in e["qd"]}}
    F0 = np.array(e["F"].subs(subs).subs(at), float)
    tau0 = np.linalg.solve(F0, np.array(e["G"].subs(subs).subs(at), float).ravel())
    residual = e["G"] - e["F"] * sp.Matrix(tau0)
    K0 = residual.jacobian(sp.Matrix(e["q"])).subs(subs).subs(at)
    D0 = e["Df"].jacobian(sp.Matrix(e["qd"])).subs(subs).subs(at_rest)
    M0 = e["M"].subs(subs).subs(at)
    return {"M0": np.array(M0, float), "K0": np.array(K0, float), "D0": np.array(D0, float),
            "tau0": tau0}
