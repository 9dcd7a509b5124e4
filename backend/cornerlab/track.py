"""A path of known curvature for the lap (SPEC §8): read, smooth, resample, check.

Three CSV forms, `#` comment lines allowed, delimiter `,`, `;` or tab:

1. **Curvature**: `distance_m,curvature_1pm[,sector]`. κ is taken piecewise linear between rows;
   a closed track's last row is the finish line (s = L, where the lap closes).
2. **Centreline or racing line** (the public TUMFTM racetrack database layout):
   `x_m,y_m[,w_tr_right_m,w_tr_left_m]`, the header possibly as the last comment line. A
   parametric cubic spline through the points (`scipy.interpolate.splprep`, chord-length
   parameter, periodic when closed) gives κ = (x'y'' − y'x'') / |r'|³ every 0.5 m of its arc
   length.
3. **Logged lap**: distance (or time) with speed and lateral acceleration (or yaw rate), units
   in the header as the telemetry import reads them (`speed_kph`, `ay [g]`, `yaw_rate_degps`,
   `time_ms`, ...). κ = a_y / V² (or r / V) where V ≥ 5 m/s, interpolated across slower
   samples. The file is also the measured lap.

Smoothing (forms 2 and 3): κ(s) is convolved with a Gaussian of `smoothing_length_m` (default
5 m) standard deviation in distance, wrapped around a closed track. Smoothing κ rather than the
points keeps a constant radius exactly (smoothing positions would tighten every arc by σ²/2R)
and removes the point-to-point noise that a second derivative amplifies; a corner is blurred
over a few σ only. Curvature files are taken as given.

Every form is resampled on a uniform mesh of at most `mesh_m` (default 2 m): N segments of
L / N, N + 1 nodes from s = 0 to s = L (for a closed track node N is node 0 again). A node's κ is
the mean curvature of its cell [s − Δs/2, s + Δs/2] (the heading change over the cell divided by
its length), so the mesh keeps the heading of every corner whatever its spacing.

Bad input raises TrackError naming the file, the line and the column.
"""

from __future__ import annotations

import csv
import hashlib
import io
import math
import re
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike

from cornerlab.telemetry import (
    ACCEL_UNITS,
    MAX_PLAUSIBLE_SPEED,
    MIN_PLAUSIBLE_SI,
    SPEED_UNITS,
)
from cornerlab.units import DEG_PER_RAD, RAD_PER_DEG

TrackForm = Literal["curvature", "centreline", "logged"]

MAX_CURVATURE = 1.0 / 3.0
"""Largest |κ| accepted [1/m] (a 3 m radius: tighter than any car's steering lock)."""
MIN_POINTS: dict[str, int] = {"curvature": 2, "centreline": 5, "logged": 10}
"""Fewest data rows per form (a cubic spline needs more than four points)."""
DEFAULT_MESH_M = 2.0
"""Default largest mesh spacing [m]."""
MIN_MESH_M, MAX_MESH_M = 0.1, 50.0
"""Bounds of the mesh spacing [m]."""
SPLINE_SAMPLE_M = 0.5
"""Arc-length spacing at which the centreline spline's curvature is sampled [m]."""
CLOSURE_FACTOR = 3.0
"""A closed centreline's last point may lie at most this many median point spacings from its
first (the TUMFTM files do not repeat the first point)."""
DEFAULT_SMOOTHING_LENGTH_M = 5.0
"""Standard deviation of the Gaussian that smooths κ(s) of a centreline or a logged lap [m]."""
LOG_MIN_SPEED = 5.0
"""Slowest logged sample whose a_y / V² is trusted [m/s]."""
CORNER_CURVATURE = 1.0 / 1000.0
"""A corner is a run of one sign with |κ| above this [1/m] ..."""
CORNER_MIN_TURN = 15.0 * RAD_PER_DEG
"""... that turns the car by at least this [rad]."""
CLOSED_TURN_TOLERANCE = 10.0 * RAD_PER_DEG
"""A closed track whose heading change differs from ±360° by more than this gets a warning."""

