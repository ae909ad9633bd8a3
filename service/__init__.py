"""singmap's HTTP service: FastAPI app, request/response models, the Redis job store."""
