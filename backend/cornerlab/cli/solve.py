"""`cornerlab solve` (one point) and `cornerlab ymd` (a beta x steer grid), SPEC §7."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from cornerlab.cli.common import CliError, parse_range, write_json
from cornerlab.cli.setup_io import run_kind


def add_longitudinal_arguments(parser: argparse.ArgumentParser) -> None:
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--throttle", type=float, help="fixed throttle/brake command u in [-1, 1]")
    group.add_argument(
        "--tangential-accel-mps2",
        type=float,
        dest="tangential_accel",
        help="target tangential acceleration [m/s^2] (default 0: constant speed)",
    )


def _common(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("setup", help="setup JSON file")
    parser.add_argument("--speed-kph", required=True, help="CG speed [km/h]")
    parser.add_argument("--method", choices=("fast", "reference"), default="fast")
    parser.add_argument("--out", help="write the result JSON here (default stdout)")
    add_longitudinal_arguments(parser)


def register(sub: Any) -> None:
    p = sub.add_parser("ymd", help="yaw moment diagram over body slip x steer")
    _common(p)
    p.add_argument("--beta-deg", required=True, help="body slip range start:stop:count [deg]")
    steer = p.add_mutually_exclusive_group(required=True)
    steer.add_argument("--steer-deg", help="mean road-wheel angle range start:stop:count [deg]")
    steer.add_argument(
        "--rack-mm", help="rack travel range start:stop:count [mm] (setups with a rack table)"
    )
    p.set_defaults(handler=_ymd)
    p = sub.add_parser("solve", help="one steady-state operating point")
    _common(p)
    p.add_argument("--beta-deg", required=True, help="body slip [deg]")
    p.add_argument("--steer-deg", required=True, help="mean road-wheel angle [deg]")
    p.set_defaults(handler=_solve)


def longitudinal_params(args: argparse.Namespace) -> dict[str, Any]:
    """Speed, method and the longitudinal condition (throttle or target a_t) of a job."""
    speed = parse_range(args.speed_kph, "--speed-kph")
    if speed.size != 1:
        raise CliError("--speed-kph must be one value")
    params: dict[str, Any] = {"speed_kph": float(speed[0]), "method": args.method}
    if args.throttle is not None:
        params["throttle"] = args.throttle
    else:
        params["tangential_accel_mps2"] = (
            args.tangential_accel if args.tangential_accel is not None else 0.0
        )
    return params


def range_param(text: str, flag: str) -> dict[str, Any]:
    """A `start:stop:count` flag as the job's {start, stop, count}."""
    values = parse_range(text, flag)
    return {"start": float(values[0]), "stop": float(values[-1]), "count": int(values.size)}


def _run(kind: str, args: argparse.Namespace, params: dict[str, Any]) -> dict[str, Any]:
    return run_kind(kind, args.setup, params)[0]


def _ymd(args: argparse.Namespace) -> int:
    params = longitudinal_params(args)
    params["beta_deg"] = range_param(args.beta_deg, "--beta-deg")
    if args.rack_mm is not None:
        params["rack_mm"] = range_param(args.rack_mm, "--rack-mm")
    else:
        params["steer_deg"] = range_param(args.steer_deg, "--steer-deg")
    result = _run("ymd", args, params)
    write_json(result, args.out)
    if args.out:
        _print_ymd_summary(result, args.out)
    return 0


def _solve(args: argparse.Namespace) -> int:
    params = longitudinal_params(args)
    for key, flag in (("beta_deg", "--beta-deg"), ("steer_deg", "--steer-deg")):
        values = parse_range(getattr(args, key), flag)
        if values.size != 1:
            raise CliError(f"{flag} must be one value")
        params[key] = float(values[0])
    result = _run("solve", args, params)
    write_json(result, args.out)
    if args.out:
        p = result["points"]
        state = "converged" if p["converged"] else f"NOT converged ({p['status']})"
        print(
            f"{result['setup']['name']}: {state}; ay {_fmt(p['ay_mps2'])} m/s^2 "
            f"({_fmt(p['ay_g'], 3)} g), yaw moment {_fmt(p['yaw_moment_Nm'], 0)} N m, "
            f"roll {_fmt(p['roll_deg'], 2)} deg, u {_fmt(p['throttle'], 3)}; written to {args.out}"
        )
    return 0


def _fmt(value: Any, digits: int = 2) -> str:
    return "n/a" if value is None else f"{value:.{digits}f}"


def _print_ymd_summary(result: dict[str, Any], out: str) -> None:
    m = result["metrics"]
    s = result["summary"]
    g = result["grid"]
    lines = [
        f"YMD of {result['setup']['name']} at {g['speed_mps'] * 3.6:.0f} km/h: "
        f"{s['converged']}/{s['points']} points converged ({100 * s['converged_share']:.1f} %)",
        f"  max trimmed ay      {_fmt(m['max_trim_ay_mps2'])} m/s^2 "
        f"({_fmt(m['max_trim_ay_g'], 3)} g)",
        f"  max stable trim ay  {_fmt(m['max_stable_trim_ay_mps2'])} m/s^2",
        f"  max ay              {_fmt(m['max_ay_mps2'])} m/s^2",
        f"  limit yaw moment    {_fmt(m['limit_yaw_moment_Nm'], 0)} N m",
        f"  understeer gradient {_fmt(m['understeer_gradient_deg_per_g'], 3)} deg/g",
        f"  stability           {_fmt(m['stability_Nm_per_deg'], 0)} N m/deg at zero ay",
        f"  control             {_fmt(m['control_Nm_per_deg'], 0)} N m/deg at zero ay",
        f"written to {out}",
    ]
    sys.stdout.write("\n".join(lines) + "\n")