_NAMES: dict[str, tuple[str, ...]] = {
    "distance": ("distance", "dist", "s", "lap_distance", "distance_along"),
    "time": ("time", "t", "timestamp", "lap_time", "elapsed_time"),
    "speed": ("speed", "v", "velocity", "vcar", "ground_speed", "speed_car"),
    "ay": ("ay", "a_y", "accel_y", "lat_accel", "lateral_accel", "lateral_acceleration", "g_lat"),
    "yaw_rate": ("yaw_rate", "yawrate", "r", "gyro_z", "yaw_velocity"),
}
"""Column names (case-insensitive, unit suffix removed) of a logged lap; speed and a_y as the
telemetry import (`cornerlab.telemetry`) names them."""
_UNITS: dict[str, dict[str, float]] = {
    "distance": {"m": 1.0, "km": 1000.0},
    "time": {"s": 1.0, "ms": 1.0e-3},
    "speed": SPEED_UNITS,
    "ay": ACCEL_UNITS,
    "yaw_rate": {"radps": 1.0, "degps": RAD_PER_DEG},
}
"""Unit factors to SI per quantity; the first is assumed when the header gives none."""
_UNIT_ALIASES = {
    "m": "m",
    "km": "km",
    "s": "s",
    "sec": "s",
    "ms": "ms",
    "mps": "mps",
    "m/s": "mps",
    "ms-1": "mps",
    "kph": "kph",
    "kmh": "kph",
    "km/h": "kph",
    "kmph": "kph",
    "mps2": "mps2",
    "m/s2": "mps2",
    "m/s^2": "mps2",
    "m/s²": "mps2",
    "ms2": "mps2",
    "ms-2": "mps2",
    "g": "g",
    "radps": "radps",
    "rad/s": "radps",
    "rads": "radps",
    "degps": "degps",
    "deg/s": "degps",
    "degs": "degps",
}
"""Header unit spellings (the telemetry import's for speed and acceleration)."""


class TrackError(ValueError):
    """A problem with a track file: `path`, `line` (1-based, None for the whole file), `column`."""

    def __init__(
        self, path: str, message: str, *, line: int | None = None, column: str | None = None
    ) -> None:
        where = path if line is None else f"{path}:{line}"
        what = f"column {column}: " if column else ""
        super().__init__(f"{where}: {what}{message}")
        self.path = path
        self.line = line
        self.column = column
        self.message = message


@dataclass(frozen=True)
class MeasuredLap:
    """A logged lap's speed trace against distance (SI)."""

    distance: np.ndarray
    """Distance from the first sample [m]."""
    speed: np.ndarray
    """V [m/s]."""
    time: np.ndarray | None
    """Time from the first sample [s] (None when the log has no time column)."""
    source: str
    """File name."""


@dataclass(frozen=True)
class Track:
    """A resampled path: N + 1 nodes from s = 0 to s = L."""

    name: str
    form: TrackForm
    closed: bool
    distance: np.ndarray
    """Node distances s [m], uniform, 0 .. L."""
    curvature: np.ndarray
    """κ at the nodes (cell means), positive in a left turn [1/m]."""
    sector: np.ndarray
    """Sector number of each node, starting at 1."""
    x: np.ndarray
    """Path x at the nodes [m]."""
    y: np.ndarray
    """Path y at the nodes [m]."""
    sha256: str = ""
    """sha256 of the file text ("" for a track built in code)."""
    source_points: int = 0
    """Data rows of the file."""
    measured: MeasuredLap | None = None
    """The logged lap itself (logged form only)."""
    warnings: tuple[str, ...] = field(default=())

    @property
    def length(self) -> float:
        """Path length L [m]."""
        return float(self.distance[-1])

    @property
    def mesh(self) -> float:
        """Node spacing Δs [m]."""
        return float(self.distance[1] - self.distance[0])

    @property
    def turn(self) -> float:
        """Heading change over the path [rad] (±2π for a simple closed circuit)."""
        return float(np.sum(_segment_turns(self.distance, self.curvature)))

    def mirrored(self) -> Track:
        """The same path with left and right swapped (κ → −κ, y → −y)."""
        return replace(
            self, name=f"{self.name} (mirrored)", curvature=-self.curvature, y=-self.y, sha256=""
        )


def track_sha256(text: str) -> str:
    """Content address of a track file's text (UTF-8)."""
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _segment_turns(distance: np.ndarray, curvature: np.ndarray) -> np.ndarray:
    return 0.5 * (curvature[1:] + curvature[:-1]) * np.diff(distance)


