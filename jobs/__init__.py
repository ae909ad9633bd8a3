"""singmap's job layer, shared by the API, the workers and the in-process pipeline: the job
schema, Redis keys and scripts, the wire format, records, enqueueing and the frontier policy."""
