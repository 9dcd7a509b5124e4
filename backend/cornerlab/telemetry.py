"""Measured data over a g-g-V result: import a logged CSV and the driver's usage of the envelope.

A log has one row per sample with the longitudinal and lateral acceleration and the speed. The
columns are found by name (`ax`, `ay`, `speed` and common aliases, case-insensitive) or chosen
explicitly, and their units by a suffix or bracket in the header (`ax_g`, `ay [m/s^2]`,
`speed_kph`, `v (km/h)`) or explicitly; without either, SI (m/s^2, m/s) is assumed and checked
for plausibility, so a log in g or km/h is not silently read as SI.

Usage of a sample is |a| / R(theta, V): its distance from the origin of the (ay, ax) plane over
the envelope's radius in the same direction, the radius interpolated linearly in speed between
the two envelopes around the sample's speed (clamped outside them). 1 means on the envelope.
Samples are binned by the nearest envelope speed for per-speed statistics.
"""

from __future__ import annotations

import csv
import io
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cornerlab.vehicle import GRAVITY

ACCEL_UNITS = {"mps2": 1.0, "g": GRAVITY}
SPEED_UNITS = {"mps": 1.0, "kph": 1.0 / 3.6}
_UNIT_ALIASES = {
    "mps2": "mps2",
    "m/s2": "mps2",
    "m/s^2": "mps2",
    "m/s²": "mps2",
    "ms2": "mps2",
    "ms-2": "mps2",
    "m s-2": "mps2",
    "g": "g",
    "mps": "mps",
    "m/s": "mps",
    "ms": "mps",
    "ms-1": "mps",
    "kph": "kph",
    "kmh": "kph",
    "km/h": "kph",
    "kmph": "kph",
}
_NAMES = {
    "ax": (
        "ax",
        "a_x",
        "accel_x",
        "long_accel",
        "longitudinal_accel",
        "longitudinal_acceleration",
        "g_long",
    ),
    "ay": ("ay", "a_y", "accel_y", "lat_accel", "lateral_accel", "lateral_acceleration", "g_lat"),
    "speed": ("speed", "v", "velocity", "vcar", "ground_speed", "speed_car"),
}
MAX_PLAUSIBLE_G = 6.0
"""Largest acceleration magnitude believable in g; above it the column is m/s^2 [g]."""
MIN_PLAUSIBLE_SI = 3.0
"""Largest |a| below which a log without declared units looks like it is in g [m/s^2]: a car
driven at all reaches 0.3 g, while a log in g rarely exceeds 3."""
MAX_PLAUSIBLE_SPEED = 120.0
"""Largest believable speed in m/s (432 km/h); above it the column is km/h [m/s]."""


