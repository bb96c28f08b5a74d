"""The Python units as they were before the symbolic form (issue 12), loaded from git history:
the baseline of tools/bench/closed_loop.py and an independent reference in tests.

``legacy_unit("controllers/pid.py", "PID")`` is the class of that file at :data:`COMMIT`, its
``@register`` decorators removed (the names now belong to the symbolic units). Nothing of it is
part of the product; it needs the repository's git history (LookupError otherwise).
"""

from __future__ import annotations

from pathlib import Path
import re
import subprocess
import types

#: The last commit with the Python PID, references and library units.
COMMIT = "c92789d"
ROOT = Path(__file__).resolve().parents[2]
_DECORATOR = re.compile(r"^@register\(.*?\)\)?\n(?=class )", re.S | re.M)
_MODULES: dict[str, types.ModuleType] = {}


def legacy_module(path: str) -> types.ModuleType:
    """The module ``path`` (repository-relative) at COMMIT, without registrations."""
    if path not in _MODULES:
        proc = subprocess.run(["git", "show", f"{COMMIT}:{path}"], cwd=ROOT,
                              capture_output=True, text=True)
        if proc.returncode != 0:
            raise LookupError(f"git history unavailable for {path} at {COMMIT}: "
                              f"{proc.stderr.strip()}")
        source = _DECORATOR.sub("", proc.stdout)
        module = types.ModuleType(f"legacy_{Path(path).stem}")
        exec(compile(source, f"{COMMIT}:{path}", "exec"), module.__dict__)
        _MODULES[path] = module
    return _MODULES[path]


def legacy_unit(path: str, name: str):
    """Class ``name`` of ``path`` at COMMIT."""
    return getattr(legacy_module(path), name)