# -- resampling -----------------------------------------------------------------------------------
def _heading(
    s: np.ndarray, kappa: np.ndarray, at: np.ndarray, closed: bool, length: float
) -> np.ndarray:
    """Θ(at) = ∫_0^at κ ds of the piecewise-linear κ(s) given at s (s[0] = 0, s[-1] = L);
    a closed path continues periodically (Θ(at + L) = Θ(at) + Θ(L))."""
    cum = np.concatenate([[0.0], np.cumsum(_segment_turns(s, kappa))])
    total = cum[-1]
    at = np.asarray(at, dtype=float)
    laps = np.floor(at / length) if closed else np.zeros_like(at)
    local = at - laps * length if closed else np.clip(at, 0.0, length)
    i = np.clip(np.searchsorted(s, local, side="right") - 1, 0, s.size - 2)
    h = local - s[i]
    ds = s[i + 1] - s[i]
    slope = (kappa[i + 1] - kappa[i]) / ds
    return laps * total + cum[i] + kappa[i] * h + 0.5 * slope * h**2


def _mesh_count(length: float, mesh_m: float) -> int:
    return max(2, math.ceil(length / mesh_m - 1e-9))


def resample(
    distance: ArrayLike,
    curvature: ArrayLike,
    *,
    closed: bool,
    mesh_m: float = DEFAULT_MESH_M,
    sector: ArrayLike | None = None,
    name: str = "track",
    form: TrackForm = "curvature",
    xy: tuple[np.ndarray, np.ndarray] | None = None,
) -> Track:
    """A Track on a uniform mesh from a κ(s) profile (piecewise linear between its points).

    Parameters
    ----------
    distance : Increasing distances of the profile [m]; shifted to start at 0.
    curvature : κ at those distances [1/m].
    closed : A circuit (the profile's last point is the finish line, where it closes).
    mesh_m : Largest node spacing [m].
    sector : Sector number per profile point (starting at 1); default equal thirds by distance.
    xy : The path's own coordinates at the profile points [m]; default integrated from κ.
    """
    s = np.asarray(distance, dtype=float) - float(np.asarray(distance, dtype=float)[0])
    k = np.asarray(curvature, dtype=float)
    if not (MIN_MESH_M <= mesh_m <= MAX_MESH_M):
        raise ValueError(f"mesh_m must be within [{MIN_MESH_M:g}, {MAX_MESH_M:g}] m")
    length = float(s[-1])
    n = _mesh_count(length, mesh_m)
    nodes = np.linspace(0.0, length, n + 1)
    h = length / n
    lo, hi = nodes - 0.5 * h, nodes + 0.5 * h
    if not closed:
        lo, hi = np.clip(lo, 0.0, length), np.clip(hi, 0.0, length)
    kappa = (_heading(s, k, hi, closed, length) - _heading(s, k, lo, closed, length)) / (hi - lo)
    if closed:
        kappa[-1] = kappa[0]
    if sector is None:
        sec = np.minimum(3, 1 + np.floor(3.0 * nodes / length).astype(int))
        sec[-1] = 3
    else:
        src = np.asarray(sector, dtype=int)
        # A node on a sector's first row (to rounding) belongs to that sector.
        near = nodes + 1e-9 * length
        idx = np.clip(np.searchsorted(s, near, side="right") - 1, 0, s.size - 1)
        sec = src[idx]
    if closed:
        sec[-1] = sec[-2]
    if xy is None:
        theta = _heading(s, k, nodes, closed, length)
        # Heading at the nodes from the exact profile, positions by the trapezoidal rule.
        c, si = np.cos(theta), np.sin(theta)
        x = np.concatenate([[0.0], np.cumsum(0.5 * (c[1:] + c[:-1]) * h)])
        y = np.concatenate([[0.0], np.cumsum(0.5 * (si[1:] + si[:-1]) * h)])
    else:
        x = np.interp(nodes, s, xy[0])
        y = np.interp(nodes, s, xy[1])
        if closed:
            x[-1], y[-1] = x[0], y[0]
    return Track(
        name=name,
        form=form,
        closed=closed,
        distance=nodes,
        curvature=kappa,
        sector=sec,
        x=x,
        y=y,
    )


