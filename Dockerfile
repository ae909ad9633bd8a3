# One image for the singmap API and its RQ workers; docker-compose.yml picks the command.
# The base image is pinned to an exact tag and the dependencies to constraints.txt.
FROM python:3.11.7-slim-bookworm

# numba keeps the compiled contractors in NUMBA_CACHE_DIR; they are compiled once, at build.
ENV PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1 NUMBA_CACHE_DIR=/home/singmap/numba-cache
WORKDIR /app
COPY pyproject.toml README.md constraints.txt ./
COPY singmap singmap
COPY jobs jobs
COPY solver solver
COPY service service
COPY worker worker
RUN pip install --no-cache-dir -c constraints.txt . && useradd --create-home --uid 1000 singmap
USER singmap
RUN python -c "from solver.compiled import warm; warm()"

EXPOSE 8000
CMD ["singmap", "serve", "--host", "0.0.0.0", "--port", "8000"]
