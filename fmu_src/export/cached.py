"""A plant's FMU through the content-addressed cache (fmu_src.cache): built once per content.

The key is made from the plant module's source, its build options and parameter start values,
the FMI version and the generator's sources, so finding a cached FMU derives, generates and
compiles nothing (and imports no CasADi). A damaged entry is discarded and rebuilt.
"""

from __future__ import annotations

from pathlib import Path
import shutil

from fmu_src import cache
from fmu_src.conventions import FMU_SUFFIX, fmi_version_number
from fmu_src.plants import PlantSource, find_plant


def fmu_key(source: PlantSource, parameters: dict[str, float] | None, options: dict | None,
            fmi_version: int, geometry_outputs: bool = False) -> str:
    """The cache key of a plant's FMU (no derivation)."""
    return cache.content_key(what="fmu", plant=source.id, source=source.digest,
                             options=options or {},
                             parameters={k: float(v) for k, v in (parameters or {}).items()},
                             fmi_version=fmi_version, geometry_outputs=bool(geometry_outputs))


def plant_fmu(plant: str | PlantSource, parameters: dict[str, float] | None = None,
              options: dict | None = None, output: Path | str | None = None,
              fmi_version: int | str = 2, geometry_outputs: bool = False) -> Path:
    """The FMU (FMI ``fmi_version``: 2, 3, "2.0" or "3.0") of ``plant`` (a plant id, a plant
    module's path or a PlantSource) with start values ``parameters`` and build ``options``;
    ``geometry_outputs``: the plant's geometry is output too (fmu_src.export.build.build_fmu).

    Taken from the cache, else built and cached; copied to ``output`` if given. Raises
    KeyError for an unknown plant or parameter.
    """
    fmi_version = fmi_version_number(fmi_version)
    source = find_plant(plant)
    key = fmu_key(source, parameters, options, fmi_version, geometry_outputs)
    name = source.id + FMU_SUFFIX
    cached = cache.lookup("fmus", key, name)
    if cached is None:
        cached = cache.store("fmus", key, name, lambda path: _build(
            source, parameters, options, fmi_version, geometry_outputs, path))
    if output is None:
        return cached
    output = Path(output)
    output.parent.mkdir(parents=True, exist_ok=True)
    shutil.copy(cached, output)
    return output


def _build(source: PlantSource, parameters, options, fmi_version: int,
           geometry_outputs: bool, path: Path) -> None:
    from fmu_src.export.build import build_fmu
    from fmu_src.plants import load_plant
    model = load_plant(source, **(options or {}))
    if parameters:
        model = model.with_values(parameters)
    build_fmu(model, path, fmi_version, geometry_outputs)
