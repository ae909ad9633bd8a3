# One image for the singmap API (uvicorn) and its RQ workers; docker-compose.yml picks the command.
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1
WORKDIR /app
COPY pyproject.toml README.md ./
COPY solver solver
COPY service service
COPY worker worker
RUN pip install --no-cache-dir . && useradd --create-home --uid 1000 singmap
USER singmap

EXPOSE 8000
CMD ["uvicorn", "service.app:app", "--host", "0.0.0.0", "--port", "8000"]
