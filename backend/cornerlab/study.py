"""Studies: how the outputs of an analysis respond to several parameters at once (SPEC §9).

A study writes each sample's parameter values into a copy of the setup JSON (dotted paths, as
`sweep` does, validated by the setup schema) or into the analysis' own parameters (the prefix
`params.`, e.g. `params.beta_deg` of a `solve` point, validated by that kind's checks), runs the
analysis on every sample on an executor (`cornerlab.parallel`) and keeps the named scalar
outputs. Every value a design can take is checked before the first sample runs.

Designs: `grid` (full factorial, `count` values per continuous parameter, every `values` entry of
a discrete one), `lhs` and `sobol` (`samples` points from `scipy.stats.qmc`, scrambled and
seeded). Sensitivity: standardised regression coefficients for any design, first-order and total
Sobol indices (SALib's HDMR estimator) for sampled designs of at least `SOBOL_MIN_SAMPLES`, and
one-at-a-time (tornado) effects around the base setup.

Which analyses a study can run, and the names of their outputs, is the registry `ANALYSES`:
adding a kind is one entry there.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import threading
import time
import traceback
import warnings
from collections import OrderedDict
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, TypeVar

import numpy as np
import pydantic
from pydantic import BaseModel, ConfigDict, Field, model_validator

from cornerlab import SOLVER_VERSION
from cornerlab.kinds.base import ParamError
from cornerlab.kinds.sweep import _PATH
from cornerlab.parallel import Executor, SerialExecutor
from cornerlab.progress import Cancelled, Progress
from cornerlab.setup import SetupError, format_errors, parse_setup, to_vehicle
from cornerlab.setup import setup_sha256 as canonical_sha256
from cornerlab.setup.schema import Setup
from cornerlab.sweep import _check_numeric, assign_parameter, set_parameter
from cornerlab.vehicle import Vehicle

ANALYSIS_PREFIX = "params."
"""Prefix of a parameter that is one of the analysis' own parameters (`params.beta_deg`)."""
MAX_PARAMETERS = 20
MAX_SAMPLES = 20_000
"""Most samples of one study (each is a full analysis)."""
MAX_VALUES = 200
"""Most entries of one discrete parameter's `values`."""
SOBOL_MIN_SAMPLES = 300
"""Fewest finished samples for Sobol indices: SALib's HDMR estimator needs 300."""
TARGET_CHUNK_S = 1.0
"""Wall time one chunk of samples should take [s]: long enough to hide the cost of sending a
chunk to a worker, short enough for steady progress and a prompt cancel."""
MAX_CHUNK = 64
"""Most samples in one chunk."""
VEHICLE_CACHE = 4
"""Vehicles a worker keeps (samples that change only analysis parameters share one)."""

SampleStatus = Literal["done", "missing_output", "failed", "cancelled"]
"""`done`: every requested output is a number; `missing_output`: the analysis ran but one of
them is null (no trim line, a point without equilibrium); `failed`: the sample could not be
run (its `error` says why); `cancelled`: not run because the study was cancelled."""

__all__ = [
    "ANALYSES",
    "ANALYSIS_PREFIX",
    "AnalysisSpec",
    "Outcome",
    "Parameter",
    "ParameterSpec",
    "StudyAnalysis",
    "StudyContext",
    "StudySpec",
    "check_analysis_params",
    "check_study_spec",
    "design_values",
    "evaluate",
    "param_error",
    "prepare",
    "regression_ranking",
    "run_analysis",
    "run_samples",
    "sobol_indices",
    "study_result",
]


def param_error(field: str, message: str) -> ParamError:
    """A ParamError at a dotted field path with list indices (`parameters[0].min`)."""
    loc: list[str | int] = []
    for part in field.split("."):
        name, *indices = part.split("[")
        if name:
            loc.append(name)
        loc += [int(i.rstrip("]")) for i in indices]
    return ParamError(tuple(loc), message)


# --- the analyses a study can run -------------------------------------------------------------


def _finite_or_none(value: Any) -> float | None:
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        return None
    number = float(value)
    return number if math.isfinite(number) else None


def _is_scalar(value: Any) -> bool:
    return value is None or (
        isinstance(value, int | float | np.floating | np.integer) and not isinstance(value, bool)
    )


def result_scalars(result: dict[str, Any]) -> dict[str, float | None]:
    """The scalar outputs of a result: every number of its `metrics` and every number at its top
    level (a lap's `lap_time_s`); null stays None."""
    out: dict[str, float | None] = {}
    for source in (result.get("metrics") or {}, result):
        for name, value in source.items():
            if name not in out and _is_scalar(value) and name not in ("kind", "solver_version"):
                out[name] = _finite_or_none(value)
    return out


def point_scalars(result: dict[str, Any]) -> dict[str, float | None]:
    """The scalar outputs of a `solve` result: the numbers of its `points` block."""
    return {k: _finite_or_none(v) for k, v in result["points"].items() if _is_scalar(v)}


def _ymd_names(params: dict[str, Any]) -> tuple[str, ...]:
    from cornerlab.kinds.ymd import metrics_json
    from cornerlab.ymd import YmdMetrics

    return tuple(k for k, v in metrics_json(YmdMetrics()).items() if _is_scalar(v))


SOLVE_OUTPUTS = (
    "ay_mps2",
    "ax_mps2",
    "ay_g",
    "yaw_moment_Nm",
    "yaw_moment_coefficient",
    "yaw_rate_radps",
    "roll_deg",
    "heave_front_m",
    "heave_rear_m",
    "ax_vehicle_mps2",
    "ay_vehicle_mps2",
    "throttle",
    "iterations",
    "residual",
)
"""The numbers of a `solve` result's `points` (a test keeps this list equal to a real result's)."""


