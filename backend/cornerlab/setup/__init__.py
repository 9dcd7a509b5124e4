"""The public setup JSON (SPEC §3, schema_version 1) and its conversion to the solver's Vehicle.

    setup, base_dir = load_setup("examples/setups/rwd-gt-car.json")
    vehicle = to_vehicle(setup, base_dir=base_dir)

Schema violations raise pydantic.ValidationError (`format_errors` gives one line per problem,
`suspension.rear.motion_ratio must be > 0 (got -0.5)`); tyre and file problems found while
converting raise `SetupError` with `.field`.
"""

from cornerlab.setup.convert import (
    load_setup,
    parse_setup,
    read_setup_json,
    setup_sha256,
    to_vehicle,
    vehicle_from_file,
)
from cornerlab.setup.errors import SetupError, field_path, format_error, format_errors
from cornerlab.setup.schema import SCHEMA_VERSION, Setup

__all__ = [
    "SCHEMA_VERSION",
    "Setup",
    "SetupError",
    "field_path",
    "format_error",
    "format_errors",
    "load_setup",
    "parse_setup",
    "read_setup_json",
    "setup_sha256",
    "to_vehicle",
    "vehicle_from_file",
]
