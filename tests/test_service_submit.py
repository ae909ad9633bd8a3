"""The API does I/O only: a submission is validated and queued, and a worker pre-paves it."""

from __future__ import annotations

import time

from service_support import all_boxes, box_set, mechanism, solved_records, wait_until

from solver.model import build_system
from solver.paver import solve_paver
from solver.run import SPECS, checked_model

SLOW = {"prepave_boxes": 100_000, "prepave_seconds": 60.0}  # the pre-pave is the whole paving
SIGMA = 0.005  # 17,439 boxes processed: about a second (at 0.1 a fast host took 0.3 s)


def prepave_seconds(name: str, sigma: float, settings) -> float:
    """Wall seconds of the pre-pave of a mechanism's inverse system, in this process."""
    model = checked_model(mechanism(name), "singular")
    paver = solve_paver(build_system(model, SPECS["inverse"]), model)
    started = time.perf_counter()
    paver.run(sigma, None, settings.policy().limits(True, settings.max_boxes, None))
    return time.perf_counter() - started


def test_a_slow_pre_pave_still_posts_fast_and_the_job_equals_the_cli(
        service_settings, fleet_factory):
    from fastapi.testclient import TestClient

    from service.app import create_app

    settings = service_settings.model_copy(update=SLOW)
    slow = prepave_seconds("arm2r", SIGMA, settings)
    assert slow > 0.4  # what the POST took when the API pre-paved
    with TestClient(create_app(settings)) as client:
        started = time.perf_counter()
        response = client.post("/v1/jobs", json={"mechanism": mechanism("arm2r"),
                                                 "options": {"sigma": SIGMA, "classify": False}})
        posted = time.perf_counter() - started
        assert response.status_code == 202 and response.json()["status"] == "queued"
        assert posted < min(0.5, slow / 4)
        job_id = response.json()["id"]
        fleet_factory(settings).start(2)
        info = wait_until(client, job_id, timeout=300)
        assert info["status"] == "done"
        assert box_set(all_boxes(client, job_id, limit=500)) == box_set(
            solved_records("arm2r", SIGMA))