def _solve_names(params: dict[str, Any]) -> tuple[str, ...]:
    return SOLVE_OUTPUTS


def _gg_names(params: dict[str, Any]) -> tuple[str, ...]:
    from cornerlab.kinds.gg import _speed_key
    from cornerlab.units import kph_to_mps

    names: list[str] = []
    for speed_kph in params["speed_kph"]:
        key = _speed_key(float(kph_to_mps(speed_kph)))
        names += [f"{limit}_limit_{key}_mps2" for limit in ("lateral", "drive", "braking")]
    # The car's top speed (issue 17): a metric in km/h and a top-level key in m/s.
    return (*names, "top_speed_kph", "top_speed_mps")


def _lap_names(params: dict[str, Any]) -> tuple[str, ...]:
    from cornerlab.lap import LIMITS

    # Sector times depend on the track file, read only when the lap runs; these do not.
    return (
        "lap_time_s",
        "max_speed_kph",
        "min_speed_kph",
        "mean_speed_kph",
        *(f"time_share_{name}" for name in LIMITS),
        "sweeps",
    )


@dataclass(frozen=True)
class StudyAnalysis:
    """How a study reads one analysis kind."""

    output_names: Callable[[dict[str, Any]], tuple[str, ...]]
    """The scalar outputs a result of these (normalised) parameters has, known before a run."""
    outputs: Callable[[dict[str, Any]], dict[str, float | None]] = result_scalars
    """The scalar outputs of a result, by name."""


ANALYSES: dict[str, StudyAnalysis] = {
    "ymd": StudyAnalysis(_ymd_names),
    "solve": StudyAnalysis(_solve_names, point_scalars),
    "gg": StudyAnalysis(_gg_names),
    "lap": StudyAnalysis(_lap_names),
}
"""Analysis kinds a study or an optimisation can run. A kind whose result keeps its numbers in
`metrics` or at its top level needs only the names, e.g.
`"lap": StudyAnalysis(lambda params: ("lap_time_s",))`."""


# The only two calls from studies into the analysis kinds (the registry `cornerlab.kinds`).


def check_analysis_params(kind: str, params: dict[str, Any]) -> dict[str, Any]:
    """The kind's normalised parameters (every name it takes); ParamError naming the field."""
    from cornerlab import kinds

    return kinds.parse(kind, params).normalised()


def run_analysis(
    kind: str, vehicle: Vehicle, params: dict[str, Any], tracks: Mapping[str, str] | None = None
) -> dict[str, Any]:
    """The result JSON of one analysis of a vehicle (numpy values inside); `tracks` are the
    stored track files (sha256 -> text) a lap names by `track_sha256`/`measured_sha256`."""
    from cornerlab import kinds
    from cornerlab.kinds.lap import TrackContext

    if tracks:
        context = TrackContext(vehicle=vehicle, track_text=lambda sha: tracks[sha.lower()])
        return kinds.run(kind, context, params)
    return kinds.run(kind, kinds.RunContext(vehicle=vehicle), params)


# --- the input (pydantic models) --------------------------------------------------------------


def _finite(value: float, name: str) -> float:
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite (got {value})")
    return value


class ParameterSpec(BaseModel):
    """One parameter: a continuous range (`min`, `max`, `count` for a grid) or `values`."""

    model_config = ConfigDict(extra="forbid")

    path: str = Field(
        description="Dotted path of a numeric setup field, or `params.<name>` for a parameter "
        "of the analysis itself."
    )
    min: float | None = Field(None, description="Lower bound (continuous parameter).")
    max: float | None = Field(None, description="Upper bound (continuous parameter).")
    count: int | None = Field(None, ge=2, le=MAX_VALUES, description="Grid values (grid only).")
    values: list[float] | None = Field(
        None, min_length=1, max_length=MAX_VALUES, description="The values of a discrete adjuster."
    )

    @model_validator(mode="after")
    def _one_form(self) -> ParameterSpec:
        if self.values is not None:
            if self.min is not None or self.max is not None or self.count is not None:
                raise ValueError("takes either values or min/max (and count), not both")
            for n, v in enumerate(self.values):
                _finite(v, f"values[{n}]")
            if len(set(self.values)) != len(self.values):
                raise ValueError("values must be distinct")
            return self
        if self.min is None or self.max is None:
            raise ValueError("needs min and max (a continuous range) or values (discrete)")
        _finite(self.min, "min")
        _finite(self.max, "max")
        if not self.min < self.max:
            raise ValueError(f"min must be < max (got {self.min:g} and {self.max:g})")
        return self


class AnalysisSpec(BaseModel):
    """The analysis each sample runs: a job kind and its parameters."""

    model_config = ConfigDict(extra="forbid")

    kind: str = Field(description="Analysis kind (`ymd`, `solve`, `gg`, ...).")
    params: dict[str, Any] = Field(
        default_factory=dict, description="The job parameters of that kind."
    )


