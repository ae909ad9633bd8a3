"""singmap's RQ workers: task functions, leases and re-queueing, result writing."""
