"""Write `synthetic-gt-lap.csv`: a made-up, deterministic log of a GT car lap (not measured).

A speed profile of corners, straights and braking zones is integrated at 5 Hz from
hand-chosen accelerations (in g) with a little seeded noise. It exists to exercise the
telemetry import and the envelope-usage report (`cornerlab gg --telemetry`); it is not data
of any real car. Run: python examples/telemetry/make_synthetic_lap.py
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

RATE_HZ = 5.0
G = 9.80665


def lap() -> list[tuple[float, float, float, float]]:
    """Rows (time [s], speed [km/h], ax [g], ay [g])."""
    rng = np.random.default_rng(20240601)
    dt = 1.0 / RATE_HZ
    v = 80.0 / 3.6
    t = 0.0
    rows: list[tuple[float, float, float, float]] = []

    def run(seconds: float, ax_g, ay_g) -> None:  # type: ignore[no-untyped-def]
        nonlocal v, t
        n = round(seconds * RATE_HZ)
        for k in range(n):
            f = k / max(n - 1, 1)
            ax = ax_g(f, v * 3.6) + rng.normal(0.0, 0.015)
            ay = ay_g(f, v * 3.6) + rng.normal(0.0, 0.015)
            rows.append((round(t, 2), round(v * 3.6, 2), round(ax, 4), round(ay, 4)))
            v = max(v + ax * G * dt, 5.0)
            t += dt

    def drive(speed_kph: float) -> float:
        # Traction-limited at low speed, power-limited (falling with speed) above.
        return min(0.55, 0.55 * 110.0 / speed_kph) - 0.04 * (speed_kph / 160.0) ** 2

    run(3.0, lambda f, s: -0.03, lambda f, s: 0.85)  # left corner, 80 km/h
    run(2.0, lambda f, s: 0.45 * f, lambda f, s: 0.85 * (1 - f))  # exit
    run(12.0, lambda f, s: drive(s), lambda f, s: 0.0)  # straight
    run(3.2, lambda f, s: -1.25, lambda f, s: 0.0)  # braking
    run(1.0, lambda f, s: -1.25 + 0.7 * f, lambda f, s: -0.6 * f)  # trail braking
    run(3.0, lambda f, s: -0.02, lambda f, s: -0.9)  # right corner
    run(2.0, lambda f, s: 0.4 * f, lambda f, s: -0.9 * (1 - f))  # exit
    run(5.0, lambda f, s: drive(s), lambda f, s: 0.0)  # short straight
    run(3.0, lambda f, s: 0.05, lambda f, s: 1.0)  # fast left
    run(1.5, lambda f, s: drive(s) * f, lambda f, s: 1.0 * (1 - f))
    run(2.5, lambda f, s: -1.1, lambda f, s: 0.0)  # braking
    run(3.0, lambda f, s: -0.02, lambda f, s: -0.8)  # hairpin right
    run(3.0, lambda f, s: 0.5 * f, lambda f, s: -0.8 * (1 - f))  # exit
    return rows


def main() -> None:
    out = Path(__file__).with_name("synthetic-gt-lap.csv")
    lines = [
        "# synthetic GT-car lap for cornerlab examples and tests (made up, not measured)",
        "time_s,speed_kph,ax_g,ay_g",
    ]
    lines += [f"{t:.2f},{v:.2f},{ax:.4f},{ay:.4f}" for t, v, ax, ay in lap()]
    out.write_text("\n".join(lines) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