class StudySpec(BaseModel):
    """A study (SPEC §9): parameters, design, analysis and the outputs to keep."""

    model_config = ConfigDict(extra="forbid")

    parameters: list[ParameterSpec] = Field(
        min_length=1,
        max_length=MAX_PARAMETERS,
        description="Setup paths (or `params.<name>`) with a range or discrete values.",
    )
    design: Literal["grid", "lhs", "sobol"] = Field(
        "grid", description="Full factorial, Latin hypercube or scrambled Sobol' sequence."
    )
    samples: int | None = Field(
        None, ge=2, le=MAX_SAMPLES, description="Points of an lhs or sobol design (sobol: 2^m)."
    )
    seed: int = Field(0, ge=0, le=2**32 - 1, description="Seed of the sampled designs.")
    analysis: AnalysisSpec = Field(description="The analysis each sample runs.")
    outputs: list[str] = Field(
        min_length=1, max_length=50, description="Scalar outputs of the analysis, by name."
    )
    tornado: bool = Field(
        True, description="One-at-a-time runs at each parameter's ends (2 per parameter)."
    )

    @model_validator(mode="after")
    def _design(self) -> StudySpec:
        _unique_paths(self.parameters)
        if self.design == "grid":
            if self.samples is not None:
                raise ValueError("samples is for the lhs and sobol designs (a grid has counts)")
            total = 1
            for n, p in enumerate(self.parameters):
                if p.values is None and p.count is None:
                    raise ValueError(f"parameters[{n}].count is required for a grid")
                total *= len(p.values) if p.values is not None else int(p.count or 0)
            if total > MAX_SAMPLES:
                raise ValueError(f"the grid has {total} samples, more than {MAX_SAMPLES}")
            return self
        if self.samples is None:
            raise ValueError(f"samples is required for design {self.design}")
        if self.design == "sobol" and self.samples & (self.samples - 1):
            raise ValueError(
                f"samples must be a power of 2 for design sobol (got {self.samples}), "
                "so the sequence keeps its balance"
            )
        for n, p in enumerate(self.parameters):
            if p.count is not None:
                raise ValueError(f"parameters[{n}].count is for the grid design only")
        return self


def _unique_paths(parameters: Sequence[ParameterSpec]) -> None:
    seen: set[str] = set()
    for n, p in enumerate(parameters):
        if p.path in seen:
            raise ValueError(f"parameters[{n}].path {p.path!r} is given twice")
        seen.add(p.path)


def spec_error(exc: pydantic.ValidationError) -> ParamError:
    """A spec's validation error as a ParamError naming the first field. A check across
    fields (no location) phrases its message from the field it blames."""
    from cornerlab.setup import field_path, format_error

    first = exc.errors()[0]
    path = field_path(first["loc"])
    line = format_error(first)
    if not path:
        # format_error writes "setup <message>" without a location; the message names the field.
        field, _, message = line.split(" ", 1)[-1].partition(" ")
        return param_error(field, message)
    return param_error(path, line[len(path) :].lstrip())


M = TypeVar("M", bound=pydantic.BaseModel)


def check_spec(model: type[M], spec: Any) -> M:
    """`spec` validated as `model` (a study's or an optimisation's spec); ParamError naming
    the field."""
    if isinstance(spec, model):
        return spec
    if not isinstance(spec, dict):
        raise param_error("spec", "must be a JSON object")
    try:
        return model.model_validate(spec)
    except pydantic.ValidationError as exc:
        raise spec_error(exc) from exc


def check_study_spec(spec: Any) -> StudySpec:
    """The validated study spec; ParamError naming the field."""
    return check_spec(StudySpec, spec)


# --- preparation: every check before the first sample -----------------------------------------


@dataclass(frozen=True)
class Parameter:
    """A checked parameter."""

    path: str
    """As given (`aero.balance_front`, `params.beta_deg`)."""
    target: Literal["setup", "analysis"]
    key: str
    """Setup path, or the analysis parameter's name (the path without `params.`)."""
    low: float
    high: float
    values: tuple[float, ...] | None
    """The values of a discrete parameter (None: continuous in [low, high])."""
    count: int | None
    """Grid values of a continuous parameter."""
    base: float
    """The base setup's value (an analysis parameter: its given value, else the middle)."""

    @property
    def discrete(self) -> bool:
        return self.values is not None

    def grid(self) -> np.ndarray:
        if self.values is not None:
            return np.asarray(self.values, dtype=float)
        return np.linspace(self.low, self.high, int(self.count or 2))

    def from_unit(self, u: np.ndarray) -> np.ndarray:
        """Values for points u in [0, 1): scaled, or the discrete entry of that share."""
        if self.values is not None:
            index = np.minimum((u * len(self.values)).astype(int), len(self.values) - 1)
            return np.asarray(self.values, dtype=float)[index]
        return self.low + u * (self.high - self.low)

    def ends(self) -> tuple[float, float]:
        return (self.low, self.high)


@dataclass(frozen=True)
class StudyContext:
    """Everything a worker needs to evaluate samples: plain, picklable data."""

    setup: dict[str, Any]
    """The base setup JSON, self-contained: defaults filled, CSV tables inlined, tyres by
    `tir_sha256`."""
    tyres: dict[str, str]
    """sha256 -> `.tir` text of the tyres the setup uses."""
    kind: str
    params: dict[str, Any]
    """The analysis parameters of the base (analysis parameters at their base values)."""
    parameters: tuple[Parameter, ...]
    outputs: tuple[str, ...]
    key: str
    """Identity of (setup, tyres) for a worker's vehicle cache."""
    tracks: dict[str, str] = field(default_factory=dict)
    """sha256 -> text of the stored track files the analysis names (a lap's `track_sha256`)."""


@dataclass
class Prepared:
    """A checked study or optimisation input."""

    context: StudyContext
    setup_dict: dict[str, Any]
    """The setup JSON as given (the best setup of an optimisation is written into a copy)."""
    setup: Setup
    setup_name: str
    setup_sha256: str
    tyre_sha256: list[str]
    available_outputs: tuple[str, ...]


