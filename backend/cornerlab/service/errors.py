"""Errors the service logic raises; `app.py` maps them to HTTP statuses (404, 409, 422)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any


class ServiceError(Exception):
    """Base of the errors a client's request can cause."""

    status_code = 400


class NotFoundError(ServiceError):
    """An id in the path that names nothing stored."""

    status_code = 404


class ConflictError(ServiceError):
    """A request that does not fit the current state (e.g. the result of an unfinished job)."""

    status_code = 409


class InvalidInputError(ServiceError):
    """Bad input, reported like FastAPI's own 422: a list of `{"loc", "msg", "type"}`."""

    status_code = 422

    def __init__(self, errors: Sequence[dict[str, Any]]) -> None:
        self.errors = [dict(e) for e in errors]
        super().__init__("; ".join(f"{'.'.join(map(str, e['loc']))}: {e['msg']}" for e in errors))

    @classmethod
    def single(
        cls, loc: Sequence[str | int], msg: str, kind: str = "value_error"
    ) -> InvalidInputError:
        """One error at `loc` (e.g. `("body", "params", "beta_deg", "count")`)."""
        return cls([{"loc": list(loc), "msg": msg, "type": kind}])


class AuthenticationError(ServiceError):
    """A write without a valid `Authorization: Bearer <token>` once tokens exist."""

    status_code = 401
