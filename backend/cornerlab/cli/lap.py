"""`cornerlab track` and `cornerlab lap` (SPEC §8).

`track FILE` reads a track in any of its three forms and prints what a user checks first
(length, closed or not, corners, tightest radius); `--out` writes the resampled κ(s) as a
curvature CSV. `lap SETUP --track FILE` computes the car's g-g-V and the quasi-steady lap on it
and writes the result JSON to `--out` (stdout when absent); the lap and sector times are printed
on stdout with `--out`, on stderr without (so stdout stays the JSON). A progress bar goes to
stderr when it is a terminal.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

from cornerlab.cli.common import CliError, parse_list, write_json
from cornerlab.units import KPH_PER_MPS


class _Bar:
    """A one-line progress bar on stderr, drawn only when stderr is a terminal."""

    def __init__(self, label: str) -> None:
        self.label = label
        self.active = sys.stderr.isatty()
        self.shown = -1

    def __call__(self, fraction: float) -> None:
        if not self.active:
            return
        percent = int(100 * min(max(fraction, 0.0), 1.0))
        if percent == self.shown:
            return
        self.shown = percent
        filled = percent // 4
        sys.stderr.write(f"\r{self.label} [{'#' * filled}{'.' * (25 - filled)}] {percent:3d} %")
        sys.stderr.flush()

    def close(self) -> None:
        if self.active and self.shown >= 0:
            sys.stderr.write("\r" + " " * (len(self.label) + 36) + "\r")
            sys.stderr.flush()


def _track_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--open", action="store_true", help="an open path (a sprint, a straight)")
    p.add_argument("--mesh-m", type=float, default=2.0, help="largest mesh spacing [m] (default 2)")
    p.add_argument(
        "--smoothing-m",
        type=float,
        default=None,
        help="std. deviation of the Gaussian smoothing κ(s) of a centreline or logged lap [m] "
        "(default 5)",
    )


def register(sub: Any) -> None:
    p = sub.add_parser("track", help="read a track: length, corners, tightest radius")
    p.add_argument("file", help="track CSV: curvature, centreline (TUMFTM layout) or logged lap")
    _track_options(p)
    p.add_argument("--out", help="write the resampled κ(s) here (curvature CSV)")
    p.set_defaults(handler=_track)

    p = sub.add_parser("lap", help="quasi-steady-state lap time on a known path")
    p.add_argument("setup", help="setup JSON file")
    p.add_argument("--track", required=True, help="track CSV (see cornerlab track)")
    _track_options(p)
    p.add_argument(
        "--start-speed-kph", type=float, default=0.0, help="start speed of an open track [km/h]"
    )
    p.add_argument("--states", action="store_true", help="the trimmed car state at every node")
    p.add_argument("--measured", help="a measured lap to compare with (distance or time, speed)")
    p.add_argument("--speeds-kph", help="envelope speeds [km/h] (default: the lap speed set)")
    p.add_argument(
        "--speed-count", type=int, default=None, help="envelopes of the default speed set"
    )
    p.add_argument("--ax-levels", type=int, default=None, help="tangential levels per envelope")
    p.add_argument("--out", help="write the result JSON here (default stdout)")
    p.set_defaults(handler=_lap)


def _load_track(args: argparse.Namespace, path: str, mesh_m: float) -> Any:
    from cornerlab.track import TrackError, read_track

    options: dict[str, Any] = {"closed": not args.open, "mesh_m": mesh_m}
    if args.smoothing_m is not None:
        if not args.smoothing_m >= 0:
            raise CliError(f"--smoothing-m must be >= 0 (got {args.smoothing_m:g})")
        options["smoothing_length_m"] = args.smoothing_m
    try:
        return read_track(path, **options)
    except TrackError as exc:
        raise CliError(str(exc)) from exc


def _check_mesh(mesh_m: float) -> float:
    from cornerlab.track import MAX_MESH_M, MIN_MESH_M

    if not MIN_MESH_M <= mesh_m <= MAX_MESH_M:
        raise CliError(f"--mesh-m must be within [{MIN_MESH_M:g}, {MAX_MESH_M:g}] (got {mesh_m:g})")
    return mesh_m


def _track(args: argparse.Namespace) -> int:
    from cornerlab.track import curvature_csv, track_summary

    track = _load_track(args, args.file, _check_mesh(args.mesh_m))
    summary = track_summary(track)
    t = summary["track"]
    lines = [
        f"{t['name']}: {t['form']} track, {t['length_m']:.1f} m, "
        f"{'closed' if t['closed'] else 'open'}, {track.source_points} points, "
        f"resampled on {t['nodes']} nodes every {t['mesh_m']:.3g} m",
        f"  turns through {t['turn_deg']:.1f} deg, {t['corners']} corners, tightest radius "
        + (
            f"{t['tightest_radius_m']:.1f} m at {t['tightest_at_m']:.0f} m"
            if t["tightest_radius_m"] is not None
            else "none (straight)"
        ),
        "  sectors: " + ", ".join(f"{s['index']} from {s['start_m']:.0f} m" for s in t["sectors"]),
    ]
    for c in summary["corners"]:
        lines.append(
            f"    corner {c['apex_m']:7.0f} m  {c['direction']:5s} R {c['radius_m']:6.1f} m  "
            f"{abs(c['turn_deg']):5.0f} deg"
        )
    lines += [f"  warning: {w}" for w in t["warnings"]]
    if args.out:
        Path(args.out).write_text(curvature_csv(track), encoding="utf-8")
        lines.append(f"resampled κ(s) written to {args.out}")
    sys.stdout.write("\n".join(lines) + "\n")
    return 0


def _summary(result: dict[str, Any], seconds: float) -> str:
    m = result["metrics"]
    lines = [
        f"lap of {result['setup']['name']} on {result['track']['name']} "
        f"({result['track']['length_m']:.0f} m): {result['lap_time_s']:.3f} s "
        f"(computed in {seconds:.1f} s)",
        "  sectors: " + ", ".join(f"{s['index']}: {s['time_s']:.3f} s" for s in result["sectors"]),
        f"  speed {m['min_speed_kph']:.1f} .. {m['max_speed_kph']:.1f} km/h "
        f"(top speed {result['envelope']['top_speed_kph']:.1f}), mean {m['mean_speed_kph']:.1f}; "
        f"time share lateral {100 * m['time_share_lateral']:.0f} %, "
        f"drive {100 * (m['time_share_drive'] + m['time_share_powertrain']):.0f} %, "
        f"brakes {100 * m['time_share_brakes']:.0f} %",
    ]
    if "states" in result:
        lines.append(
            f"  states: {100 * result['states']['converged_share']:.1f} % of the nodes trimmed"
        )
    if "measured" in result:
        c = result["measured"]
        lines.append(
            f"  measured {c['source']}: {c['lap_time_s']:.3f} s; grip factor "
            f"{c['grip_factor']:.3f} gives {c['fitted']['lap_time_s']:.3f} s "
            f"(speed RMS {c['fitted']['rms_speed_error_mps'] * KPH_PER_MPS:.1f} km/h)"
        )
    lines += [f"  warning: {w}" for w in result["warnings"]]
    return "\n".join(lines) + "\n"


def _read_text(path: str) -> str:
    try:
        return Path(path).read_text(encoding="utf-8-sig")
    except OSError as exc:
        raise CliError(f"{path}: cannot read: {exc.strerror or exc}") from exc


def _lap(args: argparse.Namespace) -> int:
    from cornerlab import kinds
    from cornerlab.cli.setup_io import load_context
    from cornerlab.kinds.lap import TrackContext
    from cornerlab.results import to_jsonable
    from cornerlab.track import track_sha256

    # The files are read here, so their errors name the file; the kind reads them again from
    # the text, as a REST job does from the stored track.
    _load_track(args, args.track, _check_mesh(args.mesh_m))
    texts = {}
    track_text = _read_text(args.track)
    texts[track_sha256(track_text)] = track_text
    params: dict[str, Any] = {
        "track_sha256": track_sha256(track_text),
        "track_name": Path(args.track).name,
        "mesh_m": args.mesh_m,
        "closed": not args.open,
        "start_speed_kph": args.start_speed_kph,
        "states": args.states,
    }
    if args.smoothing_m is not None:
        params["smoothing_m"] = args.smoothing_m
    if args.measured:
        from cornerlab.lap_compare import parse_measured_lap
        from cornerlab.track import TrackError

        log = _read_text(args.measured)
        try:
            parse_measured_lap(log, path=args.measured)
        except TrackError as exc:
            raise CliError(str(exc)) from exc
        texts[track_sha256(log)] = log
        params["measured_sha256"] = track_sha256(log)
        params["measured_name"] = Path(args.measured).name
    if args.speeds_kph:
        params["speeds_kph"] = [float(v) for v in parse_list(args.speeds_kph, "--speeds-kph")]
    if args.speed_count is not None:
        params["speed_count"] = args.speed_count
    if args.ax_levels is not None:
        params["ax_levels"] = args.ax_levels
    base = load_context(Path(args.setup))
    bar = _Bar("lap")
    context = TrackContext(
        vehicle=base.vehicle,
        setup=base.setup,
        base_dir=base.base_dir,
        setup_name=base.setup_name,
        setup_sha256=base.setup_sha256,
        progress=bar,
        track_text=texts.__getitem__,
    )
    start = time.perf_counter()
    try:
        result = to_jsonable(kinds.run("lap", context, params))
    except kinds.ParamError as exc:
        raise CliError(_flags(str(exc))) from exc
    finally:
        bar.close()
    seconds = time.perf_counter() - start
    write_json(result, args.out)
    (sys.stdout if args.out else sys.stderr).write(_summary(result, seconds))
    return 0


def _flags(message: str) -> str:
    """A parameter error in the command line's terms (`speeds_kph` -> `--speeds-kph`)."""
    head, _, rest = message.partition(" ")
    flags = {"mesh_m", "start_speed_kph", "smoothing_m", "speeds_kph", "speed_count", "ax_levels"}
    return f"--{head.replace('_', '-')} {rest}" if head in flags else message
