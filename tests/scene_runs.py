"""Scenarios whose plants bend visibly, shared by the scene and animation tests, and the
recorded row nearest a time."""

import numpy as np

#: The flexible link under a 2 V step at 20 ms, 0.3 s: the beam bends.
FLEXIBLE_LINK = """
connections = ["volts.r -> plant.V"]
[run]
stop_time = 0.3
[units.plant]
plant = "flexible_link"
[units.volts]
type = "step"
parameters = { initial = 0.0, final = 2.0, time = 0.02 }
"""
#: The continuum robot under a 6 N step of F11 at 50 ms, 0.4 s: the arm curls.
CONTINUUM = """
connections = ["force.r -> plant.F11"]
[run]
stop_time = 0.4
[units.plant]
plant = "continuum_robot"
[units.force]
type = "step"
parameters = { initial = 0.0, final = 6.0, time = 0.05 }
"""


def row_at(table, t: float):
    """The row of ``table`` (a unit's DataFrame indexed by t [s]) nearest ``t``."""
    return table.iloc[int(np.argmin(np.abs(table.index.to_numpy() - t)))]
