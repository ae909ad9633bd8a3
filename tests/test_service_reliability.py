"""Lost workers, repeated and failing tasks: the job still ends with exactly its boxes."""

from __future__ import annotations

import json
import signal
import time

import numpy as np
from redis import Redis
from rq import Queue, SimpleWorker
from rq.job import Job
from rq.registry import StartedJobRegistry
from service_support import all_boxes, box_set, mechanism, solved_records, submit, wait_until

from jobs.enqueue import enqueue_tasks
from jobs.keys import JobKeys
from jobs.schema import BoxRecord, Outcome, Task
from worker.lease import Reaper


def test_sigkill_mid_task_loses_and_duplicates_nothing(client, fleet):
    # at sigma 0.02 (about 2,000 boxes) tasks run for their time budget, so a kill lands in
    # one; at 0.5 a fast host finished each task in milliseconds and five kills fell between
    job_id = submit(client, mechanism("arm2r"), sigma=0.02, classify=False)
    store = client.app.state.store
    for attempt in range(1, 6):  # a kill between two tasks abandons nothing: kill again
        (victim,) = fleet.start(1)
        wait_until(client, job_id, until=lambda info, n=attempt: info["progress"]["tasks_done"]
                   >= 2 * n and info["progress"]["tasks_running"] == 1)
        victim.send_signal(signal.SIGKILL)
        victim.wait()
        if store.phases(job_id):  # the killed task still holds its (expiring) lease
            break
    else:
        raise AssertionError("no kill landed inside a task")
    fleet.start(1)
    info = wait_until(client, job_id)
    assert info["status"] == "done", info
    assert info["progress"]["tasks_requeued"] >= 1
    boxes = all_boxes(client, job_id, limit=100)
    assert box_set(boxes) == box_set(solved_records("arm2r", 0.02))
    # RQ's own abandoned-job handling (normally a minute or more later) retries the dead RQ
    # job too: the re-run finds its task done and changes nothing
    rq_redis = Redis.from_url(store.settings.redis_url)
    registry = StartedJobRegistry(store.queue.name, connection=rq_redis)
    assert registry.get_job_ids(cleanup=False)
    # as seen once its RQ execution TTL (job_timeout + 60 s for a SimpleWorker) has passed
    registry.cleanup(timestamp=time.time() + 2 * store.settings.job_timeout)
    wait_until(client, job_id, ended=(), until=lambda _: store.queue.count == 0
               and not registry.get_job_ids(cleanup=False) and not store.phases(job_id))
    assert client.get(f"/v1/jobs/{job_id}").json()["status"] == "done"
    assert all_boxes(client, job_id, limit=100) == boxes


def stray(key: str) -> BoxRecord:
    """A made-up box record that a repeated commit must not store."""
    return BoxRecord(key, json.dumps({"source": "inverse"}), (), "inverse", ("source inverse",))


def test_a_task_run_again_changes_nothing(client, fleet):
    fleet.start(1)
    job_id = submit(client, mechanism("fourbar"), sigma=0.05)
    wait_until(client, job_id)
    store = client.app.state.store
    before = all_boxes(client, job_id)
    task_ids = [k.rsplit(":", 1)[1] for k in store.redis.keys(JobKeys(job_id).task("*"))]
    summary = client.get(f"/v1/jobs/{job_id}").json()["summary"]
    stale = Outcome(records=[stray("fake")])
    assert not any(store.commit(job_id, task_id, "stale", stale) for task_id in task_ids)
    with store.redis.pipeline() as pipe:
        enqueue_tasks(store.queue, store.settings, job_id, task_ids, pipe)
        pipe.execute()
    wait_until(client, job_id, ended=(),
               until=lambda _: store.queue.count == 0 and not store.phases(job_id))
    assert all_boxes(client, job_id) == before
    info = client.get(f"/v1/jobs/{job_id}").json()
    assert info["status"] == "done" and info["progress"]["tasks_done"] == len(task_ids)
    assert info["summary"] == summary


