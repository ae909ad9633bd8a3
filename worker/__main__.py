"""``python -m worker [PROCESSES]``: one worker process, or a pool of them (env-configured; a
bad setting stops it at once, naming the variable); ``python -m worker --check``: the container
healthcheck (worker.health)."""

import os
import sys

if sys.argv[1:] == ["--check"]:
    from worker.health import check

    sys.exit(check())

from jobs.config import Settings, SettingsError  # noqa: E402
from worker.main import run_pool, run_worker  # noqa: E402

try:
    Settings.from_env()  # before any process starts: a pool would restart them for ever
except SettingsError as err:
    sys.exit(f"worker: {err}")
if len(sys.argv) > 1 and int(sys.argv[1]) > 1:
    sys.exit(run_pool(int(sys.argv[1]), dict(os.environ)))
run_worker()
