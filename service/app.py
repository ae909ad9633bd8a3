"""The FastAPI app: ``/v1/jobs`` (submit, poll, boxes, result, view, cancel), the job list at
``/``, ``/healthz``, ``/metrics``, and ``/docs`` served with its own assets (fastapi-offline: no
CDN).

``uvicorn service.app:app`` serves it with settings from the environment; tests and
``singmap serve`` build their own with :func:`create_app`.
"""

from __future__ import annotations

import json
import time
from typing import Annotated

from anyio import CapacityLimiter, to_thread
from fastapi import APIRouter, Depends, FastAPI, HTTPException, Query, Request, Response
from fastapi.exceptions import RequestValidationError
from fastapi.responses import HTMLResponse, JSONResponse, StreamingResponse
from fastapi_offline import FastAPIOffline
from redis.exceptions import RedisError

from jobs.config import Settings
from jobs.keys import JOB_ID, new_job_id
from jobs.records import class_key
from jobs.schema import TERMINAL
from jobs.split import first_tasks
from jobs.store import JobStore, connect
from service.access import RequestLog, configure_logging
from service.checks import MechanismChecks
from service.errors import answers, mechanism_invalid, validation_failed
from service.limits import bounded
from service.metrics import add_metrics
from service.models import (
    BoxPage,
    Health,
    JobAccepted,
    JobInfo,
    JobList,
    JobRequest,
    Trace,
)
from service.pages import index_page, job_page
from service.security import BodyLimit, require_token
from service.views import WITH_BOXES, job_info, result_stream
from solver.classes import TYPES, as_class
from solver.export import csv_lines
from solver.model import MechanismError

router = APIRouter(prefix="/v1", dependencies=[Depends(require_token)])
SUBMISSION_THREADS = 4
"""Threads a burst of submissions may use (checks and job writes); the rest of the thread pool
stays free for the status reads and other requests."""


async def get_store(request: Request) -> JobStore:
    """The app's job store (async: no I/O, so no hop to the thread pool)."""
    return request.app.state.store


Store = Annotated[JobStore, Depends(get_store)]


def stored_job(store: JobStore, job_id: str) -> dict[str, str]:
    """A job's hash, or 404 (a malformed id reads no key)."""
    job = store.job(job_id) if JOB_ID.fullmatch(job_id) else None
    if job is None:
        raise HTTPException(404, f"no job with id '{job_id}' (unknown, expired or removed)")
    return job


def class_value(text: str, name: str) -> str:
    """A class given as ``RI,IO`` or ``(RI, IO)``, as an index value; 422 if unknown."""
    types = [t.strip() for t in text.strip("() ").split(",") if t.strip()]
    unknown = [t for t in types if t not in TYPES]
    if not types or unknown:
        raise HTTPException(422, [{"loc": ["query", name], "type": "value_error",
                                   "msg": f"not a class: {text!r} (types are {', '.join(TYPES)})"}])
    return class_key(as_class(set(types)))


@router.post("/jobs", status_code=202, response_model=JobAccepted,
             responses=answers(401, 413, 503))
async def submit(body: JobRequest, request: Request, response: Response,
                 store: Store) -> JobAccepted:
    """Validate and compile the mechanism (once per distinct mechanism: service.checks) and
    queue the job's first tasks (a worker pre-paves each system and deals its frontier): no
    solver work in the request, and none on the event loop."""
    received = time.time()
    options = bounded(body.options, store.settings)
    checks: MechanismChecks = request.app.state.checks
    key, outcome = checks.cached(body.mechanism)
    if outcome is None:
        outcome = await to_thread.run_sync(checks.compute, key, body.mechanism,
                                           limiter=request.app.state.submissions)
    if isinstance(outcome, MechanismError):
        raise mechanism_invalid(outcome)
    job_id = new_job_id()
    fields = {
        "name": outcome,
        "mechanism": json.dumps(body.mechanism),
        "options": options.model_dump_json(),
        "sigma": options.sigma,
        "classify": int(options.classify),
        "max_boxes": options.max_boxes,
        "deadline": received + options.max_seconds,
    }
    if options.refine_floor is not None:
        fields["refine_floor"] = options.refine_floor
    status = await to_thread.run_sync(store.create, job_id, fields,
                                      first_tasks("singular", options.max_boxes),
                                      limiter=request.app.state.submissions)
    response.headers["Location"] = f"/v1/jobs/{job_id}"
    return JobAccepted(id=job_id, status=status)


