"""Fleet consistency: a job records its library versions; a worker whose versions differ
leaves its tasks for a matching worker (real Redis, real RQ worker processes)."""

from __future__ import annotations

import json
import time

from service_support import (
    all_boxes,
    box_set,
    mechanism,
    solved_records,
    submit,
    wait_for_log,
    wait_until,
)

from jobs.keys import JobKeys
from jobs.versions import differences, versions

REFUSAL = "not running its tasks here"


def test_versions_name_the_libraries_and_compare() -> None:
    found = versions()
    assert {"singmap", "numpy", "scipy", "numba", "llvmlite", "highspy", "blas",
            "lapack"} <= found.keys()
    assert all(isinstance(v, str) and v for v in found.values())
    assert differences(found) == {}
    assert differences({**found, "numpy": "0.0"}) == {"numpy": ("0.0", found["numpy"])}


def test_mismatched_worker_leaves_the_tasks_and_the_job_finishes_on_a_match(
        client, fleet, tmp_path) -> None:
    """The job's status shows its versions.  With them edited to differ from the worker's, the
    worker runs none of its tasks for several deferral rounds and says why once; once they match
    the worker's again, the same (deferred, never lost) tasks run and the job ends with the
    CLI's boxes."""
    job_id = submit(client, mechanism("fourbar"), sigma=0.1, classify=False)
    assert client.get(f"/v1/jobs/{job_id}").json()["versions"] == versions()
    redis = client.app.state.store.redis
    elsewhere = {**versions(), "numpy": "0.0-elsewhere"}
    redis.hset(JobKeys(job_id).job, "versions", json.dumps(elsewhere, sort_keys=True))
    fleet.start(1)
    log = wait_for_log(tmp_path / "worker-0.log", REFUSAL)
    assert "0.0-elsewhere" in log
    time.sleep(3.0)  # several deferral rounds of every queued task
    info = client.get(f"/v1/jobs/{job_id}").json()
    assert info["status"] == "queued", info
    assert info["progress"]["tasks_done"] == 0 and info["progress"]["tasks_running"] == 0
    assert info["versions"]["numpy"] == "0.0-elsewhere"
    assert (tmp_path / "worker-0.log").read_text().count(REFUSAL) == 1
    redis.hset(JobKeys(job_id).job, "versions", json.dumps(versions(), sort_keys=True))
    info = wait_until(client, job_id)
    assert info["status"] == "done", info
    assert box_set(all_boxes(client, job_id, limit=100)) == box_set(solved_records("fourbar", 0.1))
