"""End-to-end jobs: real Redis, real RQ worker processes; boxes equal the in-process pipeline."""

from __future__ import annotations

import csv
import io

from fastapi.testclient import TestClient
from service_support import all_boxes, box_set, comparable, mechanism, submit, wait_until

from jobs import pipeline
from jobs.keys import JobKeys
from service.app import create_app
from solver.export import csv_lines
from solver.model import compile_mechanism, load_mechanism
from solver.paver import Limits


def model_of(name: str):
    """The compiled model of an example."""
    return compile_mechanism(load_mechanism(mechanism(name)))


def test_classified_job_equals_pipeline(client, fleet):
    fleet.start(1)
    job_id = submit(client, mechanism("fourbar"), sigma=0.05)
    info = wait_until(client, job_id)
    assert info["status"] == "done", info
    options = info["options"]  # the server's default limits, which the CLI run gets too
    limits = Limits(max_boxes=options["max_boxes"], max_seconds=options["max_seconds"])
    document = pipeline.classify(model_of("fourbar"), sigma=0.05, processes=1, limits=limits)
    result = client.get(f"/v1/jobs/{job_id}/result")
    assert result.status_code == 200
    served = result.json()
    assert served.keys() == document.keys()
    assert [comparable(b) for b in served["boxes"]] == [comparable(b) for b in document["boxes"]]
    assert served["summary"] == document["summary"] == info["summary"]
    header = [key for key in document if key not in ("boxes", "stats")]
    assert {k: served[k] for k in header} == {k: document[k] for k in header}
    assert served["complete"] and served["warnings"] == [] and info["complete"]


def test_refined_job_equals_pipeline(client, fleet):
    fleet.start(1)
    job_id = submit(client, mechanism("fourbar"), sigma=0.05, refine_floor=0.01)
    info = wait_until(client, job_id)
    assert info["status"] == "done", info
    assert client.get(f"/v1/jobs/{job_id}").json()["options"]["refine_floor"] == 0.01
    document = pipeline.classify(model_of("fourbar"), sigma=0.05, processes=1, refine_floor=0.01)
    served = client.get(f"/v1/jobs/{job_id}/result").json()
    assert box_set(served["boxes"]) == box_set(document["boxes"])


def test_many_tasks_over_two_workers_equal_pipeline(service_settings, fleet_factory):
    # slices far shorter than the tasks' work, so the frontier is always re-queued: with
    # slices near it the number of tasks depends on the host's speed (at sigma 0.5 a fast host
    # ran whole tasks inside one 0.05 s slice; at 0.01 the job is about 4,000 boxes)
    settings = service_settings.model_copy(update={"task_seconds": 0.05})
    fleet_factory(settings).start(2)
    with TestClient(create_app(settings)) as client:
        job_id = submit(client, mechanism("arm2r"), sigma=0.01, classify=False)
        info = wait_until(client, job_id)
        assert info["status"] == "done", info
        assert info["progress"]["tasks_done"] > 10  # 2 pre-paves, 4 first tasks, re-queued
        records, _ = pipeline.solve(model_of("arm2r"), "singular", sigma=0.01, processes=1)
        assert box_set(all_boxes(client, job_id, limit=37)) == box_set(records)
        assert info["progress"]["boxes_found"] == len(records)


def test_pagination_gives_every_box_once_and_filters(client, fleet):
    fleet.start(1)
    job_id = submit(client, mechanism("fourbar"), sigma=0.05)
    wait_until(client, job_id)
    everything = all_boxes(client, job_id, limit=1000)
    paged = all_boxes(client, job_id, limit=1)
    assert len(everything) > 1
    assert box_set(paged) == box_set(everything)
    assert all_boxes(client, job_id, limit=1) == paged, "the order is stable"
    assert box_set(all_boxes(client, job_id, source="inverse")) == box_set(
        [b for b in everything if b["source"] == "inverse"])
    assert all_boxes(client, job_id, source="forward") == [
        b for b in everything if b["source"] == "forward"]
    with_class = [b for b in everything if ["RI", "IO"] in b["candidates"]]
    assert with_class
    assert box_set(all_boxes(client, job_id, candidate="IO,RI")) == box_set(with_class)
    assert box_set(all_boxes(client, job_id, confirmed="(RI, IO)", source="inverse")) == box_set(
        [b for b in with_class if ["RI", "IO"] in b["confirmed"]])


def test_unknown_class_filter_is_422(client):
    job_id = submit(client, mechanism("fourbar"), sigma=0.05)
    response = client.get(f"/v1/jobs/{job_id}/boxes", params={"candidate": "RI,XX"})
    assert response.status_code == 422
    assert "not a class" in response.text and "candidate" in response.text