def _portable(
    setup: Setup, base_dir: Path | None, tyre_text: Callable[[str], str] | None
) -> tuple[dict[str, Any], dict[str, str]]:
    """The setup as self-contained JSON and the tyre texts it refers to."""
    from cornerlab.tyre import sha256_of_text
    from cornerlab.tyre.tir import read_tir_text

    data = setup.model_dump(mode="json")
    tyres: dict[str, str] = {}
    for axle in ("front", "rear"):
        spec = data["tyres"][axle]
        if spec.get("model") != "mf":
            continue
        if spec.get("tir_file"):
            if base_dir is None:
                raise SetupError(f"tyres.{axle}.tir_file", "needs the setup file's directory")
            text = read_tir_text(base_dir / spec["tir_file"])
            sha = sha256_of_text(text)
            spec["tir_file"] = None
            spec["tir_sha256"] = sha
        else:
            sha = str(spec["tir_sha256"]).lower()
            if tyre_text is None:
                raise SetupError(f"tyres.{axle}.tir_sha256", "cannot be resolved here")
            text = tyre_text(sha)
        tyres[sha] = text
    return data, tyres


def _analysis_value(spec_params: dict[str, Any], key: str, low: float, high: float) -> float:
    given = spec_params.get(key)
    if isinstance(given, int | float) and not isinstance(given, bool):
        return float(given)
    return 0.5 * (low + high)


def _nearest(values: Sequence[float], target: float) -> float:
    return min(values, key=lambda v: (abs(v - target), v))


def _setup_value(data: dict[str, Any], path: str) -> float:
    node: Any = data
    for part in path.split("."):
        node = node[part]
    return float(node)


def _invalid(exc: pydantic.ValidationError) -> str:
    return "; ".join(format_errors(exc))


def prepare(
    setup_dict: dict[str, Any],
    parameter_specs: Sequence[ParameterSpec],
    analysis: AnalysisSpec,
    outputs: Sequence[str],
    *,
    base_dir: str | Path | None = None,
    tyre_text: Callable[[str], str] | None = None,
    setup_name: str = "",
    setup_sha256: str = "",
    output_field: Callable[[int], str] = lambda n: f"outputs[{n}]",
    track_text: Callable[[str], str] | None = None,
) -> Prepared:
    """Check a study's (or an optimisation's) setup, parameters, analysis and outputs.

    Each parameter's path must name a number of the setup, or an analysis parameter after
    `params.`; each end of its range (each discrete value) must give a valid setup (the
    schema's own message) or valid analysis parameters (the kind's own message).

    Raises
    ------
    ParamError : naming `analysis.kind`, `analysis.params.<name>`, `parameters[i].path`,
        `parameters[i].min`/`.max`/`.values[j]` or the output field.
    pydantic.ValidationError, SetupError : the base setup itself is invalid.
    """
    directory = Path(base_dir) if base_dir is not None else None
    if analysis.kind not in ANALYSES:
        raise param_error(
            "analysis.kind",
            f"must be one of {', '.join(sorted(ANALYSES))} (got {analysis.kind!r})",
        )
    base = parse_setup(setup_dict, base_dir=directory)
    vehicle = to_vehicle(base, base_dir=directory, tyre_text=tyre_text)
    portable, tyres = _portable(base, directory, tyre_text)

    parameters: list[Parameter] = []
    base_params = dict(analysis.params)
    for n, spec in enumerate(parameter_specs):
        low = min(spec.values) if spec.values is not None else float(spec.min or 0.0)
        high = max(spec.values) if spec.values is not None else float(spec.max or 0.0)
        values = tuple(spec.values) if spec.values is not None else None
        if spec.path.startswith(ANALYSIS_PREFIX):
            key = spec.path[len(ANALYSIS_PREFIX) :]
            target: Literal["setup", "analysis"] = "analysis"
            value = _analysis_value(analysis.params, key, low, high)
            if values is not None and key not in analysis.params:
                value = _nearest(values, value)
            base_params[key] = value
        else:
            key = spec.path
            target = "setup"
            if not _PATH.fullmatch(key):
                raise param_error(
                    f"parameters[{n}].path",
                    f"must be the dotted path of a numeric setup field or {ANALYSIS_PREFIX}"
                    f"<name> (got {key!r})",
                )
            try:
                _check_numeric(setup_dict, key, base)
            except ParamError as exc:
                raise param_error(f"parameters[{n}].path", exc.message) from exc
            value = _setup_value(portable, key)
        parameters.append(Parameter(spec.path, target, key, low, high, values, spec.count, value))

    try:
        normalised = check_analysis_params(analysis.kind, base_params)
    except ParamError as exc:
        for n, p in enumerate(parameters):
            if p.target == "analysis" and exc.loc[:1] == (p.key,):
                # The value came from the parameter: blame its path.
                raise param_error(f"parameters[{n}].path", f"{p.path!r} {exc.message}") from exc
        raise param_error(f"analysis.params.{exc.field}", exc.message) from exc
    for n, p in enumerate(parameters):
        if p.target == "analysis" and p.key not in normalised:
            raise param_error(
                f"parameters[{n}].path",
                f"{p.path!r} is not a parameter of {analysis.kind}; it has "
                + ", ".join(ANALYSIS_PREFIX + k for k in sorted(normalised)),
            )
    available = ANALYSES[analysis.kind].output_names(normalised)
    for n, p in enumerate(parameters):
        _check_values(n, p, analysis.kind, base_params, portable, available)

    for n, name in enumerate(outputs):
        if name not in available:
            raise param_error(
                output_field(n),
                f"{name!r} is not an output of {analysis.kind}; it has " + ", ".join(available),
            )
    digest = hashlib.sha256(
        json.dumps([portable, sorted(tyres)], sort_keys=True).encode("utf-8")
    ).hexdigest()
    context = StudyContext(
        setup=portable,
        tyres=tyres,
        kind=analysis.kind,
        params=base_params,
        parameters=tuple(parameters),
        outputs=tuple(outputs),
        key=digest,
        tracks=_track_files(normalised, track_text),
    )
    return Prepared(
        context=context,
        setup_dict=setup_dict,
        setup=base,
        setup_name=setup_name or base.name,
        setup_sha256=setup_sha256 or canonical_sha256(base),
        tyre_sha256=list(vehicle.tyre_hashes),
        available_outputs=available,
    )


