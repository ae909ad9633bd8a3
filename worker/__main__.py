"""``python -m worker [PROCESSES]``: one worker process, or a pool of them (env-configured);
``python -m worker --check``: the container healthcheck (worker.health)."""

import os
import sys

if sys.argv[1:] == ["--check"]:
    from worker.health import check

    sys.exit(check())

from worker.main import run_pool, run_worker  # noqa: E402

if len(sys.argv) > 1 and int(sys.argv[1]) > 1:
    sys.exit(run_pool(int(sys.argv[1]), dict(os.environ)))
run_worker()
