"""FMU files: the model description, read with an error naming the file
(:func:`read_description`), and the extracted folders (:func:`checkout`): one temporary folder
per FMU file for all the units of this process that load it, so N instances share one copy of
its shared library (as N instances of one fmpy extraction do), removed when the last unit
releases it. An FMU that declares
``canBeInstantiatedOnlyOncePerProcess`` gets a folder per unit: each copy of its library is
loaded apart, with its own globals."""

from __future__ import annotations

import shutil
import tempfile
import zipfile
from pathlib import Path
from typing import Callable

from fmpy import read_model_description

#: {(resolved path, mtime ns, size): [folder, units holding it]}
_SHARED: dict[tuple[str, int, int], list] = {}


class FmuFileError(ValueError):
    """A file that is not a readable FMU (bad input); the message names it."""


def read_description(path: str | Path, unit: str | None = None):
    """fmpy's model description of the FMU at ``path``; FmuFileError (naming the file and,
    given, the unit) if the file is no zip archive or has no readable modelDescription.xml."""
    prefix = f"unit {unit!r}: " if unit else ""
    if not zipfile.is_zipfile(path):
        raise FmuFileError(f"{prefix}{path} is not an FMU: not a zip archive (empty or "
                           "truncated?)")
    try:
        return read_model_description(str(path))
    except Exception as exc:  # fmpy raises plain Exception, lxml its own, zipfile BadZipFile
        raise FmuFileError(f"{prefix}{path}: cannot read its modelDescription.xml: "
                           f"{exc}") from None


class ExtractionError(RuntimeError):
    """The FMU file could not be extracted (the message names it and the cause)."""


def checkout(path: Path, shared: bool) -> tuple[str, Callable[[], None]]:
    """(folder holding the extracted FMU ``path``, the function that releases it: call it once,
    when the unit no longer loads from it). ``shared``: reuse the folder of another unit of
    the same file (same path, modification time and size)."""
    if not shared:
        folder = _extract(path)
        return folder, lambda: shutil.rmtree(folder, ignore_errors=True)
    stat = path.stat()
    key = (str(path.resolve()), stat.st_mtime_ns, stat.st_size)
    entry = _SHARED.get(key)
    if entry is None:
        entry = _SHARED[key] = [_extract(path), 0]
    entry[1] += 1

    def release() -> None:
        entry[1] -= 1
        if entry[1] == 0:
            if _SHARED.get(key) is entry:
                del _SHARED[key]
            shutil.rmtree(entry[0], ignore_errors=True)
    return entry[0], release


def _extract(path: Path) -> str:
    """Extracts FMU ``path`` into a new temporary folder (removed again if that fails)."""
    folder = tempfile.mkdtemp(prefix="flexcosim-fmu-")
    try:
        with zipfile.ZipFile(path) as archive:
            archive.extractall(folder)
    except BaseException as exc:
        shutil.rmtree(folder, ignore_errors=True)
        if isinstance(exc, Exception):
            raise ExtractionError(f"cannot extract {path}: {exc}") from None
        raise
    return folder
