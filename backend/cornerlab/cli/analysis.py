"""`cornerlab gg`, `cornerlab wt`, `cornerlab handling` and `cornerlab telemetry` (SPEC §7).

`gg` computes g-g(-V) envelopes and, with `--telemetry LOG.csv`, lays a logged run over them
(driver usage of the envelope); `telemetry` does the same for a g-g result already on disk.
Each writes its result JSON to `--out` (stdout when absent) and a short text summary on stdout
when `--out` is given.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from cornerlab.cli.common import CliError, parse_list, parse_range, write_json
from cornerlab.cli.setup_io import run_kind

G = 9.80665


def _telemetry_options(parser: argparse.ArgumentParser, *, required: bool) -> None:
    if required:
        parser.add_argument("telemetry", help="logged CSV with ax, ay and speed columns")
    else:
        parser.add_argument(
            "--telemetry",
            metavar="CSV",
            help="logged CSV with ax, ay and speed to lay over the envelopes",
        )
    parser.add_argument("--ax-column", help="header of the longitudinal acceleration column")
    parser.add_argument("--ay-column", help="header of the lateral acceleration column")
    parser.add_argument("--speed-column", help="header of the speed column")
    parser.add_argument(
        "--accel-unit",
        choices=("mps2", "g"),
        help="unit of both accelerations when the header does not say",
    )
    parser.add_argument(
        "--speed-unit",
        choices=("mps", "kph"),
        help="unit of the speed when the header does not say",
    )


def register(sub: Any) -> None:
    p = sub.add_parser("gg", help="g-g(-V) envelopes (trimmed, N = 0), optional telemetry overlay")
    p.add_argument("setup", help="setup JSON file")
    p.add_argument("--speed-kph", required=True, help="comma-separated speeds [km/h]")
    p.add_argument(
        "--ax-levels",
        type=int,
        default=9,
        help="number of tangential-acceleration levels per speed (default 9)",
    )
    p.add_argument("--out", help="write the result JSON here (default stdout)")
    _telemetry_options(p, required=False)
    p.set_defaults(handler=_gg)

    p = sub.add_parser("wt", help="weight-transfer breakdown: closed form beside the solver")
    p.add_argument("setup", help="setup JSON file")
    p.add_argument("--speed-kph", required=True, help="speed [km/h]")
    p.add_argument("--ay-mps2", required=True, help="lateral acceleration, + left [m/s^2]")
    p.add_argument("--ax-mps2", default="0", help="longitudinal acceleration [m/s^2] (default 0)")
    p.add_argument("--out", help="write the result JSON here (default stdout)")
    p.set_defaults(handler=_wt)

    p = sub.add_parser("handling", help="handling summary: single-track figures, circular test")
    p.add_argument("setup", help="setup JSON file")
    p.add_argument(
        "--radius-m",
        default="40,100",
        help="comma-separated radii of the circular test [m] (default 40,100)",
    )
    p.add_argument("--gain-speed-kph", help="comma-separated speeds of the yaw-rate gain [km/h]")
    p.add_argument("--out", help="write the result JSON here (default stdout)")
    p.set_defaults(handler=_handling)

    p = sub.add_parser("telemetry", help="driver usage of the envelopes of a g-g result")
    p.add_argument("result", help="a g-g result JSON (from cornerlab gg)")
    _telemetry_options(p, required=True)
    p.add_argument("--out", help="write the g-g result with its telemetry block here")
    p.set_defaults(handler=_telemetry)


def _one(text: str, flag: str) -> float:
    values = parse_range(text, flag)
    if values.size != 1:
        raise CliError(f"{flag} must be one value")
    return float(values[0])


def _run(kind: str, setup: str, params: dict[str, Any]) -> tuple[dict[str, Any], float]:
    return run_kind(kind, setup, params)


def _overlay(result: dict[str, Any], args: argparse.Namespace, path: str) -> None:
    """Add the telemetry block (driver usage) to a g-g result in place."""
    from cornerlab.results import to_jsonable
    from cornerlab.telemetry import TelemetryError, envelope_usage, read_telemetry, usage_json

    try:
        log = read_telemetry(
            Path(path),
            ax_column=args.ax_column,
            ay_column=args.ay_column,
            speed_column=args.speed_column,
            accel_unit=args.accel_unit,
            speed_unit=args.speed_unit,
        )
        usage = envelope_usage(result["envelopes"], log)
    except TelemetryError as exc:
        raise CliError(f"telemetry {exc}") from exc
    result["telemetry"] = to_jsonable(usage_json(log, usage, source=Path(path).name))


def _fmt(value: Any, digits: int = 3, scale: float = 1.0) -> str:
    return "n/a" if value is None else f"{value * scale:.{digits}f}"


def _gg_summary(result: dict[str, Any], seconds: float, out: str) -> str:
    lines = [
        f"g-g-V of {result['setup']['name']} ({seconds:.1f} s):",
        "  speed     lateral (left/right)   drive              braking",
    ]
    for e in result["envelopes"]:
        lines.append(
            f"  {e['speed_kph']:5.0f} km/h  {_fmt(e['lateral_limit_mps2'], scale=1 / G)} / "
            f"{_fmt(e['lateral_limit_right_mps2'], scale=1 / G)} g    "
            f"{_fmt(e['drive_limit_mps2'], scale=1 / G)} g ({e['drive_limit'] or 'n/a'})   "
            f"{_fmt(e['braking_limit_mps2'], scale=1 / G)} g ({e['braking_limit'] or 'n/a'})"
        )
    t = result.get("telemetry")
    if t:
        lines.append(
            f"  telemetry {t['source']}: {t['valid']}/{t['samples']} samples, usage median "
            f"{_fmt(t['median_usage'], 1, 100)} %, 95th percentile {_fmt(t['p95_usage'], 1, 100)} %"
        )
    lines.append(f"written to {out}")
    return "\n".join(lines) + "\n"


def _gg(args: argparse.Namespace) -> int:
    speeds = parse_list(args.speed_kph, "--speed-kph")
    params = {"speed_kph": [float(v) for v in speeds], "ax_levels": args.ax_levels}
    result, seconds = _run("gg", args.setup, params)
    if args.telemetry:
        _overlay(result, args, args.telemetry)
    write_json(result, args.out)
    if args.out:
        sys.stdout.write(_gg_summary(result, seconds, args.out))
    return 0


def _telemetry(args: argparse.Namespace) -> int:
    try:
        result = json.loads(Path(args.result).read_text(encoding="utf-8"))
    except OSError as exc:
        raise CliError(f"cannot read {args.result}: {exc.strerror or exc}") from exc
    except json.JSONDecodeError as exc:
        raise CliError(f"{args.result} is not JSON: {exc.msg} (line {exc.lineno})") from exc
    if not isinstance(result, dict) or result.get("kind") != "gg" or not result.get("envelopes"):
        raise CliError(f"{args.result} is not a g-g result (kind 'gg' with envelopes)")
    _overlay(result, args, args.telemetry)
    write_json(result, args.out)
    if args.out:
        t = result["telemetry"]
        sys.stdout.write(
            f"{t['source']} over {result['setup']['name']}: {t['valid']}/{t['samples']} samples, "
            f"usage median {_fmt(t['median_usage'], 1, 100)} %, 95th percentile "
            f"{_fmt(t['p95_usage'], 1, 100)} %; written to {args.out}\n"
        )
    return 0


def _wt(args: argparse.Namespace) -> int:
    params = {
        "speed_kph": _one(args.speed_kph, "--speed-kph"),
        "ay_mps2": _one(args.ay_mps2, "--ay-mps2"),
        "ax_mps2": _one(args.ax_mps2, "--ax-mps2"),
    }
    result, _ = _run("wt", args.setup, params)
    write_json(result, args.out)
    if args.out:
        lines = [
            f"weight transfer of {result['setup']['name']} at "
            f"{params['speed_kph']:g} km/h, ay {params['ay_mps2']:g} m/s^2, "
            f"ax {params['ax_mps2']:g} m/s^2:"
        ]
        for key in ("linear", "solver"):
            b = result[key]
            if b is None:
                lines.append(f"  {key:7s} no trimmed equilibrium ({result['solver_status']})")
                continue
            loads = ", ".join(f"{x:.0f}" for x in b["wheel_loads_N"])
            lines.append(
                f"  {key:7s} transfer F {b['front']['total_N']:.0f} N, "
                f"R {b['rear']['total_N']:.0f} N, "
                f"LLTD {100 * b['lltd_front']:.1f} %, roll {b['roll_deg']:.2f} deg, "
                f"loads [{loads}] N"
            )
        lines.append(f"written to {args.out}")
        sys.stdout.write("\n".join(lines) + "\n")
    return 0


def _handling(args: argparse.Namespace) -> int:
    radii = parse_list(args.radius_m, "--radius-m")
    params: dict[str, Any] = {"radius_m": [float(v) for v in radii]}
    if args.gain_speed_kph:
        params["gain_speed_kph"] = [
            float(v) for v in parse_list(args.gain_speed_kph, "--gain-speed-kph")
        ]
    result, seconds = _run("handling", args.setup, params)
    write_json(result, args.out)
    if args.out:
        m = result["metrics"]
        speed = m["characteristic_speed_mps"] or m["critical_speed_mps"]
        kind = "characteristic" if m["characteristic_speed_mps"] else "critical"
        lines = [
            f"handling of {result['setup']['name']} ({seconds:.1f} s):",
            f"  front weight {100 * m['weight_front']:.1f} %, cornering stiffness F "
            f"{m['cornering_stiffness_front_N_per_rad']:.0f} N/rad, R "
            f"{m['cornering_stiffness_rear_N_per_rad']:.0f} N/rad",
            f"  understeer gradient {m['understeer_gradient_deg_per_g']:.3f} deg/g, {kind} speed "
            f"{_fmt(speed, 1, 3.6)} km/h",
        ]
        for c in result["circular"]:
            lines.append(
                f"  circle R {c['radius_m']:g} m: limit {_fmt(c['limit_ay_mps2'], 3, 1 / G)} g, "
                f"understeer gradient {_fmt(c['understeer_gradient_deg_per_g'])} deg/g"
            )
        lines.append(f"written to {args.out}")
        sys.stdout.write("\n".join(lines) + "\n")
    return 0
