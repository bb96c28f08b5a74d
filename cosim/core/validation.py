"""``validate(path)``: is an FMU file usable by the master? fmpy's validation of the archive and
its modelDescription.xml, then a smoke test through the unit the master would make of it
(cosim.core.fmu_me.fmu_unit: co-simulation if the FMU has it, else model exchange; instantiate,
initialize, a few steps with the inputs at their defaults; a requested termination is fine)."""

from __future__ import annotations

from pathlib import Path
import zipfile

from fmu_src.conventions import DEFAULT_STEP

SMOKE_STEPS = 10  # steps of DEFAULT_STEP in the smoke test


def validate(path: str | Path) -> list[str]:
    """The problems found, one sentence each (empty: valid). FileNotFoundError if there is
    no such file, cosim.core.fmu_extraction.FmuFileError if it is no FMU (not a zip archive, no
    readable modelDescription.xml)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"FMU file {str(path)!r} does not exist")
    from cosim.core.fmu_me import fmu_unit
    from cosim.core.fmu_extraction import read_description
    from cosim.core.unit import Terminated
    read_description(path)  # FmuFileError (bad input) for a file that is no FMU at all
    from fmpy.validation import validate_fmu
    try:
        problems = list(validate_fmu(str(path)))
    except (zipfile.BadZipFile, KeyError, OSError) as exc:
        return [f"{path}: cannot read the archive: {exc}"]
    if problems:
        return problems
    import numpy as np
    try:
        unit = fmu_unit("smoke", path)
        try:
            unit.reset(0.0, DEFAULT_STEP)
            for k in range(SMOKE_STEPS):
                unit.advance(k * DEFAULT_STEP, DEFAULT_STEP, np.asarray(unit.input_defaults))
        except Terminated:
            pass  # the FMU ended its simulation: a valid ending
        finally:
            unit.close()
    except Exception as exc:  # report, don't crash: this is a validator
        problems.append(f"smoke test: {exc}")
    return problems
