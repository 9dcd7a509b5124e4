"""Write the example tracks of `examples/tracks/` (made up by cornerlab, no third-party data).

- `skidpad.csv`: a 40 m radius circle (curvature form, closed).
- `oval.csv`: two 400 m straights joined by 80 m half circles through 20 m spirals, as a
  centreline in the TUMFTM racetrack-database layout (points every 5 m, header as a comment,
  widths 6 m each side, first point not repeated).
- `circuit.csv`: a generated road circuit of about 5 km (curvature form with three sectors):
  a hairpin, slow and medium corners, a chicane, fast sweepers and esses, every corner entered
  and left through a linear-curvature spiral. Two straights are lengthened or shortened so the
  path closes exactly, and the last corner's angle makes the heading turn through -360 degrees.
- `straight.csv`: 1000 m of straight line (curvature form; run it with --open).

Run: python examples/tracks/make_tracks.py [OUTPUT_DIR]
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROW_M = 5.0
"""Largest spacing of the rows written between element ends [m]."""

# (kind, length [m] or radius [m], angle [deg], sector); "S" straight, "C" corner (negative
# angle = right turn). Straights marked "A" absorb the closing error.
CIRCUIT: list[tuple[str, float, float, int]] = [
    ("A", 800.0, 0.0, 1),  # start-finish straight
    ("C", 15.0, -170.0, 1),  # T1 hairpin
    ("S", 250.0, 0.0, 1),
    ("C", 60.0, 60.0, 1),  # T2
    ("S", 700.0, 0.0, 1),
    ("C", 250.0, -70.0, 1),  # T3, fast
    ("S", 1300.0, 0.0, 2),
    ("C", 45.0, -90.0, 2),  # T4
    ("S", 200.0, 0.0, 2),
    ("C", 30.0, 45.0, 2),  # T5-T6 chicane
    ("S", 15.0, 0.0, 2),
    ("C", 30.0, -45.0, 2),
    ("A", 500.0, 0.0, 2),  # back straight
    ("C", 120.0, -120.0, 2),  # T7
    ("S", 200.0, 0.0, 3),
    ("C", 35.0, 60.0, 3),  # T8
    ("S", 120.0, 0.0, 3),
    ("C", 150.0, -50.0, 3),  # T9-T10 esses
    ("S", 20.0, 0.0, 3),
    ("C", 150.0, 50.0, 3),
    ("S", 150.0, 0.0, 3),
    ("C", 80.0, -60.0, 3),  # T11
    ("S", 150.0, 0.0, 3),
    ("C", 25.0, 70.0, 3),  # T12, slow left
    ("S", 150.0, 0.0, 3),
    ("C", 100.0, 0.0, 3),  # T13 onto the straight: angle set by the closure
]


def spiral_length(radius: float) -> float:
    """Entry/exit spiral length: a quarter of the radius, between 10 and 40 m."""
    return float(np.clip(0.25 * radius, 10.0, 40.0))


def corner_pieces(radius: float, angle_deg: float) -> list[tuple[float, float, float]]:
    """(length, κ at start, κ at end) pieces: spiral in, arc, spiral out."""
    k = math.copysign(1.0 / radius, angle_deg)
    lt = spiral_length(radius)
    arc = math.radians(abs(angle_deg)) * radius - lt  # the two spirals turn by lt / R
    if arc < 0:
        raise ValueError(f"corner R {radius} m, {angle_deg} deg is too short for its spirals")
    return [(lt, 0.0, k), (arc, k, k), (lt, k, 0.0)]


def profile(elements: list[tuple[str, float, float, int]]) -> tuple[list, list]:
    """Pieces (length, κ0, κ1, sector) and the index of the first piece of each element."""
    pieces, first = [], []
    for kind, size, angle, sector in elements:
        first.append(len(pieces))
        if kind in ("S", "A"):
            pieces.append((size, 0.0, 0.0, sector))
        else:
            pieces += [(*p, sector) for p in corner_pieces(size, angle)]
    return pieces, first


def integrate(pieces: list) -> tuple[float, float, float]:
    """End heading and position of a piece list from (0, 0) heading 0."""
    x = y = theta = 0.0
    for length, k0, k1, _ in pieces:
        n = max(1, math.ceil(length / 0.05))
        h = length / n
        for i in range(n):
            # Midpoint rule in heading: exact for the linear κ of a piece to O(h^2).
            s = (i + 0.5) * h
            th = theta + k0 * s + 0.5 * (k1 - k0) / length * s * s
            x += h * math.cos(th)
            y += h * math.sin(th)
        theta += 0.5 * (k0 + k1) * length
    return theta, x, y


def closed_circuit() -> list[tuple[str, float, float, int]]:
    elements = list(CIRCUIT)
    # The last corner makes the total heading -360 degrees.
    turned = sum(angle for kind, _, angle, _ in elements[:-1] if kind == "C")
    kind, radius, _, sector = elements[-1]
    elements[-1] = (kind, radius, -360.0 - turned, sector)
    # The end point is linear in the lengths of the two "A" straights (fixed headings).
    adjustable = [i for i, e in enumerate(elements) if e[0] == "A"]
    headings = []
    for i in adjustable:
        pieces, _ = profile(elements[:i])
        headings.append(integrate(pieces)[0])
    _, gx, gy = integrate(profile(elements)[0])
    a = np.array([[math.cos(h) for h in headings], [math.sin(h) for h in headings]])
    change = np.linalg.solve(a, [-gx, -gy])
    for i, d in zip(adjustable, change, strict=True):
        kind, length, angle, sector = elements[i]
        if length + d < 100.0:
            raise ValueError(f"straight {i} would be {length + d:.0f} m long")
        elements[i] = (kind, length + float(d), angle, sector)
    return elements


def rows(pieces: list) -> list[tuple[float, float, int]]:
    """(distance, κ, sector) rows: every piece end, and points at most ROW_M apart."""
    out = [(0.0, pieces[0][1], pieces[0][3])]
    s = 0.0
    for length, k0, k1, sector in pieces:
        n = max(1, math.ceil(length / ROW_M))
        for i in range(1, n + 1):
            f = i / n
            out.append((s + f * length, k0 + f * (k1 - k0), sector))
        s += length
    return out


def write_curvature(path: Path, title: str, data: list[tuple[float, float, int]]) -> None:
    lines = [f"# {title}", "distance_m,curvature_1pm,sector"]
    lines += [f"{s:.3f},{k:.9f},{n}" for s, k, n in data]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def write_oval(path: Path) -> None:
    straight, radius = 400.0, 80.0
    lt = spiral_length(radius)
    half = [
        (lt, 0.0, 1 / radius, 1),
        (math.pi * radius - lt, 1 / radius, 1 / radius, 1),
        (lt, 1 / radius, 0.0, 1),
    ]
    pieces = [(straight, 0.0, 0.0, 1), *half, (straight, 0.0, 0.0, 1), *half]
    total = sum(p[0] for p in pieces)
    n = round(total / 5.0)
    s_points = np.linspace(0.0, total, n + 1)[:-1]  # first point not repeated
    # Position along the pieces by fine integration of the heading.
    fine = np.linspace(0.0, total, 200_001)
    ends = np.cumsum([0.0] + [p[0] for p in pieces])
    kappa = np.zeros_like(fine)
    for (length, k0, k1, _), a in zip(pieces, ends[:-1], strict=True):
        inside = (fine >= a) & (fine <= a + length)
        kappa[inside] = k0 + (k1 - k0) * (fine[inside] - a) / length

    def trapezoid(values: np.ndarray) -> np.ndarray:
        return np.concatenate([[0.0], np.cumsum(0.5 * (values[1:] + values[:-1]) * np.diff(fine))])

    theta = trapezoid(kappa)
    x, y = trapezoid(np.cos(theta)), trapezoid(np.sin(theta))
    px, py = np.interp(s_points, fine, x), np.interp(s_points, fine, y)
    lines = [
        "# oval: 400 m straights, 80 m half circles with spirals (made up by cornerlab)",
        "# x_m,y_m,w_tr_right_m,w_tr_left_m",
    ]
    lines += [f"{a:.4f},{b:.4f},6.0,6.0" for a, b in zip(px, py, strict=True)]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def main(out: Path = HERE) -> None:
    radius = 40.0
    circle = 2 * math.pi * radius
    write_curvature(
        out / "skidpad.csv",
        "skidpad: a 40 m radius circle, counter-clockwise (made up by cornerlab)",
        [(s, 1 / radius, 1) for s in np.linspace(0.0, circle, 51)],
    )
    write_curvature(
        out / "straight.csv",
        "straight: 1000 m, run it with --open (made up by cornerlab)",
        [(0.0, 0.0, 1), (1000.0, 0.0, 1)],
    )
    pieces, _ = profile(closed_circuit())
    data = rows(pieces)
    length = data[-1][0]
    write_curvature(
        out / "circuit.csv",
        f"circuit: a generated {length / 1000:.2f} km road course, clockwise, 13 corners "
        "(made up by cornerlab)",
        data,
    )
    write_oval(out / "oval.csv")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else HERE)
