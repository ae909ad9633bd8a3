"""``python -m worker``: one worker process configured from the environment."""

from worker.main import run_worker

run_worker()