def track_from_curvature(
    distance: ArrayLike,
    curvature: ArrayLike,
    *,
    closed: bool,
    mesh_m: float = DEFAULT_MESH_M,
    sector: ArrayLike | None = None,
    name: str = "track",
) -> Track:
    """A Track from a κ(s) profile built in code (checked like a curvature file)."""
    s = np.asarray(distance, dtype=float)
    k = np.asarray(curvature, dtype=float)
    rows = list(range(1, s.size + 1))
    _check_profile(name, s, k, rows, "distance_m", "curvature_1pm", "curvature")
    return resample(s, k, closed=closed, mesh_m=mesh_m, sector=sector, name=name)


def _check_profile(
    path: str,
    s: np.ndarray,
    k: np.ndarray,
    lines: list[int],
    s_column: str,
    k_column: str,
    form: str,
) -> None:
    if s.size < MIN_POINTS[form]:
        raise TrackError(
            path,
            f"{s.size} data rows: a {form} track needs at least {MIN_POINTS[form]}",
            line=lines[-1] if lines else None,
        )
    for values, column in ((s, s_column), (k, k_column)):
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            i = int(bad[0])
            raise TrackError(
                path, f"{values[i]!r} is not a finite number", line=lines[i], column=column
            )
    steps = np.diff(s)
    bad = np.flatnonzero(steps <= 0)
    if bad.size:
        i = int(bad[0]) + 1
        raise TrackError(
            path,
            f"{s[i]:g} does not increase (previous {s[i - 1]:g} on line {lines[i - 1]})",
            line=lines[i],
            column=s_column,
        )
    _check_curvature(path, k, lines, k_column)


def _check_curvature(path: str, k: np.ndarray, lines: list[int], column: str) -> None:
    bad = np.flatnonzero(np.abs(k) > MAX_CURVATURE)
    if bad.size:
        i = int(bad[np.argmax(np.abs(k[bad]))])
        raise TrackError(
            path,
            f"|κ| = {abs(k[i]):.4g} 1/m exceeds {MAX_CURVATURE:.4g} 1/m "
            f"(a radius of {1 / abs(k[i]):.3g} m, below {1 / MAX_CURVATURE:g} m)",
            line=lines[i],
            column=column,
        )


# -- CSV reading ----------------------------------------------------------------------------------
@dataclass
class _Table:
    path: str
    header: list[str]
    header_line: int
    rows: list[list[str]]
    lines: list[int]

    def column(self, name: str) -> int:
        return [h.lower() for h in self.header].index(name)

    def numbers(self, index: int) -> np.ndarray:
        out = np.empty(len(self.rows))
        for n, (row, line) in enumerate(zip(self.rows, self.lines, strict=True)):
            cell = row[index].strip() if index < len(row) else ""
            try:
                value = float(cell)
            except ValueError:
                raise TrackError(
                    self.path,
                    f"{cell!r} is not a number" if cell else "empty cell",
                    line=line,
                    column=self.header[index],
                ) from None
            if not math.isfinite(value):
                raise TrackError(
                    self.path,
                    f"{cell!r} is not a finite number",
                    line=line,
                    column=self.header[index],
                )
            out[n] = value
        return out


