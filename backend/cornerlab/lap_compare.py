"""A measured lap beside the simulated one: speed and delta time against distance, grip factor.

The measured trace (a logged-lap track file, or any telemetry CSV with distance or time and
speed) is put on the track's distance: its distance is scaled so its length is the track's (a
logger's odometer and the path's length differ by a few per mille; the scale is reported), then
interpolated at the lap's nodes. Its time is the logged time where the log has one, else
∫ ds / V. Delta time is measured minus simulated, positive where the driver is behind.

An uncalibrated quasi-steady lap is typically several per cent fast: the car's envelope is what
the model's tyres give, the driver uses less of it. The grip factor is the one scale λ on the
whole g-g-V (every acceleration times λ, the top speed unchanged) that fits the simulated speed
trace to the measured one in least squares over the nodes where the log moves at 5 m/s or more;
bounded Brent (`scipy.optimize.minimize_scalar`) on λ ∈ [0.5, 1.5].
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from cornerlab.track import LOG_MIN_SPEED, MeasuredLap, TrackError, logged_column, read_table

GRIP_BOUNDS = (0.5, 1.5)
"""Range searched for the grip factor [-]."""
GRIP_TOLERANCE = 1e-4
"""Absolute tolerance of the fitted grip factor [-]."""


class SimulatedLap(Protocol):
    """What the comparison reads of a simulated lap (`cornerlab.lap.LapSolution`)."""

    @property
    def distance(self) -> np.ndarray: ...
    @property
    def speed(self) -> np.ndarray: ...
    @property
    def time(self) -> np.ndarray: ...
    @property
    def lap_time(self) -> float: ...


def read_measured_lap(path: str | Path) -> MeasuredLap:
    """A measured speed trace from a CSV file (see `parse_measured_lap`)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8-sig")
    except OSError as exc:
        raise TrackError(str(p), f"cannot read: {exc.strerror or exc}") from exc
    return parse_measured_lap(text, path=str(p))


def parse_measured_lap(text: str, *, path: str = "measured") -> MeasuredLap:
    """A measured speed trace from CSV text with distance (or time) and speed columns.

    Units and column names as for a logged-lap track file (`cornerlab.track`); `path` names the
    file in errors.
    """
    p = Path(path)
    table = read_table(text, str(p))
    if len(table.rows) < 2:
        raise TrackError(str(p), "a measured lap needs at least 2 data rows")
    speed_col = logged_column(table, "speed")
    dist = logged_column(table, "distance")
    time_col = logged_column(table, "time")
    if speed_col is None or (dist is None and time_col is None):
        raise TrackError(
            str(p),
            f"the header ({', '.join(table.header)}) needs a speed column and a distance or "
            "time column",
            line=table.header_line,
        )
    i, f, _ = speed_col
    v = table.numbers(i) * f
    t = None
    if time_col is not None:
        j, g, _ = time_col
        t = table.numbers(j) * g
        t = t - t[0]
    if dist is not None:
        j, g, _ = dist
        s = table.numbers(j) * g
        s = s - s[0]
        column = table.header[j]
    else:
        assert t is not None
        s = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))])
        column = table.header[time_col[0]] if time_col else ""
    bad = np.flatnonzero(np.diff(s) <= 0)
    if bad.size:
        n = int(bad[0]) + 1
        raise TrackError(str(p), "distance does not increase", line=table.lines[n], column=column)
    return MeasuredLap(distance=s, speed=v, time=t, source=p.name)


def _on_track(measured: MeasuredLap, distance: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Measured speed and time at the track's nodes, and the distance scale used."""
    length = float(distance[-1])
    scale = length / float(measured.distance[-1])
    s = measured.distance * scale
    v = np.interp(distance, s, measured.speed)
    if measured.time is not None:
        t = np.interp(distance, s, measured.time)
    else:
        mean = 0.5 * (v[1:] + v[:-1])
        with np.errstate(divide="ignore"):
            dt = np.where(mean > 0, np.diff(distance) / mean, np.inf)
        t = np.concatenate([[0.0], np.cumsum(dt)])
    return v, t, scale


def fit_grip_factor(
    measured_speed: np.ndarray,
    simulate: Callable[[float], np.ndarray],
    *,
    weights: np.ndarray | None = None,
) -> tuple[float, float]:
    """The scale λ minimising Σ w (V_sim(λ) − V_measured)² over the nodes.

    Parameters
    ----------
    measured_speed : Measured V at the nodes [m/s].
    simulate : λ -> simulated V at the nodes [m/s].
    weights : Per-node weights (default 1).

    Returns
    -------
    (λ, RMS speed error at λ [m/s]).
    """
    from scipy.optimize import minimize_scalar

    w = np.ones_like(measured_speed) if weights is None else weights

    def cost(scale: float) -> float:
        return float(np.sum(w * (simulate(scale) - measured_speed) ** 2) / np.sum(w))

    best = minimize_scalar(
        cost, bounds=GRIP_BOUNDS, method="bounded", options={"xatol": GRIP_TOLERANCE}
    )
    return float(best.x), float(np.sqrt(best.fun))


def compare_measured(
    measured: MeasuredLap, lap: SimulatedLap, simulate: Callable[[float], SimulatedLap]
) -> dict[str, Any]:
    """The `measured` block of a lap result: the trace on the track, delta time, grip factor.

    Parameters
    ----------
    measured : The measured lap.
    lap : The simulated lap.
    simulate : λ -> the same lap on the g-g-V scaled by λ.
    """
    v_meas, t_meas, scale = _on_track(measured, lap.distance)
    weights = (v_meas >= LOG_MIN_SPEED).astype(float)
    if not np.any(weights):
        weights = np.ones_like(v_meas)
    grip, rms = fit_grip_factor(v_meas, lambda g: simulate(g).speed, weights=weights)
    fitted = simulate(grip)
    rms_raw = float(np.sqrt(np.sum(weights * (lap.speed - v_meas) ** 2) / np.sum(weights)))
    return {
        "source": measured.source,
        "distance_scale": scale,
        "lap_time_s": float(t_meas[-1]),
        "speed_mps": v_meas,
        "time_s": t_meas,
        "delta_time_s": t_meas - lap.time,
        "rms_speed_error_mps": rms_raw,
        "grip_factor": grip,
        "fitted": {
            "lap_time_s": fitted.lap_time,
            "speed_mps": fitted.speed,
            "delta_time_s": t_meas - fitted.time,
            "rms_speed_error_mps": rms,
        },
    }
