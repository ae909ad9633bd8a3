"""singmap's RQ workers: the task functions, leases and re-queueing, and the worker entry point."""