def _is_number(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


def read_table(text: str, path: str) -> _Table:
    numbered = [(n, ln) for n, ln in enumerate(text.splitlines(), start=1) if ln.strip()]
    data = [(n, ln) for n, ln in numbered if not ln.lstrip().startswith("#")]
    if not data:
        raise TrackError(path, "the file is empty (no header, no rows)")
    try:
        dialect: Any = csv.Sniffer().sniff(data[0][1], delimiters=",;\t")
    except csv.Error:
        dialect = csv.excel

    def cells(line: str) -> list[str]:
        return [c.strip() for c in next(csv.reader(io.StringIO(line), dialect))]

    first = cells(data[0][1])
    if all(_is_number(c) for c in first if c):
        # The TUMFTM files carry their header as the last comment line before the data.
        comments = [(n, ln) for n, ln in numbered if n < data[0][0] and ln.lstrip()[0] == "#"]
        if not comments:
            raise TrackError(path, "no header line (column names) before the data", line=1)
        header_line, line = comments[-1]
        header = cells(line.lstrip()[1:])
        rows = data
    else:
        header_line, header = data[0][0], first
        rows = data[1:]
    return _Table(
        path=path,
        header=header,
        header_line=header_line,
        rows=[cells(ln) for _, ln in rows],
        lines=[n for n, _ in rows],
    )


def _split_header(header: str) -> tuple[str, str | None]:
    """A header as (name, unit): `speed [km/h]`, `ay (g)`, `time_ms`, lowercase."""
    h = header.strip().lower()
    m = re.match(r"^(.*?)\s*[\[(]\s*([^\])]+?)\s*[\])]\s*$", h)
    if m:
        unit = m.group(2).replace(" ", "")
        return m.group(1).strip(), _UNIT_ALIASES.get(unit, unit)
    for sep in ("_", " "):
        if sep in h:
            name, tail = h.rsplit(sep, 1)
            if tail in _UNIT_ALIASES:
                return name.strip(), _UNIT_ALIASES[tail]
    return h, None


def _smooth(values: np.ndarray, sigma_samples: float, closed: bool) -> np.ndarray:
    """Gaussian smoothing of uniformly sampled values (σ in samples; wrapped when closed)."""
    from scipy.ndimage import gaussian_filter1d

    if sigma_samples <= 0:
        return values
    if closed:
        # The last sample is the first again: filter one period, then close it.
        out = gaussian_filter1d(values[:-1], sigma_samples, mode="wrap")
        return np.append(out, out[0])
    return np.asarray(gaussian_filter1d(values, sigma_samples, mode="nearest"))


def logged_column(table: _Table, quantity: str) -> tuple[int, float, bool] | None:
    """(column index, factor to SI, unit declared) of a logged quantity, or None."""
    for i, h in enumerate(table.header):
        name, unit = _split_header(h)
        if name not in _NAMES[quantity]:
            continue
        units = _UNITS[quantity]
        if unit is None:
            return i, next(iter(units.values())), False
        if unit not in units:
            raise TrackError(
                table.path,
                f"unit {unit!r} is not one of {', '.join(units)}",
                line=table.header_line,
                column=h,
            )
        return i, units[unit], True
    return None


# -- the three forms ------------------------------------------------------------------------------
def _curvature_form(table: _Table, closed: bool, mesh_m: float, name: str) -> Track:
    s = table.numbers(table.column("distance_m"))
    k = table.numbers(table.column("curvature_1pm"))
    _check_profile(table.path, s, k, table.lines, "distance_m", "curvature_1pm", "curvature")
    sector = None
    if "sector" in [h.lower() for h in table.header]:
        col = table.column("sector")
        raw = table.numbers(col)
        for n, (value, line) in enumerate(zip(raw, table.lines, strict=True)):
            previous = raw[n - 1] if n else 1.0
            if value != round(value) or (n == 0 and value != 1) or not 0 <= value - previous <= 1:
                raise TrackError(
                    table.path,
                    f"{value:g} is not a sector number (integers from 1, each the previous or "
                    "one more)",
                    line=line,
                    column=table.header[col],
                )
        sector = raw.astype(int)
    return resample(s, k, closed=closed, mesh_m=mesh_m, sector=sector, name=name)


def _centreline_form(
    table: _Table, closed: bool, mesh_m: float, name: str, smoothing_length_m: float
) -> Track:
    from scipy.interpolate import splev, splprep

    x = table.numbers(table.column("x_m"))
    y = table.numbers(table.column("y_m"))
    lines = list(table.lines)
    column = "x_m,y_m"
    if x.size < MIN_POINTS["centreline"]:
        raise TrackError(
            table.path,
            f"{x.size} data rows: a centreline needs at least {MIN_POINTS['centreline']}",
            line=lines[-1] if lines else None,
        )
    step = np.hypot(np.diff(x), np.diff(y))
    bad = np.flatnonzero(step == 0)
    if bad.size:
        i = int(bad[0]) + 1
        raise TrackError(
            table.path,
            f"the point repeats the previous one (line {lines[i - 1]})",
            line=lines[i],
            column=column,
        )
    spacing = float(np.median(step))
    gap = float(np.hypot(x[-1] - x[0], y[-1] - y[0]))
    if closed:
        if gap <= 1e-6 * spacing:  # the first point repeated at the end
            x, y, lines = x[:-1], y[:-1], lines[:-1]
            gap = float(np.hypot(x[-1] - x[0], y[-1] - y[0]))
        if gap > CLOSURE_FACTOR * spacing:
            raise TrackError(
                table.path,
                f"the centreline does not close: its last point is {gap:.1f} m from the first "
                f"(line {lines[0]}), more than {CLOSURE_FACTOR:g} point spacings "
                f"({CLOSURE_FACTOR * spacing:.1f} m); give --open (closed = false) for an "
                "open path",
                line=lines[-1],
                column=column,
            )
        px, py = np.append(x, x[0]), np.append(y, y[0])
    else:
        px, py = x, y
    chord = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(px), np.diff(py)))])
    tck, _ = splprep([px, py], u=chord, k=3, s=0.0, per=1 if closed else 0, quiet=2)
    # Arc length of the spline on a fine parameter grid, then samples uniform in arc length.
    dense = np.linspace(chord[0], chord[-1], max(2000, 20 * px.size))
    dx, dy = splev(dense, tck, der=1)
    speed = np.hypot(dx, dy)
    arc = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(dense))])
    length = float(arc[-1])
    count = max(MIN_POINTS["curvature"], math.ceil(length / SPLINE_SAMPLE_M))
    s = np.linspace(0.0, length, count + 1)
    u = np.interp(s, arc, dense)
    sx, sy = splev(u, tck)
    d1x, d1y = splev(u, tck, der=1)
    d2x, d2y = splev(u, tck, der=2)
    raw = (d1x * d2y - d1y * d2x) / np.hypot(d1x, d1y) ** 3
    kappa = _smooth(raw, smoothing_length_m / (s[1] - s[0]), closed)
    # Each sample's source line: the nearest input point by chord parameter.
    nearest = np.clip(np.searchsorted(chord, u), 0, len(lines) - 1)
    _check_curvature(table.path, kappa, [lines[i] for i in nearest], column)
    return resample(
        s,
        kappa,
        closed=closed,
        mesh_m=mesh_m,
        name=name,
        form="centreline",
        xy=(np.asarray(sx) - sx[0], np.asarray(sy) - sy[0]),
    )


