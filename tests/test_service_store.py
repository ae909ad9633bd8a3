"""The Redis job store on a real Redis, without workers: leases, commits, expiry of indexes."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest
from redis import Redis
from rq.job import Job
from service_support import mechanism, submit

from jobs.keys import ACTIVE, JOBS, JobKeys, new_job_id
from jobs.schema import BoxRecord, Outcome, Task
from jobs.store import JobStore
from jobs.wire import encode_boxes

TASK = "inverse"


def record(key: str) -> BoxRecord:
    """A made-up box record."""
    return BoxRecord(key, json.dumps({"source": "inverse"}), (), "inverse", ("source inverse",))


def rerun(client) -> tuple[JobStore, str]:
    """A job whose task TASK was claimed by a worker (token ``stale``) that stopped beating,
    then re-queued and claimed again (token ``fresh``)."""
    store = client.app.state.store
    job_id = submit(client, mechanism("arm2r"), sigma=0.5, classify=False)
    assert store.claim(job_id, TASK, "stale") == "running"
    store.redis.delete(JobKeys(job_id).lease(TASK))  # its lease expired
    assert store.reap(job_id) == [TASK]
    assert store.claim(job_id, TASK, "fresh") == "running"
    return store, job_id


@pytest.mark.parametrize("stale_first", [True, False])
def test_a_stale_workers_commit_after_a_re_run_is_a_no_op(client, stale_first):
    store, job_id = rerun(client)
    keys = JobKeys(job_id)
    stale, fresh = Outcome(records=[record("stale")]), Outcome(records=[record("fresh")])
    if stale_first:
        assert store.commit(job_id, TASK, "stale", stale) is False
        assert store.redis.get(keys.lease(TASK)) == "fresh"  # the re-run keeps its lease
    assert store.commit(job_id, TASK, "fresh", fresh) is True
    assert store.commit(job_id, TASK, "stale", stale) is False
    assert store.redis.hkeys(keys.boxes) == ["fresh"]
    assert int(store.job(job_id)["tasks_done"]) == 1


def test_a_done_task_drops_its_boxes(client):
    store, job_id = rerun(client)
    boxes = encode_boxes(np.array([[[0.0], [1.0]]]))
    store.redis.hset(JobKeys(job_id).task(TASK), mapping={"boxes": boxes, "solutions": boxes})
    assert store.commit(job_id, TASK, "fresh", Outcome())
    task = store.task(job_id, TASK)
    assert task["state"] == "done" and "boxes" not in task and "solutions" not in task


def test_the_running_hash_expires_with_the_job(client):
    store, job_id = rerun(client)
    assert client.delete(f"/v1/jobs/{job_id}").json()["status"] == "cancelled"
    running = JobKeys(job_id).running
    assert store.redis.hkeys(running) == [TASK]  # its worker died: the entry stays ...
    assert 0 < store.redis.ttl(running) <= store.settings.job_ttl  # ... until the job expires
    store.redis.delete(JobKeys(job_id).lease(TASK))  # and its lease expired
    assert client.get(f"/v1/jobs/{job_id}").json()["progress"]["tasks_running"] == 0


def paving(task_id: str, budget: int) -> Task:
    """A child task that paves one box with ``budget`` boxes."""
    return Task(task_id, "inverse", boxes=np.array([[[0.0], [1.0]]]), budget=budget)


def test_no_rq_job_for_a_dropped_child(client):
    store, job_id = rerun(client)
    queued = store.queue.count
    children = [paving("a", 5), paving("b", 0),
                Task("c", "inverse", "classify", solutions=np.array([[[0.0], [0.1]]]))]
    assert store.commit(job_id, TASK, "fresh", Outcome(children=children))
    ids = store.queue.get_job_ids()[queued:]
    jobs = Job.fetch_many(ids, connection=Redis.from_url(store.settings.redis_url))
    assert sorted(job.args[1] for job in jobs) == ["a", "c"]
    assert not store.task(job_id, "b")
    assert store.job(job_id)["truncated"] == "1"


def test_past_the_deadline_no_child_is_registered(client):
    store, job_id = rerun(client)
    store.redis.hset(JobKeys(job_id).job, "deadline", time.time() - 1)
    queued = store.queue.count
    children = [paving("a", 5),
                Task("c", "inverse", "classify", solutions=np.array([[[0.0], [0.1]]]))]
    assert store.commit(job_id, TASK, "fresh", Outcome(children=children))
    assert store.queue.count == queued and store.job(job_id)["truncated"] == "1"


def test_index_and_active_entries_expire_with_their_jobs(client, service_settings):
    short = JobStore(client.app.state.store.redis, service_settings.model_copy(
        update={"job_ttl": 1}))
    old = new_job_id()
    short.create(old, {"name": "old"}, [paving("t", 1)])
    while short.redis.exists(JobKeys(old).job):
        time.sleep(0.1)
    fresh = submit(client, mechanism("fourbar"), sigma=0.2)
    assert short.job_ids(1) == [fresh]
    assert short.redis.zrange(JOBS, 0, -1) == [fresh]  # pruned beyond the listing's limit too
    assert short.active_jobs() == [fresh]
    assert short.redis.zcard(ACTIVE) == 1


def test_delete_of_an_ended_job_removes_its_data(client):
    store, job_id = rerun(client)
    client.delete(f"/v1/jobs/{job_id}")
    assert store.redis.keys(f"{JobKeys(job_id).prefix}*")
    response = client.delete(f"/v1/jobs/{job_id}")
    assert response.status_code == 204
    assert store.redis.keys(f"{JobKeys(job_id).prefix}*") == []
    assert client.get(f"/v1/jobs/{job_id}").status_code == 404
    assert job_id not in store.job_ids(100)
