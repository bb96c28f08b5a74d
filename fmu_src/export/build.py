"""Turn a PlantModel into an FMU: sources, modelDescription.xml, documentation, gcc, zip.

Every FMU has both interfaces, co-simulation and model exchange, in one binary built from the
shared runtime (``runtime/``) and the plant's generated code, for FMI 2.0 or FMI 3.0 (one FMI
layer per binary, so its exports are exactly that version's API). Its ``sources/`` rebuild the
binary with any FMI build tool (FMI 2 ``<SourceFiles>``, FMI 3 ``sources/buildDescription.xml``).

``build_fmu(model, path)`` writes one FMU; ``plant_fmu(plant, ...)`` (fmu_src.export.cached,
importable from here too) does the same through the content-addressed cache, so a scenario
run rebuilds nothing that has not changed. The steps, for timing them one by one
(tools/bench/gen.py): :func:`exported_model`, :func:`stage_fmu`, :func:`compile_binary` on
:func:`binary_path`, :func:`zip_fmu`.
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

from fmu_src.conventions import FMU_SUFFIX, fmi_version_number
from fmu_src.export import codegen
from fmu_src.export.cached import plant_fmu  # noqa: F401  (the cached API, kept importable here)
from fmu_src.export.documentation import documentation_html
from fmu_src.export.resources import resource_files
from fmu_src.model.lagrange import PlantModel
from fmu_src.model.deviations import with_deviations
from fmu_src.model.geometry_outputs import with_geometry_outputs
from fmu_src.model.lie_outputs import with_lie_outputs
from fmu_src.export.model_description import build_description_xml, model_description_xml

RUNTIME_DIR = Path(__file__).parents[1] / "runtime"
RUNTIME_SOURCES = ("fcs_log.c", "fcs_plant.c", "fcs_linalg.c", "fcs_radau.c",
                   "fcs_resolution.c", "fcs_stiffness.c", "fcs_solver.c", "fcs_instance.c",
                   "fcs_machine.c", "fcs_me.c", "fcs_state.c", "fcs_partials.c",
                   "fcs_discrete.c")
RUNTIME_HEADERS = ("fcs_model.h", "fcs_log.h", "fcs_plant.h", "fcs_linalg.h", "fcs_radau.h",
                   "fcs_resolution.h", "fcs_stiffness.h", "fcs_solver.h", "fcs_instance.h",
                   "fcs_machine.h", "fcs_me.h", "fcs_state.h", "fcs_partials.h",
                   "fcs_discrete.h")
#: The FMI layer of each version, the binary's only exported functions.
FMI_LAYERS = {2: "fmi2.c", 3: "fmi3.c"}
#: Binary folders: FMI 2 platform names, FMI 3 platform tuples.
PLATFORM_DIRS = {2: "linux64", 3: "x86_64-linux"}
#: The Python modules that write an FMU's text files: part of its token.
GENERATORS = ("codegen.py", "model_description.py", "documentation.py", "build.py",
              "resources.py")
SOURCE_FILES = ["all.c"]
CFLAGS = ("-O2", "-fPIC", "-shared", "-fvisibility=hidden", "-std=c99",
          "-Wall", "-Wextra", "-Wpedantic", "-Werror")


class BuildError(RuntimeError):
    """The C compiler rejected the generated sources (message holds its output)."""


def _amalgamation(fmi_version: int) -> str:
    """``all.c``: the one translation unit the FMU's build descriptions list."""
    runtime = "\n".join(f'#include "{name}"'
                        for name in RUNTIME_SOURCES + (FMI_LAYERS[fmi_version],))
    return ("/* One translation unit: generated plant code plus the shared runtime. */\n"
            "#define CASADI_SYMBOL_EXPORT /* CasADi entry points stay hidden */\n"
            "#if defined(__GNUC__)\n#pragma GCC diagnostic push\n"
            '#pragma GCC diagnostic ignored "-Wunused-parameter"\n#endif\n'
            '#include "plant_casadi.c"\n'
            "#if defined(__GNUC__)\n#pragma GCC diagnostic pop\n#endif\n"
            '#include "model.c"\n'
            f"{runtime}\n")


def write_sources(model: PlantModel, directory: Path, fmi_version: int | str = 2,
                  resources: dict[str, bytes] | None = None) -> str:
    """Write every C source into ``directory``; returns the instantiation token (GUID).

    The token is derived from the sources, the variable table, the FMI version, the
    generators and the FMU's ``resources`` ({path: content}), so it changes exactly when the
    FMU's content does.
    """
    fmi_version = fmi_version_number(fmi_version)
    directory.mkdir(parents=True, exist_ok=True)
    codegen.generate(model, directory, token="{}")
    digest = hashlib.sha256(f"FMI {fmi_version}".encode())
    digest.update((directory / "plant_casadi.c").read_bytes())
    digest.update(json.dumps([v.__dict__ for v in codegen.variables(model)],
                             default=str).encode())
    digest.update(json.dumps([(L.what, L.severity, L.explanation) for L in model.limits])
                  .encode())
    for name, content in sorted((resources or {}).items()):
        digest.update(name.encode() + content)
    token = with_runtime(directory, fmi_version, digest, GENERATORS)
    (directory / "model.c").write_text(codegen.model_table_c(model, token))
    return token