def _track_files(params: dict[str, Any], track_text: Callable[[str], str] | None) -> dict[str, str]:
    """The stored files a lap analysis names, looked up once (sent with every chunk)."""
    found: dict[str, str] = {}
    for field_name in ("track_sha256", "measured_sha256"):
        sha = params.get(field_name)
        if isinstance(sha, str) and track_text is not None:
            try:
                found[sha.lower()] = track_text(sha)
            except LookupError:
                raise param_error(
                    f"analysis.params.{field_name}", f"is not a stored track ({sha})"
                ) from None
    return found


def _check_values(
    n: int,
    p: Parameter,
    kind: str,
    base_params: dict[str, Any],
    portable: dict[str, Any],
    names: tuple[str, ...],
) -> None:
    """Each end of a range (every discrete value) is valid with the others at their base, and
    an analysis parameter leaves the names of the outputs as they are (a g-g's metrics are
    named after its speeds)."""
    checks = (
        [(f"parameters[{n}].values[{j}]", v) for j, v in enumerate(p.values)]
        if p.values is not None
        else [(f"parameters[{n}].min", p.low), (f"parameters[{n}].max", p.high)]
    )
    for where, value in checks:
        if p.target == "analysis":
            try:
                normalised = check_analysis_params(kind, {**base_params, p.key: value})
            except ParamError as exc:
                raise param_error(where, f"({value:g}) is refused by the analysis: {exc}") from exc
            if ANALYSES[kind].output_names(normalised) != names:
                raise param_error(
                    f"parameters[{n}].path",
                    f"{p.path!r} changes the names of the outputs of {kind}, so samples could "
                    "not be compared; keep it fixed in analysis.params",
                )
        else:
            try:
                parse_setup(set_parameter(portable, p.key, value))
            except pydantic.ValidationError as exc:
                raise param_error(
                    where, f"({value:g}) makes the setup invalid: {_invalid(exc)}"
                ) from exc


def check_samples(context: StudyContext, values: np.ndarray, field_name: str = "samples") -> None:
    """Every sample's setup is valid (parameters that are valid alone can clash together, e.g.
    the CG position and the wheelbase); ParamError naming the first bad sample."""
    setup_columns = [k for k, p in enumerate(context.parameters) if p.target == "setup"]
    if not setup_columns:
        return
    seen: set[tuple[float, ...]] = set()
    for n, row in enumerate(values):
        key = tuple(float(row[k]) for k in setup_columns)
        if key in seen:
            continue
        seen.add(key)
        try:
            parse_setup(sample_setup(context.setup, context.parameters, row))
        except pydantic.ValidationError as exc:
            shown = ", ".join(f"{context.parameters[k].path}={row[k]:g}" for k in setup_columns)
            raise param_error(
                f"{field_name}[{n}]", f"({shown}) makes the setup invalid: {_invalid(exc)}"
            ) from exc


def sample_setup(
    setup: dict[str, Any], parameters: Sequence[Parameter], values: Sequence[float]
) -> dict[str, Any]:
    """A copy of the setup JSON with the sample's setup parameters written in."""
    changes = [
        (p.key, float(v)) for p, v in zip(parameters, values, strict=True) if p.target == "setup"
    ]
    if not changes:
        return dict(setup)
    # One deep copy for all of the sample's parameters (a copy each cost as much as validating).
    out = copy.deepcopy(setup)
    for key, value in changes:
        assign_parameter(out, key, value)
    return out


# --- evaluation (runs on the workers) ---------------------------------------------------------


@dataclass(frozen=True)
class Outcome:
    """One sample's outputs (NaN where missing) and status."""

    outputs: tuple[float, ...]
    status: SampleStatus
    error: str | None = None
    seconds: float = 0.0
    """Wall time of the evaluation [s] (machine-dependent: kept out of results)."""
    cpu_seconds: float = 0.0
    """CPU time of the evaluating thread [s] (machine-dependent: kept out of results)."""


_VEHICLES: OrderedDict[tuple[str, tuple[float, ...]], Vehicle] = OrderedDict()
_VEHICLES_LOCK = threading.Lock()
"""A Dask worker may run several chunks in threads of one process."""


def _vehicle(context: StudyContext, values: Sequence[float]) -> Vehicle:
    setup_values = tuple(
        float(v) for p, v in zip(context.parameters, values, strict=True) if p.target == "setup"
    )
    key = (context.key, setup_values)
    with _VEHICLES_LOCK:
        cached = _VEHICLES.get(key)
        if cached is not None:
            _VEHICLES.move_to_end(key)
            return cached
    setup = parse_setup(sample_setup(context.setup, context.parameters, values))
    vehicle = to_vehicle(setup, tyre_text=lambda sha: context.tyres[sha.lower()])
    with _VEHICLES_LOCK:
        _VEHICLES[key] = vehicle
        while len(_VEHICLES) > VEHICLE_CACHE:
            _VEHICLES.popitem(last=False)
    return vehicle


def evaluate(context: StudyContext, values: Sequence[float]) -> Outcome:
    """Run the analysis on one sample; a sample that fails is flagged, never raised."""
    start, start_cpu = time.perf_counter(), time.thread_time()
    nan = tuple(math.nan for _ in context.outputs)

    def outcome(outputs: tuple[float, ...], status: SampleStatus, error: str | None) -> Outcome:
        return Outcome(
            outputs,
            status,
            error,
            time.perf_counter() - start,
            time.thread_time() - start_cpu,
        )

    try:
        vehicle = _vehicle(context, values)
        params = dict(context.params)
        for p, v in zip(context.parameters, values, strict=True):
            if p.target == "analysis":
                params[p.key] = float(v)
        result = run_analysis(context.kind, vehicle, params, context.tracks)
        found = ANALYSES[context.kind].outputs(result)
    except (ParamError, SetupError, ValueError) as exc:
        message = format_errors(exc) if isinstance(exc, pydantic.ValidationError) else [str(exc)]
        return outcome(nan, "failed", "; ".join(message))
    except Exception as exc:  # a solver bug must not take the other samples down
        where = traceback.extract_tb(exc.__traceback__)[-1:] if exc.__traceback__ else []
        at = f" (at {Path(where[0].filename).name}:{where[0].lineno})" if where else ""
        return outcome(nan, "failed", f"{type(exc).__name__}: {exc}{at}")
    picked = [found.get(name) for name in context.outputs]
    outputs = tuple(math.nan if v is None else float(v) for v in picked)
    status: SampleStatus = "done" if all(math.isfinite(v) for v in outputs) else "missing_output"
    return outcome(outputs, status, None)


@dataclass(frozen=True)
class Chunk:
    """Samples sent to a worker together."""

    context: StudyContext
    values: tuple[tuple[float, ...], ...]


def evaluate_chunk(chunk: Chunk) -> list[Outcome]:
    """Every sample of a chunk (the executor's task function)."""
    return [evaluate(chunk.context, v) for v in chunk.values]


def chunk_size(seconds_per_sample: float, samples: int, workers: int) -> int:
    """Samples per chunk: about TARGET_CHUNK_S of work, at least two chunks per worker."""
    by_time = max(1, int(TARGET_CHUNK_S / max(seconds_per_sample, 1e-6)))
    by_balance = max(1, math.ceil(samples / (2 * max(workers, 1))))
    return max(1, min(by_time, by_balance, MAX_CHUNK))


def run_samples(
    context: StudyContext,
    values: np.ndarray,
    executor: Executor,
    *,
    seconds_per_sample: float,
    on_outcome: Callable[[int, Outcome], None] | None = None,
    cancelled: Cancelled | None = None,
) -> list[Outcome | None]:
    """Evaluate the rows of `values` in chunks on the executor; None where a cancel left a
    sample unrun. `on_outcome(index, outcome)` is called as each sample's result arrives."""
    rows = [tuple(float(v) for v in row) for row in values]
    outcomes: list[Outcome | None] = [None] * len(rows)
    if not rows:
        return outcomes
    size = chunk_size(seconds_per_sample, len(rows), executor.workers) if executor.chunked else 1
    starts = list(range(0, len(rows), size))
    chunks = [Chunk(context, tuple(rows[s : s + size])) for s in starts]
    for k, chunk_outcomes in executor.map(evaluate_chunk, chunks, cancelled=cancelled):
        for offset, outcome in enumerate(chunk_outcomes):
            index = starts[k] + offset
            outcomes[index] = outcome
            if on_outcome is not None:
                on_outcome(index, outcome)
    return outcomes


# --- designs ----------------------------------------------------------------------------------


def design_values(
    parameters: Sequence[Parameter], design: str, samples: int | None, seed: int
) -> np.ndarray:
    """The samples of a design, shape (n, k): a full factorial grid (first parameter slowest) or
    `samples` points of a scrambled, seeded Latin hypercube or Sobol' sequence."""
    from scipy.stats import qmc

    k = len(parameters)
    if design == "grid":
        axes = [p.grid() for p in parameters]
        return np.array(list(itertools.product(*axes)), dtype=float).reshape(-1, k)
    count = int(samples or 0)
    rng = np.random.default_rng(seed)
    engine: qmc.QMCEngine
    if design == "lhs":
        engine = qmc.LatinHypercube(d=k, rng=rng)
    elif design == "sobol":
        engine = qmc.Sobol(d=k, scramble=True, rng=rng)
    else:
        raise param_error("design", f"must be grid, lhs or sobol (got {design!r})")
    unit = engine.random(count)
    return np.column_stack([p.from_unit(unit[:, j]) for j, p in enumerate(parameters)])


def tornado_values(parameters: Sequence[Parameter]) -> np.ndarray:
    """Rows for the one-at-a-time runs: the base, then each parameter at its low and high end
    with the others at their base values, shape (1 + 2k, k)."""
    base = np.array([p.base for p in parameters], dtype=float)
    rows = [base]
    for j, p in enumerate(parameters):
        for end in p.ends():
            row = base.copy()
            row[j] = end
            rows.append(row)
    return np.array(rows, dtype=float)


# --- sensitivity ------------------------------------------------------------------------------


