"""An infeasible system gives no boxes, and says its run was complete."""

import pytest

from jobs.pipeline import solve
from solver.model import compile_mechanism, load_mechanism

INFEASIBLE = {
    "circle outside its box": {
        "variables": [
            {"name": "x", "kind": "real", "range": [-1, 1]},
            {"name": "y", "kind": "real", "range": [-1, 1]},
        ],
        "equations": ["x**2 + y**2 = 4"],
    },
    "circle and a line that misses it": {
        "variables": [
            {"name": "x", "kind": "real", "range": [-3, 3]},
            {"name": "y", "kind": "real", "range": [-3, 3]},
        ],
        "equations": ["x**2 + y**2 - 1", "x + y - 2"],
    },
    "four-bar whose links cannot close": {
        "variables": [
            {"name": "t1", "kind": "angle"},
            {"name": "t2", "kind": "angle"},
            {"name": "t3", "kind": "angle"},
        ],
        "equations": [
            "cos(t1) + cos(t2) - cos(t3) - 5",
            "sin(t1) + sin(t2) - sin(t3)",
        ],
    },
}


@pytest.mark.parametrize("name", INFEASIBLE)
@pytest.mark.parametrize("processes", [1, 2])
def test_infeasible_system_gives_no_boxes(name, processes):
    model = compile_mechanism(load_mechanism({"name": name, **INFEASIBLE[name]}))
    records, stats = solve(model, "config", 0.05, processes=processes)
    assert records == []
    assert stats["complete"]
    assert stats["boxes_processed"] >= 1
