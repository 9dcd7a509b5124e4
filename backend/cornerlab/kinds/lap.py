"""The `lap` kind: lap time on a known path, quasi-steady state (SPEC §8).

The track is a file of one of the three forms of `cornerlab.track`, given either by the sha256
it is stored under (`track_sha256`, looked up through the run context's `track_text`, as tyre
files are through `tyre_text`) or as its text (`track_csv`). A measured lap to compare with is
given the same way (`measured_sha256` or `measured_csv`). The physics is `cornerlab.lap`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Annotated, Any, ClassVar, Literal

import numpy as np
from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, model_validator

from cornerlab.gg import points_per_level
from cornerlab.kinds.base import Kind, KindParams, ParamError, RunContext
from cornerlab.kinds.params import Count, IntegerWithin, SpeedKph, number_type
from cornerlab.kinds.schemas import ResultBase
from cornerlab.lap import LapRun, lap_json, run_lap
from cornerlab.lap_envelope import DEFAULT_AX_LEVELS, DEFAULT_SPEED_COUNT, THROTTLE_SCAN
from cornerlab.setup.fields import Problem as FieldProblem
from cornerlab.setup.fields import Within, raise_errors
from cornerlab.track import (
    DEFAULT_MESH_M,
    DEFAULT_SMOOTHING_LENGTH_M,
    MAX_MESH_M,
    MIN_MESH_M,
    MeasuredLap,
    Track,
    TrackError,
    parse_track,
    track_sha256,
)
from cornerlab.units import kph_to_mps

MAX_LAP_SPEEDS = 20
MAX_TRACK_CSV = 5_000_000
"""Largest track or measured-lap text given inline [characters]."""
STATE_POINTS_PER_NODE = 9
"""Operating points a node's trim solves, about (three per Newton step)."""
NEWTON_POINTS_PER_NODE = 3
"""Operating points a node's Newton step solves at once (all nodes are one array)."""
NOMINAL_NODES = 3000
"""Nodes assumed for the point count before the track is read (a 6 km lap at 2 m)."""

MeshM = Annotated[float, BeforeValidator(number_type), Within(ge=MIN_MESH_M, le=MAX_MESH_M)]
StartKph = Annotated[float, BeforeValidator(number_type), Within(ge=0.0, le=500.0)]
SmoothingM = Annotated[float, BeforeValidator(number_type), Within(ge=0.0, le=100.0)]
Sha256 = Annotated[str, Field(pattern=r"^[0-9a-fA-F]{64}$")]


class TrackContext(RunContext):
    """A run context with a track store: `track_text(sha256)` gives a stored file's text
    (LookupError if unknown). The command line builds one for its files; the service can pass
    its store the same way."""

    def __init__(self, *, track_text: Callable[[str], str] | None = None, **options: Any) -> None:
        super().__init__(**options)
        self.track_text = track_text


class LapParams(KindParams):
    """Parameters of a `lap` job."""

    kind: ClassVar[str] = "lap"
    omit_if_none: ClassVar[frozenset[str]] = frozenset(
        {"track_sha256", "track_csv", "measured_sha256", "measured_csv", "speeds_kph"}
    )
    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {
                    "track_csv": "distance_m,curvature_1pm\n0,0.025\n251.327,0.025\n",
                    "mesh_m": 2.0,
                    "speeds_kph": [60.0, 90.0],
                    "ax_levels": 3,
                }
            ]
        }
    )

    track_sha256: Sha256 | None = Field(
        default=None, description="sha256 of a stored track file; give this or track_csv."
    )
    track_csv: Annotated[str, Field(max_length=MAX_TRACK_CSV)] | None = Field(
        default=None,
        description="The track file's text (curvature, centreline or logged-lap CSV, SPEC §8).",
    )
    track_name: str = Field(default="track", description="The track's name (file name).")
    measured_sha256: Sha256 | None = Field(
        default=None, description="sha256 of a stored measured lap (distance or time, speed)."
    )
    measured_csv: Annotated[str, Field(max_length=MAX_TRACK_CSV)] | None = Field(
        default=None, description="A measured lap's text, instead of measured_sha256."
    )
    measured_name: str = Field(default="measured", description="The measured lap's file name.")
    mesh_m: MeshM = Field(default=DEFAULT_MESH_M, description="Largest mesh spacing [m].")
    closed: bool = Field(default=True, description="A circuit (false: an open path).")
    start_speed_kph: StartKph = Field(
        default=0.0, description="Speed at the start of an open track [km/h]."
    )
    smoothing_m: SmoothingM = Field(
        default=DEFAULT_SMOOTHING_LENGTH_M,
        description="Std. deviation of the Gaussian smoothing κ(s) of a centreline or a logged "
        "lap [m].",
    )
    states: bool = Field(default=False, description="The trimmed car state at every node.")
    speeds_kph: Annotated[list[SpeedKph], Count(2, MAX_LAP_SPEEDS, scalar=False)] | None = Field(
        default=None, description="Envelope speeds [km/h] (default: the lap speed set)."
    )
    speed_count: Annotated[int, IntegerWithin(3, MAX_LAP_SPEEDS)] = Field(
        default=DEFAULT_SPEED_COUNT, description="Envelopes of the default speed set."
    )
    ax_levels: Annotated[int, IntegerWithin(1, 41)] = Field(
        default=DEFAULT_AX_LEVELS, description="Tangential-acceleration levels per envelope."
    )

    @model_validator(mode="after")
    def _one_source(self) -> LapParams:
        problems: list[FieldProblem] = []
        if (self.track_sha256 is None) == (self.track_csv is None):
            problems.append(
                (("track_sha256",), "value_error", "or track_csv is required (give one)", None)
            )
        if self.measured_sha256 is not None and self.measured_csv is not None:
            problems.append(
                (
                    ("measured_sha256",),
                    "value_error",
                    "and measured_csv are exclusive: give one",
                    self.measured_sha256,
                )
            )
        if problems:
            raise_errors(type(self).__name__, problems)
        return self


def _text(context: RunContext, sha: str, field: str) -> str:
    lookup: Callable[[str], str] | None = getattr(context, "track_text", None)
    if lookup is None:
        raise ParamError(
            (field,), "cannot be looked up in this run (no track store); give the file's text"
        )
    try:
        text = lookup(sha.lower())
    except LookupError:
        raise ParamError((field,), f"is not a stored track ({sha})") from None
    if track_sha256(text) != sha.lower():
        raise ParamError((field,), "names a file whose text does not hash to it")
    return text


def _parse_track(params: LapParams, text: str, field: str) -> Track:
    # A stored file keeps its byte-order mark (its sha256 is of the bytes sent); the command
    # line reads files as utf-8-sig, so both parse the same text.
    try:
        return parse_track(
            text.removeprefix("\ufeff"),
            path=params.track_name,
            closed=params.closed,
            mesh_m=params.mesh_m,
            smoothing_length_m=params.smoothing_m,
        )
    except TrackError as exc:
        raise ParamError((field,), str(exc)) from exc


def _parse_measured(params: LapParams, text: str, field: str) -> MeasuredLap:
    from cornerlab.lap_compare import parse_measured_lap

    try:
        return parse_measured_lap(text.removeprefix("\ufeff"), path=params.measured_name)
    except TrackError as exc:
        raise ParamError((field,), str(exc)) from exc


def load_track(params: LapParams, context: RunContext) -> tuple[Track, MeasuredLap | None]:
    """The job's track and measured lap (ParamError at the field, with the file's line)."""
    if params.track_csv is not None:
        track = _parse_track(params, params.track_csv, "track_csv")
    else:
        assert params.track_sha256 is not None
        text = _text(context, params.track_sha256, "track_sha256")
        track = _parse_track(params, text, "track_sha256")
    measured = None
    if params.measured_csv is not None:
        measured = _parse_measured(params, params.measured_csv, "measured_csv")
    elif params.measured_sha256 is not None:
        log = _text(context, params.measured_sha256, "measured_sha256")
        measured = _parse_measured(params, log, "measured_sha256")
    return track, measured


def check(params: LapParams, setup_json: Mapping[str, Any]) -> None:
    """Before a job is stored: an inline track or measured lap must parse. Files named by
    sha256 are checked by whoever holds the store (the service reads them from its track
    library with `load_track` and a `TrackContext`)."""
    if params.track_csv is not None:
        _parse_track(params, params.track_csv, "track_csv")
    if params.measured_csv is not None:
        _parse_measured(params, params.measured_csv, "measured_csv")


def lap_points(params: LapParams, nodes: int = NOMINAL_NODES) -> int:
    """Operating points of a lap on a track of `nodes` nodes: the g-g-V's envelopes (every
    level of every speed), the throttle scan, and the trims of `states`."""
    count = len(params.speeds_kph) if params.speeds_kph is not None else params.speed_count
    envelopes = count * (params.ax_levels * points_per_level() + 100)
    states = nodes * STATE_POINTS_PER_NODE if params.states else 0
    return int(envelopes + THROTTLE_SCAN.size + states)


def job_points(params: LapParams) -> int:
    return lap_points(params)


def compute(params: LapParams, context: RunContext) -> LapRun:
    track, measured = load_track(params, context)
    try:
        return run_lap(
            context.vehicle,
            track,
            start_speed=float(kph_to_mps(params.start_speed_kph)),
            states=params.states,
            speeds=None if params.speeds_kph is None else np.asarray(kph_to_mps(params.speeds_kph)),
            speed_count=params.speed_count,
            ax_levels=params.ax_levels,
            measured=measured,
            progress=context.progress,
            cancelled=context.cancelled,
        )
    except ValueError as exc:
        if str(exc).startswith("start_speed_kph"):
            message = str(exc).removeprefix("start_speed_kph ")
            raise ParamError(("start_speed_kph",), message) from exc
        raise


def serialise(run: LapRun, params: LapParams, context: RunContext) -> dict[str, Any]:
    return lap_json(run)


CSV_CHANNELS = (
    "distance_m",
    "time_s",
    "speed_mps",
    "ax_mps2",
    "ay_mps2",
    "curvature_1pm",
    "limit",
    "sector",
    "x_m",
    "y_m",
)
CSV_STATES = ("beta_deg", "steer_deg", "roll_deg", "throttle", "converged")


def csv_rows(result: Mapping[str, Any]) -> list[dict[str, Any]]:
    """One row per node: the channels, and the states when the lap has them."""
    channels = result["channels"]
    states = result.get("states")
    rows = []
    for n in range(len(channels["distance_m"])):
        row = {key: channels[key][n] for key in CSV_CHANNELS}
        if states:
            row.update({key: states[key][n] for key in CSV_STATES})
            loads = states["fz_N"][n]
            row.update({f"fz_{w}_N": loads[i] for i, w in enumerate(("FL", "FR", "RL", "RR"))})
        rows.append(row)
    return rows


class TrackBlock(BaseModel):
    model_config = ConfigDict(extra="allow")

    name: str
    length_m: float = Field(description="Path length L [m].")
    closed: bool
    sha256: str = Field(description="sha256 of the track file's text.")


class SectorBlock(BaseModel):
    index: int = Field(description="Sector number, from 1.")
    start_m: float = Field(description="Where it starts [m].")
    time_s: float = Field(description="Time through it [s].")


class LapResult(ResultBase):
    """A quasi-steady-state lap (`kind: lap`)."""

    kind: Literal["lap"]
    track: TrackBlock = Field(
        description="The track (`form`, `mesh_m`, `nodes`, `turn_deg`, `corners`, "
        "`tightest_radius_m`, `sectors`, `warnings` besides SPEC §8's keys)."
    )
    lap_time_s: float = Field(description="Lap time [s].")
    sectors: list[SectorBlock]
    channels: dict[str, list[Any]] = Field(
        description="Per node: `distance_m`, `time_s`, `speed_mps`, `speed_kph`, `ax_mps2` "
        "(a_t, the limit of the curve the node is on) [m/s^2], `ay_mps2` [m/s^2], "
        "`curvature_1pm` [1/m], `limit` (lateral, drive, powertrain, brakes, top_speed), "
        "`cornering_speed_mps`, `extrapolated`, `sector`, `x_m`, `y_m`."
    )
    envelope: dict[str, Any] = Field(
        description="The g-g-V: `speeds_kph`, `top_speed_kph`, per speed the pure limits "
        "`lateral_limit_mps2`, `lateral_limit_right_mps2`, `drive_limit_mps2`, "
        "`braking_limit_mps2` [m/s^2], and the `grip_scale` [-]."
    )
    metrics: dict[str, float | None] = Field(
        description="`lap_time_s`, `sector_<n>_time_s` [s], `max_speed_kph`, `min_speed_kph`, "
        "`mean_speed_kph` [km/h], `time_share_<limit>` [-], `grip_factor` with a measured lap."
    )
    sweeps: int = Field(description="Forward-backward sweep pairs the lap took.")
    warnings: list[str]
    states: dict[str, Any] | None = Field(
        default=None,
        description="With `states`: per node `beta_deg`, `steer_deg`, `roll_deg`, `throttle`, "
        "`fz_N` [FL, FR, RL, RR], `converged`, `status`, `target_scale`; `converged_share`.",
    )
    measured: dict[str, Any] | None = Field(
        default=None,
        description="With a measured lap: `speed_mps`, `time_s`, `delta_time_s` (measured − "
        "simulated) per node, `distance_scale`, `lap_time_s`, `rms_speed_error_mps`, "
        "`grip_factor` and the `fitted` lap at that factor.",
    )
    params: LapParams


KIND: Kind[LapParams, LapRun] = Kind(
    name="lap",
    description="Quasi-steady-state lap time on a known path, on the car's own g-g-V.",
    params=LapParams,
    result=LapResult,
    points=job_points,
    compute=compute,
    serialise=serialise,
    csv_rows=csv_rows,
    check=check,
)
