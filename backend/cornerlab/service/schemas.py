"""Request and response bodies: one family per entity (Base / Create / Public), as in SPEC §7."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Any, Literal, Union

from pydantic import BaseModel, ConfigDict, Field, RootModel, StringConstraints, create_model

from cornerlab import kinds
from cornerlab.kinds import Kind, KindParams

JobStatus = Literal["queued", "running", "done", "failed", "cancelled"]

# The RWD GT reference setup (SPEC §3) as the OpenAPI example; its tyre is
# examples/tyres/mfeval/MagicFormula61_Parameters.tir by library hash.
_EXAMPLE_TYRE = {
    "model": "mf",
    "tir_sha256": "4d3cd2fbd17456dcaf6f4cd060d897d0d5a89344cf475fba3265920968b7789e",
}
EXAMPLE_SETUP: dict[str, Any] = {
    "schema_version": 1,
    "name": "RWD GT car",
    "notes": "Rear-drive GT car with a splitter and wing.",
    "mass": {
        "total_kg": 1300.0,
        "cg_to_front_axle_m": 1.378,
        "cg_height_m": 0.42,
        "yaw_inertia_kgm2": 2000.0,
        "unsprung_front_kg": 90.0,
        "unsprung_rear_kg": 95.0,
        "unsprung_cg_height_front_m": 0.36,
        "unsprung_cg_height_rear_m": 0.36,
    },
    "geometry": {"wheelbase_m": 2.6, "track_front_m": 1.65, "track_rear_m": 1.62},
    "suspension": {
        "front": {
            "spring_rate_N_per_m": 160000.0,
            "motion_ratio": 0.8,
            "arb_roll_stiffness_Nm_per_deg": 900.0,
            "roll_centre_height_m": 0.04,
            "static_camber_deg": -3.8,
            "static_toe_deg": -0.05,
            "camber_per_roll_deg_per_deg": 0.6,
        },
        "rear": {
            "spring_rate_N_per_m": 180000.0,
            "motion_ratio": 0.75,
            "arb_roll_stiffness_Nm_per_deg": 500.0,
            "roll_centre_height_m": 0.09,
            "static_camber_deg": -3.0,
            "static_toe_deg": 0.15,
            "camber_per_roll_deg_per_deg": 0.7,
        },
        "chassis_torsional_stiffness_Nm_per_deg": None,
    },
    "tyres": {
        "front": _EXAMPLE_TYRE,
        "rear": _EXAMPLE_TYRE,
        "vertical_stiffness_N_per_m": 315000.0,
        "unloaded_radius_m": 0.3943,
        "rolling_resistance_coefficient": 0.01,
    },
    "steering": {"ratio": 12.0, "ackermann_percent": 10.0},
    "aero": {
        "downforce_area_m2": 2.2,
        "drag_area_m2": 0.85,
        "balance_front": 0.42,
        "air_density_kg_per_m3": 1.2,
        "centre_of_pressure_height_m": 0.4,
    },
    "powertrain": {
        "layout": "RWD",
        "max_power_W": 370000.0,
        "max_wheel_torque_Nm": 6000.0,
        "awd_front_share": 0.0,
    },
    "differential": {"rear": {"type": "lsd", "preload_Nm": 100.0, "ramp_coefficient": 0.45}},
    "brakes": {"max_torque_Nm": 9000.0, "front_share": 0.6},
}

EXAMPLE_YMD_PARAMS: dict[str, Any] = {
    "speed_kph": 100.0,
    "beta_deg": {"start": -8.0, "stop": 8.0, "count": 17},
    "steer_deg": {"start": -8.0, "stop": 8.0, "count": 17},
    "throttle": 0.0,
}


# --- errors and lists -------------------------------------------------------------------------


class ErrorDetail(BaseModel):
    """One problem with a request."""

    loc: list[str | int] = Field(
        description='Where: `["body", "params", "beta_deg", "count"]`, '
        '`["query", "limit"]`, `["path", "job_id"]`; `[]` for the request as a whole.'
    )
    msg: str = Field(description="What is wrong, naming the bound where there is one.")
    type: str = Field(
        description="Machine-readable kind: pydantic's error type for bad input "
        "(`missing`, `extra_forbidden`, `out_of_bounds`, ...), else `not_found`, `conflict`, "
        "`unauthorized`, `bad_request`, `method_not_allowed`, `too_large`."
    )


class ErrorBody(BaseModel):
    """The body of every 4xx answer."""

    detail: list[ErrorDetail]


class Page(BaseModel):
    """Common part of the list answers."""

    total: int = Field(ge=0, description="Rows matching the query, all pages together.")


# --- setups -----------------------------------------------------------------------------------


class SetupBase(BaseModel):
    """A setup body (SPEC §3) with who wrote this revision and why."""

    setup: dict[str, Any] = Field(description="The setup JSON (SPEC §3); tyres by `tir_sha256`.")
    author: str | None = Field(
        default=None,
        max_length=200,
        description="Author of the revision; ignored once API tokens exist (the token's name).",
    )
    note: str = Field(default="", max_length=5000, description="Why this revision was made.")


Tag = Annotated[str, StringConstraints(min_length=1, max_length=50)]
RecordText = Annotated[str, StringConstraints(max_length=200)]


class SetupRecordBase(BaseModel):
    """How a setup is filed in the library: not physics, so not part of the setup JSON, and
    changing it makes no revision."""

    car: RecordText = Field(default="", description="The car (chassis) the setup is for.")
    event: RecordText = Field(default="", description="Event or test, e.g. `Spa 6h 2026`.")
    session: RecordText = Field(default="", description="Session, e.g. `FP2`, `Q`, `race`.")
    tags: list[Tag] = Field(
        default_factory=list, max_length=30, description="Free tags (`wet`, `baseline`)."
    )


class SetupSource(BaseModel):
    """The setup revision a copy was made from."""

    setup_id: int = Field(ge=1, le=2_147_483_647)
    revision: int = Field(ge=1, le=2_147_483_647)


class SetupCreate(SetupBase, SetupRecordBase):
    """Body of `POST /api/setups`: the first revision of a new setup and its record."""

    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {
                    "setup": EXAMPLE_SETUP,
                    "author": "jo",
                    "note": "baseline",
                    "car": "GT #7",
                    "event": "Spa 2026",
                    "session": "FP1",
                    "tags": ["baseline"],
                }
            ]
        }
    )

    source: SetupSource | None = Field(
        default=None, description="The revision this setup copies (recorded, not applied)."
    )


class SetupUpdate(BaseModel):
    """Body of `PATCH /api/setups/{id}`: the record fields to change (absent ones stay)."""

    car: RecordText | None = None
    event: RecordText | None = None
    session: RecordText | None = None
    tags: list[Tag] | None = Field(default=None, max_length=30)


class SetupRevisionCreate(SetupBase):
    """Body of `POST /api/setups/{id}/revisions`: a new revision on top of the latest."""

    parent_revision: int | None = Field(
        default=None,
        ge=1,
        le=2_147_483_647,
        description="The latest revision when the edit started, which the new one is to be "
        "stored on top of (its `parent_revision`): when another revision has been stored on "
        "top of it since, the answer is 409 and nothing is stored (optimistic concurrency). "
        "Default: on top of whatever revision is the latest.",
    )

    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {
                    "setup": EXAMPLE_SETUP,
                    "author": "jo",
                    "note": "stiffer rear ARB",
                    "parent_revision": 1,
                }
            ]
        }
    )

    based_on_revision: int | None = Field(
        default=None,
        ge=1,
        le=2_147_483_647,
        description="The revision the body was edited from (default: the latest).",
    )


class SetupRevert(BaseModel):
    """Body of `POST /api/setups/{id}/revisions/{n}/revert`."""

    author: str | None = Field(default=None, max_length=200)
    note: str = Field(default="", max_length=5000, description="Default: `revert to rN`.")


class BestSetupCreate(BaseModel):
    """Body of `POST /api/jobs/{id}/best-setup`: store a done optimisation's best setup."""

    author: str | None = Field(default=None, max_length=200)
    note: str = Field(
        default="",
        max_length=5000,
        description="Put before the note the service writes (how the setup was found, the job).",
    )


class SetupCheck(BaseModel):
    """Body of `POST /api/setups/validate`: a setup to check without storing it."""

    setup: dict[str, Any] = Field(description="The setup JSON (SPEC §3); tyres by `tir_sha256`.")


class SetupWarningPublic(BaseModel):
    """A plausibility warning: never blocking, about a value no circuit car has."""

    loc: list[str | int] = Field(description="Path of the field, as in a 422 (`body.setup...`).")
    msg: str = Field(description="What is implausible, in engineering units.")


class SetupCheckPublic(BaseModel):
    """A setup that passed every check, as it would be stored, with plausibility warnings."""

    valid: Literal[True]
    name: str
    sha256: str
    tyre_sha256: dict[str, str]
    warnings: list[SetupWarningPublic] = Field(
        description="Soft checks (mass, spring and bar rates, ride frequencies, weight "
        "distribution, CG height) against what circuit cars have; empty when all are plausible."
    )


class AxleSheet(BaseModel):
    """Derived values of one axle (linear rates, rigid tyres unless stated)."""

    wheel_rate_N_per_m: float = Field(description="Spring rate · motion ratio² [N/m].")
    ride_rate_N_per_m: float = Field(description="Wheel rate in series with the tyre [N/m].")
    sprung_corner_mass_kg: float = Field(description="Sprung mass over one wheel [kg].")
    ride_frequency_Hz: float | None = Field(description="√(ride rate / corner mass) / 2π [Hz].")
    spring_roll_stiffness_Nm_per_deg: float = Field(description="Wheel rate · t²/2 [N·m/deg].")
    roll_stiffness_Nm_per_deg: float = Field(description="Springs plus bar [N·m/deg].")
    static_load_N: float = Field(description="Static axle load without downforce [N].")


class SheetDerived(BaseModel):
    """What a setup sheet shows beside the entered values."""

    front: AxleSheet
    rear: AxleSheet
    sprung_mass_kg: float
    sprung_cg_height_m: float
    front_weight_share: float = Field(description="Static front axle load / weight [-].")
    cross_weight_share: float = Field(description="(FL + RR) / total static load [-].")
    roll_stiffness_front_share: float = Field(description="Front share of roll stiffness [-].")
    aero_balance_front: float = Field(description="Front share of the downforce [-].")
    lift_to_drag: float | None = Field(description="C_L·A / C_D·A [-].")
    yaw_inertia_ratio: float = Field(description="I_z / (m·a·b), the dynamic index [-].")
    lltd_front: float | None = Field(
        description="Front share of the lateral load transfer, closed form of SPEC §6 [-]."
    )
    roll_gradient_deg_per_g: float | None = Field(description="Closed-form roll gradient.")
    effective_roll_stiffness_front_Nm_per_deg: float | None = Field(
        description="Front roll stiffness with a compliant chassis in series [N·m/deg]."
    )
    effective_roll_stiffness_rear_Nm_per_deg: float | None = None
    roll_axis_to_sprung_cg_m: float | None = Field(
        description="Sprung CG height above the roll axis, d [m]."
    )


class SetupSheetPublic(BaseModel):
    """The read-only setup sheet of one revision: its body, derived values and warnings."""

    setup_id: int
    revision: int
    name: str
    setup: dict[str, Any]
    derived: SheetDerived
    warnings: list[SetupWarningPublic]


class SetupRevisionSummary(BaseModel):
    """A revision without its body."""

    setup_id: int
    revision: int
    parent_revision: int | None
    based_on_revision: int | None = Field(
        description="The revision the body was edited from (the parent unless an older one "
        "was edited or reverted to)."
    )
    author: str
    note: str
    created_at: datetime
    name: str
    sha256: str = Field(description="Hash of the setup body (cornerlab.setup.setup_sha256).")
    tyre_sha256: dict[str, str] = Field(description="Axle -> sha256 of the tyre file it uses.")


class SetupRevisionPublic(SetupRevisionSummary):
    """A revision with its setup body."""

    setup: dict[str, Any]


class SetupSummary(BaseModel):
    """A setup in the library listing, with what the library shows of its latest revision."""

    id: int
    name: str
    author: str
    created_at: datetime
    archived: bool
    archived_at: datetime | None
    revision: int = Field(description="Number of the latest revision.")
    car: str
    event: str
    session: str
    tags: list[str]
    source_setup_id: int | None = Field(description="The setup this one was copied from.")
    source_revision: int | None
    latest_author: str | None = Field(description="Author of the latest revision.")
    latest_note: str | None = Field(description="Note of the latest revision.")
    latest_created_at: datetime | None
    notes: str = Field(description="The latest revision's setup notes.")


class SetupPublic(SetupSummary):
    """A setup with its latest revision."""

    latest: SetupRevisionPublic


class SetupsPublic(Page):
    data: list[SetupSummary]


class SetupRevisionsPublic(Page):
    data: list[SetupRevisionSummary]


# --- tyres ------------------------------------------------------------------------------------


class TyrePublic(BaseModel):
    """A tyre property file in the library."""

    sha256: str
    filename: str
    size_bytes: int
    fittyp: int | None = Field(description="The file's FITTYP (Magic Formula version), if set.")
    author: str
    created_at: datetime


class TyresPublic(Page):
    data: list[TyrePublic]


# --- tracks -----------------------------------------------------------------------------------


class TrackPublic(BaseModel):
    """A track file in the library (SPEC §8), with what `cornerlab track` reports of it."""

    sha256: str = Field(description="sha256 of the bytes uploaded: a lap job's `track_sha256`.")
    filename: str
    name: str = Field(description="The track's name (the upload's `name`, else the file's).")
    form: str = Field(
        description="curvature, centreline or logged; `measured` for a measured lap (distance "
        "or time and speed, no path), usable as a lap job's `measured_sha256`."
    )
    length_m: float = Field(description="Path length [m].")
    closed: bool = Field(description="It closes (a circuit); else an open path.")
    corners: int = Field(description="Number of corners.")
    tightest_radius_m: float | None = Field(description="Tightest corner radius [m].")
    size_bytes: int
    author: str
    created_at: datetime


class TracksPublic(Page):
    data: list[TrackPublic]


# --- jobs and results -------------------------------------------------------------------------


class JobCreateBase(BaseModel):
    """What every job body has; each kind's model narrows `kind` and `params`."""

    setup_id: int = Field(ge=1, le=2_147_483_647)
    revision: int | None = Field(
        default=None, ge=1, le=2_147_483_647, description="Default: the latest revision."
    )
    kind: str
    params: KindParams


def _job_create(kind: Kind[Any, Any]) -> type[JobCreateBase]:
    """The body of `POST /api/jobs` for one kind: `kind` is its tag, `params` its model."""
    required = any(f.is_required() for f in kind.params.model_fields.values())
    params: Any = (
        Field(description=f"Parameters of a `{kind.name}` job.")
        if required
        else Field(default_factory=kind.params, description=f"Parameters of a `{kind.name}` job.")
    )
    tag: Any = Literal.__getitem__(kind.name)
    model: type[JobCreateBase] = create_model(
        f"{kind.name.title().replace('_', '')}JobCreate",
        __base__=JobCreateBase,
        __doc__=f"A `{kind.name}` job: {kind.description}",
        kind=(tag, Field(description="The job kind.")),
        params=(kind.params, params),
    )
    return model


JOB_CREATE_MODELS = tuple(_job_create(kind) for kind in kinds.all_kinds())
"""One body model per kind of the registry, in its order."""
_JobCreateUnion: Any = Annotated[Union[JOB_CREATE_MODELS], Field(discriminator="kind")]  # noqa: UP007


class JobCreate(RootModel[_JobCreateUnion]):
    """Body of `POST /api/jobs`: `kind` selects the parameters model (`params`)."""

    @property
    def job(self) -> JobCreateBase:
        """The body as its kind's model."""
        job: JobCreateBase = self.root
        return job

    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {"setup_id": 1, "revision": 1, "kind": "ymd", "params": EXAMPLE_YMD_PARAMS},
                {
                    "setup_id": 1,
                    "kind": "sweep",
                    "params": {
                        "parameter": "suspension.front.arb_roll_stiffness_Nm_per_deg",
                        "values": [500.0, 900.0, 1300.0],
                        **EXAMPLE_YMD_PARAMS,
                    },
                },
            ]
        }
    )


_ResultUnion: Any = Annotated[
    Union[tuple(kind.result for kind in kinds.all_kinds())],  # noqa: UP007
    Field(discriminator="kind"),
]


class ResultBody(RootModel[_ResultUnion]):
    """The result JSON of SPEC §7 (the body `cornerlab <kind> --out` writes); `kind` says which
    of the models it is. NaN is written as null."""


class ResultPublic(BaseModel):
    """A stored result's provenance: everything needed to reproduce it."""

    id: int
    job_id: int
    kind: str
    setup_id: int
    revision: int
    setup_sha256: str
    solver_version: str
    tyre_sha256: list[str]
    track_sha256: str | None = Field(
        default=None, description="sha256 of the track file a lap ran on (null: no track)."
    )
    params: dict[str, Any]
    metrics: dict[str, Any]
    size_bytes: int = Field(description="Size of the result JSON [bytes].")
    stored_bytes: int = Field(description="Size of its compressed form in the database [bytes].")
    created_at: datetime


class ResultsPublic(Page):
    data: list[ResultPublic]


class JobPublic(BaseModel):
    """A job's state; poll it or follow `GET /api/jobs/{id}/events`."""

    id: int
    status: JobStatus
    progress: float = Field(ge=0.0, le=1.0)
    error: str | None
    runner: str | None = Field(description="Where it runs: `local` (process pool) or `dask`.")
    kind: str
    setup_id: int
    revision: int
    params: dict[str, Any] = Field(description="The normalised parameters the job runs with.")
    grid_points: int
    author: str
    token_name: str | None = Field(
        default=None, description="Name of the API token it was submitted with (null: none)."
    )
    attempts: int = Field(description="How many times it was started (restarts re-queue it).")
    created_at: datetime
    started_at: datetime | None
    finished_at: datetime | None
    result: ResultPublic | None


class JobsPublic(Page):
    data: list[JobPublic]


# --- compare ----------------------------------------------------------------------------------


class CompareJob(BaseModel):
    id: int
    kind: str
    setup_id: int
    revision: int
    setup_name: str
    solver_version: str | None = Field(description="Solver version of the job's result.")
    conditions: dict[str, Any] = Field(
        description="What the job ran under: `kind`, its normalised parameters "
        "(speed_kph, grid ranges, throttle or tangential_accel_mps2, method, ...) and "
        "`solver_version`."
    )


class CompareWarning(BaseModel):
    """A run condition that differs between the compared jobs."""

    condition: str = Field(
        description="speed, grid, throttle mode, method, track, kind, solver version, ..."
    )
    parameters: list[str] = Field(description="The job parameters this condition covers.")
    values: list[Any] = Field(description="The condition of each job, in the order asked.")
    msg: str


class MetricComparison(BaseModel):
    values: list[Any] = Field(description="The metric of each job, in the order asked.")
    deltas: list[float | None] = Field(
        description="Each value less the reference job's; 0 below the metric's resolution."
    )
    percent: list[float | None] = Field(
        default_factory=list, description="Each delta in percent of the reference's magnitude."
    )
    better: list[Literal["better", "worse", "same"] | None] = Field(
        default_factory=list,
        description="Against the reference, for metrics with a better direction (grip: a "
        "larger magnitude); None for balance metrics.",
    )
    resolution: float | None = Field(
        default=None, description="Smallest meaningful difference, in the metric's SI unit."
    )
    comparable: bool = Field(
        default=True, description="False when the jobs ran under different conditions."
    )


class ComparePublic(BaseModel):
    """Metric deltas against a reference job, the jobs' conditions and the setups' diff."""

    jobs: list[CompareJob]
    reference: int = Field(description="Id of the job the deltas are taken against.")
    warnings: list[CompareWarning] = Field(
        description="One per run condition that differs between the jobs (empty when all match)."
    )
    comparable: bool = Field(description="True when every condition matches (no warnings).")
    metrics: dict[str, MetricComparison]
    parameters: dict[str, list[Any]] = Field(
        description="Dotted setup path -> the value in each revision (only paths that differ)."
    )


class HealthPublic(BaseModel):
    status: Literal["ok"]
    solver_version: str
    runner: str
    database: str
    auth: bool = Field(description="True once API tokens exist (writes need a bearer token).")
    reads_need_token: bool = Field(
        description="True when every request but this one needs a bearer token."
    )


# --- telemetry --------------------------------------------------------------------------------


class TelemetryUsageCreate(BaseModel):
    """Body of `POST /api/telemetry/usage`: a logged CSV to lay over a g-g job's envelopes."""

    model_config = ConfigDict(
        extra="forbid",
        json_schema_extra={
            "examples": [
                {
                    "job_id": 1,
                    "csv": "time_s,speed_kph,ax_g,ay_g\n0.0,120,0.1,0.9\n0.1,121,0.2,0.8\n",
                    "accel_unit": "g",
                }
            ]
        },
    )

    job_id: int = Field(ge=1, le=2_147_483_647, description="A finished job of kind `gg`.")
    csv: str = Field(
        description="The log: a header and one row per sample with ax, ay and speed; delimiter "
        "`,`, `;` or tab, `#` comments. Columns are found by name (`ax`, `ay`, `speed` and "
        "aliases) and units by a suffix or bracket (`ax_g`, `speed [km/h]`)."
    )
    ax_column: str | None = Field(
        default=None, max_length=200, description="Header of the ax column."
    )
    ay_column: str | None = Field(
        default=None, max_length=200, description="Header of the ay column."
    )
    speed_column: str | None = Field(
        default=None, max_length=200, description="Header of the speed column."
    )
    accel_unit: Literal["mps2", "g"] | None = Field(
        default=None, description="Unit of both accelerations when the header does not say."
    )
    speed_unit: Literal["mps", "kph"] | None = Field(
        default=None, description="Unit of the speed when the header does not say."
    )


class UsageStatistics(BaseModel):
    samples: int = Field(description="Samples (rows with all three values).")
    valid: int = Field(description="Samples with an envelope radius in their direction.")
    median_usage: float | None = Field(description="Median of |a| / R(theta, V) [-].")
    p95_usage: float | None = Field(description="95th percentile of the usage [-].")
    mean_usage: float | None
    max_usage: float | None
    above_envelope_share: float | None = Field(description="Share of samples with usage > 1.")


class UsageBin(UsageStatistics):
    speed_mps: float = Field(description="The envelope speed the samples are nearest to [m/s].")


class TelemetryData(BaseModel):
    ax_mps2: list[float] = Field(description="Logged longitudinal acceleration [m/s^2].")
    ay_mps2: list[float] = Field(description="Logged lateral acceleration, + left [m/s^2].")
    speed_mps: list[float] = Field(description="Logged speed [m/s].")


class TelemetryUsagePublic(UsageStatistics):
    """The driver's usage of the envelopes (`cornerlab.telemetry.usage_json`), the `telemetry`
    block `cornerlab gg --telemetry` adds to a result."""

    source: str = Field(description="Name of the log (empty for a request).")
    columns: dict[str, str] = Field(description="Header used for `ax`, `ay` and `speed`.")
    units: dict[str, str] = Field(description="Unit read for each (`mps2`/`g`, `mps`/`kph`).")
    skipped_rows: int = Field(description="Rows left out for an empty cell.")
    outside_speed_range: int = Field(description="Samples slower or faster than every envelope.")
    bins: list[UsageBin] = Field(description="Statistics per nearest envelope speed.")
    data: TelemetryData = Field(description="The samples in SI.")
    usage: list[float | None] = Field(description="Usage per sample [-] (null: no radius).")
    speed_bin: list[int] = Field(description="Index into `bins` per sample.")
