"""Builds an FMU from CasADi's ``DaeBuilder.export_fmu`` (FMI 3.0 model exchange): CasADi
writes the C sources and modelDescription.xml, gcc compiles them against fmpy's FMI headers,
and the archive is zipped here."""

from __future__ import annotations

import os
import subprocess
import zipfile
from pathlib import Path

import fmpy


def export_casadi_fmu(dae, folder: Path) -> Path:
    """``folder``/<name>.fmu of the DaeBuilder ``dae`` (sources written into ``folder``)."""
    folder.mkdir(parents=True, exist_ok=True)
    cwd = os.getcwd()
    os.chdir(folder)  # export_fmu writes into the current directory
    try:
        files = dae.export_fmu({"no_warning": True, "with_serialization": False})
    finally:
        os.chdir(cwd)
    name = dae.name()
    library = folder / f"{name}{fmpy.sharedLibraryExtension}"
    headers = os.path.join(os.path.dirname(fmpy.__file__), "c-code")
    sources = [str(folder / f) for f in files if f.endswith(".c")]
    subprocess.run(["gcc", "-shared", "-fPIC", "-O2", f"-I{headers}", *sources, "-o",
                    str(library), "-lm"], check=True, capture_output=True)
    fmu = folder / f"{name}.fmu"
    with zipfile.ZipFile(fmu, "w") as archive:
        archive.write(folder / "modelDescription.xml", "modelDescription.xml")
        archive.write(library, f"binaries/{fmpy.platform_tuple}/{library.name}")
        for local, inside in files.items():
            if local != "modelDescription.xml":
                archive.write(folder / local, inside)
    return fmu
