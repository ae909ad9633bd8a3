"""singmap's HTTP service: the FastAPI app, its request/response models and views (I/O only:
the job store and the schema are the job layer's, jobs)."""
