"""A linkage (bodies, joints, actuators, output) -> the equation format, as a plain dict."""

from __future__ import annotations

from typing import Any

from pydantic import ValidationError

from solver.model.compile import compile_mechanism
from solver.model.linkage.mobility import check_mobility
from solver.model.linkage.plane import PlanarDerivation
from solver.model.linkage.schema import Linkage
from solver.model.linkage.space import SpatialDerivation
from solver.model.mechanism import Mechanism, MechanismError, validation_error


def derive(data: dict[str, Any]) -> dict[str, Any]:
    """The equation-format mechanism of a linkage document; raises MechanismError.

    The result is validated, and the linkage's mobility checked at an assembled configuration.
    """
    try:
        link = Linkage.model_validate(data)
    except ValidationError as err:
        raise validation_error(err) from None
    derivation = (PlanarDerivation if link.space == "plane" else SpatialDerivation)(link)
    mechanism = {
        "name": link.name,
        "description": derivation.description(),
        "variables": derivation.variables,
        "equations": derivation.equations,
    }
    try:
        model = compile_mechanism(Mechanism.model_validate(mechanism))
    except ValidationError as err:
        raise derivation.located(validation_error(err)) from None
    except MechanismError as err:
        raise derivation.located(err) from None
    check_mobility(model, derivation.sources)
    return mechanism
