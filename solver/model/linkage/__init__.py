"""The linkage format: bodies, joints, actuators and an output, compiled to the equation format."""

from solver.model.linkage.build import derive

__all__ = ["derive"]
