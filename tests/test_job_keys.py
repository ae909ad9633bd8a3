"""Redis correctness: a job's keys share one hash slot, scripts touch only the keys they
declare, the active set drops ended jobs, RQ reads its jobs on a bytes client."""

from __future__ import annotations

import json

import numpy as np
import pytest
from redis.crc import key_slot
from redis.exceptions import ResponseError
from service_support import mechanism, submit, wait_until

from jobs import scripts
from jobs.enqueue import TASK_FUNCTION
from jobs.keys import ACTIVE, JobKeys
from jobs.schema import BoxRecord, Outcome, Task
from jobs.store import JobStore

GUARD = """
local declared = {}
for _, key in ipairs(KEYS) do declared[key] = true end
local function call(command, key, ...)
  if key == nil then return redis.call(command) end
  if not declared[key] then error('undeclared key ' .. tostring(key)) end
  return redis.call(command, key, ...)
end
"""
SCRIPTS = ("CLAIM", "HEARTBEAT", "RELEASE", "COMMIT", "END")


def guarded(script: str) -> str:
    """A script that fails on any key it touches but did not get in KEYS."""
    return GUARD + script.replace("redis.call(", "call(")


def test_the_guard_refuses_an_undeclared_key(client):
    sneaky = client.app.state.store.redis.register_script(guarded(
        "return call('GET', 'singmap:other')"))
    with pytest.raises(ResponseError, match="undeclared key singmap:other"):
        sneaky(keys=["singmap:declared"])


def test_every_script_touches_only_the_keys_it_declares(client, service_settings, monkeypatch):
    for name in SCRIPTS:
        monkeypatch.setattr(scripts, name, guarded(getattr(scripts, name)))
    store = JobStore(client.app.state.store.redis, service_settings)
    job_id = submit(client, mechanism("arm2r"), sigma=0.5, classify=False)
    assert store.claim(job_id, "inverse", "tok") == "running"
    assert store.heartbeat(job_id, "inverse", "tok", "classifying")
    indexed = BoxRecord("k", json.dumps({"source": "inverse"}), (("source", "inverse"),
                                                                 ("candidate", "RI,IO")),
                        "inverse", ("source inverse",))
    child = Task("inverse.0", "inverse", "solve", "inverse", boxes=np.zeros((1, 2, 1)), budget=3)
    assert store.commit(job_id, "inverse", "tok", Outcome(records=[indexed], children=[child]))
    assert store.task(job_id, "inverse.0")["budget"] == "3"
    assert store.claim(job_id, "forward", "tok2") == "running"
    store.release(job_id, "forward", "tok2")
    assert store.end(job_id, "cancelled", "test") == "cancelled"


def test_every_key_of_a_job_is_hash_tagged_into_one_slot(client, fleet):
    fleet.start(1)
    job_id = submit(client, mechanism("fourbar"), sigma=0.1)
    assert wait_until(client, job_id)["status"] == "done"
    redis = client.app.state.store.redis
    keys = redis.keys(f"*{job_id}*")
    assert len(keys) > 5 and {JobKeys(job_id).trace, JobKeys(job_id).boxes} <= set(keys)
    assert all(k.startswith(f"singmap:{{{job_id}}}") for k in keys), keys
    assert {key_slot(k.encode()) for k in keys} == {key_slot(job_id.encode())}


def test_ended_jobs_leave_the_active_set(client):
    store = client.app.state.store
    cancelled = submit(client, mechanism("fourbar"), sigma=0.2)
    running = submit(client, mechanism("fourbar"), sigma=0.2)
    client.delete(f"/v1/jobs/{cancelled}")
    assert store.redis.zscore(ACTIVE, cancelled) is None
    store.redis.zadd(ACTIVE, {cancelled: 2**40})  # a removal a dead process missed
    assert store.active_jobs() == [running]
    assert store.redis.zrange(ACTIVE, 0, -1) == [running]


def test_the_rq_queue_reads_its_task_jobs(client):
    store = client.app.state.store
    job_id = submit(client, mechanism("fourbar"), sigma=0.2)
    jobs = [store.queue.fetch_job(rq_id) for rq_id in store.queue.job_ids]
    assert sorted(j.args for j in jobs) == [(job_id, "forward"), (job_id, "inverse")]
    assert {j.func_name for j in jobs} == {TASK_FUNCTION}
