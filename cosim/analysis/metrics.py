"""Tracking and step-response metrics, and the statistical indices of [pena_sfanfis].

Signals are sampled: t (n,) [s] strictly increasing, y the output and r the reference (n,),
e = r − y the tracking error. Integrals use the trapezoidal rule over the samples; the window
starts at t_0 = t[0] (ITAE weights by t − t_0).
"""

from __future__ import annotations

import numpy as np


def _arrays(*arrays) -> list[np.ndarray]:
    out = [np.asarray(a, dtype=float).ravel() for a in arrays]
    n = len(out[0])
    if n == 0 or any(len(a) != n for a in out):
        raise ValueError(f"need non-empty arrays of one length, got {[len(a) for a in out]}")
    return out


def _trapezoid(f: np.ndarray, t: np.ndarray) -> float:
    """Σ_k ½ (f_k + f_{k+1}) (t_{k+1} − t_k)."""
    return float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(t)))


def rms(e) -> float:
    """Root mean square of the samples: RMS = √( (1/n) Σ_k e_k² )."""
    (e,) = _arrays(e)
    return float(np.sqrt(np.mean(e * e)))


def iae(t, e) -> float:
    """Integral of the absolute error: IAE = ∫ |e(t)| dt (trapezoidal), [unit·s]."""
    t, e = _arrays(t, e)
    return _trapezoid(np.abs(e), t)


def ise(t, e) -> float:
    """Integral of the squared error: ISE = ∫ e(t)² dt (trapezoidal), [unit²·s]."""
    t, e = _arrays(t, e)
    return _trapezoid(e * e, t)


def itae(t, e) -> float:
    """Integral of time-weighted absolute error: ITAE = ∫ (t − t_0)·|e(t)| dt (trapezoidal),
    [unit·s²], t_0 = t[0]."""
    t, e = _arrays(t, e)
    return _trapezoid((t - t[0]) * np.abs(e), t)


def max_error(e) -> float:
    """Largest absolute error: max_k |e_k|."""
    (e,) = _arrays(e)
    return float(np.max(np.abs(e)))


def tracking(t, y, r) -> dict[str, float]:
    """{"rms", "iae", "ise", "itae", "max_error", "final_error"} of e = r − y (final_error:
    e at the last sample)."""
    t, y, r = _arrays(t, y, r)
    e = r - y
    return {"rms": rms(e), "iae": iae(t, e), "ise": ise(t, e), "itae": itae(t, e),
            "max_error": max_error(e), "final_error": float(e[-1])}


def step_response(t, y, y_final: float, y_initial: float | None = None,
                  settling: float = 0.02, rise: tuple[float, float] = (0.1, 0.9)
                  ) -> dict[str, float]:
    """Overshoot, rise and settling time of a step response y(t) from ``y_initial`` (default
    y[0]) towards ``y_final`` (for a tracking run: the step reference's final value), t[0]
    the time of the step. With Δ = y_final − y_initial and the normalized response
    x = (y − y_initial)/Δ (python-control's ``step_info`` convention, applied to x):

    * overshoot [%] = 100·max(0, max_k x_k − 1);
    * rise_time [s] = t(first x_k ≥ rise[1]) − t(first x_k ≥ rise[0]) (10–90 %);
    * settling_time [s] = t(first sample after the last one with |x_k − 1| ≥ settling)
      − t[0], i.e. from then on y stays within ±2 % of |Δ| around y_final (threshold relative
      to the step size, not to the peak error as MATLAB's newer stepinfo); NaN if the last
      sample is still outside, NaN rise time if a level is never reached;
    * peak [unit] = y at the largest x, peak_time [s] from t[0].
    """
    t, y = _arrays(t, y)
    y0 = float(y[0]) if y_initial is None else float(y_initial)
    delta = float(y_final) - y0
    if delta == 0.0 or not np.isfinite(delta):
        raise ValueError(f"step size y_final − y_initial must be finite and non-zero, got "
                         f"{delta!r}")
    x = (y - y0) / delta
    lo, hi = np.flatnonzero(x >= rise[0]), np.flatnonzero(x >= rise[1])
    rise_time = float(t[hi[0]] - t[lo[0]]) if len(lo) and len(hi) else float("nan")
    outside = np.flatnonzero(np.abs(x - 1.0) >= settling)
    settled = 0 if len(outside) == 0 else outside[-1] + 1
    settling_time = float(t[settled] - t[0]) if settled < len(t) else float("nan")
    i = int(np.argmax(x))
    return {"overshoot": float(100.0 * max(0.0, x[i] - 1.0)), "rise_time": rise_time,
            "settling_time": settling_time, "peak": float(y[i]),
            "peak_time": float(t[i] - t[0])}


