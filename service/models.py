"""Request and response models: the API contract (they make the OpenAPI page)."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

Status = Literal["queued", "solving", "classifying", "done", "failed", "cancelled", "truncated"]

FOURBAR = {
    "name": "fourbar",
    "variables": [
        {"name": "t1", "kind": "angle", "role": "input"},
        {"name": "t2", "kind": "angle", "role": "passive"},
        {"name": "t3", "kind": "angle", "role": "output"},
    ],
    "equations": [
        "2*cos(t1) + 4*cos(t2) = 4 + 3*cos(t3)",
        "2*sin(t1) + 4*sin(t2) = 3*sin(t3)",
    ],
}

FIVEBAR_LINKAGE = {
    "format": "linkage",
    "name": "fivebar",
    "bodies": [
        {"name": "ground", "points": {"A1": [0, 0], "A2": [2, 0]}},
        {"name": "prox1", "points": {"B1": [1.5, 0]}},
        {"name": "dist1", "points": {"P": [2, 0]}},
        {"name": "prox2", "points": {"B2": [1.5, 0]}},
        {"name": "dist2", "points": {"P": [2, 0]}},
    ],
    "joints": [
        {"name": "tA1", "type": "R", "bodies": ["ground", "prox1"], "at": ["A1", [0, 0]],
         "actuated": True},
        {"name": "tB1", "type": "R", "bodies": ["prox1", "dist1"], "at": ["B1", [0, 0]]},
        {"name": "tA2", "type": "R", "bodies": ["ground", "prox2"], "at": ["A2", [0, 0]],
         "actuated": True},
        {"name": "tB2", "type": "R", "bodies": ["prox2", "dist2"], "at": ["B2", [0, 0]]},
        {"name": "tP", "type": "R", "bodies": ["dist1", "dist2"], "at": ["P", "P"]},
    ],
    "output": {"body": "dist1", "point": "P"},
}


SIGMA_RANGE = (1e-6, 1e3)
"""Bounds of sigma and refine_floor (docs/service.md)."""


class JobOptions(BaseModel):
    """How to solve: the box size and the limits that end a job early as ``truncated``; floats
    are finite and bounded, and a limit left out is the server's (its largest allowed value).
    Types are strict: a float takes a number (an integer too), a bool only true or false, an
    integer only an integer (no strings, no booleans as numbers)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, strict=True)

    sigma: float = Field(0.1, ge=SIGMA_RANGE[0], le=SIGMA_RANGE[1],
                         description="Solution boxes are narrower than sigma.")
    classify: bool = Field(True, description="Classify every box (false: only solve).")
    max_boxes: int | None = Field(
        None, ge=1, description="Stop after processing this many boxes (at most, and by "
                                "default, the server's SINGMAP_MAX_BOXES).")
    max_seconds: float | None = Field(
        None, gt=0, description="Stop this long after submission (at most, and by default, "
                                "the server's SINGMAP_MAX_SECONDS).")
    refine_floor: float | None = Field(
        None, ge=SIGMA_RANGE[0], le=SIGMA_RANGE[1],
        description="Split ambiguous boxes down to this width (classify only).")


class JobRequest(BaseModel):
    """A mechanism (the same JSON as a mechanism file, in the equation or the linkage format)
    and the options of the run."""

    model_config = ConfigDict(
        extra="forbid",
        json_schema_extra={"examples": [
            {"mechanism": FOURBAR, "options": {"sigma": 0.1}},
            {"mechanism": FIVEBAR_LINKAGE, "options": {"sigma": 0.2}},
        ]},
    )

    mechanism: dict[str, Any] = Field(
        description="The mechanism, as in a mechanism file: equations (the default) or "
                    "\"format\": \"linkage\" (bodies, joints, actuators, output).")
    options: JobOptions = Field(default_factory=JobOptions)


class JobAccepted(BaseModel):
    """The answer to a submission; poll ``Location`` for progress."""

    model_config = ConfigDict(json_schema_extra={"examples": [{"id": "x3Jq…", "status": "queued"}]})

    id: str
    status: Status


class Progress(BaseModel):
    """Counters of a job's tasks and boxes."""

    tasks_queued: int
    tasks_running: int
    tasks_done: int
    tasks_requeued: int = Field(description="Tasks re-run after their worker was lost.")
    boxes_processed: int
    boxes_found: int
    boxes_classified: int
    elapsed_seconds: float


class JobInfo(BaseModel):
    """A job's status, progress and, once it has ended with boxes, its summary."""

    model_config = ConfigDict(json_schema_extra={"examples": [{
        "id": "x3Jq…", "status": "done", "mechanism": "fourbar",
        "options": {"sigma": 0.05, "classify": True, "max_boxes": None, "max_seconds": None,
                    "refine_floor": None},
        "progress": {"tasks_queued": 0, "tasks_running": 0, "tasks_done": 3,
                     "tasks_requeued": 0, "boxes_processed": 74, "boxes_found": 4,
                     "boxes_classified": 4, "elapsed_seconds": 1.07},
        "summary": {"boxes": 4, "by_source": {"inverse": 4},
                    "candidate_sets": [{"candidates": [["RI", "IO"]], "boxes": 4}],
                    "confirmed": [{"class": ["RI", "IO"], "boxes": 4}]},
        "complete": True, "warnings": [],
        "error": None,
    }]})

    id: str
    status: Status
    mechanism: str
    options: JobOptions
    progress: Progress
    summary: dict[str, Any] | None = Field(
        None, description="As in result.json: boxes per source and candidate set, confirmed.")
    complete: bool | None = Field(
        None, description="Once ended with boxes: true if done, false if a limit cut it short.")
    warnings: list[dict[str, str]] = Field(
        default_factory=list, description="As in result.json: code and message of each warning.")
    error: str | None = None
    versions: dict[str, str] | None = Field(
        None, description="singmap, numpy, scipy, highspy and BLAS/LAPACK versions the job was "
        "created with; only workers with the same versions run its tasks.")


class JobList(BaseModel):
    """The newest jobs first."""

    jobs: list[JobInfo]


class BoxPage(BaseModel):
    """One page of box records (as in result.json) and the link to the next page."""

    boxes: list[dict[str, Any]]
    cursor: str | None = Field(None, description="Pass as ``cursor`` for the next page.")
    next: str | None = Field(None, description="URL of the next page; null on the last one.")


class TaskRun(BaseModel):
    """One successful task run, as the workers recorded it (jobs.trace)."""

    task: str = Field(description="The task's id (its parent's id, a dot, its place).")
    parent: str | None = Field(description="The task that left it; null for a job's first tasks.")
    kind: Literal["prepave", "solve", "classify"]
    system: str | None = Field(description="forward or inverse.")
    seconds: float = Field(description="Wall seconds of the run.")
    started: float = Field(description="Unix time the run started.")
    children: list[str] = Field(description="Ids of the tasks the run registered.")


class Trace(BaseModel):
    """A job's task tree with each run's duration: the input of the fleet simulation."""

    job: str
    tasks: list[TaskRun]


class Health(BaseModel):
    """Liveness of the API and its Redis."""

    status: Literal["ok"]
    redis: str