def newest_jobs(store: JobStore, limit: int) -> list[JobInfo]:
    """The newest jobs' infos, skipping any that expired meanwhile."""
    jobs = []
    for job_id in store.job_ids(limit):
        job = store.job(job_id)
        if job is not None:
            jobs.append(job_info(store, job_id, job))
    return jobs


@router.get("/jobs", response_model=JobList, responses=answers(401, 503))
def list_jobs(store: Store, limit: Annotated[int, Query(ge=1, le=1000)] = 100) -> JobList:
    """The newest jobs first."""
    return JobList(jobs=newest_jobs(store, limit))


@router.get("/jobs/{job_id}", response_model=JobInfo, responses=answers(401, 404, 503))
def get_job(job_id: str, store: Store) -> JobInfo:
    """Status and progress; the summary once the job is done (or truncated)."""
    return job_info(store, job_id, stored_job(store, job_id))


@router.get("/jobs/{job_id}/trace", response_model=Trace, responses=answers(401, 404, 503))
def trace(job_id: str, store: Store) -> Trace:
    """Every successful task run so far (task, parent, kind, system, wall seconds, start,
    children), in the order they started; kept as long as the job."""
    stored_job(store, job_id)
    return Trace(job=job_id, tasks=store.trace(job_id))


@router.delete("/jobs/{job_id}", response_model=JobInfo, responses={
    204: {"description": "The job had ended: its data is removed."}, **answers(401, 404, 503)})
def cancel(job_id: str, store: Store) -> JobInfo | Response:
    """Cancel a queued or running job (its remaining tasks stop at their next box, without
    storing work); remove an ended job's data (204)."""
    job = stored_job(store, job_id)
    if job["status"] in TERMINAL:
        store.remove(job_id)
        return Response(status_code=204)
    store.end(job_id, "cancelled", "cancelled by request")
    return job_info(store, job_id, stored_job(store, job_id))


@router.get("/jobs/{job_id}/boxes", response_model=BoxPage,
            responses={200: {"content": {"text/csv": {}},
                             "description": "JSON, or with Accept: text/csv the page as CSV "
                                            "(solver.export columns) and the next page in Link"},
                       **answers(401, 404, 503)})
def boxes(
    job_id: str,
    request: Request,
    store: Store,
    source: Annotated[str | None, Query(description="forward or inverse")] = None,
    candidate: Annotated[str | None, Query(description="A candidate class, e.g. RI,IO")] = None,
    confirmed: Annotated[str | None, Query(description="A confirmed class, e.g. RO,II")] = None,
    limit: Annotated[int, Query(ge=1, le=1000)] = 100,
    cursor: Annotated[str | None, Query(description="From the previous page")] = None,
) -> BoxPage:
    """Box records in a stable order, one page at a time; filters combine (a page may then be
    shorter than ``limit``, and ``next`` is still right)."""
    job = stored_job(store, job_id)
    filters = [(kind, class_value(value, kind)) for kind, value in
               (("confirmed", confirmed), ("candidate", candidate)) if value]
    filters += [("source", source)] if source else []  # the first filter picks the index
    pairs, next_cursor = store.page(job_id, filters[0] if filters else None, cursor, limit)
    records = [json.loads(text) for _, text in pairs if text is not None]
    records = [r for r in records if all(_matches(r, kind, value) for kind, value in filters)]
    next_url = None
    if next_cursor is not None:
        next_url = str(request.url.include_query_params(cursor=next_cursor))
    if "text/csv" in request.headers.get("accept", ""):
        headers = {"Link": f'<{next_url}>; rel="next"'} if next_url else {}
        text = "".join(csv_lines(json.loads(job["mechanism"]), records))
        return Response(text, media_type="text/csv", headers=headers)
    return BoxPage(boxes=records, cursor=next_cursor, next=next_url)