# --- statistical indices: O observed (the reference / set point), P predicted (the model) ---
def fractional_bias(o, p) -> float:
    """FB = (Ō − P̄) / (½ (Ō + P̄)) (Chang & Hanna 2004); 0 is unbiased, > 0 the model
    under-predicts. ValueError when Ō + P̄ = 0."""
    o, p = _arrays(o, p)
    mo, mp = o.mean(), p.mean()
    if mo + mp == 0:
        raise ValueError("FB is undefined for Ō + P̄ = 0")
    return float((mo - mp) / (0.5 * (mo + mp)))


def nmse(o, p) -> float:
    """NMSE = mean((O − P)²) / (Ō·P̄) (Chang & Hanna 2004); 0 is perfect. ValueError when
    Ō·P̄ = 0."""
    o, p = _arrays(o, p)
    if o.mean() * p.mean() == 0:
        raise ValueError("NMSE is undefined for Ō·P̄ = 0")
    return float(np.mean((o - p) ** 2) / (o.mean() * p.mean()))


def _positive(o, p, name: str) -> tuple[np.ndarray, np.ndarray]:
    o, p = _arrays(o, p)
    if np.any(o <= 0) or np.any(p <= 0):
        raise ValueError(f"{name} needs positive O and P (logarithms): a signal that reaches "
                         "or crosses zero has no geometric mean; shift both by one constant "
                         "first if that is meaningful")
    return o, p


def geometric_mean_bias(o, p) -> float:
    """MG = exp(mean(ln O) − mean(ln P)) (Chang & Hanna 2004); 1 is unbiased. O and P must be
    positive: signals that cross zero raise ValueError (no silent clipping)."""
    o, p = _positive(o, p, "MG")
    return float(np.exp(np.mean(np.log(o)) - np.mean(np.log(p))))


def geometric_variance(o, p) -> float:
    """VG = exp(mean((ln O − ln P)²)) (Chang & Hanna 2004); 1 is perfect. O and P must be
    positive (ValueError otherwise)."""
    o, p = _positive(o, p, "VG")
    return float(np.exp(np.mean((np.log(o) - np.log(p)) ** 2)))


def fac2(o, p) -> float:
    """FAC2 = fraction of samples with 0.5 ≤ P/O ≤ 2 (Chang & Hanna 2004). A sample with
    O = 0 counts as within only if P = 0 too; opposite signs give P/O < 0: not within."""
    o, p = _arrays(o, p)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = p / o
    within = (ratio >= 0.5) & (ratio <= 2.0)
    within |= (o == 0) & (p == 0)
    return float(np.mean(within))


def index_of_agreement(o, p) -> float:
    """IOA = 1 − Σ(P − O)² / Σ(|P − Ō| + |O − Ō|)² (Willmott 1981); 1 is perfect agreement,
    and 1 when the denominator is 0 (O constant and P = O)."""
    o, p = _arrays(o, p)
    mo = o.mean()
    den = np.sum((np.abs(p - mo) + np.abs(o - mo)) ** 2)
    return 1.0 if den == 0 else float(1.0 - np.sum((p - o) ** 2) / den)


def unpaired_peak_accuracy(o, p) -> float:
    """UAPC2 = (max P − max O) / max O, the unpaired peak prediction accuracy of the US EPA's
    photochemical model guidance (peaks compared regardless of time); 0 is perfect, < 0 the
    model's peak is below the observed one. ValueError when max O ≤ 0."""
    o, p = _arrays(o, p)
    if o.max() <= 0:
        raise ValueError("UAPC2 needs a positive observed peak (max O > 0)")
    return float((p.max() - o.max()) / o.max())


def mean_relative_error(o, p) -> float:
    """MRE = mean((O − P) / O); 0 is perfect, > 0 the model under-predicts (the sign of FB).
    ValueError when a sample of O is 0."""
    o, p = _arrays(o, p)
    if np.any(o == 0):
        raise ValueError("MRE is undefined where O = 0")
    return float(np.mean((o - p) / o))


#: The statistical indices by their names in the tables of [pena_sfanfis].
INDICES = {"FB": fractional_bias, "NMSE": nmse, "MG": geometric_mean_bias,
           "VG": geometric_variance, "FAC2": fac2, "IOA": index_of_agreement,
           "UAPC2": unpaired_peak_accuracy, "MRE": mean_relative_error}


def indices(o, p) -> dict[str, float]:
    """Every statistical index of observed O and predicted P; NaN where one is undefined
    (see each function for when)."""
    out = {}
    for name, fn in INDICES.items():
        try:
            out[name] = fn(o, p)
        except ValueError:
            out[name] = float("nan")
    return out
