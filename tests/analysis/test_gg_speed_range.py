"""g-g-V over the whole speed range (issue 17): every example setup from 5 km/h to its top
speed in 5 km/h steps, one speed per call and all speeds in one call. No exception, every speed
answered, the same envelope either way, and envelopes continuous in V except where the
limiting mechanism switches (and is labelled)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cornerlab.gg import Envelope, gg_envelopes, top_speed
from cornerlab.setup import vehicle_from_file
from cornerlab.units import KPH_PER_MPS, MPS_PER_KPH
from cornerlab.vehicle import Vehicle

EXAMPLES = Path(__file__).resolve().parents[2] / "examples" / "setups"
SETUPS = ("rwd-gt-car", "fwd-touring-car", "formula-student", "gt-car-tabled")
STEP_KPH = 5.0
LEVELS = 1
"""The pure-lateral level: the sweep checks the lateral, drive and braking extremes."""
STATUSES = {"ok", "tyre_range", "no_lateral_trim"}
"""What an envelope up to the top speed may be: computed, or flagged where the tyre data are
used beyond their range (the Formula Student file above 1.625 FNOMIN) or where the pure-lateral
level holds no trim next to the top speed."""


def _sweep(name: str) -> tuple[Vehicle, np.ndarray, list[Envelope], list[Envelope]]:
    vehicle = vehicle_from_file(EXAMPLES / f"{name}.json")
    top = top_speed(vehicle) * KPH_PER_MPS
    speeds = np.arange(STEP_KPH, top + 1e-9, STEP_KPH) * MPS_PER_KPH
    one = [gg_envelopes(vehicle, [v], ax_levels=LEVELS)[0] for v in speeds]
    many = gg_envelopes(vehicle, speeds, ax_levels=LEVELS)
    return vehicle, speeds, one, many


@pytest.fixture(scope="module", params=SETUPS)
def sweep(
    request: pytest.FixtureRequest,
) -> tuple[Vehicle, np.ndarray, list[Envelope], list[Envelope]]:
    return _sweep(request.param)


def _extremes(env: Envelope) -> dict[str, tuple[float, tuple[object, ...]]]:
    """Lateral (pure, left), drive and braking extremes with the label of what limits them."""
    out = {}
    for side, key in (("drive", "drive"), ("braking", "braking")):
        m = env.side.index(side)
        out[key] = (float(env.tangential_accel[m]), (env.limit[m], env.axle[m]))
    k = env.level_index(0.0)
    if k is not None:
        m = next(
            i
            for i, (s, a) in enumerate(zip(env.side, env.tangential_accel, strict=True))
            if s == "left" and a == 0.0
        )
        branch = None if not np.isfinite(env.stability[m]) else env.stability[m] > 0
        out["lateral"] = (float(env.lateral_accel[m]), (env.limit[m], env.axle[m], branch))
    return out


def test_every_speed_is_answered_the_same_either_way(sweep) -> None:  # type: ignore[no-untyped-def]
    _, speeds, one, many = sweep
    assert len(one) == len(many) == speeds.size
    for a, b in zip(one, many, strict=True):
        assert a.speed == b.speed
        assert a.status == b.status and a.status in STATUSES, (a.speed, a.status, a.reason)
        # Flagged envelopes say why; at the top speed the pure-lateral level may find no trim
        # (cornering at a_t = 0 needs power the car no longer has).
        assert (a.reason is None) == (a.status == "ok")
        assert a.side == b.side and a.limit == b.limit and a.axle == b.axle
        np.testing.assert_allclose(b.tangential_accel, a.tangential_accel, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(b.lateral_accel, a.lateral_accel, rtol=1e-9, atol=1e-9)


def test_envelopes_are_continuous_in_speed(sweep) -> None:  # type: ignore[no-untyped-def]
    vehicle, speeds, one, _ = sweep
    rows = [_extremes(e) for e in one]
    ok = np.array([e.status == "ok" for e in one])
    # Flags only where they belong: tyre_range where points use the tyre data beyond their
    # range (the Formula Student file from about 80 km/h), no_lateral_trim at the top speed.
    for e in one:
        assert (e.status == "tyre_range") == bool(np.any(e.tyre_warning))
    assert ok.mean() >= (0.4 if vehicle.name.startswith("Formula") else 0.9), ok
    for key in ("lateral", "drive", "braking"):
        values = np.array([r[key][0] if key in r else np.nan for r in rows])
        labels = [r[key][1] if key in r else None for r in rows]
        assert np.all(np.isfinite(values[ok])), (key, values)
        d = np.diff(values)
        for k in range(1, values.size - 1):
            if not (ok[k - 1 : k + 2].all() and labels[k - 1] == labels[k] == labels[k + 1]):
                continue
            # A jump J makes a second difference of J against first differences of J and the
            # trend; a smooth curve's is small against its first differences (V^2 growth on the
            # steering lock: 2 h^2 against (2V + h) h) or against its value (a smooth maximum,
            # as where the power starts to limit the lateral limit near the top speed: 2.5 %
            # here). A jump must exceed both to fail; 0.01 m/s^2 is the search resolution.
            second = abs(d[k] - d[k - 1])
            allowed = max(0.75 * max(abs(d[k]), abs(d[k - 1])), 0.03 * abs(values[k])) + 0.01
            assert second <= allowed, (
                f"{key} at {speeds[k] * KPH_PER_MPS:.0f} km/h: {values[k - 1 : k + 2]} "
                f"labels {labels[k - 1 : k + 2]}"
            )
