# cornerlab scaled out: the api (FastAPI + supervisor), a Dask scheduler, Dask workers, PostgreSQL.
# `docker compose up --build`, then open http://127.0.0.1:8000/. On the first start the api
# creates an admin API token and prints it to its log (`docker compose logs api`): it is needed for
# every write, since this api listens on all interfaces of its container.
x-cornerlab-env: &cornerlab-env
  CORNERLAB_DATABASE_URL: postgresql+psycopg://cornerlab:cornerlab@postgres:5432/cornerlab
  CORNERLAB_DASK_SCHEDULER: tcp://scheduler:8786

services:
  postgres:
    image: postgres:16
    environment:
      POSTGRES_USER: cornerlab
      POSTGRES_PASSWORD: cornerlab
      POSTGRES_DB: cornerlab
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U cornerlab -d cornerlab"]
      interval: 2s
      timeout: 5s
      retries: 30

  scheduler:
    build: .
    image: cornerlab
    command: ["dask", "scheduler", "--host", "0.0.0.0", "--port", "8786", "--no-dashboard"]

  worker:
    image: cornerlab
    depends_on:
      - scheduler
    # One thread per worker process: the solver is CPU-bound numpy code.
    command: ["dask", "worker", "tcp://scheduler:8786", "--nworkers", "2", "--nthreads", "1"]
    environment:
      # Dask's statistical profiler samples every task's stack every 10 ms: about half of a
      # worker's own overhead per study sample (benchmarks/bench_study.py), and unused here.
      DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED: "False"
    deploy:
      replicas: 2

  api:
    image: cornerlab
    depends_on:
      postgres:
        condition: service_healthy
      scheduler:
        condition: service_started
    environment:
      <<: *cornerlab-env
    # Migrate, make sure a token exists (printed once), then serve with the reference setups.
    command:
      - sh
      - -c
      - >-
        alembic upgrade head &&
        cornerlab token create --name admin --if-none &&
        cornerlab serve --host 0.0.0.0 --port 8000 --load-examples examples/setups
    ports:
      - "127.0.0.1:8000:8000"

volumes:
  pgdata:
