"""Errors the service logic raises, and the one body every 4xx answer has.

`app.py` maps each error to its HTTP status; every 4xx body is `{"detail": [{"loc", "msg",
"type"}]}` (`schemas.ErrorBody`), whether the error is bad input (422), an unknown id (404), a
conflict with the current state (409), a missing token (401), a malformed request (400), a wrong
method (405) or a large body (413).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

# Error types of the non-validation statuses (422 uses pydantic's types).
STATUS_TYPES = {
    400: "bad_request",
    401: "unauthorized",
    403: "forbidden",
    404: "not_found",
    405: "method_not_allowed",
    409: "conflict",
    413: "too_large",
    429: "too_many_requests",
}


def error_body(loc: Sequence[str | int], msg: str, kind: str) -> dict[str, Any]:
    """A body of one problem: `{"detail": [{"loc", "msg", "type"}]}`."""
    return {"detail": [{"loc": list(loc), "msg": msg, "type": kind}]}


class ServiceError(Exception):
    """Base of the errors a client's request can cause; `loc` says where when it is known."""

    status_code = 400

    def __init__(self, message: str, loc: Sequence[str | int] = ()) -> None:
        super().__init__(message)
        self.loc = list(loc)

    @property
    def errors(self) -> list[dict[str, Any]]:
        """The `detail` list of the answer."""
        kind = STATUS_TYPES.get(self.status_code, "bad_request")
        return [{"loc": self.loc, "msg": str(self), "type": kind}]


class NotFoundError(ServiceError):
    """An id that names nothing stored."""

    status_code = 404


class ConflictError(ServiceError):
    """A request that does not fit the current state (e.g. the result of an unfinished job)."""

    status_code = 409


class InvalidInputError(ServiceError):
    """Bad input, reported like FastAPI's own 422: a list of `{"loc", "msg", "type"}`."""

    status_code = 422

    def __init__(self, errors: Sequence[dict[str, Any]]) -> None:
        self._errors = [dict(e) for e in errors]
        super().__init__(
            "; ".join(f"{'.'.join(map(str, e['loc']))}: {e['msg']}" for e in self._errors)
        )

    @property
    def errors(self) -> list[dict[str, Any]]:
        return self._errors

    @classmethod
    def single(
        cls, loc: Sequence[str | int], msg: str, kind: str = "value_error"
    ) -> InvalidInputError:
        """One error at `loc` (e.g. `("body", "params", "beta_deg", "count")`)."""
        return cls([{"loc": list(loc), "msg": msg, "type": kind}])


class AuthenticationError(ServiceError):
    """A write without a valid `Authorization: Bearer <token>` once tokens exist."""

    status_code = 401

    def __init__(self, message: str) -> None:
        super().__init__(message, ("header", "Authorization"))


class TooManyRequestsError(ServiceError):
    """More of something at once than one client may have (e.g. event streams)."""

    status_code = 429