def _logged_form(
    table: _Table, closed: bool, mesh_m: float, name: str, smoothing_length_m: float
) -> Track:
    speed_col = logged_column(table, "speed")
    lateral = logged_column(table, "ay")
    yaw = logged_column(table, "yaw_rate")
    dist = logged_column(table, "distance")
    time_col = logged_column(table, "time")
    has_distance = dist is not None or time_col is not None
    if speed_col is None or (lateral is None and yaw is None) or not has_distance:
        raise TrackError(
            table.path,
            f"the header ({', '.join(table.header)}) names no track form: give "
            "distance_m,curvature_1pm (curvature), x_m,y_m (centreline) or a logged lap "
            "(distance or time, speed, ay or yaw rate)",
            line=table.header_line,
        )
    lines = table.lines
    if len(lines) < MIN_POINTS["logged"]:
        raise TrackError(
            table.path,
            f"{len(lines)} data rows: a logged lap needs at least {MIN_POINTS['logged']}",
            line=lines[-1] if lines else None,
        )
    i, factor, declared = speed_col
    v_raw = table.numbers(i)
    v = v_raw * factor
    if np.any(v < 0):
        n = int(np.argmax(v < 0))
        raise TrackError(table.path, "speed must be >= 0", line=lines[n], column=table.header[i])
    if not declared and float(np.max(v)) > MAX_PLAUSIBLE_SPEED:
        raise TrackError(
            table.path,
            f"values up to {np.max(v):g} m/s are not plausible: the column looks like km/h "
            "(name it speed_kph)",
            line=table.header_line,
            column=table.header[i],
        )
    if dist is not None:
        j, f, _ = dist
        s = table.numbers(j) * f
        s_column = table.header[j]
    else:
        assert time_col is not None
        j, f, _ = time_col
        t = table.numbers(j) * f
        bad = np.flatnonzero(np.diff(t) <= 0)
        if bad.size:
            n = int(bad[0]) + 1
            raise TrackError(
                table.path,
                f"{t[n] / f:g} does not increase (previous {t[n - 1] / f:g} on line "
                f"{lines[n - 1]})",
                line=lines[n],
                column=table.header[j],
            )
        s = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))])
        s_column = table.header[j]
    bad = np.flatnonzero(np.diff(s) <= 0)
    if bad.size:
        n = int(bad[0]) + 1
        raise TrackError(
            table.path,
            f"distance does not increase at line {lines[n]} "
            f"({s[n]:g} m after {s[n - 1]:g} m on line {lines[n - 1]})",
            line=lines[n],
            column=s_column,
        )
    if lateral is not None:
        k_idx, f, declared = lateral
        ay = table.numbers(k_idx) * f
        if not declared and float(np.max(np.abs(ay))) < MIN_PLAUSIBLE_SI:
            raise TrackError(
                table.path,
                f"no unit given and |ay| stays below {np.max(np.abs(ay)):.3g}: that looks like "
                "g, not m/s^2; name the column ay_g (or ay_mps2)",
                line=table.header_line,
                column=table.header[k_idx],
            )
        with np.errstate(divide="ignore", invalid="ignore"):
            raw_kappa = ay / v**2
    else:
        assert yaw is not None
        k_idx, f, _ = yaw
        with np.errstate(divide="ignore", invalid="ignore"):
            raw_kappa = table.numbers(k_idx) * f / v
    k_column = table.header[k_idx]
    trusted = v >= LOG_MIN_SPEED
    if np.count_nonzero(trusted) < 2:
        raise TrackError(
            table.path,
            f"fewer than two samples at {LOG_MIN_SPEED:g} m/s or more: no curvature",
            column=table.header[i],
        )
    kappa = np.interp(s, s[trusted], raw_kappa[trusted])
    # Smooth on a uniform grid in distance (the samples are uniform in time).
    grid = np.linspace(s[0], s[-1], max(MIN_POINTS["logged"], math.ceil((s[-1] - s[0]) / 0.5)))
    on_grid = np.interp(grid, s, kappa)
    smooth = _smooth(on_grid, smoothing_length_m / (grid[1] - grid[0]), closed)
    nearest = np.clip(np.searchsorted(s, grid), 0, len(lines) - 1)
    _check_curvature(table.path, smooth, [lines[n] for n in nearest], k_column)
    track = resample(grid, smooth, closed=closed, mesh_m=mesh_m, name=name, form="logged")
    t_col = None
    if time_col is not None:
        j, f, _ = time_col
        t_col = table.numbers(j) * f
        t_col = t_col - t_col[0]
    measured = MeasuredLap(distance=s - s[0], speed=v, time=t_col, source=Path(table.path).name)
    return replace(track, measured=measured)