class TelemetryError(ValueError):
    """A problem with a logged file; `field` names the column or option."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"{field}: {message}")
        self.field = field
        self.message = message


@dataclass(frozen=True)
class Telemetry:
    """Logged samples in SI."""

    longitudinal_accel: np.ndarray
    """ax [m/s^2]."""
    lateral_accel: np.ndarray
    """ay, positive to the left [m/s^2]."""
    speed: np.ndarray
    """V [m/s]."""
    columns: dict[str, str]
    """The header names used for ax, ay and speed."""
    units: dict[str, str]
    """The unit read for each ("mps2" or "g"; "mps" or "kph")."""
    skipped_rows: int = 0
    """Rows with an empty cell in one of the three columns."""


def _split_header(header: str) -> tuple[str, str | None]:
    """A header as (name, unit) — `ax [g]`, `ax (m/s^2)`, `ax_g`, `speed_kph` — lowercase."""
    h = header.strip().lower()
    m = re.match(r"^(.*?)\s*[\[(]\s*([^\])]+?)\s*[\])]\s*$", h)
    if m:
        unit = _UNIT_ALIASES.get(m.group(2).replace(" ", ""), m.group(2))
        return m.group(1).strip(), unit
    for sep in ("_", " "):
        if sep in h:
            name, tail = h.rsplit(sep, 1)
            if tail in _UNIT_ALIASES:
                return name.strip(), _UNIT_ALIASES[tail]
    return h, None


def _find(headers: list[str], quantity: str, chosen: str | None, option: str) -> int:
    if chosen is not None:
        lowered = [h.strip().lower() for h in headers]
        if chosen.strip().lower() not in lowered:
            raise TelemetryError(
                option, f"no column {chosen!r} in the header ({', '.join(headers)})"
            )
        return lowered.index(chosen.strip().lower())
    for i, h in enumerate(headers):
        if _split_header(h)[0] in _NAMES[quantity]:
            return i
    raise TelemetryError(
        quantity,
        f"no {quantity} column in the header ({', '.join(headers)}); name it one of "
        f"{', '.join(_NAMES[quantity][:3])} (with a unit suffix such as _g or _kph) or choose it",
    )


def _unit(
    header: str, chosen: str | None, allowed: dict[str, float], option: str
) -> tuple[str, bool]:
    """The column's unit and whether it was declared (header or option)."""
    declared = _split_header(header)[1]
    if declared is not None and declared not in allowed:
        raise TelemetryError(header, f"unit {declared!r} is not one of {', '.join(allowed)}")
    if chosen is not None:
        if chosen not in allowed:
            raise TelemetryError(option, f"must be one of {', '.join(allowed)} (got {chosen!r})")
        if declared is not None and declared != chosen:
            raise TelemetryError(option, f"{chosen} contradicts the header {header!r} ({declared})")
        return chosen, True
    if declared is not None:
        return declared, True
    return next(iter(allowed)), False


def read_telemetry(
    source: str | Path,
    *,
    ax_column: str | None = None,
    ay_column: str | None = None,
    speed_column: str | None = None,
    accel_unit: str | None = None,
    speed_unit: str | None = None,
) -> Telemetry:
    """Read a logged CSV (a path, or the text itself when it contains a newline).

    Parameters
    ----------
    source : CSV path or text. Delimiter `,`, `;` or tab; lines starting with `#` are comments.
    ax_column, ay_column, speed_column : Header names to use instead of the detected ones.
    accel_unit : "mps2" or "g" for both accelerations, when the header does not say.
    speed_unit : "mps" or "kph", when the header does not say.

    Raises
    ------
    TelemetryError naming the column or option: empty file, missing column, non-numeric cell,
    unknown or contradictory unit, or values implausible for their unit.
    """
    if isinstance(source, Path) or "\n" not in source:
        path = Path(source)
        try:
            text = path.read_text(encoding="utf-8-sig")
        except OSError as exc:
            raise TelemetryError("telemetry", f"cannot read {path}: {exc.strerror or exc}") from exc
    else:
        text = source
    return parse_telemetry(
        text,
        ax_column=ax_column,
        ay_column=ay_column,
        speed_column=speed_column,
        accel_unit=accel_unit,
        speed_unit=speed_unit,
    )


