"""API logs: one line per request (method, path, status, milliseconds, client, job id), each
with the API process's id, and the warning of an API reachable beyond loopback without a
token."""

from __future__ import annotations

import ipaddress
import logging
import re
import time

from jobs.config import Settings

log = logging.getLogger("singmap.api")
JOB_PATH = re.compile(r"/v1/jobs/([^/?]+)")


def configure_logging() -> None:
    """Give the API's logger a handler at INFO once (uvicorn configures only its own); each line
    names its process, one of ``singmap serve --workers N``."""
    if not log.handlers:
        handler = logging.StreamHandler()
        handler.setFormatter(logging.Formatter(
            "%(asctime)s %(name)s[%(process)d] %(levelname)s %(message)s"))
        log.addHandler(handler)
        log.setLevel(logging.INFO)


def exposure_warning(host: str, settings: Settings) -> str | None:
    """The warning for an API listening on ``host`` beyond loopback with no token, else None."""
    if settings.api_token is not None or host == "localhost":
        return None
    try:
        if ipaddress.ip_address(host).is_loopback:
            return None
    except ValueError:
        pass  # a host name: it may resolve beyond loopback
    return (f"the API listens on {host} with no SINGMAP_API_TOKEN: anyone who reaches it can "
            "submit, read and delete jobs")


class RequestLog:
    """ASGI middleware: log each HTTP request once it has been answered."""

    def __init__(self, app):
        self.app = app

    async def __call__(self, scope, receive, send) -> None:
        """Pass the request on, noting the answer's status and Location."""
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        started = time.perf_counter()
        answer = {"status": 500, "location": ""}

        async def noting(message: dict) -> None:
            """Send a message on, remembering the status and Location of the answer."""
            if message["type"] == "http.response.start":
                answer["status"] = message["status"]
                answer["location"] = dict(message.get("headers", [])).get(b"location", b"").decode()
            await send(message)

        try:
            await self.app(scope, receive, noting)
        finally:
            found = JOB_PATH.match(scope["path"]) or JOB_PATH.match(answer["location"])
            client = scope.get("client")
            log.info("%s %s %d %.1f ms client=%s job=%s", scope["method"], scope["path"],
                     answer["status"], 1000 * (time.perf_counter() - started),
                     client[0] if client else "-", found.group(1) if found else "-")
