"""A running task stops classifying when its job is cancelled, past its deadline, or its lease
is lost: the check between boxes (or refinements) and what the commit then makes of it."""

from __future__ import annotations

import time

import pytest
from service_support import mechanism, submit

from jobs import pipeline
from jobs.keys import JobKeys
from jobs.schema import Outcome
from solver.run import CLASSIFY_BATCH, classify_until
from worker.context import build_context
from worker.lease import Lease
from worker.solve import stop_check


@pytest.fixture(scope="module")
def arm2r():
    """The arm2r context at sigma 0.5 and its solution records (more than a batch)."""
    context = build_context(mechanism("arm2r"), 0.5, True)
    records = pipeline.solve(context.model, "singular", sigma=0.5, processes=1)[0]
    assert len(records) > CLASSIFY_BATCH
    return context, records


def stop_after(checks: int):
    """A stop check that says stop from its ``checks + 1``-th call on."""
    calls = []

    def stop() -> bool:
        calls.append(1)
        return len(calls) > checks

    return stop


@pytest.mark.parametrize(("floor", "covered"), [(None, CLASSIFY_BATCH), (0.01, 1)])
def test_classification_stops_at_the_next_box(arm2r, floor, covered):
    context, records = arm2r
    leaves, done = classify_until(context.classifier, context.model, records, floor,
                                  stop=stop_after(1))
    assert done == covered and len(leaves) >= covered
    assert all("confirmed" in leaf for leaf in leaves)
    _, done = classify_until(context.classifier, context.model, records[:3], floor,
                             stop=stop_after(10))
    assert done == 3


def test_a_task_stops_once_cancelled_past_its_deadline_or_without_its_lease(client):
    store = client.app.state.store
    job_id = submit(client, mechanism("arm2r"), sigma=0.5, max_seconds=600)
    assert store.claim(job_id, "inverse", "tok") == "running"
    lease = Lease(store, job_id, "inverse", "tok")
    job = store.job(job_id)
    assert stop_check(lease, job)() is False
    assert stop_check(lease, {**job, "deadline": str(time.time() - 1)})() is True
    lease.lost = True
    assert stop_check(lease, job)() is True
    lease.lost = False
    client.delete(f"/v1/jobs/{job_id}")
    assert stop_check(lease, job)() is True


def test_a_cut_outcome_truncates_the_job(client):
    store = client.app.state.store
    job_id = submit(client, mechanism("arm2r"), sigma=0.5)
    assert store.claim(job_id, "inverse", "tok") == "running"
    assert store.commit(job_id, "inverse", "tok", Outcome(cut=True))
    assert store.redis.hget(JobKeys(job_id).job, "truncated") == "1"