def test_max_boxes_truncates(client, fleet):
    fleet.start(1)
    job_id = submit(client, mechanism("arm2r"), sigma=0.5, classify=False, max_boxes=400)
    info = wait_until(client, job_id)
    assert info["status"] == "truncated", info
    assert info["progress"]["boxes_processed"] <= 400
    boxes = all_boxes(client, job_id)
    assert len(boxes) > 0
    assert len(boxes) == info["progress"]["boxes_found"]
    assert client.get(f"/v1/jobs/{job_id}/result").json()["summary"]["boxes"] == len(boxes)


def test_max_seconds_truncates(client, fleet):
    fleet.start(1)
    # sigma 0.005: several seconds of paving, so the 1 s limit, not the work, ends the job
    job_id = submit(client, mechanism("arm2r"), sigma=0.005, classify=False, max_seconds=1.0)
    info = wait_until(client, job_id, timeout=30)
    assert info["status"] == "truncated", info
    assert info["progress"]["elapsed_seconds"] < 10


def test_cancel_stops_the_job(client, fleet):
    # sigma 0.005: the job is still running when the cancel comes (at 0.5 it may be done)
    job_id = submit(client, mechanism("arm2r"), sigma=0.005, classify=False)
    fleet.start(1)
    wait_until(client, job_id, until=lambda info: info["progress"]["tasks_done"] >= 1)
    response = client.delete(f"/v1/jobs/{job_id}")
    assert response.status_code == 200
    assert response.json()["status"] == "cancelled"
    # every remaining task ends within about one time slice, without work
    info = wait_until(client, job_id, ended=(), timeout=20,
                      until=lambda info: info["progress"]["tasks_running"] == 0 and
                      client.app.state.store.queue.count == 0)
    assert info["status"] == "cancelled"
    assert client.get(f"/v1/jobs/{job_id}/result").status_code == 409
    assert client.delete(f"/v1/jobs/{job_id}").status_code == 204  # an ended job: removed
    assert client.get(f"/v1/jobs/{job_id}").status_code == 404


def test_status_and_listing(client, fleet):
    job_id = submit(client, mechanism("fourbar"), sigma=0.05)
    info = client.get(f"/v1/jobs/{job_id}").json()
    assert info["status"] == "queued"
    assert info["progress"]["tasks_queued"] >= 1 and info["summary"] is None
    assert client.get(f"/v1/jobs/{job_id}/result").status_code == 409
    fleet.start(1)
    wait_until(client, job_id)
    listed = client.get("/v1/jobs").json()["jobs"]
    assert [j["id"] for j in listed] == [job_id]
    assert listed[0]["status"] == "done" and listed[0]["mechanism"] == "fourbar"


def test_job_keys_expire(client, fleet):
    fleet.start(1)
    job_id = submit(client, mechanism("fourbar"), sigma=0.05)
    wait_until(client, job_id)
    redis = client.app.state.store.redis
    keys = redis.keys(f"{JobKeys(job_id).prefix}*")
    assert len(keys) > 3
    assert all(0 < redis.ttl(k) <= 3600 for k in keys)


def test_job_without_singularities_is_done_after_its_pre_pave(client, fleet):
    identity = {
        "name": "identity",
        "variables": [{"name": "x", "kind": "real", "range": [-1, 1], "role": "output"},
                      {"name": "u", "kind": "real", "range": [-1, 1], "role": "input"}],
        "equations": ["x = u"],
    }
    response = client.post("/v1/jobs", json={"mechanism": identity})
    assert response.status_code == 202 and response.json()["status"] == "queued"
    job_id = response.json()["id"]
    fleet.start(1)
    info = wait_until(client, job_id)
    assert info["status"] == "done" and info["progress"]["tasks_done"] == 2
    assert info["summary"]["boxes"] == 0
    assert client.get(f"/v1/jobs/{job_id}/result").json()["boxes"] == []


def test_boxes_as_csv_are_the_export_of_the_same_page(client, fleet):
    fleet.start(1)
    job_id = submit(client, mechanism("fourbar"), sigma=0.1)
    assert wait_until(client, job_id)["status"] == "done"
    url = f"/v1/jobs/{job_id}/boxes"
    page = client.get(url, params={"limit": 3}).json()
    answer = client.get(url, params={"limit": 3}, headers={"Accept": "text/csv"})
    assert answer.status_code == 200 and answer.headers["content-type"].startswith("text/csv")
    assert answer.text == "".join(csv_lines(mechanism("fourbar"), page["boxes"]))
    assert answer.headers["link"] == f'<{page["next"]}>; rel="next"'
    rows = list(csv.DictReader(io.StringIO(answer.text)))
    assert [r["candidates"] for r in rows] == ["RI,IO"] * 3