RECORD_FIELD = {"candidate": "candidates", "confirmed": "confirmed"}


def _matches(record: dict, kind: str, value: str) -> bool:
    """Whether a record has ``value`` as its source, or among its candidate/confirmed classes."""
    if kind == "source":
        return record["source"] == value
    return value in (class_key(c) for c in record.get(RECORD_FIELD[kind], ()))


@router.get("/jobs/{job_id}/result", responses={200: {"content": {"application/json": {}}},
                                                **answers(401, 404, 409, 503)})
def result(job_id: str, store: Store) -> StreamingResponse:
    """The whole result in the CLI's result.json format, streamed. 409 until the job ends."""
    job = ended_with_boxes(store, job_id, "result")
    return StreamingResponse(result_stream(store, job_id, job), media_type="application/json")


def ended_with_boxes(store: JobStore, job_id: str, what: str) -> dict[str, str]:
    """A job that has ended with boxes (done or truncated), or 404 / 409."""
    job = stored_job(store, job_id)
    if job["status"] not in WITH_BOXES:
        raise HTTPException(409, f"job '{job_id}' is {job['status']}; the {what} is there "
                                 "once it is done or truncated")
    return job


@router.get("/jobs/{job_id}/view", response_class=HTMLResponse)
def view(job_id: str, store: Store) -> HTMLResponse:
    """The interactive page of the job's boxes (as ``singmap view``). 409 until the job ends."""
    return HTMLResponse(job_page(store, job_id, ended_with_boxes(store, job_id, "page")))


def create_app(settings: Settings | None = None) -> FastAPI:
    """The app for ``settings`` (default: from the environment)."""
    settings = settings or Settings.from_env()
    app = FastAPIOffline(
        title="singmap",
        version="1",
        summary="Singularity sets of robot manipulators, classified into Zlatanov's 21 classes.",
    )
    app.state.settings = settings
    app.state.store = JobStore(connect(settings.redis_url), settings)
    app.state.checks = MechanismChecks("singular")
    app.state.submissions = CapacityLimiter(SUBMISSION_THREADS)
    app.include_router(router)

    @app.get("/", response_class=HTMLResponse, dependencies=[Depends(require_token)])
    def index(limit: Annotated[int, Query(ge=1, le=1000)] = 100) -> HTMLResponse:
        """The newest jobs, with links to their status, page, result and boxes."""
        return HTMLResponse(index_page(newest_jobs(app.state.store, limit)))

    @app.get("/healthz", response_model=Health, responses={503: {"description": "No Redis"}})
    def healthz() -> Health | JSONResponse:
        """Whether the API reaches Redis."""
        try:
            app.state.store.redis.ping()
        except RedisError as err:
            return JSONResponse({"status": "error", "redis": str(err)}, status_code=503)
        return Health(status="ok", redis="ok")

    @app.exception_handler(RedisError)
    def store_unavailable(_request: Request, err: RedisError) -> JSONResponse:
        """503 (not 500) when Redis cannot be reached."""
        return JSONResponse({"detail": f"job store unavailable: {err}"}, status_code=503)

    app.add_exception_handler(RequestValidationError, validation_failed)
    app.add_middleware(BodyLimit, max_bytes=settings.max_body_bytes)
    add_metrics(app, app.state.store)
    configure_logging()
    app.add_middleware(RequestLog)
    return app


app = create_app()
