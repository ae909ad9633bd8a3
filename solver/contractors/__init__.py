"""Contractors: operations that shrink a box without losing any solution of the system."""

from solver.contractors.kernel import KernelContractor
from solver.contractors.linearization import Linearization
from solver.contractors.lp import LPShrink
from solver.contractors.propagation import Propagation

__all__ = ["KernelContractor", "LPShrink", "Linearization", "Propagation"]
