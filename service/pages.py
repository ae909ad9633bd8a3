"""The API's HTML pages: the list of jobs at ``/`` and a finished job's viewer."""

from __future__ import annotations

import html
import json

from jobs.store import JobStore
from service.models import JobInfo
from service.views import WITH_BOXES, presented_records, result_header
from solver.viewer import page

INDEX_STYLE = "body { font: 14px sans-serif; margin: 1.5em; } td, th { padding: 0.2em 0.8em; }"


def job_page(store: JobStore, job_id: str, job: dict[str, str]) -> str:
    """The viewer page (solver.viewer) of an ended job's boxes, read from Redis."""
    document, model = result_header(store, job_id, job)
    boxes = [json.loads(text) for text in presented_records(store, job_id, model)]
    return page(document, boxes)


def _links(info: JobInfo) -> str:
    """The links of a job's row: its status, and once it has boxes its page, result, CSV."""
    base = f"v1/jobs/{html.escape(info.id)}"
    links = [f"<a href='{base}'>status</a>"]
    if info.status in WITH_BOXES:
        links += [f"<a href='{base}/view'>view</a>", f"<a href='{base}/result'>result.json</a>",
                  f"<a href='{base}/boxes'>boxes</a>"]
    return " · ".join(links)


def index_page(jobs: list[JobInfo]) -> str:
    """The newest jobs with their status, box count and links."""
    rows = "".join(
        f"<tr><td><code>{html.escape(info.id)}</code></td><td>{html.escape(info.mechanism)}</td>"
        f"<td>{info.status}</td><td>{info.progress.boxes_found}</td>"
        f"<td>{'; '.join(html.escape(w['code']) for w in info.warnings)}</td>"
        f"<td>{_links(info)}</td></tr>"
        for info in jobs
    )
    empty = "" if jobs else "<p>No jobs yet: POST one to <code>/v1/jobs</code>.</p>"
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>singmap jobs</title>
<style>{INDEX_STYLE}</style></head><body><h1>singmap jobs</h1>
<p>The API is described at <a href="docs">/docs</a>.</p>{empty}
<table><tr><th>id</th><th>mechanism</th><th>status</th><th>boxes</th><th>warnings</th>
<th>links</th></tr>{rows}</table></body></html>
"""