def test_lost_lease_first_commit_wins(client, fleet):
    job_id = submit(client, mechanism("arm2r"), sigma=0.5, classify=False)
    store = client.app.state.store
    assert store.claim(job_id, "inverse", "stale-worker") == "running"
    store.redis.delete(JobKeys(job_id).lease("inverse"))  # its heartbeat stopped
    assert store.reap(job_id) == ["inverse"]
    fleet.start(1)
    info = wait_until(client, job_id)
    late = Outcome(records=[stray("late")],
                   children=[Task("inverse.0", "inverse", boxes=np.array([[[0.0], [1.0]]]))])
    assert store.commit(job_id, "inverse", "stale-worker", late) is False
    assert info["status"] == "done"
    assert box_set(all_boxes(client, job_id, limit=100)) == box_set(solved_records("arm2r", 0.5))


def test_a_task_that_keeps_failing_fails_the_job(client, fleet):
    job_id = submit(client, mechanism("arm2r"), sigma=0.5, classify=False)
    store = client.app.state.store
    store.redis.hset(JobKeys(job_id).task("inverse"), "solutions", "[[oops")
    fleet.start(1)
    info = wait_until(client, job_id)
    assert info["status"] == "failed"
    assert "inverse" in info["error"] and "boxes are not base64 text" in info["error"]


def dequeue(store) -> Job:
    """Take the next RQ job off the queue as a worker does (into RQ's intermediate list)."""
    job, _ = Queue.dequeue_any([rq_queue(store)], None, connection=rq_queue(store).connection)
    return job


def start_executing(store) -> Job:
    """What a worker does after the dequeue up to just before the task's claim (the RQ job is
    then in the started registry with its worker's name, out of the intermediate list)."""
    job = dequeue(store)
    worker = SimpleWorker([rq_queue(store)], connection=rq_queue(store).connection)
    worker.register_birth()
    worker.prepare_execution(job)
    worker.prepare_job_execution(job, remove_from_intermediate_queue=True)
    return job


def rq_queue(store) -> Queue:
    """The store's RQ queue on a connection that reads RQ's pickled jobs."""
    return Queue(store.queue.name, connection=Redis.from_url(store.settings.redis_url))


def test_a_worker_killed_between_dequeue_and_claim_delays_its_task_one_round(client, fleet):
    job_id = submit(client, mechanism("fourbar"), sigma=0.05, classify=False)
    store = client.app.state.store
    # two workers die right after taking a task: one just after RQ's dequeue, one just
    # before the claim; neither task has a lease, so only the RQ jobs show them
    stranded = [dequeue(store), start_executing(store)]
    assert store.in_flight() == {job.id for job in stranded}
    fleet.start(1)
    info = wait_until(client, job_id, timeout=60)  # RQ's own cleanup: 10 min, or an hour
    assert info["status"] == "done", info
    assert info["progress"]["tasks_requeued"] == 2
    assert box_set(all_boxes(client, job_id)) == box_set(solved_records("fourbar", 0.05))
    for job in stranded:
        assert store.task(*job.args)["runs"] == "1"
    # the dead workers' RQ jobs left RQ's registries: RQ will not run them again
    wait_until(client, job_id, ended=(), until=lambda _: not store.in_flight())


def test_the_reaper_leaves_waiting_and_claimed_rq_jobs_alone(client):
    job_id = submit(client, mechanism("fourbar"), sigma=0.05, classify=False)
    store = client.app.state.store
    reaper = Reaper(store, rq_queue(store).connection)
    waiting = store.queue.get_job_ids()
    claimed, lost = start_executing(store), dequeue(store)
    assert store.claim(*claimed.args, "live-worker", claimed.id) == "running"
    assert [reaper.round(), reaper.round()] == [0, 1]  # the lost job, once seen twice
    assert store.queue.get_job_ids() == waiting[2:] + [lost.id]
    assert [reaper.round(), reaper.round()] == [0, 0]
    assert store.in_flight() == {claimed.id}
    assert store.task(job_id, lost.args[1])["state"] == "queued"
