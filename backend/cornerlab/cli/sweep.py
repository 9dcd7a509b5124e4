"""`cornerlab sweep`: one setup parameter over values, the YMD metrics at each (SPEC §7)."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from cornerlab.cli.common import parse_list, parse_range, write_json
from cornerlab.cli.setup_io import run_kind
from cornerlab.cli.solve import add_longitudinal_arguments, longitudinal_params, range_param

# Metrics of the summary table: key, column title, decimals.
SUMMARY_COLUMNS = (
    ("max_trim_ay_mps2", "max trim ay [m/s^2]", 2),
    ("max_ay_mps2", "max ay [m/s^2]", 2),
    ("limit_yaw_moment_Nm", "limit N [N m]", 0),
    ("understeer_gradient_deg_per_g", "US grad [deg/g]", 3),
    ("stability_Nm_per_deg", "stability [N m/deg]", 0),
    ("control_Nm_per_deg", "control [N m/deg]", 0),
)


def register(sub: Any) -> None:
    p = sub.add_parser("sweep", help="YMD metrics over the values of one setup parameter")
    p.add_argument("setup", help="setup JSON file")
    p.add_argument(
        "--parameter",
        required=True,
        help="dotted path of a numeric setup field, e.g. "
        "suspension.front.arb_roll_stiffness_Nm_per_deg",
    )
    p.add_argument(
        "--values", required=True, help="values of the parameter: 500,900,1300 or start:stop:count"
    )
    p.add_argument("--speed-kph", required=True, help="CG speed [km/h]")
    p.add_argument("--beta-deg", required=True, help="body slip range start:stop:count [deg]")
    steer = p.add_mutually_exclusive_group(required=True)
    steer.add_argument("--steer-deg", help="mean road-wheel angle range start:stop:count [deg]")
    steer.add_argument(
        "--rack-mm", help="rack travel range start:stop:count [mm] (setups with a rack table)"
    )
    p.add_argument("--method", choices=("fast", "reference"), default="fast")
    p.add_argument("--out", help="write the result JSON here (default stdout)")
    add_longitudinal_arguments(p)
    p.set_defaults(handler=_sweep)


def _values(text: str) -> list[float]:
    if ":" in text:
        values = parse_range(text, "--values")
    else:
        values = parse_list(text, "--values")
    return [float(v) for v in values]


def _sweep(args: argparse.Namespace) -> int:
    params = longitudinal_params(args)
    params["parameter"] = args.parameter
    params["values"] = _values(args.values)
    params["beta_deg"] = range_param(args.beta_deg, "--beta-deg")
    if args.rack_mm is not None:
        params["rack_mm"] = range_param(args.rack_mm, "--rack-mm")
    else:
        params["steer_deg"] = range_param(args.steer_deg, "--steer-deg")
    # The base setup and its tyre files are loaded first, so their errors are not blamed on a
    # value.
    result, _ = run_kind("sweep", args.setup, params, message=_flag_name)
    write_json(result, args.out)
    if args.out:
        _print_summary(result, args.out)
    return 0


def _flag_name(message: str) -> str:
    """Name the command-line flag the sweep's own fields come from."""
    for field in ("parameter", "values"):
        if message.startswith(field):
            return f"--{message}"
    return message


def _cell(value: Any, digits: int) -> str:
    return "n/a" if value is None else f"{value:.{digits}f}"


def _print_summary(result: dict[str, Any], out: str) -> None:
    m = result["metrics"]
    values = result["values"]
    p = result["params"]
    title = result["parameter"].rsplit(".", 1)[-1]
    widths = [max(len(title), 10)] + [max(len(name), 8) for _, name, _ in SUMMARY_COLUMNS]
    header = [title] + [name for _, name, _ in SUMMARY_COLUMNS]
    lines = [
        f"Sweep of {result['parameter']} on {result['setup']['name']} at "
        f"{p['speed_kph']:g} km/h ({len(values)} values):",
        "  " + "  ".join(h.rjust(w) for h, w in zip(header, widths, strict=True)),
    ]
    for n, value in enumerate(values):
        cells = [f"{value:g}"] + [
            _cell(m.get(key, [None] * len(values))[n], digits) for key, _, digits in SUMMARY_COLUMNS
        ]
        lines.append("  " + "  ".join(c.rjust(w) for c, w in zip(cells, widths, strict=True)))
    shares = result["summary"]["converged_share"]
    lines.append(f"  converged: {min(shares) * 100:.1f} % of the points at worst")
    lines.append(f"written to {out}")
    sys.stdout.write("\n".join(lines) + "\n")