def parse_telemetry(
    text: str,
    *,
    ax_column: str | None = None,
    ay_column: str | None = None,
    speed_column: str | None = None,
    accel_unit: str | None = None,
    speed_unit: str | None = None,
) -> Telemetry:
    """Read the text of a logged CSV (never a path: text from a request stays text); the
    arguments and errors are `read_telemetry`'s."""
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise TelemetryError("telemetry", "the file is empty (no header, no rows)")
    try:
        dialect: Any = csv.Sniffer().sniff(lines[0], delimiters=",;\t")
    except csv.Error:
        dialect = csv.excel
    rows = list(csv.reader(io.StringIO("\n".join(lines)), dialect))
    headers = [h.strip() for h in rows[0]]
    data = rows[1:]
    if not data:
        raise TelemetryError("telemetry", "the file has a header but no data rows")
    idx = {
        "ax": _find(headers, "ax", ax_column, "ax_column"),
        "ay": _find(headers, "ay", ay_column, "ay_column"),
        "speed": _find(headers, "speed", speed_column, "speed_column"),
    }
    values: dict[str, list[float]] = {k: [] for k in idx}
    skipped = 0
    for n, row in enumerate(data, start=2):
        cells = {k: row[i].strip() if i < len(row) else "" for k, i in idx.items()}
        if any(c == "" for c in cells.values()):
            skipped += 1
            continue
        for k, cell in cells.items():
            try:
                value = float(cell)
            except ValueError:
                raise TelemetryError(
                    headers[idx[k]], f"row {n}: {cell!r} is not a number"
                ) from None
            if not np.isfinite(value):
                raise TelemetryError(headers[idx[k]], f"row {n}: {cell!r} is not finite")
            values[k].append(value)
    if not values["ax"]:
        raise TelemetryError("telemetry", "no row has all of ax, ay and speed")

    units: dict[str, str] = {}
    declared: dict[str, bool] = {}
    for k in ("ax", "ay"):
        units[k], declared[k] = _unit(headers[idx[k]], accel_unit, ACCEL_UNITS, "accel_unit")
    units["speed"], declared["speed"] = _unit(
        headers[idx["speed"]], speed_unit, SPEED_UNITS, "speed_unit"
    )
    raw = {k: np.array(v) for k, v in values.items()}
    for k in ("ax", "ay"):
        peak = float(np.max(np.abs(raw[k])))
        if units[k] == "g" and peak > MAX_PLAUSIBLE_G:
            raise TelemetryError(
                headers[idx[k]],
                f"values up to {peak:g} are not plausible in g "
                f"(> {MAX_PLAUSIBLE_G:g} g): the column looks like m/s^2",
            )
    if not (declared["ax"] or declared["ay"]):
        peak = float(np.max(np.hypot(raw["ax"], raw["ay"])))
        if peak < MIN_PLAUSIBLE_SI:
            raise TelemetryError(
                "accel_unit",
                f"no unit given and |a| stays below {peak:.3g}: that looks like g, not m/s^2; "
                "name the columns ax_g/ay_g (or ax_mps2/ay_mps2) or choose the unit",
            )
    if np.any(raw["speed"] < 0):
        raise TelemetryError(headers[idx["speed"]], "speed must be >= 0")
    speed = raw["speed"] * SPEED_UNITS[units["speed"]]
    if units["speed"] == "mps" and float(np.max(speed)) > MAX_PLAUSIBLE_SPEED:
        raise TelemetryError(
            headers[idx["speed"]],
            f"values up to {np.max(speed):g} m/s are not "
            "plausible: the column looks like km/h (name it speed_kph)",
        )
    return Telemetry(
        longitudinal_accel=raw["ax"] * ACCEL_UNITS[units["ax"]],
        lateral_accel=raw["ay"] * ACCEL_UNITS[units["ay"]],
        speed=speed,
        columns={k: headers[i] for k, i in idx.items()},
        units=units,
        skipped_rows=skipped,
    )


