"""``python -m worker [PROCESSES]``: one worker process, or a pool of them (env-configured)."""

import os
import sys

from worker.main import run_pool, run_worker

if len(sys.argv) > 1 and int(sys.argv[1]) > 1:
    sys.exit(run_pool(int(sys.argv[1]), dict(os.environ)))
run_worker()
