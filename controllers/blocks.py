"""Expression helpers for symbolic units (controllers.symbolic): nonlinear blocks, switching,
fuzzy systems and radial basis functions, as CasADi SX expressions (they accept floats too).

Everything here is a pure function of its arguments, so it composes inside F and G and is
differentiated by CasADi where a unit needs derivatives.
"""

from __future__ import annotations

import casadi as ca


def saturate(x, lower, upper):
    """clip(x, lower, upper), element-wise; lower <= upper."""
    return ca.fmin(ca.fmax(x, lower), upper)


def sat(x):
    """The unit saturation clip(x, -1, 1)."""
    return saturate(x, -1.0, 1.0)


def sign_boundary_layer(s, phi):
    """sign(s) outside the boundary layer |s| <= phi, linear s/phi inside (phi > 0): the
    continuous replacement of sign(s) that removes the chattering of sliding-mode laws."""
    return sat(s / phi)


def smooth_sign(s, epsilon):
    """tanh(s / epsilon): a smooth sign for laws that need a differentiable switching term."""
    return ca.tanh(s / epsilon)


def dead_zone(x, lower, upper):
    """0 inside [lower, upper], x − upper above, x − lower below (unit slope outside)."""
    return x - saturate(x, lower, upper)


def switch(condition, if_true, if_false):
    """if_true where ``condition`` (an SX comparison, e.g. ``s > 0``) holds, else if_false."""
    return ca.if_else(condition, if_true, if_false)


# --- fuzzy systems ----------------------------------------------------------------------------
def triangular(x, a, b, c):
    """Triangular membership: 0 outside (a, c), 1 at b, linear in between (a < b < c)."""
    return ca.fmax(ca.fmin((x - a) / (b - a), (c - x) / (c - b)), 0.0)


def trapezoidal(x, a, b, c, d):
    """Trapezoidal membership: 0 outside (a, d), 1 on [b, c] (a < b <= c < d)."""
    return ca.fmax(ca.fmin(ca.fmin((x - a) / (b - a), 1.0), (d - x) / (d - c)), 0.0)


def gaussian(x, center, width):
    """Gaussian membership exp(−(x − center)² / (2 width²))."""
    return ca.exp(-((x - center) ** 2) / (2.0 * width**2))


def rule_strengths(memberships_a: list, memberships_b: list, t_norm: str = "product") -> ca.SX:
    """Firing strengths of the full rule table of two inputs, row major: rule (i, j) =
    μ_a,i · μ_b,j (``t_norm`` "product") or min(μ_a,i, μ_b,j) ("min"); shape (len(a)·len(b),)."""
    if t_norm not in ("product", "min"):
        raise ValueError(f"t_norm must be 'product' or 'min', got {t_norm!r}")
    both = ca.fmin if t_norm == "min" else (lambda x, y: x * y)
    return ca.vertcat(*[both(ma, mb) for ma in memberships_a for mb in memberships_b])


def weighted_average(strengths, consequents, epsilon: float = 1e-12):
    """Weighted-average (centre-of-sets) defuzzification Σ w_r c_r / Σ w_r; ``epsilon`` keeps
    the quotient finite where no rule fires."""
    w, c = ca.vertcat(strengths), ca.vertcat(consequents)
    return ca.dot(w, c) / (ca.sum1(w) + epsilon)


def _normalized_exp(d2) -> ca.SX:
    """exp(−d2_l) / Σ_m exp(−d2_m), computed as exp(−(d2_l − min d2)) / Σ …: the same ratio
    without the 0/0 of plain exp far outside the universe."""
    d2 = ca.vertcat(d2)
    smallest = d2[0]
    for i in range(1, d2.numel()):
        smallest = ca.fmin(smallest, d2[i])
    mu = ca.exp(-(d2 - smallest))
    return mu / ca.sum1(mu)


def gaussian_basis(x, centers, widths) -> ca.SX:
    """Normalized fuzzy basis of one input, [octarm_mfvsc] eq. (52)–(53): ζ_l(x) =
    μ_l(x) / Σ_m μ_m(x), μ_l(x) = exp(−((x − α_l)/δ_l)²) (note: no factor 2, unlike
    :func:`gaussian`); shape (L,)."""
    return _normalized_exp(ca.vertcat(*[((x - a) / w) ** 2 for a, w in zip(centers, widths)]))


def grid_product(basis_a, basis_b) -> ca.SX:
    """The rule grid of two normalized bases, row major: (a_l1 b_l2) for l = l1·L2 + l2. For
    product memberships this *is* the normalized product basis of eq. (52):
    μ_l1 ν_l2 / Σ μ ν = (μ_l1 / Σ μ)(ν_l2 / Σ ν)."""
    a, b = ca.vertcat(basis_a), ca.vertcat(basis_b)
    return ca.vertcat(*[a[i] * b[j] for i in range(a.numel()) for j in range(b.numel())])


# --- radial basis function networks -----------------------------------------------------------
def rbf(z, centers, width) -> ca.SX:
    """Gaussian basis h_j(z) = exp(−‖z − c_j‖² / (2 b²)) for the columns c_j of ``centers``
    (shape (len(z), n)); width b > 0. Returns h, shape (n,)."""
    z = ca.vertcat(z)
    centers = centers if isinstance(centers, ca.SX) else ca.DM(centers)
    if centers.shape[0] != z.shape[0]:
        raise ValueError(f"rbf: centers must have one row per entry of z ({z.shape[0]}), got "
                         f"shape {centers.shape}")
    return ca.vertcat(*[ca.exp(-ca.sumsqr(z - centers[:, j]) / (2.0 * width**2))
                        for j in range(centers.shape[1])])
