"""singmap: the composition root. The ``singmap`` command (singmap.cli) wires the numerics
(solver), the job layer (jobs), the API (service) and the workers (worker) together."""

from solver import __version__

__all__ = ["__version__"]
