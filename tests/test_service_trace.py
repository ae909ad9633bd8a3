"""GET /v1/jobs/{id}/trace: the task tree of a job with each run's duration (real workers)."""

from __future__ import annotations

from fastapi.testclient import TestClient
from service_support import mechanism, submit, wait_until

from jobs.keys import JobKeys
from service.app import create_app


def test_the_trace_is_the_whole_task_tree_of_a_finished_job(client, fleet):
    fleet.start(2)
    job_id = submit(client, mechanism("arm2r"), sigma=0.05)
    info = wait_until(client, job_id)
    assert info["status"] == "done"
    answer = client.get(f"/v1/jobs/{job_id}/trace")
    assert answer.status_code == 200
    trace = answer.json()
    assert trace["job"] == job_id
    tasks = {t["task"]: t for t in trace["tasks"]}
    assert len(tasks) == len(trace["tasks"]) == info["progress"]["tasks_done"] > 2
    roots = sorted(t["task"] for t in tasks.values() if t["parent"] is None)
    assert roots == ["forward", "inverse"]
    assert all(tasks[r]["kind"] == "prepave" and tasks[r]["system"] == r for r in roots)
    for task in tasks.values():
        assert sorted(task["children"]) == sorted(u["task"] for u in trace["tasks"]
                                                  if u["parent"] == task["task"])
        assert task["kind"] in ("prepave", "solve", "classify")
        assert task["system"] in ("forward", "inverse") and task["seconds"] > 0
        if task["parent"] is not None:
            assert task["started"] >= tasks[task["parent"]]["started"]
            assert task["system"] == tasks[task["parent"]]["system"]
    assert {"prepave", "solve"} <= {t["kind"] for t in tasks.values()}
    redis = client.app.state.store.redis
    assert 0 < redis.ttl(JobKeys(job_id).trace) <= redis.ttl(JobKeys(job_id).job) + 1


def test_trace_of_an_unknown_job_is_404_and_needs_the_token(client, service_settings):
    assert client.get("/v1/jobs/nope/trace").status_code == 404
    queued = submit(client, mechanism("fourbar"), sigma=0.2)
    assert client.get(f"/v1/jobs/{queued}/trace").json() == {"job": queued, "tasks": []}
    secured = TestClient(create_app(service_settings.model_copy(update={"api_token": "s3cret"})))
    assert secured.get(f"/v1/jobs/{queued}/trace").status_code == 401
    ok = secured.get(f"/v1/jobs/{queued}/trace", headers={"Authorization": "Bearer s3cret"})
    assert ok.status_code == 200
    assert "/v1/jobs/{job_id}/trace" in client.get("/openapi.json").json()["paths"]
