"""``flexcosim export``: a recorded run as one table per unit (CSV or Parquet) in a folder.

Each unit's file ``<unit>.csv`` / ``<unit>.parquet`` has the time column ``t [s]`` (a name no
port can have: ports are dotted identifiers, so a port named ``t`` cannot collide with it) and
one column per recorded port (dotted names as recorded) of the port's type
(cosim.recording.reader: float64, float32, int8 … uint64, bool; CSV writes integers as
integers and Booleans as True/False, Parquet keeps the dtypes); ``metadata.json`` holds every
metadata record of the run (scenario text, versions, parameters, stop record) and, for a
damaged file, ``"damage"``: the parts that could not be read.
"""

from __future__ import annotations

import json
from os import PathLike
from pathlib import Path

from cosim.recording.reader import read, read_metadata

FORMATS = ("csv", "parquet")
TIME_COLUMN = "t [s]"


def export(path: str | PathLike, folder: str | PathLike, fmt: str = "csv",
           damage: list | None = None) -> list[Path]:
    """Writes the tables of MCAP ``path`` into ``folder`` (created); returns the files.
    ``damage``: None reads strictly (a damaged file raises DamagedFileError); a list receives
    the damaged parts (cosim.recording.scan.Damage), and every intact part is exported."""
    if fmt not in FORMATS:
        raise ValueError(f"format {fmt!r}: expected one of {list(FORMATS)}")
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"MCAP file {str(path)!r} does not exist")
    strict = damage is None
    frames = read(path, None if strict else damage)
    meta = read_metadata(path, None if strict else [])
    if damage:
        meta["damage"] = [str(part) for part in damage]
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    files = []
    for unit, df in frames.items():
        out = folder / f"{unit}.{fmt}"
        if fmt == "csv":
            df.to_csv(out, float_format="%.17g", index_label=TIME_COLUMN)
        else:
            df.rename_axis(TIME_COLUMN).reset_index().to_parquet(out, index=False)
        files.append(out)
    meta_file = folder / "metadata.json"
    meta_file.write_text(json.dumps(meta, indent=2))
    return files + [meta_file]
