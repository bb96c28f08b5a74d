"""Turn a PlantModel into an FMI 2.0 co-simulation FMU: sources, modelDescription.xml, gcc, zip.

``build_fmu(model, path)`` writes one FMU; ``plant_fmu(plant_id, ...)`` does the same through a
content-addressed cache (``$FLEXCOSIM_CACHE``, default ``~/.cache/flexcosim``), so a scenario
run rebuilds nothing that has not changed.
"""

from __future__ import annotations

import datetime
import hashlib
import json
import os
from pathlib import Path
import shutil
import subprocess
import tempfile
import uuid
import zipfile

import fmpy

from fmu_src import codegen
from fmu_src.lagrange import PlantModel
from fmu_src.deviations import with_deviations
from fmu_src.lie_outputs import with_lie_outputs
from fmu_src.model_description import model_description_xml
from fmu_src.plants import load_plant

RUNTIME_DIR = Path(__file__).parent / "runtime"
RUNTIME_SOURCES = ("fcs_instance.c", "fcs_linalg.c", "fcs_solver.c", "fmi2_cs.c")
RUNTIME_HEADERS = ("fcs_model.h", "fcs_instance.h", "fcs_linalg.h", "fcs_solver.h")
CFLAGS = ("-O2", "-fPIC", "-shared", "-fvisibility=hidden", "-std=c99",
          "-Wall", "-Wextra", "-Wpedantic", "-Werror")
PLATFORM_DIR = "linux64"


class BuildError(RuntimeError):
    """The C compiler rejected the generated sources (message holds its output)."""


def _amalgamation() -> str:
    """``all.c``: the one translation unit listed in <SourceFiles>."""
    runtime = "\n".join(f'#include "{name}"' for name in RUNTIME_SOURCES)
    return ("/* One translation unit: generated plant code plus the shared runtime. */\n"
            "#define CASADI_SYMBOL_EXPORT /* CasADi entry points stay hidden */\n"
            "#if defined(__GNUC__)\n#pragma GCC diagnostic push\n"
            '#pragma GCC diagnostic ignored "-Wunused-parameter"\n#endif\n'
            '#include "plant_casadi.c"\n'
            "#if defined(__GNUC__)\n#pragma GCC diagnostic pop\n#endif\n"
            '#include "model.c"\n'
            f"{runtime}\n")


def write_sources(model: PlantModel, directory: Path) -> str:
    """Write every C source into ``directory``; returns the instantiation token (GUID).

    The token is derived from the sources and the variable table, so it changes exactly when
    the FMU's content does.
    """
    directory.mkdir(parents=True, exist_ok=True)
    codegen.generate(model, directory, token="{}")
    digest = hashlib.sha256()
    for name in ("plant_casadi.c",):
        digest.update((directory / name).read_bytes())
    digest.update(json.dumps([v.__dict__ for v in codegen.variables(model)],
                             default=str).encode())
    digest.update(json.dumps([(L.what, L.severity, L.explanation) for L in model.limits])
                  .encode())
    for name in RUNTIME_SOURCES + RUNTIME_HEADERS:
        shutil.copy(RUNTIME_DIR / name, directory / name)
        digest.update((RUNTIME_DIR / name).read_bytes())
    token = "{" + str(uuid.UUID(digest.hexdigest()[:32])) + "}"
    codegen.generate(model, directory, token=token)
    (directory / "all.c").write_text(_amalgamation())
    return token


def compile_binary(sources: Path, library: Path) -> None:
    """gcc the amalgamation into ``library`` (a Linux x86_64 shared object)."""
    include = Path(fmpy.__file__).parent / "c-code"
    library.parent.mkdir(parents=True, exist_ok=True)
    cmd = ["gcc", *CFLAGS, f"-I{include}", f"-I{sources}", str(sources / "all.c"),
           "-o", str(library), "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise BuildError(f"gcc failed building {library.name}:\n{proc.stderr}")


def exported_model(model: PlantModel) -> PlantModel:
    """The model as its FMU exposes it: true-plant deviations ``delta.*`` of its parameters,
    its outputs, and the Lie outputs of the nominal model."""
    return with_lie_outputs(with_deviations(model), nominal=model)[0]


def build_fmu(model: PlantModel, path: Path | str) -> Path:
    """Build the FMI 2.0 co-simulation FMU of ``model`` at ``path``; returns ``path``."""
    return _build(exported_model(model), Path(path))


def _build(model: PlantModel, path: Path) -> Path:
    with tempfile.TemporaryDirectory(prefix="flexcosim-build-") as tmp:
        root = Path(tmp)
        token = write_sources(model, root / "sources")
        xml = model_description_xml(model, token, source_files=["all.c"],
                                    generated=datetime.datetime.now(datetime.timezone.utc))
        (root / "modelDescription.xml").write_text(xml)
        compile_binary(root / "sources", root / "binaries" / PLATFORM_DIR / f"{model.name}.so")
        path.parent.mkdir(parents=True, exist_ok=True)
        partial = path.with_suffix(".fmu.part")
        with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as zf:
            for file in sorted(root.rglob("*")):
                if file.is_file():
                    zf.write(file, file.relative_to(root).as_posix())
        os.replace(partial, path)
    return path


def cache_dir() -> Path:
    """Where built FMUs are kept, keyed by content."""
    return Path(os.environ.get("FLEXCOSIM_CACHE", Path.home() / ".cache" / "flexcosim"))


def plant_fmu(plant_id: str, parameters: dict[str, float] | None = None,
              options: dict | None = None, output: Path | str | None = None) -> Path:
    """The FMU of ``plant_id`` with start values ``parameters`` and build ``options``.

    Built once per content (sources + variable table) and cached; copied to ``output`` if given.
    Raises KeyError for an unknown plant or parameter.
    """
    model = load_plant(plant_id, **(options or {}))
    if parameters:
        model = model.with_values(parameters)
    model = exported_model(model)
    with tempfile.TemporaryDirectory(prefix="flexcosim-key-") as tmp:
        token = write_sources(model, Path(tmp))
    cached = cache_dir() / "fmus" / token.strip("{}") / f"{plant_id}.fmu"
    if not cached.exists():
        _build(model, cached)
    if output is None:
        return cached
    output = Path(output)
    output.parent.mkdir(parents=True, exist_ok=True)
    shutil.copy(cached, output)
    return output
