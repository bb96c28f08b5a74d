"""The one random-seed mechanism of flexcosim's random units (noise, stochastic disturbances).

A random unit declares the parameter ``seed`` (:data:`SEED`: a whole number in [0, 2^53], or
None). Its draws come from the generator of the compiled runtime (runtime/fcs_discrete.h:
splitmix64 words through Box–Muller, a function of seed, sample and draw index only), so a
reset unit, an FMU restored from a saved state and an exported FMU given the same seed all
repeat the same stream. With None the unit draws fresh entropy once, at construction, and
keeps it, so a rerun from the recorded metadata (``describe()["seed"]``) repeats the run.

A scenario's ``[run] seed`` gives each random unit without a seed of its own the seed
:func:`derive_seed` (run seed, unit name): units get independent streams that do not change when
other units are added or removed.
"""

from __future__ import annotations

import hashlib
from numbers import Integral
import secrets

from cosim.core.params import Param
from fmu_src.model.discrete import MAX_SEED

_SEED_BITS = 53  # seeds are FMU parameters: doubles hold whole numbers up to 2^53 exactly


def check_seed(seed) -> int | None:
    """``seed`` as an int ≥ 0, or None; ValueError otherwise."""
    if seed is None:
        return None
    if isinstance(seed, bool) or not isinstance(seed, Integral) or seed < 0:
        raise ValueError(f"seed must be a whole number >= 0 or None, got {seed!r}")
    return int(seed)


def derive_seed(run_seed: int, unit_name: str) -> int:
    """Seed of unit ``unit_name`` in a run seeded ``run_seed``: the first 53 bits of
    SHA-256("<run_seed>/<unit_name>") (stable across Python versions and platforms)."""
    digest = hashlib.sha256(f"{check_seed(run_seed)}/{unit_name}".encode()).digest()
    return int.from_bytes(digest[:8], "little") >> (64 - _SEED_BITS)


def fresh_seed() -> int:
    """A seed from the operating system's entropy (for a unit given none)."""
    return secrets.randbits(_SEED_BITS)


#: The seed parameter every random unit declares (None: drawn once and recorded).
SEED = Param("seed", "int", None, "random seed (none: drawn once and recorded)", lower=0,
             upper=MAX_SEED, nullable=True)
