"""The paper's manipulator through the service: the same classified boxes as the CLI (slow)."""

from __future__ import annotations

import pytest
from service_support import box_set, mechanism, submit, wait_until

from solver import pipeline
from solver.model import compile_mechanism, load_mechanism

SIGMA = 1.0


@pytest.mark.slow
def test_planar_job_equals_singmap_classify(client, fleet):
    fleet.start(2)
    job_id = submit(client, mechanism("planar_2dof"), sigma=SIGMA)
    info = wait_until(client, job_id, timeout=3600, poll=1.0)
    assert info["status"] == "done", info
    served = client.get(f"/v1/jobs/{job_id}/result").json()
    model = compile_mechanism(load_mechanism(mechanism("planar_2dof")))
    document = pipeline.classify(model, sigma=SIGMA, processes=2)
    assert box_set(served["boxes"]) == box_set(document["boxes"])
    assert served["summary"] == document["summary"]
