"""`cornerlab validate SETUP.json` (SPEC §7): check a setup and its tyre and table files.

Exit 0 with a short summary on stdout, or exit 2 with one line per problem on stderr, each
naming the field path and the bound (`suspension.rear.motion_ratio must be > 0 (got -0.5)`).
A valid setup with values no circuit car has (a 130 t car, a 1.6 MN/mm spring) still exits 0,
with a `warning:` line per implausible value.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from cornerlab.cli.common import CliError


def register(sub: Any) -> None:
    p = sub.add_parser("validate", help="check a setup file, its tyre files and tables")
    p.add_argument("setup", help="setup JSON file")
    p.add_argument(
        "--tyre-dir",
        help="directory of .tir files that `tir_sha256` tyres are looked up in",
    )
    p.set_defaults(handler=_validate)


def tyre_directory_lookup(directory: Path) -> Callable[[str], str]:
    """Look-up of .tir text by sha256 among the `*.tir` files of `directory` (recursive)."""
    from cornerlab.tyre import sha256_of_text
    from cornerlab.tyre.tir import read_tir_text

    if not directory.is_dir():
        raise CliError(f"--tyre-dir {directory} is not a directory")
    texts: dict[str, str] = {}
    for path in sorted(directory.rglob("*.tir")):
        text = read_tir_text(path)
        texts[sha256_of_text(text)] = text
    return lambda sha256: texts[sha256.lower()]


def _tyre_line(axle: str, spec: Any, model: Any) -> str:
    if spec.model == "mf":
        where = spec.tir_file if spec.tir_file is not None else f"sha256 {spec.tir_sha256}"
        scaling = ""
        if spec.scaling:
            scaling = ", scaling " + " ".join(f"{k}={v:g}" for k, v in spec.scaling.items())
        return (
            f"{axle} tyre: mf {where} (FITTYP {model.fittyp}, MF {model.version}, "
            f"TYRESIDE {model.side}, FNOMIN {model.nominal_load:g} N{scaling})"
        )
    if spec.model == "linear":
        return (
            f"{axle} tyre: linear (cornering stiffness {spec.cornering_stiffness_N_per_rad:g} "
            f"N/rad, longitudinal stiffness {spec.longitudinal_stiffness_N:g} N)"
        )
    return (
        f"{axle} tyre: simple_mf (mu_x {spec.mu_x:g}, mu_y {spec.mu_y:g} at "
        f"{spec.nominal_load_N:g} N, load sensitivity {spec.load_sensitivity:g})"
    )


def _table_paths(setup: Any) -> list[str]:
    paths = []
    for axle in ("front", "rear"):
        tables = getattr(setup.suspension, axle).tables
        if tables is None:
            continue
        for name in type(tables).model_fields:
            if getattr(tables, name) is not None:
                paths.append(f"suspension.{axle}.tables.{name}")
    if setup.aero.map is not None:
        paths.append("aero.map")
    return paths


def tyre_warnings(vehicle: Any) -> list[str]:
    """Load ranges where a tyre's slip stiffnesses have the wrong sign, per axle.

    Checked up to the file's FZMAX where it has one, else up to three times the static wheel
    load plus the downforce at 300 km/h (a generous bound on any wheel load the solver meets).
    """
    from cornerlab.aero import dynamic_pressure
    from cornerlab.tyre.checks import load_range_warnings
    from cornerlab.vehicle import GRAVITY

    static = vehicle.mass.total * GRAVITY / 4.0
    downforce = float(dynamic_pressure(vehicle.aero.air_density, 300 / 3.6)) * max(
        vehicle.aero.downforce_area, 0.0
    )
    lines = []
    for axle in ("front", "rear"):
        tyre = getattr(vehicle.tyres, axle)
        limit = getattr(getattr(tyre, "coefficients", None), "FZMAX", np.inf)
        max_load = limit if np.isfinite(limit) else 3.0 * (static + downforce / 4.0)
        lines += [f"tyres.{axle}: {text}" for text in load_range_warnings(tyre, max_load)]
    return lines


def summary_lines(setup: Any, vehicle: Any, sha256: str) -> list[str]:
    """The human-readable summary `validate` prints for a valid setup."""
    m, wheelbase = setup.mass, setup.geometry.wheelbase_m
    front_share = (wheelbase - m.cg_to_front_axle_m) / wheelbase
    _, sprung_height = setup.sprung_cg()
    lines = [
        f"{setup.name}: valid (schema_version {setup.schema_version}, sha256 {sha256[:16]})",
        f"mass {m.total_kg:g} kg, weight distribution {100 * front_share:.1f} % front / "
        f"{100 * (1 - front_share):.1f} % rear (a {m.cg_to_front_axle_m:g} m, "
        f"b {wheelbase - m.cg_to_front_axle_m:.4g} m), sprung CG height {sprung_height:.3f} m",
        f"wheel rates {vehicle.front.wheel_rate / 1000:.1f} / {vehicle.rear.wheel_rate / 1000:.1f}"
        f" N/mm front / rear, layout {setup.powertrain.layout}",
        _tyre_line("front", setup.tyres.front, vehicle.tyres.front),
        _tyre_line("rear", setup.tyres.rear, vehicle.tyres.rear),
    ]
    tables = _table_paths(setup)
    lines.append("tables: " + (", ".join(tables) if tables else "none"))
    aero_map = vehicle.aero.map
    if aero_map is not None:
        # The closed-form analyses use the scalar values; show how far the map is from them.
        front, rear = (
            vehicle.geometry.static_ride_height_front,
            vehicle.geometry.static_ride_height_rear,
        )
        downforce = float(aero_map.downforce_area(front, rear)[0])
        balance = float(aero_map.balance_front(front, rear)[0])
        lines.append(
            f"aero map at the static ride heights {1000 * front:g}/{1000 * rear:g} mm: "
            f"C_L A {downforce:.3f} m^2, balance {balance:.3f} "
            f"(scalar {setup.aero.downforce_area_m2:g}, {setup.aero.balance_front:g})"
        )
    return lines


def _validate(args: argparse.Namespace) -> int:
    import pydantic

    from cornerlab.setup import SetupError, format_errors, load_setup, setup_sha256, to_vehicle

    lookup = tyre_directory_lookup(Path(args.tyre_dir)) if args.tyre_dir else None
    try:
        setup, base_dir = load_setup(args.setup)
        vehicle = to_vehicle(setup, base_dir=base_dir, tyre_text=lookup)
    except pydantic.ValidationError as exc:
        for line in format_errors(exc):
            print(line, file=sys.stderr)
        return 2
    except SetupError as exc:
        print(str(exc), file=sys.stderr)
        return 2
    from cornerlab.setup.plausibility import plausibility_warnings

    print("\n".join(summary_lines(setup, vehicle, setup_sha256(setup))))
    for line in tyre_warnings(vehicle):
        print(f"warning: {line}")
    # Soft checks: a setup no circuit car has is still valid (exit 0), but said so.
    for warning in plausibility_warnings(setup):
        print(f"warning: {'.'.join(warning.loc)}: {warning.msg}")
    return 0
