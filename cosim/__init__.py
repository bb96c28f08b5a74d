"""flexcosim's co-simulation master: units, systems, stepping, MCAP recording."""

from cosim.run import run

__all__ = ["run"]
