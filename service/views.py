"""What the API shows of a stored job: status, progress, summary and the result document."""

from __future__ import annotations

import json
import time
from collections.abc import Iterator
from functools import lru_cache

from jobs.records import summary_of_tally
from jobs.schema import TERMINAL
from jobs.store import JobStore
from service.models import JobInfo, JobOptions, Progress
from solver.io import iter_document, presented_text, result_document
from solver.model import Model, compile_mechanism, load_mechanism
from solver.report import finds_configuration, warnings_of

STREAM_CHUNK = 1 << 20
WITH_BOXES = ("done", "truncated")


def status_of(job: dict[str, str], phases: list[str]) -> str:
    """The public status: a running job is ``classifying`` once only classification is left."""
    status = job["status"]
    if status == "queued" or status in TERMINAL:
        return status
    if phases and queued_tasks(job, phases) == 0 and all(p == "classifying" for p in phases):
        return "classifying"
    return "solving"


def queued_tasks(job: dict[str, str], phases: list[str]) -> int:
    """Tasks waiting for a worker (none once the job has ended)."""
    if job["status"] in TERMINAL:
        return 0
    return max(0, int(job["pending"]) - len(phases))


def job_summary(store: JobStore, job_id: str, job: dict[str, str]) -> dict | None:
    """solver.io.summary of an ended job's boxes, from the counters its tasks kept, computed
    once and kept with the job."""
    if job["status"] not in WITH_BOXES:
        return None
    if "summary" not in job:
        job["summary"] = json.dumps(summary_of_tally(store.tally(job_id)))
        store.save_summary(job_id, job["summary"])
    return json.loads(job["summary"])


def model_of(job: dict[str, str]) -> Model:
    """The compiled model of a stored job's mechanism."""
    return compile_mechanism(load_mechanism(json.loads(job["mechanism"])))


def configuration_of(job: dict[str, str], summary: dict | None) -> bool | None:
    """Whether a finished job's mechanism has a configuration in its ranges, checked only when
    the job found no boxes (None: not checked, or undecided)."""
    if job["status"] != "done" or summary is None or summary["boxes"]:
        return None
    return _finds_configuration(job["mechanism"], float(job["sigma"]))


@lru_cache(maxsize=64)
def _finds_configuration(mechanism: str, sigma: float) -> bool | None:
    """solver.report.finds_configuration of a mechanism's JSON text, kept for repeated polls."""
    return finds_configuration(compile_mechanism(load_mechanism(json.loads(mechanism))), sigma)


def job_info(store: JobStore, job_id: str, job: dict[str, str]) -> JobInfo:
    """The JobInfo of a stored job."""
    phases = store.phases(job_id)
    end = float(job.get("finished_at") or time.time())
    progress = Progress(
        tasks_queued=queued_tasks(job, phases),
        tasks_running=len(phases),
        tasks_done=int(job["tasks_done"]),
        tasks_requeued=int(job["tasks_requeued"]),
        boxes_processed=int(job["boxes_processed"]),
        boxes_found=int(job["boxes_found"]),
        boxes_classified=int(job["boxes_classified"]),
        elapsed_seconds=round(end - float(job["created_at"]), 3),
    )
    summary = job_summary(store, job_id, job)
    ended = job["status"] in WITH_BOXES
    complete = job["status"] == "done" if ended else None
    warnings = warnings_of(summary, bool(complete), configuration_of(job, summary)) if ended else []
    return JobInfo(
        id=job_id,
        status=status_of(job, phases),
        mechanism=job["name"],
        options=JobOptions.model_construct(**json.loads(job["options"])),
        progress=progress,
        summary=summary,
        complete=complete,
        warnings=warnings,
        error=job.get("error") or None,
        versions=json.loads(job["versions"]) if "versions" in job else None,
    )


def result_header(store: JobStore, job_id: str, job: dict[str, str]) -> tuple[dict, Model]:
    """An ended job's result document without its boxes (solver.io.result_document), and its
    model."""
    info = job_info(store, job_id, job)
    stats = {"seconds": info.progress.elapsed_seconds, "service": info.progress.model_dump()}
    model = model_of(job)
    document = result_document(model, [], stats, info.options.model_dump(),
                               job["status"] == "done", configuration_of(job, info.summary),
                               info.summary)
    return document, model


def presented_records(store: JobStore, job_id: str, model: Model) -> Iterator[str]:
    """The job's records in the CLI's order, as result.json shows them (witness values)."""
    return (presented_text(model, text) for text in store.ordered_records(job_id))


def result_stream(store: JobStore, job_id: str, job: dict[str, str]) -> Iterator[str]:
    """The job's result.json, its boxes streamed from Redis in the CLI's order."""
    document, model = result_header(store, job_id, job)
    return joined(iter_document(document, presented_records(store, job_id, model)))


def joined(chunks: Iterator[str], size: int = STREAM_CHUNK) -> Iterator[str]:
    """The same text in pieces of about ``size`` characters (one HTTP chunk, and one hop
    to the thread that reads Redis, per piece instead of per box)."""
    pending: list[str] = []
    length = 0
    for chunk in chunks:
        pending.append(chunk)
        length += len(chunk)
        if length >= size:
            yield "".join(pending)
            pending, length = [], 0
    if pending:
        yield "".join(pending)
