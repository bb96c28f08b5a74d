"""The runtime's N(0, 1) stream (runtime/fcs_discrete.h) written again in Python from its
documentation: splitmix64 words through Box–Muller (cosine branch). An independent reference
for the random units' draws."""

import math

MASK = 2**64 - 1
GOLDEN = 0x9E3779B97F4A7C15


def word(seed: int, i: int) -> int:
    z = (seed + (i + 1) * GOLDEN) & MASK
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK
    return z ^ (z >> 31)


def normal(seed: int, k: int, nw: int, j: int) -> float:
    """Draw j of sample k of a unit drawing nw numbers per sample."""
    i = 2 * (k * nw + j)
    u1 = ((word(seed, i) >> 11) + 1) / 2.0**53
    u2 = (word(seed, i + 1) >> 11) / 2.0**53
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)