def regression_ranking(x: np.ndarray, y: np.ndarray) -> dict[str, Any] | None:
    """Standardised regression coefficients of a linear least-squares fit.

    With x and y scaled to zero mean and unit standard deviation, y ≈ Σ SRC_j x_j; |SRC_j|
    ranks the parameters and, for a nearly linear response (R² near 1), SRC_j² is the share of
    the output's variance due to parameter j. None with too few samples (n ≤ k + 1) or a
    constant output. Parameters that do not vary get SRC 0.
    """
    n, k = x.shape
    if n <= k + 1:
        return None
    sy = float(np.std(y))
    if not sy > 0.0:
        return None
    sx = np.std(x, axis=0)
    moving = sx > 0.0
    z = (x[:, moving] - x[:, moving].mean(axis=0)) / sx[moving]
    zy = (y - y.mean()) / sy
    coef, *_ = np.linalg.lstsq(z, zy, rcond=None)
    src = np.zeros(k)
    src[moving] = coef
    residual = zy - z @ coef
    r2 = 1.0 - float(np.mean(residual**2))
    return {"src": src, "r2": r2, "samples": n}


def sobol_indices(
    x: np.ndarray, y: np.ndarray, low: np.ndarray, high: np.ndarray, seed: int
) -> dict[str, np.ndarray] | None:
    """First-order and total Sobol indices from any space-filling sample (SALib's HDMR
    estimator: a second-order ANOVA expansion fitted to the samples); None below
    SOBOL_MIN_SAMPLES samples, for one parameter, or a constant output."""
    n, k = x.shape
    if n < SOBOL_MIN_SAMPLES or k < 2 or not float(np.std(y)) > 0.0:
        return None
    from SALib.analyze import hdmr

    # A parameter that does not vary (a discrete one with one value) has no share.
    moving = high > low
    names = [f"x{j}" for j in range(k) if moving[j]]
    problem = {
        "num_vars": len(names),
        "names": names,
        "bounds": [[float(low[j]), float(high[j])] for j in range(k) if moving[j]],
    }
    if len(names) < 2:
        return None
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        # SALib's HDMR accepts `seed` but draws its bootstrap from the global legacy
        # `np.random` (hdmr.py: `np.random.rand(N, K)`): seed that state for the call and put
        # it back, so the confidence intervals depend on `seed` only, not on what ran before.
        state = np.random.get_state()  # noqa: NPY002 (SALib uses the legacy state)
        np.random.seed(seed)  # noqa: NPY002
        try:
            found = hdmr.analyze(problem, x[:, moving], y, seed=seed, print_to_console=False)
        except (ValueError, np.linalg.LinAlgError, ZeroDivisionError):
            return None
        finally:
            np.random.set_state(state)  # noqa: NPY002
    out = {name: np.zeros(k) for name in ("S1", "S1_conf", "ST")}
    out["S1"][moving] = np.asarray(found["S"], dtype=float)[: len(names)]
    out["S1_conf"][moving] = np.asarray(found["S_conf"], dtype=float)[: len(names)]
    out["ST"][moving] = np.asarray(found["ST"], dtype=float)[: len(names)]
    return out


def _by_path(parameters: Sequence[Parameter], values: np.ndarray) -> dict[str, float]:
    return {p.path: float(v) for p, v in zip(parameters, values, strict=True)}


def sensitivity(
    parameters: Sequence[Parameter],
    outputs: Sequence[str],
    values: np.ndarray,
    results: np.ndarray,
    tornado: tuple[np.ndarray, np.ndarray] | None,
    *,
    sampled: bool,
    seed: int,
) -> dict[str, Any]:
    """Per output: `regression` (SRC, R², rank), `sobol` (S1, ST; sampled designs with enough
    samples, else null) and `tornado` (one-at-a-time effects, largest first)."""
    low = np.array([p.low for p in parameters])
    high = np.array([p.high for p in parameters])
    out: dict[str, Any] = {}
    for m, name in enumerate(outputs):
        y = results[:, m]
        ok = np.isfinite(y)
        entry: dict[str, Any] = {"regression": None, "sobol": None, "tornado": None}
        reg = regression_ranking(values[ok], y[ok])
        if reg is not None:
            order = np.argsort(-np.abs(reg["src"]), kind="stable")
            entry["regression"] = {
                "src": _by_path(parameters, reg["src"]),
                "r2": reg["r2"],
                "rank": [parameters[j].path for j in order],
                "samples": reg["samples"],
            }
        if sampled:
            sob = sobol_indices(values[ok], y[ok], low, high, seed)
            if sob is not None:
                entry["sobol"] = {
                    key: _by_path(parameters, array) for key, array in sob.items()
                } | {"samples": int(np.count_nonzero(ok)), "estimator": "hdmr"}
        if tornado is not None:
            rows, found = tornado
            bars = []
            for j, p in enumerate(parameters):
                lo, hi = found[1 + 2 * j, m], found[2 + 2 * j, m]
                bars.append(
                    {
                        "path": p.path,
                        "low_value": float(rows[1 + 2 * j, j]),
                        "high_value": float(rows[2 + 2 * j, j]),
                        "low": lo,
                        "high": hi,
                        "effect": hi - lo,
                    }
                )
            bars.sort(key=lambda b: -abs(b["effect"]) if math.isfinite(b["effect"]) else 1.0)
            entry["tornado"] = bars
        out[name] = entry
    return out


# --- the study --------------------------------------------------------------------------------


@dataclass
class _Tally:
    total: int
    progress: Progress | None
    done: int = 0

    def step(self, count: int = 1) -> None:
        self.done += count
        if self.progress is not None:
            self.progress(min(1.0, self.done / max(self.total, 1)))


def _outputs_json(names: Sequence[str], values: Sequence[float]) -> dict[str, float | None]:
    return {n: (float(v) if math.isfinite(v) else None) for n, v in zip(names, values, strict=True)}


