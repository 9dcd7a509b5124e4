# One image for the api, the Dask scheduler and the Dask workers (docker-compose.yml).
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    CORNERLAB_ALEMBIC_DIR=/app/alembic \
    CORNERLAB_FRONTEND_DIR=/app/frontend

WORKDIR /app
COPY pyproject.toml alembic.ini ./
COPY backend ./backend
COPY alembic ./alembic
COPY frontend ./frontend
COPY examples ./examples
# Editable install: the package, its migrations and the dashboard stay together under /app.
RUN pip install -e '.[scale]'

EXPOSE 8000
CMD ["cornerlab", "serve", "--host", "127.0.0.1", "--port", "8000"]