def with_runtime(directory: Path, fmi_version: int, digest, generators) -> str:
    """Copy the runtime and the FMI layer into ``directory`` and write ``all.c``; returns the
    token: ``digest`` (of the generated parts) updated with the runtime and the
    ``generators`` (file names in this folder)."""
    for name in RUNTIME_SOURCES + RUNTIME_HEADERS + (FMI_LAYERS[fmi_version],):
        shutil.copy(RUNTIME_DIR / name, directory / name)
        digest.update((RUNTIME_DIR / name).read_bytes())
    for name in generators:
        digest.update((Path(__file__).parent / name).read_bytes())
    (directory / "all.c").write_text(_amalgamation(fmi_version))
    return "{" + str(uuid.UUID(digest.hexdigest()[:32])) + "}"


def stage_fmu(model: PlantModel, root: Path, fmi_version: int | str = 2) -> str:
    """Everything of the FMU but its binary, in folder ``root``; returns its token."""
    fmi_version = fmi_version_number(fmi_version)
    resources = resource_files(model)
    token = write_sources(model, root / "sources", fmi_version, resources)
    for name, content in resources.items():
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_bytes(content)
    xml = model_description_xml(model, token, source_files=SOURCE_FILES,
                                generated=datetime.datetime.now(datetime.timezone.utc),
                                fmi_version=fmi_version)
    write_descriptions(root, model.name, fmi_version, xml,
                       documentation_html(model, fmi_version, token))
    return token


def write_descriptions(root: Path, identifier: str, fmi_version: int, xml: str,
                       html: str) -> None:
    """modelDescription.xml, FMI 3's sources/buildDescription.xml, documentation/index.html."""
    (root / "modelDescription.xml").write_text(xml)
    if fmi_version == 3:
        (root / "sources" / "buildDescription.xml").write_text(
            build_description_xml(identifier, SOURCE_FILES))
    (root / "documentation").mkdir(exist_ok=True)
    (root / "documentation" / "index.html").write_text(html)


def binary_path(root: Path, identifier: str, fmi_version: int | str) -> Path:
    """Where the FMU's Linux x86_64 shared object goes, relative to its root ``root``."""
    return root / "binaries" / PLATFORM_DIRS[fmi_version_number(fmi_version)] / f"{identifier}.so"


def compile_binary(sources: Path, library: Path) -> None:
    """gcc the amalgamation into ``library`` (a Linux x86_64 shared object)."""
    include = Path(fmpy.__file__).parent / "c-code"
    library.parent.mkdir(parents=True, exist_ok=True)
    cmd = ["gcc", *CFLAGS, f"-I{include}", f"-I{sources}", str(sources / "all.c"),
           "-o", str(library), "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise BuildError(f"gcc failed building {library.name}:\n{proc.stderr}")


def zip_fmu(root: Path, path: Path) -> Path:
    """Zip folder ``root`` into the FMU file ``path`` (atomically); returns ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_suffix(f"{FMU_SUFFIX}.{os.getpid()}.part")
    with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as zf:
        for file in sorted(root.rglob("*")):
            if file.is_file():
                zf.write(file, file.relative_to(root).as_posix())
    os.replace(partial, path)
    return path


def exported_model(model: PlantModel, geometry_outputs: bool = False) -> PlantModel:
    """The model as its FMU exposes it: true-plant deviations ``delta.*`` of its parameters,
    its outputs (with ``geometry_outputs``, then its geometry's coordinates,
    fmu_src.model.geometry_outputs), and the Lie outputs of the nominal model."""
    true = with_deviations(model)
    if geometry_outputs:
        true = with_geometry_outputs(true)
    return with_lie_outputs(true, nominal=model)[0]


def build_fmu(model: PlantModel, path: Path | str, fmi_version: int | str = 2,
              geometry_outputs: bool = False) -> Path:
    """Build the FMU (FMI ``fmi_version``, co-simulation and model exchange) of ``model`` at
    ``path``; returns ``path``. ``geometry_outputs``: the geometry's coordinates are outputs
    too (default off: the FMU's interface is the plant's own)."""
    fmi_version = fmi_version_number(fmi_version)
    model = exported_model(model, geometry_outputs)
    return built_fmu(lambda root: stage_fmu(model, root, fmi_version), model.name, fmi_version,
                     path)


def built_fmu(stage, identifier: str, fmi_version: int, path: Path | str) -> Path:
    """Stage (``stage(root)`` writes everything but the binary), compile and zip an FMU at
    ``path``."""
    with tempfile.TemporaryDirectory(prefix="flexcosim-build-") as tmp:
        root = Path(tmp)
        stage(root)
        compile_binary(root / "sources", binary_path(root, identifier, fmi_version))
        return zip_fmu(root, Path(path))
