"""The integrators of a model-exchange unit (cosim.core.fmu_me), one interface for all.

``cvode`` is fmpy's own :class:`fmpy.sundials.CVodeSolver` (SUNDIALS CVODE, BDF with a dense
Newton solver and root finding on the event indicators), as ``fmpy.simulate_fmu`` uses it. The
scipy methods (``RK45``, ``DOP853``, ``BDF``, ``Radau``) run through :class:`ScipySolver`,
which gives a ``scipy.integrate.OdeSolver`` the same interface: the solver object lives across
communication points (its bound is infinite; a communication point is read from the step's
dense output, as CVODE interpolates) and is rebuilt only by ``reset`` (after an event or an
input discontinuity). scipy's ``LSODA`` is not offered: with an infinite bound it takes an
infinite step once the derivatives vanish (a ball at rest).

Interface (that of CVodeSolver): ``step(t, t_next) -> (state_event, roots, t_reached)``
integrates from the FMU's current state at ``t`` towards ``t_next`` and stops early at a state
event (an event indicator changes sign; ``roots``: int32 per indicator, ±1 where one crossed);
the FMU's continuous states are set to the state at ``t_reached``. ``reset(t)`` restarts the
integration from the FMU's states at ``t``.
"""

from __future__ import annotations

from ctypes import POINTER, c_double

import numpy as np

#: Every solver name a model-exchange unit accepts (the ``solver`` key).
SOLVERS = ("cvode", "RK45", "DOP853", "BDF", "Radau")
#: A located state event lies within this relative distance (times max(1, |t|)) after the
#: indicator's sign change, as scipy's solve_ivp locates its events (4 machine epsilons).
EVENT_XTOL = 4 * np.finfo(float).eps


def make_solver(name: str, **callbacks):
    """The solver ``name`` (one of :data:`SOLVERS`) with ``callbacks``, the keyword arguments
    of fmpy's CVodeSolver: nx, nz, get_x, set_x, get_dx, get_z, get_nominals, set_time, input,
    startTime, maxStep, relativeTolerance (the absolute tolerance of state i is
    nominal_i · relativeTolerance, as in fmpy)."""
    if name == "cvode":
        from fmpy.sundials import CVodeSolver
        return CVodeSolver(**callbacks)
    import scipy.integrate
    return ScipySolver(getattr(scipy.integrate, name), **callbacks)


class ScipySolver:
    """A ``scipy.integrate.OdeSolver`` class (``method``) over an FMU's continuous states, with
    state events located on each step's dense output by Brent's method (scipy.optimize.brentq)
    to :data:`EVENT_XTOL`, the located time taken just after the sign change."""

    def __init__(self, method, nx, nz, get_x, set_x, get_dx, get_z, get_nominals, set_time,
                 input, startTime, maxStep=np.inf, relativeTolerance=1e-5):
        self.method, self.nx, self.nz = method, nx, nz
        self.get_x, self.set_x, self.get_dx, self.get_z = get_x, set_x, get_dx, get_z
        self.get_nominals, self.set_time, self.input = get_nominals, set_time, input
        self.max_step, self.rtol = maxStep, relativeTolerance
        n = max(nx, 1)  # no continuous state: one dummy state with derivative 0, as CVodeSolver
        self.x, self.dx, self.z = np.zeros(n), np.zeros(n), np.zeros(nz)
        self.atol = np.ones(n)
        self._px, self._pdx, self._pz, self._patol = (
            a.ctypes.data_as(POINTER(c_double)) for a in (self.x, self.dx, self.z, self.atol))
        self.reset(startTime)

    def _load(self, t: float, y: np.ndarray) -> None:
        """Time ``t`` [s] and states ``y`` (shape (nx,)) into the FMU."""
        self.set_time(t)
        if self.nx:
            self.x[:] = y
            self.set_x(self._px, self.nx)

    def _derivatives(self, t: float, y: np.ndarray) -> np.ndarray:
        self._load(t, y)
        if self.nx:
            self.get_dx(self._pdx, self.nx)
        return self.dx.copy()

    def _indicators(self, t: float, y: np.ndarray) -> np.ndarray:
        self._load(t, y)
        self.input.apply(t)
        self.get_z(self._pz, self.nz)
        return self.z.copy()

    def reset(self, time: float) -> None:
        if self.nx:
            self.get_x(self._px, self.nx)
            self.get_nominals(self._patol, self.nx)
        self.atol *= self.rtol
        self._ode = self.method(self._derivatives, time, self.x.copy(), np.inf,
                                max_step=self.max_step, rtol=self.rtol, atol=self.atol.copy())
        # the FMU back at the restart point (choosing the first step evaluates a trial point)
        self._load(time, self._ode.y)
        self._z = self._indicators(time, self._ode.y) if self.nz else self.z
        self._dense = None  # the last step's dense output
        self._root: tuple[float, np.ndarray] | None = None  # a state event found ahead

    def step(self, t: float, t_next: float):
        ode = self._ode
        while self._root is None and ode.t < t_next:
            t_old = ode.t
            message = ode.step()
            if ode.status == "failed":
                raise RuntimeError(f"{self.method.__name__} failed at t = {ode.t:.9g} s: "
                                   f"{message}")
            self._dense = ode.dense_output()
            if self.nz:
                self._root = self._locate(t_old, ode.t, self._indicators(ode.t, ode.y))
        if self._root is not None and self._root[0] <= t_next:
            t_event, roots = self._root
            self._root = None
            self._load(t_event, self._dense(t_event))
            return True, roots, t_event
        self._load(t_next, self._dense(t_next))
        return False, np.zeros(self.nz, dtype=np.int32), t_next

    def _locate(self, t_old: float, t_new: float, z_new: np.ndarray):
        """The earliest state event in the step (t_old, t_new] (the indicators were
        ``self._z`` at t_old, ``z_new`` at t_new): (time, roots) or None. Keeps z_new."""
        z_old, self._z = self._z, z_new
        # an indicator that starts at zero (just after an event) has not crossed, as in CVODE
        crossed = np.flatnonzero((z_old != 0.0) & (np.sign(z_old) != np.sign(z_new)))
        if not crossed.size:
            return None
        from scipy.optimize import brentq
        best, roots = t_new, np.zeros(self.nz, dtype=np.int32)
        for i in crossed:
            def indicator(s, i=i):
                return self._indicators(s, self._dense(s))[i]
            t_i = brentq(indicator, t_old, t_new, xtol=EVENT_XTOL, rtol=EVENT_XTOL)
            while np.sign(indicator(t_i)) == np.sign(z_old[i]) and t_i < t_new:
                t_i = min(t_new, t_i + EVENT_XTOL * max(1.0, abs(t_i)))
            if t_i < best:
                best, roots[:] = t_i, 0
            if t_i == best:
                roots[i] = 1 if z_new[i] > z_old[i] else -1
        return best, roots
