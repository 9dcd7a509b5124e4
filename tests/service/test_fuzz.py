"""Contract fuzz of the whole OpenAPI with schemathesis, against a real `cornerlab serve`.

Every operation the service documents (whatever routes exist when this runs) gets generated
requests, valid and invalid: no answer may be a 5xx, and every answer must be one the
operation documents, with the documented content type and body schema. It runs twice: while
no token exists (writes open) and with a token sent on every request. The examples per
operation are bounded for `make test` (`CORNERLAB_FUZZ_EXAMPLES`, default 25, derandomised so
a run is reproducible); raise it to search further.
"""

from __future__ import annotations

import os
import subprocess
from collections import Counter
from collections.abc import Iterator
from typing import Any

import pytest
import schemathesis
from hypothesis import HealthCheck, given, settings
from schemathesis.checks import (
    content_type_conformance,
    not_a_server_error,
    response_schema_conformance,
    status_code_conformance,
)

from tests.service.conftest import CORNERLAB, EXAMPLES, ServiceProcess

FUZZ_EXAMPLES = int(os.environ.get("CORNERLAB_FUZZ_EXAMPLES", "25"))
CHECKS = [
    not_a_server_error,
    status_code_conformance,
    content_type_conformance,
    response_schema_conformance,
]


@pytest.fixture(scope="module")
def fuzzed(tmp_path_factory: pytest.TempPathFactory) -> Iterator[ServiceProcess]:
    tmp = tmp_path_factory.mktemp("fuzz")
    service = ServiceProcess(
        f"sqlite:///{tmp / 'fuzz.db'}",
        tmp / "serve.log",
        # Small jobs only: the fuzz submits whatever the schema allows.
        env={"CORNERLAB_WORKERS": "1", "CORNERLAB_MAX_GRID_POINTS": "200"},
    )
    service.start("--load-examples", str(EXAMPLES))
    yield service
    service.stop()


def _schema(service: ServiceProcess) -> Any:
    schema = schemathesis.openapi.from_url(f"{service.url}/openapi.json")
    schema.config.update(base_url=service.url)
    return schema


FUZZ = settings(
    max_examples=FUZZ_EXAMPLES,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=list(HealthCheck),
)


def fuzz(schema: Any, headers: dict[str, str]) -> tuple[int, list[str]]:
    """Run every operation's generated cases; (operations, failures as "METHOD path: why").

    Prints the number of requests sent and of 5xx answers (the figures issue 16 asks for;
    `pytest -s` shows them)."""
    failures: list[str] = []
    operations = 0
    sent: Counter[str] = Counter()
    for result in schema.get_all_operations():
        operation = result.ok()
        operations += 1

        @FUZZ
        @given(case=operation.as_strategy())
        def run(case: Any) -> None:
            response = case.call(headers=headers, timeout=60)
            sent["requests"] += 1
            sent["5xx"] += response.status_code >= 500
            case.validate_response(response, checks=CHECKS, headers=headers)

        try:
            run()
        except Exception as exc:  # one line per operation; the case is in the message
            failures.append(f"{operation.label}: {type(exc).__name__}: {exc}"[:2000])
    print(f"fuzz: {operations} operations, {sent['requests']} requests, {sent['5xx']} answers 5xx")
    assert sent["requests"] >= operations  # every operation sent at least one request
    assert sent["5xx"] == 0, failures
    return operations, failures


def test_the_whole_api_while_no_token_exists(fuzzed: ServiceProcess) -> None:
    operations, failures = fuzz(_schema(fuzzed), {})
    assert operations >= 20
    assert failures == [], "\n\n".join(failures)


def test_the_whole_api_with_a_token(fuzzed: ServiceProcess) -> None:
    done = subprocess.run(
        [
            str(CORNERLAB),
            "token",
            "create",
            "--name",
            "fuzz",
            "--database-url",
            fuzzed.database_url,
        ],
        capture_output=True,
        text=True,
        check=True,
        timeout=120,
    )
    token = done.stdout.strip().splitlines()[-1]
    operations, failures = fuzz(_schema(fuzzed), {"Authorization": f"Bearer {token}"})
    assert operations >= 20
    assert failures == [], "\n\n".join(failures)
