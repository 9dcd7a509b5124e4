# Two commands set everything up on a fresh machine: `make run` and `make test`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
HOST ?= 127.0.0.1
PORT ?= 8000

.PHONY: run test lint typecheck bench clean system-deps

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/pip install --quiet -e '.[test]'
	touch $(STAMP)

# `make run`: migrate the database, load the reference setups into an empty one, serve the
# dashboard and REST API on http://$(HOST):$(PORT)/ (the URL is printed once it is up).
DATABASE_URL ?= sqlite:///cornerlab.db

run: $(STAMP)
	$(BIN)/cornerlab serve --host $(HOST) --port $(PORT) --database-url '$(DATABASE_URL)' \
		--load-examples examples/setups

# Debian packages the tests need, installed only when missing: Chromium (browser tests) and
# PostgreSQL (initdb/pg_ctl for the throw-away cluster of tests/service/test_postgres.py).
system-deps:
	@command -v chromium >/dev/null 2>&1 || { \
		echo "installing chromium (Debian package)"; \
		apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null; }
	@{ command -v initdb && command -v pg_ctl; } >/dev/null 2>&1 || \
		{ ls /usr/lib/postgresql/*/bin/initdb && ls /usr/lib/postgresql/*/bin/pg_ctl; } >/dev/null 2>&1 || { \
		echo "installing postgresql (Debian package)"; \
		apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq postgresql >/dev/null; }

test: $(STAMP) system-deps
	$(BIN)/ruff check backend tests benchmarks examples alembic
	$(BIN)/ruff format --check backend tests benchmarks examples alembic
	$(BIN)/mypy
	$(BIN)/pytest -q --durations=15

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_ymd.py

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache
