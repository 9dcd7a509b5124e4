"""`cornerlab tyre FILE.tir ...`: Magic Formula forces and moments of one tyre (SPEC §7).

Any one of the inputs may be a range `start:stop:count` (inclusive); the others are single
values. A negative range may be written `--alpha-deg=-5:5:11` or `--alpha-deg -5:5:11`.
"""

from __future__ import annotations

import argparse
import math
import re
from typing import Any

import numpy as np

from cornerlab.cli.common import CliError, parse_range, write_json
from cornerlab.results import to_jsonable

# (flag, dest, output key, help); angles are converted from degrees.
_INPUTS = (
    ("--fz-N", "fz", "fz_N", "vertical load [N]"),
    ("--alpha-deg", "alpha", "alpha_deg", "slip angle [deg], ISO-W"),
    ("--kappa", "kappa", "kappa", "longitudinal slip [-], positive when driving"),
    ("--gamma-deg", "gamma", "gamma_deg", "inclination angle [deg], ISO-W"),
    ("--pressure-Pa", "pressure", "pressure_Pa", "inflation pressure [Pa] (default INFLPRES)"),
    ("--speed-mps", "speed", "speed_mps", "forward speed [m/s] (default LONGVL)"),
)
_REQUIRED = {"fz", "alpha"}
_DEFAULTS = {"kappa": "0", "gamma": "0"}

# argparse takes "-5:5:11" for an option flag; numbers and ranges starting with "-" are values.
_NEGATIVE_VALUE = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?(:[-+0-9.eE]*)*$")


def register(sub: Any) -> None:
    parser: argparse.ArgumentParser = sub.add_parser(
        "tyre",
        help="forces and moments of a .tir tyre over a range of one input",
        description=(
            "Evaluate a Magic Formula .tir tyre. Any one input may be a range start:stop:count "
            "(inclusive), e.g. --alpha-deg=-10:10:21. Output: JSON with fx_N, fy_N, mz_Nm, "
            "my_Nm, mx_Nm (ISO-W axes) and the inputs."
        ),
    )
    # Let "-5:5:11" and "-3" be values (the parser has no option that looks like a number).
    parser._negative_number_matcher = _NEGATIVE_VALUE
    parser.add_argument("tir_file", metavar="FILE.tir", help="tyre property file")
    for flag, dest, _key, text in _INPUTS:
        required = dest in _REQUIRED
        parser.add_argument(
            flag,
            dest=dest,
            required=required,
            default=_DEFAULTS.get(dest),
            metavar="V|START:STOP:COUNT",
            help=text + (f" (default {_DEFAULTS[dest]})" if dest in _DEFAULTS else ""),
        )
    parser.add_argument(
        "--side", choices=("left", "right"), default=None,
        help="wheel side (default: the file's TYRESIDE); the other side is mirrored",
    )  # fmt: skip
    parser.add_argument(
        "--use-mode", type=int, default=None, help="MFeval useMode digits (default 221)"
    )
    parser.add_argument("--out", help="write the result JSON here (default stdout)")
    parser.set_defaults(handler=_run)


def _inputs(args: argparse.Namespace) -> dict[str, np.ndarray | None]:
    values: dict[str, np.ndarray | None] = {}
    ranged: list[str] = []
    for flag, dest, _key, _text in _INPUTS:
        text = getattr(args, dest)
        if text is None:
            values[dest] = None
            continue
        array = parse_range(text, flag)
        if ":" in text:
            ranged.append(flag)
        values[dest] = array
    if len(ranged) > 1:
        raise CliError(f"only one input may be a range (got {' and '.join(ranged)})")
    return values


def _run(args: argparse.Namespace) -> int:
    from cornerlab.tyre import DEFAULT_USE_MODE, MagicFormulaTyre, TirError

    values = _inputs(args)
    fz = values["fz"]
    assert fz is not None  # required by the parser
    if np.any(fz < 0.0):
        raise CliError(f"--fz-N must be >= 0 N (got {float(np.min(fz)):g})")
    pressure, speed = values["pressure"], values["speed"]
    if pressure is not None and np.any(pressure <= 0.0):
        raise CliError(f"--pressure-Pa must be > 0 Pa (got {float(np.min(pressure)):g})")
    if speed is not None and np.any(speed < 0.0):
        raise CliError(f"--speed-mps must be >= 0 m/s (got {float(np.min(speed)):g})")
    use_mode = DEFAULT_USE_MODE if args.use_mode is None else args.use_mode
    try:
        tyre = MagicFormulaTyre.from_file(args.tir_file, use_mode=use_mode)
    except TirError as exc:
        raise CliError(str(exc)) from exc
    except OSError as exc:
        raise CliError(f"FILE.tir: cannot read {args.tir_file}: {exc.strerror}") from exc
    except ValueError as exc:
        raise CliError(f"--use-mode: {exc}") from exc
    side = args.side or tyre.side
    alpha = values["alpha"]
    kappa = values["kappa"]
    gamma = values["gamma"]
    assert alpha is not None and kappa is not None and gamma is not None
    pressure_used = np.asarray(tyre.inflation_pressure if pressure is None else pressure)
    speed_used = np.asarray(tyre.reference_speed if speed is None else speed)
    forces = tyre.forces(
        fz, kappa, np.radians(alpha), np.radians(gamma),
        pressure=pressure_used, speed=speed_used, side=side,
    )  # fmt: skip
    shape = forces.fx.shape
    inputs = {
        "fz_N": fz,
        "alpha_deg": alpha,
        "kappa": kappa,
        "gamma_deg": gamma,
        "pressure_Pa": pressure_used,
        "speed_mps": speed_used,
    }
    result: dict[str, Any] = {
        "kind": "tyre",
        "tyre": {
            "file": args.tir_file,
            "sha256": tyre.sha256,
            "fittyp": tyre.fittyp,
            "version": tyre.version,
            "tyreside": tyre.side,
            "side": side,
            "use_mode": tyre.use_mode.code,
        },
        "inputs": {k: np.broadcast_to(v, shape).ravel() for k, v in inputs.items()},
        "fx_N": forces.fx.ravel(),
        "fy_N": forces.fy.ravel(),
        "mz_Nm": forces.mz.ravel(),
        "my_Nm": forces.my.ravel(),
        "mx_Nm": forces.mx.ravel(),
    }
    if not all(math.isfinite(float(v)) for v in forces.fy.ravel()):
        raise CliError("the tyre model returned non-finite forces for these inputs")
    write_json(to_jsonable(result), args.out)
    return 0