def parse_track(
    text: str,
    *,
    path: str = "track",
    name: str | None = None,
    closed: bool = True,
    mesh_m: float = DEFAULT_MESH_M,
    smoothing_length_m: float = DEFAULT_SMOOTHING_LENGTH_M,
) -> Track:
    """A Track from the text of a track file (any of the three forms, told apart by the header).

    Parameters
    ----------
    text : The CSV text.
    path : The file's name in error messages.
    name : Track name; default the file name without its suffix.
    closed : A circuit (default) or an open path (a sprint, a straight).
    mesh_m : Largest node spacing [m].
    smoothing_length_m : Standard deviation of the Gaussian that smooths κ(s) of a centreline
        or a logged lap [m] (0: none).
    """
    if not (MIN_MESH_M <= mesh_m <= MAX_MESH_M):
        raise TrackError(path, f"mesh_m must be within [{MIN_MESH_M:g}, {MAX_MESH_M:g}] m")
    table = read_table(text, path)
    if not table.rows:
        raise TrackError(path, "the file has a header but no data rows", line=table.header_line)
    names = {h.lower() for h in table.header}
    title = name or Path(path).stem
    if {"distance_m", "curvature_1pm"} <= names:
        track = _curvature_form(table, closed, mesh_m, title)
    elif {"x_m", "y_m"} <= names:
        track = _centreline_form(table, closed, mesh_m, title, smoothing_length_m)
    else:
        track = _logged_form(table, closed, mesh_m, title, smoothing_length_m)
    warnings = list(track.warnings)
    if closed and abs(abs(track.turn) - 2 * math.pi) > CLOSED_TURN_TOLERANCE:
        warnings.append(
            f"a closed track turns through ±360°; this one turns {track.turn * DEG_PER_RAD:.0f}° "
            "(an open path needs --open)"
        )
    return replace(
        track, sha256=track_sha256(text), source_points=len(table.rows), warnings=tuple(warnings)
    )