def ray_radius(ay: np.ndarray, ax: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """Distance from the origin to a closed polygon along directions theta [same unit].

    Parameters
    ----------
    ay, ax : Polygon vertices (n,), closed implicitly; NaN vertices are dropped.
    theta : Directions atan2(ax, ay) (m,) [rad].

    Returns
    -------
    The farthest crossing per direction (m,), NaN where the ray meets no edge.
    """
    ok = np.isfinite(ay) & np.isfinite(ax)
    px, py = np.asarray(ay, float)[ok], np.asarray(ax, float)[ok]
    th = np.atleast_1d(np.asarray(theta, dtype=float))
    if px.size < 3:
        return np.full(th.shape, np.nan)
    ex, ey = np.roll(px, -1) - px, np.roll(py, -1) - py
    dx, dy = np.cos(th)[:, None], np.sin(th)[:, None]
    # t d = p + s e, solved for the ray length t and the position s on the edge.
    det = ex[None, :] * dy - ey[None, :] * dx
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (ex[None, :] * py[None, :] - ey[None, :] * px[None, :]) / det
        s = (dx * py[None, :] - dy * px[None, :]) / det
    hit = (np.abs(det) > 1e-12) & (t > 0) & (s >= -1e-9) & (s <= 1 + 1e-9)
    best = np.where(hit, t, -np.inf).max(axis=1)
    return np.where(np.isfinite(best), best, np.nan)


@dataclass(frozen=True)
class Usage:
    """Driver usage of the envelope per sample and its statistics."""

    usage: np.ndarray
    """|a| / R(theta, V) per sample [-] (NaN where the envelope has no radius there)."""
    speed_bin: np.ndarray
    """Index of the nearest envelope speed per sample."""
    bin_speeds: np.ndarray
    """Envelope speeds, sorted [m/s]."""
    outside_speed_range: int
    """Samples slower or faster than every envelope (their radius is the end envelope's)."""

    def statistics(self, mask: np.ndarray | None = None) -> dict[str, Any]:
        u = self.usage if mask is None else self.usage[mask]
        valid = u[np.isfinite(u)]
        if valid.size == 0:
            return {
                "samples": int(u.size),
                "valid": 0,
                "median_usage": None,
                "p95_usage": None,
                "mean_usage": None,
                "max_usage": None,
                "above_envelope_share": None,
            }
        return {
            "samples": int(u.size),
            "valid": int(valid.size),
            "median_usage": float(np.median(valid)),
            "p95_usage": float(np.percentile(valid, 95.0)),
            "mean_usage": float(np.mean(valid)),
            "max_usage": float(np.max(valid)),
            "above_envelope_share": float(np.mean(valid > 1.0)),
        }


def envelope_usage(envelopes: Sequence[dict[str, Any]], telemetry: Telemetry) -> Usage:
    """Usage of the g-g envelopes (result JSON items: speed_mps, ax_mps2, ay_mps2) per sample."""
    if not envelopes:
        raise TelemetryError("envelopes", "the g-g result has no envelopes")
    env = sorted(envelopes, key=lambda e: float(e["speed_mps"]))
    speeds = np.array([float(e["speed_mps"]) for e in env])
    ax, ay, v = telemetry.longitudinal_accel, telemetry.lateral_accel, telemetry.speed
    theta = np.arctan2(ax, ay)
    magnitude = np.hypot(ax, ay)

    def floats(values: Sequence[Any]) -> np.ndarray:
        return np.array([np.nan if x is None else float(x) for x in values])

    radii = np.stack([ray_radius(floats(e["ay_mps2"]), floats(e["ax_mps2"]), theta) for e in env])
    if speeds.size == 1:
        radius = radii[0]
        nearest = np.zeros(v.size, dtype=int)
    else:
        upper = np.clip(np.searchsorted(speeds, v), 1, speeds.size - 1)
        lower = upper - 1
        w = np.clip((v - speeds[lower]) / (speeds[upper] - speeds[lower]), 0.0, 1.0)
        cols = np.arange(v.size)
        r0, r1 = radii[lower, cols], radii[upper, cols]
        radius = np.where(
            np.isfinite(r0) & np.isfinite(r1),
            (1 - w) * r0 + w * r1,
            np.where(np.isfinite(r0), r0, r1),
        )
        nearest = np.argmin(np.abs(v[:, None] - speeds[None, :]), axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        usage = np.where(radius > 0, magnitude / radius, np.nan)
    outside = int(np.count_nonzero((v < speeds[0]) | (v > speeds[-1])))
    return Usage(usage=usage, speed_bin=nearest, bin_speeds=speeds, outside_speed_range=outside)


def usage_json(telemetry: Telemetry, usage: Usage, *, source: str = "") -> dict[str, Any]:
    """The `telemetry` block added to a g-g result."""
    bins = []
    for k, speed in enumerate(usage.bin_speeds):
        stats = usage.statistics(usage.speed_bin == k)
        bins.append({"speed_mps": float(speed), **stats})
    return {
        "source": source,
        "columns": telemetry.columns,
        "units": telemetry.units,
        "skipped_rows": telemetry.skipped_rows,
        **usage.statistics(),
        "outside_speed_range": usage.outside_speed_range,
        "bins": bins,
        "data": {
            "ax_mps2": telemetry.longitudinal_accel,
            "ay_mps2": telemetry.lateral_accel,
            "speed_mps": telemetry.speed,
        },
        "usage": usage.usage,
        "speed_bin": usage.speed_bin,
    }
