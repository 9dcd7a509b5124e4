"""Response models shared by the kinds' result documentation (OpenAPI)."""

from __future__ import annotations

from pydantic import BaseModel, Field


class SetupProvenance(BaseModel):
    """The setup a result ran on."""

    name: str
    sha256: str = Field(description="Hash of the setup (cornerlab.setup.setup_sha256).")
    tyre_sha256: list[str] = Field(description="Hashes of the tyre files it uses.")


class ResultBase(BaseModel):
    """The keys every result starts with; `params` (the normalised parameters) ends it."""

    kind: str = Field(description="The job kind that made it.")
    solver_version: str
    setup: SetupProvenance


class Summary(BaseModel):
    points: int = Field(description="Grid points solved.")
    converged: int = Field(description="Points with an equilibrium.")
    converged_share: float = Field(description="converged / points [-].")