def read_track(path: str | Path, **options: Any) -> Track:
    """A Track from a file (see `parse_track` for the options)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8-sig")
    except OSError as exc:
        raise TrackError(str(p), f"cannot read: {exc.strerror or exc}") from exc
    except UnicodeDecodeError as exc:
        raise TrackError(str(p), f"not UTF-8 text ({exc.reason})") from exc
    return parse_track(text, path=str(p), **options)


# -- summary --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Corner:
    """A run of one turning direction that turns the car by at least CORNER_MIN_TURN."""

    start_m: float
    end_m: float
    apex_m: float
    """Distance of the largest |κ| [m]."""
    radius_m: float
    """Tightest radius [m]."""
    turn_deg: float
    """Heading change, positive to the left [deg]."""


def corners(track: Track) -> list[Corner]:
    """The track's corners: runs where |κ| ≥ CORNER_CURVATURE with one sign, turning ≥ 15°.

    On a closed track a corner through the finish line counts once.
    """
    s, k = track.distance, track.curvature
    n = s.size - 1 if track.closed else s.size
    sign = np.where(np.abs(k[:n]) >= CORNER_CURVATURE, np.sign(k[:n]), 0.0)
    runs: list[tuple[int, int]] = []
    start = None
    for i in range(n):
        if start is not None and sign[i] != sign[start]:
            runs.append((start, i))
            start = None
        if start is None and sign[i] != 0:
            start = i
    if start is not None:
        runs.append((start, n))
    if track.closed and len(runs) > 1 and runs[0][0] == 0 and runs[-1][1] == n:
        if sign[0] == sign[runs[-1][0]]:
            last = runs.pop()
            runs[0] = (last[0] - n, runs[0][1])
    out = []
    h = track.mesh
    for a, b in runs:
        idx = np.arange(a, b) % n
        turn = float(np.sum(k[idx]) * h)
        if abs(turn) < CORNER_MIN_TURN:
            continue
        apex = int(idx[np.argmax(np.abs(k[idx]))])
        out.append(
            Corner(
                start_m=float(s[idx[0]]),
                end_m=float(s[idx[-1]]),
                apex_m=float(s[apex]),
                radius_m=float(1.0 / abs(k[apex])),
                turn_deg=turn * DEG_PER_RAD,
            )
        )
    return out


def sector_starts(track: Track) -> list[tuple[int, float]]:
    """(sector number, start distance [m]) of each sector."""
    sec = track.sector
    starts = [0, *(np.flatnonzero(np.diff(sec) != 0) + 1).tolist()]
    if track.closed:
        starts = [i for i in starts if i < sec.size - 1]
    return [(int(sec[i]), float(track.distance[i])) for i in starts]


def track_json(track: Track) -> dict[str, Any]:
    """The `track` block of a lap result (SPEC §8, extended)."""
    tight = int(np.argmax(np.abs(track.curvature)))
    kappa = float(abs(track.curvature[tight]))
    return {
        "name": track.name,
        "length_m": track.length,
        "closed": track.closed,
        "sha256": track.sha256,
        "form": track.form,
        "mesh_m": track.mesh,
        "nodes": int(track.distance.size),
        "turn_deg": track.turn * DEG_PER_RAD,
        "corners": len(corners(track)),
        "tightest_radius_m": 1.0 / kappa if kappa > 0 else None,
        "tightest_at_m": float(track.distance[tight]) if kappa > 0 else None,
        "sectors": [{"index": k, "start_m": s0} for k, s0 in sector_starts(track)],
        "warnings": list(track.warnings),
    }


def track_summary(track: Track) -> dict[str, Any]:
    """What `cornerlab track` reports: the track block with the corner list."""
    return {
        "kind": "track",
        "track": track_json(track),
        "corners": [
            {
                "start_m": c.start_m,
                "end_m": c.end_m,
                "apex_m": c.apex_m,
                "radius_m": c.radius_m,
                "turn_deg": c.turn_deg,
                "direction": "left" if c.turn_deg > 0 else "right",
            }
            for c in corners(track)
        ],
    }


def curvature_csv(track: Track) -> str:
    """The resampled κ(s) as a curvature-form CSV (readable back by `read_track`)."""
    lines = [
        f"# {track.name}: resampled by cornerlab on a {track.mesh:.4g} m mesh "
        f"({'closed' if track.closed else 'open'})",
        "distance_m,curvature_1pm,sector",
    ]
    lines += [
        f"{s:.6f},{k:.9g},{int(n)}"
        for s, k, n in zip(track.distance, track.curvature, track.sector, strict=True)
    ]
    return "\n".join(lines) + "\n"
