"""Mechanism format, compiled model (q, Phi, L) and the builder of the systems to solve."""

from solver.model.angles import arc_interval
from solver.model.compile import Model, compile_mechanism
from solver.model.mechanism import (
    Mechanism,
    MechanismError,
    Variable,
    VelocitySpec,
    load_mechanism,
)
from solver.model.systems import (
    CONFIG,
    FORWARD,
    INVERSE,
    Kernel,
    Orthogonal,
    SystemSpec,
    build_system,
    check_spec,
    lift,
    other_side,
)

__all__ = [
    "CONFIG",
    "FORWARD",
    "INVERSE",
    "Kernel",
    "Mechanism",
    "MechanismError",
    "Model",
    "Orthogonal",
    "SystemSpec",
    "Variable",
    "VelocitySpec",
    "arc_interval",
    "build_system",
    "check_spec",
    "compile_mechanism",
    "lift",
    "load_mechanism",
    "other_side",
]
