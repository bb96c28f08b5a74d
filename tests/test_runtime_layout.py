"""The C runtime's structure: headers include only layers below them (no cycle; the solvers do
not know the instance), and the FMI layers take the states each function may be called in
from the one table of fcs_machine.c, not from masks of their own."""

from __future__ import annotations

import re

from fmu_src.export.build import FMI_LAYERS, RUNTIME_DIR, RUNTIME_HEADERS

INCLUDE = re.compile(r'#include "(fcs_\w+\.h)"')


def includes(name: str) -> set[str]:
    return set(INCLUDE.findall((RUNTIME_DIR / name).read_text()))


def test_the_runtime_headers_form_no_include_cycle():
    graph = {h: includes(h) for h in RUNTIME_HEADERS}
    state: dict[str, str] = {}

    def visit(node: str, path: list[str]) -> None:
        state[node] = "open"
        for nxt in graph[node]:
            assert state.get(nxt) != "open", " -> ".join(path + [node, nxt])
            if nxt not in state:
                visit(nxt, path + [node])
        state[node] = "done"

    for header in graph:
        if header not in state:
            visit(header, [])


def test_the_solvers_do_not_know_the_instance():
    for name in ("fcs_solver.h", "fcs_solver.c", "fcs_resolution.h", "fcs_resolution.c",
                 "fcs_plant.h", "fcs_plant.c"):
        text = (RUNTIME_DIR / name).read_text()
        assert "fcs_instance.h" not in includes(name) and "FcsInstance" not in text, name


def test_both_fmi_layers_take_the_allowed_states_from_the_shared_table():
    table = (RUNTIME_DIR / "fcs_machine.c").read_text()
    for version, layer in FMI_LAYERS.items():
        text = (RUNTIME_DIR / layer).read_text()
        calls = re.findall(r"fcs_enter\(\w+, ([^)]*)\)", text)
        assert calls and all(re.fullmatch(r"FCS_FN_[A-Z_]+", c) for c in calls), calls
        assert "FCS_ST_ANY" not in text and "READABLE" not in text
        for fn in set(calls):
            row = re.search(rf"\[{fn}\] = \{{\{{([^}}]*)\}}", table)
            assert row, fn
            names = [n.strip() for n in row[1].split(",")]
            assert names[version - 2].startswith(f'"fmi{version}'), (fn, names)
