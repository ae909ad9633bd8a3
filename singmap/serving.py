"""The processes of ``singmap serve``: its listening sockets, one uvicorn server on a socket, and
N API processes each listening on a socket of its own on the same port.

The N sockets share the port with SO_REUSEPORT, and the kernel deals each new connection to one
of them by a hash of its addresses, so a burst of connections is shared about evenly; behind
one shared socket, the process that woke first accepted every connection waiting
(docs/benchmarks.md, latency under a burst). ``python -m singmap.serving HOST PORT`` is one such
process.
"""

from __future__ import annotations

import os
import signal
import socket
import sys

BACKLOG = 2048  # connections waiting on each socket, uvicorn's default
STARTUP_FAILURE = 3  # uvicorn's exit status for an app that did not start


def listening(host: str, port: int, shared: bool = False) -> socket.socket:
    """A TCP socket listening on ``host``:``port`` (IPv6 when ``host`` has a colon), with
    SO_REUSEPORT when ``shared``; OSError when the port is taken (without ``shared``, also by a
    group of SO_REUSEPORT sockets)."""
    sock = socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    if shared:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEPORT, 1)
    try:
        sock.bind((host, port))
        sock.listen(BACKLOG)
    except OSError:
        sock.close()
        raise
    return sock


def run_server(sock: socket.socket) -> int:
    """Serve the API on a listening socket until SIGTERM or SIGINT; 0, or STARTUP_FAILURE when
    it did not start. uvicorn's default loop and http ("auto") are uvloop and httptools,
    installed with singmap: about a quarter less CPU per request than asyncio and h11
    (docs/benchmarks.md, the API's CPU per request); service.access.RequestLog writes the one
    line per request, so no uvicorn access log."""
    import uvicorn

    server = uvicorn.Server(uvicorn.Config("service.app:app", access_log=False))
    server.run(sockets=[sock])
    return 0 if server.started else STARTUP_FAILURE


def run_processes(host: str, port: int, count: int) -> int:
    """Run ``count`` API processes, each on its own SO_REUSEPORT socket of ``host``:``port``,
    until they end (worker.main.supervise: one that dies unasked is started again after a
    pause, SIGTERM is passed on); the worst exit status."""
    from service.access import log
    from worker.main import Child, supervise

    command = [sys.executable, "-m", "singmap.serving", host, str(port)]
    return supervise([Child(f"API process {number}", command, dict(os.environ), log)
                      for number in range(count)])


if __name__ == "__main__":
    signal.signal(signal.SIGINT, signal.SIG_DFL)  # uvicorn re-raises it once stopped: end quietly
    sys.exit(run_server(listening(sys.argv[1], int(sys.argv[2]), shared=True)))
