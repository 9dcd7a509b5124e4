"""What a job kind is: its parameters, point count, computation, serialiser and CSV rows.

`Kind.run(params, context)` is the one path from parameters to a result for the command line,
the service and the worker: it validates the parameters (`ParamError` naming the field), calls
the kind's physics, serialises it to the SPEC §7 JSON and writes the provenance (`kind`,
`solver_version`, `setup`, `params`) around it. See docs/kinds.md for how to add a kind.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, Generic, TypeVar

from pydantic import BaseModel, ValidationError

from cornerlab.kinds.params import StrictModel
from cornerlab.progress import Cancelled, Progress, check_cancelled
from cornerlab.results import provenance
from cornerlab.setup import field_path, format_error, parse_setup, to_vehicle
from cornerlab.vehicle import Vehicle

UNION_TAGS = frozenset({"list_form", "range_form"})
"""Tags of the parameter unions (`values` as a list or a range): not part of the JSON path."""


@dataclass(frozen=True)
class Problem:
    """One parameter problem: where (`("beta_deg", "count")`), what, and its error type."""

    loc: tuple[str | int, ...]
    message: str
    """Phrased to follow the field's name: `must be within [1, 500] (got 900)`."""
    type: str = "value_error"

    @property
    def field(self) -> str:
        return field_path(self.loc)

    @property
    def line(self) -> str:
        return f"{self.field} {self.message}" if self.loc else self.message


def _problem(error: Mapping[str, Any]) -> Problem:
    loc = tuple(item for item in error["loc"] if item not in UNION_TAGS)
    if not loc:
        return Problem((), str(error["msg"]), str(error["type"]))
    if error["type"] == "extra_forbidden" and not str(error["msg"]).startswith("Extra inputs"):
        # The model's own message names what it takes.
        return Problem(loc, str(error["msg"]), "extra_forbidden")
    line = format_error({**error, "loc": loc})
    field = field_path(loc)
    message = line[len(field) + 1 :] if line.startswith(field + " ") else line
    return Problem(loc, message, str(error["type"]))


class ParamError(ValueError):
    """Job parameters that are missing, out of bounds or do not fit the setup.

    `problems` lists each with its location; `field` and `message` are the first one's
    (`beta_deg.count`, `must be an integer within [1, 401] (got 1000)`), and the text is one
    line per problem, `; `-joined, as the command line prints it.
    """

    def __init__(self, loc: Sequence[str | int], message: str, kind: str = "value_error") -> None:
        self.problems = [Problem(tuple(loc), message, kind)]
        super().__init__(self.problems[0].line)

    @classmethod
    def of(cls, problems: Sequence[Problem]) -> ParamError:
        error = cls(problems[0].loc, problems[0].message, problems[0].type)
        error.problems = list(problems)
        error.args = ("; ".join(p.line for p in problems),)
        return error

    @classmethod
    def from_validation(cls, exc: ValidationError) -> ParamError:
        return cls.from_validation_errors(exc.errors(include_url=False))

    @classmethod
    def from_validation_errors(cls, errors: Sequence[Mapping[str, Any]]) -> ParamError:
        """From pydantic's error dicts (`ValidationError.errors()`), locations relative to the
        parameters."""
        return cls.of([_problem(e) for e in errors])

    def __reduce__(self) -> tuple[Any, ...]:
        return (ParamError.of, (self.problems,))

    @property
    def loc(self) -> tuple[str | int, ...]:
        return self.problems[0].loc

    @property
    def field(self) -> str:
        return self.problems[0].field

    @property
    def message(self) -> str:
        return self.problems[0].message

    def detail(self, prefix: Sequence[str | int] = ()) -> list[dict[str, Any]]:
        """The problems as a 422 `detail`: `{"loc": [*prefix, *loc], "msg": line, "type"}`."""
        return [{"loc": [*prefix, *p.loc], "msg": p.line, "type": p.type} for p in self.problems]


class KindParams(StrictModel):
    """Base of a kind's parameters model: unknown names are refused, naming the known ones."""

    kind: ClassVar[str] = ""
    omit_if_none: ClassVar[frozenset[str]] = frozenset()
    """Optional fields left out of `normalised()` when not given (one of two alternatives)."""

    @classmethod
    def unknown_message(cls, takes: str) -> str:
        return f"is not a parameter of the {cls.kind} kind (it takes {takes})"

    def normalised(self, exclude: frozenset[str] = frozenset()) -> dict[str, Any]:
        """The parameters as stored with the job and written to the result (`params`), less
        the names in `exclude`."""
        omit = {name for name in self.omit_if_none if getattr(self, name) is None}
        return self.model_dump(mode="python", exclude=omit | exclude)