def _sample_json(
    parameters: Sequence[Parameter],
    names: Sequence[str],
    row: np.ndarray,
    outcome: Outcome | None,
) -> dict[str, Any]:
    if outcome is None:
        return {
            "values": _by_path(parameters, row),
            "outputs": {n: None for n in names},
            "status": "cancelled",
        }
    body: dict[str, Any] = {
        "values": _by_path(parameters, row),
        "outputs": _outputs_json(names, outcome.outputs),
        "status": outcome.status,
    }
    if outcome.error:
        body["error"] = outcome.error
    return body


def study_result(
    setup_dict: dict[str, Any],
    spec: Any,
    *,
    base_dir: str | Path | None = None,
    tyre_text: Callable[[str], str] | None = None,
    setup_name: str = "",
    setup_sha256: str = "",
    executor: Executor | None = None,
    progress: Progress | None = None,
    cancelled: Cancelled | None = None,
    on_sample: Callable[[int, Outcome], None] | None = None,
    track_text: Callable[[str], str] | None = None,
) -> dict[str, Any]:
    """Run a study (SPEC §9) and return its result JSON (NaN inside; see `to_jsonable`).

    Parameters
    ----------
    setup_dict : The base setup JSON (SPEC §3).
    spec : The study spec (`StudySpec` or its JSON).
    base_dir : Directory of the setup file (`tir_file` and CSV tables are relative to it).
    tyre_text : Look-up of `.tir` text by sha256 (setups that name tyres by `tir_sha256`).
    setup_name, setup_sha256 : Recorded under `setup`; default: the setup's own.
    executor : Where samples run (default: in this process).
    progress : Finished share in [0, 1], called as each sample finishes.
    cancelled : Polled between chunks; a cancelled study returns the samples it finished
        (`"cancelled": true`, the others with status `cancelled`).
    on_sample : Called with (row, outcome) as each sample finishes: rows are the design's
        samples, then the one-at-a-time runs (per-sample events, timings).
    track_text : Look-up of stored track files by sha256, for a lap analysis that names its
        track by `track_sha256`.

    Returns
    -------
    `{"kind": "study", "solver_version", "setup", "spec", "parameters", "design", "samples":
    [{"values": {path: v}, "outputs": {name: v}, "status"}], "base", "sensitivity", "summary",
    "cancelled", "runner"}`.

    Raises
    ------
    ParamError : a bad spec, parameter, value or output name (before any sample runs).
    """
    s = check_study_spec(spec)
    prepared = prepare(
        setup_dict,
        s.parameters,
        s.analysis,
        s.outputs,
        base_dir=base_dir,
        tyre_text=tyre_text,
        setup_name=setup_name,
        setup_sha256=setup_sha256,
        track_text=track_text,
    )
    context = prepared.context
    parameters = context.parameters
    values = design_values(parameters, s.design, s.samples, s.seed)
    extra = tornado_values(parameters)
    check_samples(context, values)
    check_samples(context, extra, "tornado")
    executor = executor or SerialExecutor()
    rows = np.concatenate([values, extra[1:]]) if s.tornado else values
    tally = _Tally(total=1 + len(rows), progress=progress)

    def finished(index: int, outcome: Outcome) -> None:
        tally.step()
        if on_sample is not None:
            on_sample(index, outcome)

    # The base first, here: its outputs anchor the tornado, its time sizes the chunks.
    base = evaluate(context, extra[0])
    tally.step()
    outcomes = run_samples(
        context,
        rows,
        executor,
        seconds_per_sample=base.seconds,
        on_outcome=finished,
        cancelled=cancelled,
    )
    was_cancelled = any(o is None for o in outcomes)
    names = context.outputs
    found = np.array(
        [o.outputs if o is not None else [math.nan] * len(names) for o in outcomes],
        dtype=float,
    ).reshape(len(rows), len(names))
    n = len(values)
    tornado = None
    if s.tornado:
        tornado = (extra, np.concatenate([np.array([base.outputs], dtype=float), found[n:]]))
    samples = [_sample_json(parameters, names, values[i], outcomes[i]) for i in range(n)]
    statuses = [body["status"] for body in samples]
    return {
        "kind": "study",
        "solver_version": SOLVER_VERSION,
        "setup": {
            "name": prepared.setup_name,
            "sha256": prepared.setup_sha256,
            "tyre_sha256": prepared.tyre_sha256,
        },
        "spec": s.model_dump(mode="json"),
        "analysis": {"kind": context.kind, "params": context.params},
        "parameters": [_parameter_json(p) for p in parameters],
        "design": s.design,
        "outputs": list(names),
        "samples": samples,
        "base": _sample_json(parameters, names, extra[0], base),
        "sensitivity": sensitivity(
            parameters,
            names,
            values,
            found[:n],
            tornado,
            sampled=s.design != "grid",
            seed=s.seed,
        ),
        "summary": {
            "samples": n,
            "evaluations": 1 + sum(o is not None for o in outcomes),
            **{status: statuses.count(status) for status in _STATUSES},
        },
        "cancelled": was_cancelled,
        "runner": executor.name,
    }


_STATUSES: tuple[SampleStatus, ...] = ("done", "missing_output", "failed", "cancelled")


def _parameter_json(p: Parameter) -> dict[str, Any]:
    body: dict[str, Any] = {"path": p.path, "target": p.target, "base": p.base}
    if p.values is not None:
        body["values"] = list(p.values)
    else:
        body["min"], body["max"] = p.low, p.high
        if p.count is not None:
            body["count"] = p.count
    return body
