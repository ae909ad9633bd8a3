"""The paper's manipulator through the service: the same classified boxes as the CLI.

Its inputs are held to the window of test_solve_planar (joint limits tA in [0.4, 1],
tE in [2.4, 3]) and sigma is 0.5, so that the whole comparison (real Redis, two real RQ worker
processes, then ``singmap classify`` on two processes) runs in CI in a few minutes; it still has
forward and inverse singularities (133 boxes) and the joint-limit chords.
"""

from __future__ import annotations

from service_support import box_set, submit, wait_until
from test_solve_planar import INPUT_WINDOW, windowed_mechanism

from jobs import pipeline
from solver.model import compile_mechanism, load_mechanism

SIGMA = 0.5


def test_planar_job_equals_singmap_classify(client, fleet):
    mechanism = windowed_mechanism(INPUT_WINDOW)
    fleet.start(2)
    job_id = submit(client, mechanism, sigma=SIGMA)
    info = wait_until(client, job_id, timeout=1800, poll=1.0)
    assert info["status"] == "done", info
    served = client.get(f"/v1/jobs/{job_id}/result").json()
    model = compile_mechanism(load_mechanism(mechanism))
    document = pipeline.classify(model, sigma=SIGMA, processes=2)
    assert {"forward", "inverse"} <= document["summary"]["by_source"].keys()
    assert box_set(served["boxes"]) == box_set(document["boxes"])
    assert served["summary"] == document["summary"]
