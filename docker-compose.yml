# singmap as a service: Redis (persistent, never evicts), the API, and a scalable worker fleet.
#   docker compose up -d --build --scale worker=4
# See docs/service.md (also for workers on other machines against this Redis).
services:
  redis:
    image: redis:7.2.4
    # maxmemory: at most half the container's memory (an AOF rewrite forks, and copy-on-write
    # can double the footprint); size it to the jobs kept for SINGMAP_JOB_TTL (docs/service.md)
    command: ["redis-server", "--appendonly", "yes", "--appendfsync", "everysec",
              "--maxmemory", "${REDIS_MAXMEMORY:-1gb}", "--maxmemory-policy", "noeviction"]
    mem_limit: ${REDIS_MEM_LIMIT:-2g}
    volumes:
      - redis-data:/data
    # no "ports": Redis is reachable only inside the compose network
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 5s
      timeout: 3s
      retries: 10
    restart: unless-stopped

  api:
    build: .
    # warns at start when SINGMAP_API_TOKEN is empty: the port is published
    command: ["singmap", "serve", "--host", "0.0.0.0", "--port", "8000"]
    environment:
      REDIS_URL: redis://redis:6379/0
      SINGMAP_API_TOKEN: ${SINGMAP_API_TOKEN:-}
      # API processes, each listening on its own SO_REUSEPORT socket of the port, so the kernel
      # shares the connections between them (docs/service.md, "API processes")
      SINGMAP_API_WORKERS: ${SINGMAP_API_WORKERS:-2}
    ports:
      - "${SINGMAP_PORT:-8000}:8000"
    depends_on:
      redis:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "python", "-c",
             "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/healthz')"]
      interval: 10s
      timeout: 5s
      retries: 5
    restart: unless-stopped

  worker:
    build: .
    # two worker processes per container, one per CPU; scale with --scale worker=K
    command: ["python", "-m", "worker", "2"]
    environment:
      REDIS_URL: redis://redis:6379/0
    cpus: 2
    depends_on:
      redis:
        condition: service_healthy
    # Redis answers and this container has a live RQ worker (registered, heartbeat current,
    # process running)
    healthcheck:
      test: ["CMD", "python", "-m", "worker", "--check"]
      interval: 30s
      timeout: 10s
      start_period: 20s
      retries: 3
    # SIGTERM: RQ's warm shutdown lets each process finish its task (at most one time slice
    # plus its classification); a task cut off anyway is re-run elsewhere when its lease expires
    stop_grace_period: 2m
    restart: unless-stopped

volumes:
  redis-data:
