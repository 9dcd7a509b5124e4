"""Request and response bodies: one family per entity (Base / Create / Public), as in SPEC §7."""

from __future__ import annotations

from datetime import datetime
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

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


class SetupCreate(SetupBase):
    """Body of `POST /api/setups`: the first revision of a new setup."""

    model_config = ConfigDict(
        json_schema_extra={
            "examples": [{"setup": EXAMPLE_SETUP, "author": "jo", "note": "baseline"}]
        }
    )


class SetupRevisionCreate(SetupBase):
    """Body of `POST /api/setups/{id}/revisions`: a new revision on top of the latest."""

    model_config = ConfigDict(
        json_schema_extra={
            "examples": [{"setup": EXAMPLE_SETUP, "author": "jo", "note": "stiffer rear ARB"}]
        }
    )


class SetupCheck(BaseModel):
    """Body of `POST /api/setups/validate`: a setup to check without storing it."""

    setup: dict[str, Any] = Field(description="The setup JSON (SPEC §3); tyres by `tir_sha256`.")


class SetupCheckPublic(BaseModel):
    """A setup that passed every check, as it would be stored."""

    valid: Literal[True]
    name: str
    sha256: str
    tyre_sha256: dict[str, str]


class SetupRevisionSummary(BaseModel):
    """A revision without its body."""

    setup_id: int
    revision: int
    parent_revision: int | None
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
    """A setup in the library listing."""

    id: int
    name: str
    author: str
    created_at: datetime
    archived: bool
    archived_at: datetime | None
    revision: int = Field(description="Number of the latest revision.")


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


# --- jobs and results -------------------------------------------------------------------------


class JobCreate(BaseModel):
    """Body of `POST /api/jobs`."""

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

    setup_id: int = Field(ge=1, le=2_147_483_647)
    revision: int | None = Field(
        default=None, ge=1, le=2_147_483_647, description="Default: the latest revision."
    )
    kind: str = Field(
        description="One of cornerlab.compute.KINDS: ymd, solve, gg, wt, handling, sweep."
    )
    params: dict[str, Any] = Field(default_factory=dict, description="Parameters of the kind.")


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


class MetricComparison(BaseModel):
    values: list[Any] = Field(description="The metric of each job, in the order asked.")
    deltas: list[float | None] = Field(description="Each value less the first job's value.")


class ComparePublic(BaseModel):
    """Metric deltas relative to the first job and the parameter diff of the setup revisions."""

    jobs: list[CompareJob]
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
