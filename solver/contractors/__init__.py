"""Contractors: operations that shrink a box without losing any solution of the system."""

from solver.contractors.linearization import Linearization
from solver.contractors.lp import LPShrink
from solver.contractors.propagation import Propagation
from solver.contractors.weyl import WeylContractor

__all__ = ["LPShrink", "Linearization", "Propagation", "WeylContractor"]