class RunContext:
    """What a run needs besides its parameters.

    Parameters
    ----------
    vehicle : The vehicle; built from `setup` when not given.
    setup : The setup JSON (SPEC §3); a kind that changes the setup (a sweep) needs it.
    base_dir : Directory the setup's `tir_file` and CSV tables are relative to.
    tyre_text : Look-up of .tir text by sha256, for setups that name tyres by `tir_sha256`.
    setup_name, setup_sha256 : Recorded under the result's `setup`; the name defaults to the
        vehicle's.
    progress, cancelled : Progress in [0, 1]; a cancel check polled between chunks of work.
    """

    def __init__(
        self,
        *,
        vehicle: Vehicle | None = None,
        setup: Mapping[str, Any] | None = None,
        base_dir: str | Path | None = None,
        tyre_text: Callable[[str], str] | None = None,
        setup_name: str = "",
        setup_sha256: str = "",
        progress: Progress | None = None,
        cancelled: Cancelled | None = None,
    ) -> None:
        if vehicle is None and setup is None:
            raise ValueError("a run needs a vehicle or a setup")
        self._vehicle = vehicle
        self.setup = setup
        self.base_dir = None if base_dir is None else Path(base_dir)
        self.tyre_text = tyre_text
        self.setup_name = setup_name
        self.setup_sha256 = setup_sha256
        self.progress = progress
        self.cancelled = cancelled

    @property
    def vehicle(self) -> Vehicle:
        """The vehicle (built once from the setup JSON when needed)."""
        if self._vehicle is None:
            assert self.setup is not None
            parsed = parse_setup(dict(self.setup), base_dir=self.base_dir)
            self._vehicle = to_vehicle(parsed, base_dir=self.base_dir, tyre_text=self.tyre_text)
        return self._vehicle

    def report(self, fraction: float) -> None:
        if self.progress is not None:
            self.progress(fraction)


P = TypeVar("P", bound=KindParams)
R = TypeVar("R")


@dataclass(frozen=True)
class Kind(Generic[P, R]):
    """A job kind: what the registry (`cornerlab.kinds`) knows about it.

    Attributes
    ----------
    name : The `kind` of jobs and results (`ymd`).
    description : One line for the command line's and OpenAPI's listings.
    params : The parameters model (pydantic, a `KindParams` with bounds and an example).
    result : The result's response model (OpenAPI documentation of the JSON it writes).
    points : Operating points a run solves, about (checked against the service's limit).
    compute : The physics: parameters and context to dataclasses (or any value `serialise`
        takes).
    serialise : That value to the kind's keys of the SPEC §7 JSON (numpy arrays may stay
        inside; `cornerlab.results` packs them); provenance and `params` are added around it.
    csv_rows : The result JSON as CSV rows (one dict per row).
    check : Optional check of the parameters against the setup JSON before a job is stored
        (raises ParamError).
    needs_setup_json : The run changes the setup (a sweep): it needs `RunContext.setup`.
    """

    name: str
    description: str
    params: type[P]
    result: type[BaseModel]
    points: Callable[[P], int]
    compute: Callable[[P, RunContext], R]
    serialise: Callable[[R, P, RunContext], dict[str, Any]]
    csv_rows: Callable[[Mapping[str, Any]], list[dict[str, Any]]]
    check: Callable[[P, Mapping[str, Any]], None] | None = None
    needs_setup_json: bool = False

    def parse(self, params: Mapping[str, Any] | BaseModel) -> P:
        """Validated parameters; `ParamError` names every problem."""
        if isinstance(params, self.params):
            return params
        if isinstance(params, BaseModel):
            params = params.model_dump()
        if not isinstance(params, Mapping):
            raise ParamError(("params",), "must be an object")
        try:
            return self.params.model_validate(dict(params))
        except ValidationError as exc:
            raise ParamError.from_validation(exc) from exc

    def run(self, params: Mapping[str, Any] | BaseModel, context: RunContext) -> dict[str, Any]:
        """The result JSON of SPEC §7 (numpy arrays inside; `cornerlab.results` packs it)."""
        p = self.parse(params)
        if self.needs_setup_json and context.setup is None:
            raise ParamError(
                ("kind",),
                f"{self.name} changes the setup itself: it needs the setup JSON, not only a "
                "vehicle (compute.run_sweep(setup, params))",
            )
        check_cancelled(context.cancelled)
        body = self.serialise(self.compute(p, context), p, context)
        vehicle = context.vehicle
        result = {
            **provenance(
                self.name,
                name=context.setup_name or vehicle.name,
                sha256=context.setup_sha256,
                tyre_sha256=vehicle.tyre_hashes,
            ),
            **body,
            "params": p.normalised(),
        }
        context.report(1.0)
        return result
