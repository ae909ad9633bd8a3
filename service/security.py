"""Optional bearer token on /v1, and the request body size limit."""

from __future__ import annotations

import json
import secrets
from typing import Annotated

from fastapi import Depends, HTTPException, Request
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

bearer = HTTPBearer(auto_error=False, description="Set when the server has SINGMAP_API_TOKEN.")


async def require_token(
    request: Request,
    credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(bearer)],
) -> None:
    """Raise 401 unless the server has no token or the request carries it as a bearer token
    (async: no I/O, so no hop to the thread pool)."""
    token = request.app.state.settings.api_token
    if token is None:
        return
    challenge = {"WWW-Authenticate": "Bearer"}
    if credentials is None:
        raise HTTPException(401, "missing bearer token: send 'Authorization: Bearer <token>'",
                            headers=challenge)
    if not secrets.compare_digest(credentials.credentials.encode(), token.encode()):
        raise HTTPException(401, "invalid bearer token", headers=challenge)


class BodyLimit:
    """ASGI middleware: answer 413 to a request whose body exceeds ``max_bytes``."""

    def __init__(self, app, max_bytes: int):
        self.app, self.max_bytes = app, max_bytes

    async def __call__(self, scope, receive, send) -> None:
        """Buffer the body up to the limit, then hand it on (or refuse it)."""
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        declared = dict(scope["headers"]).get(b"content-length")
        body, more = b"", True
        if declared is None or int(declared) <= self.max_bytes:
            while more and len(body) <= self.max_bytes:
                message = await receive()
                body += message.get("body", b"")
                more = message.get("more_body", False)
        if more or len(body) > self.max_bytes:
            await self._refuse(send)
            return
        replayed = False

        async def replay() -> dict:
            """The buffered body once, then whatever the server sends (a disconnect)."""
            nonlocal replayed
            if replayed:
                return await receive()
            replayed = True
            return {"type": "http.request", "body": body, "more_body": False}

        await self.app(scope, replay, send)

    async def _refuse(self, send) -> None:
        """Send the 413 answer."""
        detail = json.dumps({"detail": f"request body larger than {self.max_bytes} bytes"})
        await send({"type": "http.response.start", "status": 413,
                    "headers": [(b"content-type", b"application/json")]})
        await send({"type": "http.response.body", "body": detail.encode()})
